//! Narrow phase between two dilated convex bodies by closest features.
//!
//! Contacts of a body pair (range r_a + r_b):
//! - every vertex of a's core within range of b's core, with its exact closest point on b
//!   (face interior, edge or vertex), and likewise every vertex of b against a's core;
//!   a mutual vertex-vertex pair is kept once;
//! - every edge pair whose closest points are interior to both edges, within range, and
//!   whose connecting direction lies in both edges' normal cones (Voronoi test, so an
//!   edge pair never double counts a vertex or face contact).
//!
//! Face-to-face contact thus yields several contacts (vertices inside the other face and
//! crossing edges), as in dilated-polyhedron codes. Cheap rejects: a vertex whose largest
//! face-plane distance is beyond range, and an edge with both ends beyond range of one face
//! plane of the other core, cannot touch.

use glam::{DQuat, DVec3};

use crate::posed::{PosedBuffer, PosedCore};
use crate::shape::{ConvexShape, Feature};

/// Position and orientation of a body (body frame → world: x = position + rotation · x_b).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    /// World position of the body-frame origin (the centre of mass).
    pub position: DVec3,
    /// Rotation body → world (unit quaternion).
    pub rotation: DQuat,
}

/// Feature-pair kind: a vertex of body a (key low bits: vertex id).
pub const KIND_VERTEX_A: u64 = 0;
/// Feature-pair kind: a vertex of body b (or of the wall).
pub const KIND_VERTEX_B: u64 = 1;
/// Feature-pair kind: edge of a × edge of b.
pub const KIND_EDGE_EDGE: u64 = 2;

/// Packs a feature-pair key: kind in bits 62-63, id on a in bits 31-61, id on b in 0-30.
#[inline]
pub fn feature_key(kind: u64, id_a: u32, id_b: u32) -> u64 {
    (kind << 62) | ((id_a as u64 & 0x7fff_ffff) << 31) | (id_b as u64 & 0x7fff_ffff)
}

/// One contact between a feature of body a and a feature of body b.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureContact {
    /// Feature-pair key ([`feature_key`]); the history store is keyed by it.
    pub key: u64,
    /// Contact point (world), halfway between the dilated surfaces.
    pub point: DVec3,
    /// Unit normal from a towards b (world).
    pub normal: DVec3,
    /// Signed distance between the cores along the normal (negative: cores interpenetrate).
    pub core_distance: f64,
    /// Overlap δ = r_a + r_b − d (> 0).
    pub overlap: f64,
    /// Effective Hertz radius R*: the dilation radius of the vertex side for a vertex
    /// contact, (r_a + r_b)/4 for an edge-edge contact (r_d/2 for equal radii).
    pub r_star: f64,
}

/// Reusable buffers of the narrow phase (one per thread).
#[derive(Default, Debug, Clone)]
pub struct NarrowScratch {
    pose_a: PosedBuffer,
    pose_b: PosedBuffer,
    work: NarrowWork,
    cached_queries: u64,
    cacheable_queries: u64,
}

impl NarrowScratch {
    /// How many vertex queries of [`posed_contacts_cached`] a cached closest feature
    /// decided (without a search) through this scratch (a statistic).
    pub fn cached_queries(&self) -> u64 {
        self.cached_queries
    }

    /// How many vertex queries of [`posed_contacts_cached`] between two tetrahedra (the
    /// ones the cache serves) ran through this scratch, cached or searched.
    pub fn cacheable_queries(&self) -> u64 {
        self.cacheable_queries
    }
}

#[derive(Default, Debug, Clone)]
struct NarrowWork {
    plane: Vec<f64>,
    plane_b: Vec<f64>,
    feat_a: Vec<Option<Feature>>,
    near_b: Vec<NearEdge>,
    /// n_g · d̂_k for every face g of a and near edge k of b (face-major).
    normal_dot_b: Vec<f64>,
    /// n_h · d̂ for every face h of b and the current edge of a.
    normal_dot_a: Vec<f64>,
    beyond_a: Vec<u64>,
    beyond_b: Vec<u64>,
}

