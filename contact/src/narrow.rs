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

use glam::{DMat3, DQuat, DVec3};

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
    pts: Vec<DVec3>,
    plane: Vec<f64>,
    pts_b: Vec<DVec3>,
    plane_b: Vec<f64>,
    feat_a: Vec<Option<Feature>>,
    near_b: Vec<u32>,
}

/// Effective radius of a vertex contact: the vertex's own dilation sphere, or the other
/// side's where the vertex side is sharp.
#[inline]
pub(crate) fn vertex_r_star(r_vertex: f64, r_other: f64) -> f64 {
    if r_vertex > 0.0 { r_vertex } else { r_other }
}

/// Interior closest points of two non-parallel segments: (s, t, p on 1, q on 2).
#[inline]
pub(crate) fn segment_interior(
    p1: DVec3,
    q1: DVec3,
    p2: DVec3,
    q2: DVec3,
) -> Option<(f64, f64, DVec3, DVec3)> {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.length_squared();
    let e = d2.length_squared();
    let b = d1.dot(d2);
    let c = d1.dot(r);
    let f = d2.dot(r);
    let denom = a * e - b * b;
    if denom <= 1e-12 * a * e {
        return None;
    }
    let s = (b * f - c * e) / denom;
    let t = (a * f - b * c) / denom;
    const EPS: f64 = 1e-12;
    if s <= EPS || s >= 1.0 - EPS || t <= EPS || t >= 1.0 - EPS {
        return None;
    }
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

/// Appends the contacts between dilated bodies a and b to `out` (sorted by key).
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
    let range = r_a + r_b;
    let rot_a = DMat3::from_quat(pose_a.rotation);
    let rot_b = DMat3::from_quat(pose_b.rotation);
    // a's frame → b's frame and back.
    let rab = rot_b.transpose() * rot_a;
    let tab = rot_b.transpose() * (pose_a.position - pose_b.position);
    let rba = rab.transpose();
    let tba = rot_a.transpose() * (pose_b.position - pose_a.position);

    let (na, nb) = (a.vertices().len(), b.vertices().len());
    let (fa, fb) = (a.faces().len(), b.faces().len());
    let NarrowScratch {
        pts,
        plane,
        pts_b,
        plane_b,
        feat_a,
        near_b,
    } = scratch;
    pts.clear();
    pts.extend(a.vertices().iter().map(|v| rab * *v + tab));
    plane.clear();
    for p in pts.iter() {
        plane.extend(b.faces().iter().map(|f| f.normal.dot(*p) - f.offset));
    }
    pts_b.clear();
    pts_b.extend(b.vertices().iter().map(|v| rba * *v + tba));
    plane_b.clear();
    for p in pts_b.iter() {
        plane_b.extend(a.faces().iter().map(|f| f.normal.dot(*p) - f.offset));
    }

    // Separating face planes: all of a beyond one face of b (or all of b beyond one face
    // of a) by the range means no contact at all.
    let separated = |pl: &[f64], n_pts: usize, n_faces: usize| {
        (0..n_faces).any(|f| (0..n_pts).all(|i| pl[i * n_faces + f] >= range))
    };
    if separated(plane, na, fb) || separated(plane_b, nb, fa) {
        return;
    }
    // Vertices of a against b's core (in b's frame).
    feat_a.clear();
    feat_a.resize(na, None);
    for i in 0..na {
        let pl = &plane[i * fb..(i + 1) * fb];
        if let Some(c) = b.closest_with_planes(pts[i], pl, range) {
            feat_a[i] = Some(c.feature);
            let normal = rot_b * -c.normal;
            let pa = pose_a.position + rot_a * a.vertices()[i];
            let overlap = range - c.distance;
            out.push(FeatureContact {
                key: feature_key(KIND_VERTEX_A, i as u32, 0),
                point: pa + normal * (r_a - 0.5 * overlap),
                normal,
                core_distance: c.distance,
                overlap,
                r_star: vertex_r_star(r_a, r_b),
            });
        }
    }
    // Vertices of b against a's core (in a's frame).
    for j in 0..nb {
        let pl = &plane_b[j * fa..(j + 1) * fa];
        if let Some(c) = a.closest_with_planes(pts_b[j], pl, range) {
            if let Feature::Vertex(i) = c.feature
                && feat_a[i as usize] == Some(Feature::Vertex(j as u32))
            {
                continue;
            }
            let normal = rot_a * c.normal;
            let qa = pose_a.position + rot_a * c.point;
            let overlap = range - c.distance;
            out.push(FeatureContact {
                key: feature_key(KIND_VERTEX_B, j as u32, 0),
                point: qa + normal * (r_a - 0.5 * overlap),
                normal,
                core_distance: c.distance,
                overlap,
                r_star: vertex_r_star(r_b, r_a),
            });
        }
    }
    // Edge pairs (in b's frame). An edge with both ends beyond range of one face plane of
    // the other core cannot touch it.
    let far = |pl: &[f64], n_faces: usize, v0: u32, v1: u32| -> bool {
        let (s0, s1) = (
            &pl[v0 as usize * n_faces..(v0 as usize + 1) * n_faces],
            &pl[v1 as usize * n_faces..(v1 as usize + 1) * n_faces],
        );
        s0.iter().zip(s1).any(|(x, y)| *x >= range && *y >= range)
    };
    near_b.clear();
    near_b.extend(
        b.edges()
            .iter()
            .enumerate()
            .filter(|(_, e)| !far(plane_b, fa, e.v[0], e.v[1]))
            .map(|(k, _)| k as u32),
    );
    if near_b.is_empty() {
        return;
    }
    for (ea, edge_a) in a.edges().iter().enumerate() {
        if far(plane, fb, edge_a.v[0], edge_a.v[1]) {
            continue;
        }
        let (p1, q1) = (pts[edge_a.v[0] as usize], pts[edge_a.v[1] as usize]);
        let ta = [rab * edge_a.into_face[0], rab * edge_a.into_face[1]];
        for &eb in near_b.iter() {
            let edge_b = &b.edges()[eb as usize];
            let (p2, q2) = (
                b.vertices()[edge_b.v[0] as usize],
                b.vertices()[edge_b.v[1] as usize],
            );
            let Some((pa, u, d)) = edge_edge(p1, q1, &ta, p2, q2, &edge_b.into_face, range) else {
                continue;
            };
            let normal = rot_b * u;
            let overlap = range - d;
            let pa_w = pose_b.position + rot_b * pa;
            out.push(FeatureContact {
                key: feature_key(KIND_EDGE_EDGE, ea as u32, eb),
                point: pa_w + normal * (r_a - 0.5 * overlap),
                normal,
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