/// Per point (row of `plane`, `n_faces` wide): the bits of the faces among the first 64
/// whose plane it lies at least `range` beyond. Faces past 64 get no bit, so every test
/// built on the masks stays a sufficient condition for "cannot touch".
#[inline]
fn beyond_masks(plane: &[f64], n_points: usize, n_faces: usize, range: f64, out: &mut Vec<u64>) {
    // Resized and written in place: small extends cost more than their work here.
    set_len(out, n_points, 0);
    if n_faces == 0 {
        out.fill(0);
        return;
    }
    for (m, row) in out.iter_mut().zip(plane.chunks_exact(n_faces)) {
        let mut bits = 0u64;
        for (f, s) in row[..row.len().min(64)].iter().enumerate() {
            bits |= ((*s >= range) as u64) << f;
        }
        *m = bits;
    }
}

/// An edge of b that may touch a: id, adjacent faces, the sign of its into-face vectors,
/// 1/length, start, direction and squared length.
#[derive(Clone, Copy, Debug)]
struct NearEdge {
    id: u32,
    faces: [u16; 2],
    sign: f64,
    inv_len: f64,
    start: DVec3,
    dir: DVec3,
    len2: f64,
}

/// `v.resize(n, fill)`, with the (usual) case of an unchanged length kept inline.
#[inline(always)]
pub(crate) fn set_len<T: Clone>(v: &mut Vec<T>, n: usize, fill: T) {
    if v.len() != n {
        v.resize(n, fill);
    }
}

/// Effective radius of a vertex contact: the vertex's own dilation sphere, or the other
/// side's where the vertex side is sharp.
#[inline]
pub(crate) fn vertex_r_star(r_vertex: f64, r_other: f64) -> f64 {
    if r_vertex > 0.0 { r_vertex } else { r_other }
}

/// The contact of a vertex (of either body) with the other core: `on_a` the closest-point
/// pair's end on a's core, `normal` from a to b, `distance` between the cores.
#[inline(always)]
fn vertex_contact(
    key: u64,
    on_a: DVec3,
    normal: DVec3,
    distance: f64,
    (r_a, range): (f64, f64),
    r_star: f64,
) -> FeatureContact {
    let overlap = range - distance;
    FeatureContact {
        key,
        point: on_a + normal * (r_a - 0.5 * overlap),
        normal,
        core_distance: distance,
        overlap,
        r_star,
    }
}

/// Interior closest points of two non-parallel segments: (s, t, p on 1, q on 2).
#[inline]
pub(crate) fn segment_interior(
    p1: DVec3,
    q1: DVec3,
    p2: DVec3,
    q2: DVec3,
) -> Option<(f64, f64, DVec3, DVec3)> {
    let (d1, d2) = (q1 - p1, q2 - p2);
    segment_interior_from(p1, d1, d1.length_squared(), p2, d2, d2.length_squared())
}

/// [`segment_interior`] of the segments `p1 + s d1` and `p2 + t d2` with their squared
/// lengths `a` and `e` given (hoisted out of the narrow phase's edge-pair loop).
#[inline]
fn segment_interior_from(
    p1: DVec3,
    d1: DVec3,
    a: f64,
    p2: DVec3,
    d2: DVec3,
    e: f64,
) -> Option<(f64, f64, DVec3, DVec3)> {
    let r = p1 - p2;
    let b = d1.dot(d2);
    let c = d1.dot(r);
    let f = d2.dot(r);
    let denom = a * e - b * b;
    if denom <= 1e-12 * a * e {
        return None;
    }
    // Interior test on the numerators (denom > 0), dividing only for the survivors.
    let s_num = b * f - c * e;
    let t_num = a * f - b * c;
    const EPS: f64 = 1e-12;
    let (lo, hi) = (EPS * denom, (1.0 - EPS) * denom);
    if s_num <= lo || s_num >= hi || t_num <= lo || t_num >= hi {
        return None;
    }
    let inv = 1.0 / denom;
    let (s, t) = (s_num * inv, t_num * inv);
    Some((s, t, p1 + d1 * s, p2 + d2 * t))
}

/// Tolerance of the edge normal-cone test (cosine).
const CONE_TOL: f64 = 1e-9;

/// Edge-edge feature test: interior closest points of edges (p1, q1) and (p2, q2), closer
/// than `range`, with the direction u from edge 1 to edge 2 inside edge 1's normal cone
/// (`u · t <= 0` for its into-face vectors `t1`) and −u inside edge 2's.
/// Returns (closest point on edge 1, u, distance).
#[inline]
pub(crate) fn edge_edge(
    p1: DVec3,
    q1: DVec3,
    t1: &[DVec3; 2],
    p2: DVec3,
    q2: DVec3,
    t2: &[DVec3; 2],
    range: f64,
) -> Option<(DVec3, DVec3, f64)> {
    let (_, _, pa, qb) = segment_interior(p1, q1, p2, q2)?;
    let diff = qb - pa;
    let d = diff.length();
    if d >= range || d <= 0.0 {
        return None;
    }
    let u = diff / d;
    if t1.iter().any(|t| t.dot(u) > CONE_TOL) || t2.iter().any(|t| t.dot(-u) > CONE_TOL) {
        return None;
    }
    Some((pa, u, d))
}

/// Appends the contacts between dilated bodies a and b to `out` (sorted by key): poses
/// both cores and runs [`posed_contacts`].
#[allow(clippy::too_many_arguments)]
pub fn body_contacts(
    a: &ConvexShape,
    pose_a: &Pose,
    r_a: f64,
    b: &ConvexShape,
    pose_b: &Pose,
    r_b: f64,
    scratch: &mut NarrowScratch,
    out: &mut Vec<FeatureContact>,
) {
    let NarrowScratch {
        pose_a: buf_a,
        pose_b: buf_b,
        work,
        ..
    } = scratch;
    let ca = buf_a.pose(a, pose_a);
    let cb = buf_b.pose(b, pose_b);
    contacts(&ca, r_a, &cb, r_b, work, None, out);
}

/// Appends the contacts between dilated bodies a and b, given their cores posed in the
/// world frame (`ca`, `cb`, e.g. from [`crate::PosedCores`]), to `out` (sorted by key).
#[allow(clippy::too_many_arguments)]
pub fn posed_contacts(
    ca: &PosedCore<'_>,
    r_a: f64,
    cb: &PosedCore<'_>,
    r_b: f64,
    scratch: &mut NarrowScratch,
    out: &mut Vec<FeatureContact>,
) {
    contacts(ca, r_a, cb, r_b, &mut scratch.work, None, out);
}

/// No separating-axis witness yet ([`posed_contacts_cached`]).
pub const NO_WITNESS: u32 = u32::MAX;

/// What a body pair carries from step to step to skip work in [`posed_contacts_cached`].
/// It never changes a contact: any cache gives exactly the contacts of
/// [`posed_contacts`], so it need not be checkpointed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PairCache {
    /// The separating-axis witness (an edge pair of a non-touching pair), or
    /// [`NO_WITNESS`].
    pub witness: u32,
    /// For two tetrahedra: each vertex's closest feature on the other core last step, one
    /// byte per vertex (a's four, then b's; 0 for none), tried before a search
    /// ([`PosedCore::closest_cached`]).
    pub features: u64,
}

impl Default for PairCache {
    fn default() -> Self {
        Self {
            witness: NO_WITNESS,
            features: 0,
        }
    }
}

/// One byte for a feature of id below 64 (0: none).
#[inline(always)]
fn feature_code(f: Option<Feature>) -> u64 {
    match f {
        Some(Feature::Face(k)) if k < 64 => 0x40 | k as u64,
        Some(Feature::Edge(k)) if k < 64 => 0x80 | k as u64,
        Some(Feature::Vertex(k)) if k < 64 => 0xc0 | k as u64,
        _ => 0,
    }
}

#[inline(always)]
fn feature_of(code: u64) -> Option<Feature> {
    let k = (code & 0x3f) as u32;
    match code & 0xc0 {
        0x40 => Some(Feature::Face(k)),
        0x80 => Some(Feature::Edge(k)),
        0xc0 => Some(Feature::Vertex(k)),
        _ => None,
    }
}

/// A pair without contact for which no edge axis separates the cores (their closest
/// features are not an edge pair): not searched again until it touches or the pair list
/// is rebuilt.
const WITNESS_NOT_FOUND: u32 = u32::MAX - 1;

/// Relative margin of the witness test: a pair is skipped only if its cores are at least
/// range (1 + 1e-9) apart along the witness axis, far beyond the narrow phase's round-off,
/// so a skipped pair is one the narrow phase would have found no contact for.
const WITNESS_MARGIN: f64 = 1e-9;

/// Whether the axis d_a × d_b of edge `ea` of a and edge `eb` of b separates the posed
/// cores by at least range (1 + margin). Exact as a sufficient condition: the gap between
/// the projections of the two vertex sets on any axis is a lower bound of the distance.
#[inline]
fn edge_axis_separates(
    ca: &PosedCore<'_>,
    cb: &PosedCore<'_>,
    ea: usize,
    eb: usize,
    range: f64,
) -> bool {
    let (Some(e1), Some(e2)) = (ca.edges.get(ea), cb.edges.get(eb)) else {
        return false;
    };
    let d1 = ca.vertices[e1.v[1] as usize] - ca.vertices[e1.v[0] as usize];
    let d2 = cb.vertices[e2.v[1] as usize] - cb.vertices[e2.v[0] as usize];
    let u = d1.cross(d2);
    let uu = u.length_squared();
    if uu.is_nan() || uu <= 0.0 {
        return false;
    }
    let (mut lo_a, mut hi_a) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in ca.vertices {
        let x = u.dot(*v);
        lo_a = lo_a.min(x);
        hi_a = hi_a.max(x);
    }
    let (mut lo_b, mut hi_b) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in cb.vertices {
        let x = u.dot(*v);
        lo_b = lo_b.min(x);
        hi_b = hi_b.max(x);
    }
    let gap = (lo_b - hi_a).max(lo_a - hi_b);
    let need = range * (1.0 + WITNESS_MARGIN);
    gap > 0.0 && gap * gap >= need * need * uu
}

/// An edge pair whose cross-product axis separates the cores by at least the range, as a
/// witness code `ea << 16 | eb`, or [`NO_WITNESS`].
fn find_edge_witness(ca: &PosedCore<'_>, cb: &PosedCore<'_>, range: f64) -> u32 {
    for ea in 0..ca.edges.len() {
        for eb in 0..cb.edges.len() {
            if edge_axis_separates(ca, cb, ea, eb, range) {
                return (ea as u32) << 16 | eb as u32;
            }
        }
    }
    NO_WITNESS
}

/// [`posed_contacts`] with a per-pair cache carried from step to step ([`PairCache`]):
/// - a pair that had no contact keeps the edge pair whose axis separated its cores, and
///   while that axis still separates them by the range the narrow phase is skipped (it
///   would find nothing: see [`WITNESS_MARGIN`]; about 40 % of a dense bed's candidates);
/// - two tetrahedra keep each vertex's closest feature, and a vertex still inside that
///   feature's Voronoi region (by a margin) takes it without a search.
///
/// The contacts are exactly those of [`posed_contacts`], whatever the cache.
#[allow(clippy::too_many_arguments)]
pub fn posed_contacts_cached(
    ca: &PosedCore<'_>,
    r_a: f64,
    cb: &PosedCore<'_>,
    r_b: f64,
    cache: &mut PairCache,
    scratch: &mut NarrowScratch,
    out: &mut Vec<FeatureContact>,
) {
    let range = r_a + r_b;
    let witness = &mut cache.witness;
    if *witness < WITNESS_NOT_FOUND {
        let (ea, eb) = ((*witness >> 16) as usize, (*witness & 0xffff) as usize);
        if edge_axis_separates(ca, cb, ea, eb, range) {
            return;
        }
        *witness = NO_WITNESS;
    }
    let n0 = out.len();
    let [cached, cacheable] = contacts(
        ca,
        r_a,
        cb,
        r_b,
        &mut scratch.work,
        Some(&mut cache.features),
        out,
    );
    scratch.cached_queries += cached;
    scratch.cacheable_queries += cacheable;
    if out.len() > n0 {
        *witness = NO_WITNESS;
    } else if *witness == NO_WITNESS {
        *witness = match find_edge_witness(ca, cb, range) {
            NO_WITNESS => WITNESS_NOT_FOUND,
            w => w,
        };
    }
}

/// [`contacts_in`], with the slices of two tetrahedral cores cut to their known lengths
/// first, so the compiler unrolls the loops of the commonest pair (loose elements); with
/// `features` ([`PairCache::features`]), two tetrahedra try their cached closest features
/// first. Returns how many vertex queries the cache decided, and how many it could have.
fn contacts(
    ca: &PosedCore<'_>,
    r_a: f64,
    cb: &PosedCore<'_>,
    r_b: f64,
    work: &mut NarrowWork,
    features: Option<&mut u64>,
    out: &mut Vec<FeatureContact>,
) -> [u64; 2] {
    match (ca.as_tetrahedron(), cb.as_tetrahedron()) {
        (Some(ta), Some(tb)) => contacts_in::<true>(&ta, r_a, &tb, r_b, work, features, out),
        _ => contacts_in::<false>(ca, r_a, cb, r_b, work, None, out),
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn contacts_in<const TET: bool>(
    ca: &PosedCore<'_>,
    r_a: f64,
    cb: &PosedCore<'_>,
    r_b: f64,
    work: &mut NarrowWork,
    features: Option<&mut u64>,
    out: &mut Vec<FeatureContact>,
) -> [u64; 2] {
    let range = r_a + r_b;
    let (na, nb) = (ca.vertices.len(), cb.vertices.len());
    let (fa, fb) = (ca.normals.len(), cb.normals.len());
    let NarrowWork {
        plane,
        plane_b,
        feat_a,
        near_b,
        normal_dot_b,
        normal_dot_a,
        beyond_a,
        beyond_b,
    } = work;
    // Separating face planes: all of a beyond one face of b (or all of b beyond one face
    // of a) by the range means no contact at all.
    cb.plane_distances(ca.vertices, plane);
    beyond_masks(plane, na, fb, range, beyond_a);
    if fb > 0 && beyond_a.iter().fold(u64::MAX, |m, x| m & x) != 0 {
        return [0; 2];
    }
    ca.plane_distances(cb.vertices, plane_b);
    beyond_masks(plane_b, nb, fa, range, beyond_b);
    if fa > 0 && beyond_b.iter().fold(u64::MAX, |m, x| m & x) != 0 {
        return [0; 2];
    }
    // The closest feature of vertex `slot` (a's 0..4, b's 4..8 for two tetrahedra): from
    // the cache when its region still holds, else by a search (the cache then learns it).
    let (old_codes, mut new_codes) = (features.as_deref().copied(), 0u64);
    let (mut cached, mut cacheable) = (0u64, 0u64);
    let mut closest = |core: &PosedCore<'_>, p: DVec3, pl: &[f64], slot: usize| {
        let old = old_codes.filter(|_| TET && slot < 8);
        cacheable += old.is_some() as u64;
        if let Some(f) = old.and_then(|c| feature_of(c >> (8 * slot) & 0xff))
            && let Some(found) = core.closest_cached(p, pl, range, f)
        {
            cached += 1;
            new_codes |= feature_code(Some(f)) << (8 * slot);
            return found;
        }
        if old.is_none() {
            return core.closest_with_planes(p, pl, range);
        }
        let (found, f) = core.closest_feature_with_planes(p, pl, range);
        new_codes |= feature_code(f) << (8 * slot);
        found
    };
    // Vertices of a against b's core.
    set_len(feat_a, na, None);
    feat_a.fill(None);
    for i in 0..na {
        // A vertex beyond one face plane by the range cannot touch.
        if beyond_a[i] != 0 {
            continue;
        }
        let pl = &plane[i * fb..(i + 1) * fb];
        let pa = ca.vertices[i];
        if let Some(c) = closest(cb, pa, pl, i) {
            feat_a[i] = Some(c.feature);
            let key = feature_key(KIND_VERTEX_A, i as u32, 0);
            let r_star = vertex_r_star(r_a, r_b);
            out.push(vertex_contact(
                key,
                pa,
                -c.normal,
                c.distance,
                (r_a, range),
                r_star,
            ));
        }
    }
    // Vertices of b against a's core.
    for j in 0..nb {
        if beyond_b[j] != 0 {
            continue;
        }
        let pl = &plane_b[j * fa..(j + 1) * fa];
        if let Some(c) = closest(ca, cb.vertices[j], pl, 4 + j) {
            if let Feature::Vertex(i) = c.feature
                && feat_a[i as usize] == Some(Feature::Vertex(j as u32))
            {
                continue;
            }
            let key = feature_key(KIND_VERTEX_B, j as u32, 0);
            let r_star = vertex_r_star(r_b, r_a);
            out.push(vertex_contact(
                key,
                c.point,
                c.normal,
                c.distance,
                (r_a, range),
                r_star,
            ));
        }
    }
    if let Some(codes) = features {
        *codes = new_codes;
    }
    edge_pairs::<TET>(
        ca,
        r_a,
        cb,
        r_b,
        beyond_a,
        beyond_b,
        near_b,
        normal_dot_b,
        normal_dot_a,
        out,
    );
    [cached, cacheable]
}

/// The edge-edge contacts of [`contacts_in`], given each vertex's beyond-range masks.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn edge_pairs<const TET: bool>(
    ca: &PosedCore<'_>,
    r_a: f64,
    cb: &PosedCore<'_>,
    r_b: f64,
    beyond_a: &[u64],
    beyond_b: &[u64],
    near_b: &mut Vec<NearEdge>,
    normal_dot_b: &mut Vec<f64>,
    normal_dot_a: &mut Vec<f64>,
    out: &mut Vec<FeatureContact>,
) {
    // Two tetrahedra: the lengths are known (and the loops unrolled) past this check.
    let tet = |c: &PosedCore<'_>| c.as_tetrahedron().is_some();
    if TET && !(tet(ca) && tet(cb) && beyond_a.len() == 4 && beyond_b.len() == 4) {
        return;
    }
    let range = r_a + r_b;
    let (fa, fb) = (ca.normals.len(), cb.normals.len());
    // Edge pairs. An edge with both ends beyond range of one face plane of the other core
    // cannot touch it.
    let far = |mask: &[u64], v0: u16, v1: u16| mask[v0 as usize] & mask[v1 as usize] != 0;
    near_b.clear();
    for (k, e) in cb.edges.iter().enumerate() {
        if far(beyond_b, e.v[0], e.v[1]) {
            continue;
        }
        let start = cb.vertices[e.v[0] as usize];
        let dir = cb.vertices[e.v[1] as usize] - start;
        near_b.push(NearEdge {
            id: k as u32,
            faces: e.faces,
            sign: if e.flip { -1.0 } else { 1.0 },
            inv_len: e.inv_len,
            start,
            dir,
            len2: dir.length_squared(),
        });
    }
    let m = near_b.len();
    if m == 0 {
        return;
    }
    // The Gauss-map screen of an edge pair (the cone test below without the positions):
    // with w = d_a × d_b, the into-face vectors t of edge a satisfy t · w = ∓|d_a||d_b|
    // (n · d̂_b) for its adjacent face normals n, and likewise for edge b, so the cone
    // test's four values are σ |d_a||d_b|/|w| times the `gauss` values, σ = ±1 the side
    // of b along w. A pair whose values allow neither sign cannot pass it.
    set_len(normal_dot_b, fa * m, 0.0);
    for (row, n) in normal_dot_b.chunks_exact_mut(m).zip(ca.normals) {
        for (o, e) in row.iter_mut().zip(near_b.iter()) {
            *o = n.dot(e.dir) * e.inv_len;
        }
    }
    set_len(normal_dot_a, fb, 0.0);
    for (ea, edge_a) in ca.edges.iter().enumerate() {
        if far(beyond_a, edge_a.v[0], edge_a.v[1]) {
            continue;
        }
        let p1 = ca.vertices[edge_a.v[0] as usize];
        let d1 = ca.vertices[edge_a.v[1] as usize] - p1;
        let a1 = d1.length_squared();
        let unit1 = d1 * edge_a.inv_len;
        for (o, n) in normal_dot_a.iter_mut().zip(cb.normals) {
            *o = n.dot(unit1);
        }
        let sign_a = if edge_a.flip { -1.0 } else { 1.0 };
        let row0 = &normal_dot_b[edge_a.faces[0] as usize * m..][..m];
        let row1 = &normal_dot_b[edge_a.faces[1] as usize * m..][..m];
        let near = &near_b[..m];
        for k in 0..m {
            let nb = &near[k];
            let gauss = [
                -sign_a * row0[k],
                sign_a * row1[k],
                -nb.sign * normal_dot_a[nb.faces[0] as usize],
                nb.sign * normal_dot_a[nb.faces[1] as usize],
            ];
            let above = (gauss[0] > CONE_TOL)
                | (gauss[1] > CONE_TOL)
                | (gauss[2] > CONE_TOL)
                | (gauss[3] > CONE_TOL);
            let below = (gauss[0] < -CONE_TOL)
                | (gauss[1] < -CONE_TOL)
                | (gauss[2] < -CONE_TOL)
                | (gauss[3] < -CONE_TOL);
            if above & below {
                continue;
            }
            let Some((_, _, pa, qb)) = segment_interior_from(p1, d1, a1, nb.start, nb.dir, nb.len2)
            else {
                continue;
            };
            let diff = qb - pa;
            let d2 = diff.length_squared();
            if d2 >= range * range || d2 <= 0.0 {
                continue;
            }
            let d = d2.sqrt();
            if d >= range {
                continue;
            }
            // The normal is ±ŵ (exact, unlike diff / d for small d), on b's side.
            let w = d1.cross(nb.dir);
            let w_len = w.length();
            let sigma = if diff.dot(w) >= 0.0 { 1.0 } else { -1.0 };
            let tol = CONE_TOL * w_len * edge_a.inv_len * nb.inv_len;
            if gauss.iter().any(|g| sigma * g > tol) || w_len <= 0.0 {
                continue;
            }
            let u = w * (sigma / w_len);
            let eb = nb.id;
            let overlap = range - d;
            out.push(FeatureContact {
                key: feature_key(KIND_EDGE_EDGE, ea as u32, eb),
                point: pa + u * (r_a - 0.5 * overlap),
                normal: u,
                core_distance: d,
                overlap,
                r_star: 0.25 * (r_a + r_b),
            });
        }
    }
}

/// Exact distance between two separated convex cores: the least of all vertex-core and
/// edge-edge distances (a brute-force reference for tests and diagnostics). For
/// intersecting cores it is 0 when a vertex lies inside the other core, and otherwise not
/// meaningful.
pub fn core_distance(a: &ConvexShape, pose_a: &Pose, b: &ConvexShape, pose_b: &Pose) -> f64 {
    let to_b = |p: DVec3| {
        pose_b.rotation.inverse() * (pose_a.position + pose_a.rotation * p - pose_b.position)
    };
    let to_a = |p: DVec3| {
        pose_a.rotation.inverse() * (pose_b.position + pose_b.rotation * p - pose_a.position)
    };
    let mut best = f64::INFINITY;
    for v in a.vertices() {
        if let Some(c) = b.closest_point(to_b(*v), f64::INFINITY) {
            best = best.min(c.distance);
        }
    }
    for v in b.vertices() {
        if let Some(c) = a.closest_point(to_a(*v), f64::INFINITY) {
            best = best.min(c.distance);
        }
    }
    for ea in a.edges() {
        let (p1, q1) = (
            to_b(a.vertices()[ea.v[0] as usize]),
            to_b(a.vertices()[ea.v[1] as usize]),
        );
        for eb in b.edges() {
            let (p2, q2) = (
                b.vertices()[eb.v[0] as usize],
                b.vertices()[eb.v[1] as usize],
            );
            if let Some((_, _, p, q)) = segment_interior(p1, q1, p2, q2) {
                best = best.min((q - p).length());
            }
        }
    }
    best.max(0.0)
}
