//! Tetrahedral meshing of a convex polyhedron to a relative element size or an element count.
//!
//! **Relative element size** (PHYSICS.md's definition): `l_e = mean_e d_e / D`, with `d_e`
//! the equivalent-sphere diameter `(6 V_e / π)^{1/3}` of element e and `D` that of the
//! rock. Equal elements would give `N = l_e^{-3}` (94 at 0.22). Note that a spread of
//! element sizes *lowers* N at a given l_e, not raises it: by Jensen's inequality
//! `mean_e V_e^{1/3} ≤ (V/N)^{1/3}`, so `N ≤ l_e^{-3}` always (≈ 80–95 at 0.22 here). The
//! paper's 123 elements at 0.22 therefore imply a mesher whose size parameter measures
//! edges: [`MeshQuality::mean_relative_edge_diameter`] reports that reading too —
//! `d_e = h̄_e / (π √2)^{1/3} ≈ 0.608 h̄_e`, the equivalent diameter of the regular
//! tetrahedron with element e's mean edge length h̄_e, which equals the volume reading for
//! regular elements and exceeds it for real ones.
//!
//! **Method.** Points = the hull vertices + one point under each hull facet (inward by
//! ¼–½ lattice side) + a body-centred-cubic (BCC) lattice of interior points at cube side
//! `a = k_a l_e D` (BCC's Delaunay cells are well-shaped disphenoids), offset by a seeded
//! random shift, keeping points at least `0.3 a` inside every hull face plane and `0.5 a`
//! apart. Bowyer-Watson with exact predicates (`delaunay`) tetrahedralises them; since
//! the domain is convex and every point is inside the hull, the tetrahedra fill the hull
//! exactly. **Sliver repair**, in rounds (at most 6): flips (2-3 and edge removal, see
//! `improve`), smoothing of the interior points, flips again; then the interior corners
//! of elements still below the target radius ratio are dropped, and under each bad
//! element spanned by four hull vertices (a nearly flat hull edge) a point is added
//! inside the rock for the next round's flips to use. The round with the best worst
//! element is kept. When that still fails the target, up to three other lattice offsets
//! are tried and the best mesh kept, so a mesh is always returned and its
//! [`MeshQuality::min_radius_ratio`] says how good it is. The spacing factor `k_a` is a
//! constant calibrated on generated rocks so that the median l_e matches the target (the
//! surface, fixed by the hull vertices, makes the figure vary from rock to rock; it is
//! reported per mesh).
//!
//! **Element count.** [`mesh_convex_to_count`] meshes to a target count N instead (the
//! paper's n_b = 123 per rock, which l_e = 0.22 cannot give under the equivalent-diameter
//! reading): a deterministic, bounded search over l_e that meets N within ±10 % or fails
//! with the nearest count found.
//!
//! **Radius ratio** `ρ = 3 r_in / R_circ` (1 for the regular tetrahedron, 0 for a flat one).
//!
//! **Invariant:** no inverted or flat element (exact orientation); the element volumes
//! sum to the hull volume (checked to 1e-9 relative, else an error).

use std::f64::consts::PI;

use crate::delaunay::delaunay;
use crate::dilation::tet_incentre;
use crate::error::{GeometryError, Result};
use crate::improve::{improve_by_flips, smooth_free_vertices};
use crate::mass::polyhedron_mass_properties;
use crate::predicates::orient3d;
use crate::types::{ConvexPolyhedron, Point, TetMesh, cross, dot, norm, signed_tet_volume, sub};

/// Options of [`mesh_convex`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshOptions {
    /// Target relative element size l_e, in (0, 1) (searched, so ignored, by
    /// [`mesh_convex_to_count`]).
    pub relative_element_size: f64,
    /// Radius ratio below which the sliver repair acts (default 0.12, above the 0.1 floor
    /// asked of generated rocks).
    pub min_radius_ratio: f64,
    /// Seed of the lattice offset.
    pub seed: u64,
    /// Smallest element inradius wanted, m (default 0): set it to the dilation radius r_d
    /// so that the choice among the lattice offsets tried prefers meshes whose every core
    /// survives the dilation, and the count search counts a thinner mesh as failing.
    pub min_inradius_m: f64,
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions {
            relative_element_size: 0.22,
            min_radius_ratio: 0.12,
            seed: 0,
            min_inradius_m: 0.0,
        }
    }
}

/// Quality figures of a tetrahedral mesh of a hull.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MeshQuality {
    /// Number of elements.
    pub elements: usize,
    /// Number of nodes.
    pub nodes: usize,
    /// Sum of element volumes, m³.
    pub volume_m3: f64,
    /// Volume of the hull that was meshed, m³.
    pub hull_volume_m3: f64,
    /// |volume − hull volume| / hull volume.
    pub relative_volume_error: f64,
    /// Smallest radius ratio 3 r_in / R_circ over the elements.
    pub min_radius_ratio: f64,
    /// Mean radius ratio.
    pub mean_radius_ratio: f64,
    /// Smallest element inradius, m (a core dilated by r_d needs r_d below it).
    pub min_inradius_m: f64,
    /// l_e as measured: mean over elements of (6 V_e / π)^{1/3} / D.
    pub mean_relative_element_size: f64,
    /// Mean over elements of 0.608 h̄_e / D, h̄_e the element's mean edge length.
    pub mean_relative_edge_diameter: f64,
}

/// Circumradius of a tetrahedron.
pub fn circumradius(p: &[Point; 4]) -> f64 {
    let a = sub(p[1], p[0]);
    let b = sub(p[2], p[0]);
    let c = sub(p[3], p[0]);
    let num = [0, 1, 2].map(|k| {
        dot(a, a) * cross(b, c)[k] + dot(b, b) * cross(c, a)[k] + dot(c, c) * cross(a, b)[k]
    });
    let den = 2.0 * dot(a, cross(b, c));
    norm(num) / den.abs()
}

/// Radius ratio `3 r_in / R_circ` (1 regular, 0 flat).
pub fn radius_ratio(p: &[Point; 4]) -> f64 {
    let (_, r) = tet_incentre(p);
    let rr = 3.0 * r / circumradius(p);
    if rr.is_finite() { rr } else { 0.0 }
}

/// Equivalent-sphere diameter `(6 V / π)^{1/3}`.
pub fn equivalent_diameter(volume_m3: f64) -> f64 {
    (6.0 * volume_m3 / PI).cbrt()
}

/// Quality figures of `mesh` against a hull volume.
pub fn mesh_quality(mesh: &TetMesh, hull_volume_m3: f64) -> MeshQuality {
    let d_rock = equivalent_diameter(hull_volume_m3);
    let mut volume = 0.0;
    let mut min_rr = f64::INFINITY;
    let mut min_inradius = f64::INFINITY;
    let mut sum_rr = 0.0;
    let mut sum_size = 0.0;
    let mut sum_edge = 0.0;
    for t in 0..mesh.tets.len() {
        let p = mesh.tet_points(t);
        let mut edges = 0.0;
        for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
            edges += norm(sub(p[i], p[j]));
        }
        sum_edge += edges / 6.0 * REGULAR_EDGE_TO_DIAMETER / d_rock;
        let v = signed_tet_volume(p[0], p[1], p[2], p[3]);
        volume += v;
        let rr = radius_ratio(&p);
        min_rr = min_rr.min(rr);
        min_inradius = min_inradius.min(tet_incentre(&p).1);
        sum_rr += rr;
        sum_size += equivalent_diameter(v.max(0.0)) / d_rock;
    }
    let n = mesh.tets.len().max(1) as f64;
    MeshQuality {
        elements: mesh.tets.len(),
        nodes: mesh.nodes.len(),
        volume_m3: volume,
        hull_volume_m3,
        relative_volume_error: (volume - hull_volume_m3).abs() / hull_volume_m3,
        min_radius_ratio: if mesh.tets.is_empty() { 0.0 } else { min_rr },
        mean_radius_ratio: sum_rr / n,
        min_inradius_m: if mesh.tets.is_empty() {
            0.0
        } else {
            min_inradius
        },
        mean_relative_element_size: sum_size / n,
        mean_relative_edge_diameter: sum_edge / n,
    }
}

/// `(1 / (π √2))^{1/3}`: equivalent-sphere diameter of the regular tetrahedron of unit edge.
const REGULAR_EDGE_TO_DIAMETER: f64 = 0.608_291_446_7;

/// Lattice side per (l_e D): calibrated on generated rocks so that the mean relative size
/// comes out near l_e before the one-step correction.
const LATTICE_FACTOR: f64 = 1.6;

fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Unit outward planes `(n, d)` of the hull faces, `n·x ≤ d` inside.
fn planes(hull: &ConvexPolyhedron) -> Vec<(Point, f64)> {
    hull.faces
        .iter()
        .filter_map(|f| {
            let [a, b, c] = f.map(|i| hull.vertices[i as usize]);
            let n = cross(sub(b, a), sub(c, a));
            let l = norm(n);
            (l > 0.0).then(|| {
                let n = [n[0] / l, n[1] / l, n[2] / l];
                (n, dot(n, a))
            })
        })
        .collect()
}

fn lattice_points(
    hull: &ConvexPolyhedron,
    planes: &[(Point, f64)],
    a: f64,
    seed: u64,
) -> Vec<Point> {
    let mut lo = [f64::MAX; 3];
    let mut hi = [f64::MIN; 3];
    for p in &hull.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let mut state = seed;
    let offset = [
        splitmix(&mut state) * a,
        splitmix(&mut state) * a,
        splitmix(&mut state) * a,
    ];
    let margin = 0.3 * a;
    let count = |k: usize| ((hi[k] - lo[k]) / a).ceil() as i64 + 1;
    let mut out = Vec::new();
    for i in -1..=count(0) {
        for j in -1..=count(1) {
            for k in -1..=count(2) {
                for half in [0.0, 0.5] {
                    let p = [
                        lo[0] + offset[0] + (i as f64 + half) * a,
                        lo[1] + offset[1] + (j as f64 + half) * a,
                        lo[2] + offset[2] + (k as f64 + half) * a,
                    ];
                    if planes.iter().all(|&(n, d)| d - dot(n, p) >= margin) {
                        out.push(p);
                    }
                }
            }
        }
    }
    out
}

/// One point under each hull facet: at its centroid moved inward by a depth of
/// `clamp(facet size, 0.25 a, 0.5 a)`, kept when at least `0.2 a` from every other plane
/// and `0.5 a` from the points already kept. Points right beneath the surface keep
/// flat tetrahedra of four hull vertices out of the Delaunay mesh (their huge
/// circumspheres, centred inside the convex rock, contain these points).
fn facet_points(hull: &ConvexPolyhedron, planes: &[(Point, f64)], a: f64) -> Vec<Point> {
    let mut out: Vec<Point> = Vec::new();
    for f in &hull.faces {
        let [p, q, r] = f.map(|i| hull.vertices[i as usize]);
        let n = cross(sub(q, p), sub(r, p));
        let area2 = norm(n);
        if area2 == 0.0 {
            continue;
        }
        let n = [n[0] / area2, n[1] / area2, n[2] / area2];
        let size = (0.5 * area2).sqrt();
        let depth = size.clamp(0.25 * a, 0.5 * a);
        let c = [0, 1, 2].map(|k| (p[k] + q[k] + r[k]) / 3.0 - depth * n[k]);
        let inside = planes.iter().all(|&(m, d)| d - dot(m, c) >= 0.2 * a);
        if inside
            && out
                .iter()
                .all(|x| dot(sub(c, *x), sub(c, *x)) >= 0.25 * a * a)
        {
            out.push(c);
        }
    }
    out
}

/// Whether a mesh meets the options' radius-ratio target and inradius floor.
fn passes_quality(q: &MeshQuality, options: &MeshOptions) -> bool {
    q.min_radius_ratio >= options.min_radius_ratio && q.min_inradius_m > options.min_inradius_m
}

/// Tetrahedral mesh of a convex polyhedron (see the module docs for the method).
///
/// Errors: `relative_element_size` outside (0, 1), a degenerate hull, or an internal
/// failure (volume mismatch), each named.
pub fn mesh_convex(
    hull: &ConvexPolyhedron,
    options: &MeshOptions,
) -> Result<(TetMesh, MeshQuality)> {
    let le = options.relative_element_size;
    if !(le > 0.0 && le < 1.0) {
        return Err(GeometryError::InvalidParameter {
            name: "relative_element_size",
            value: le,
            expected: "a relative element size strictly between 0 and 1",
        });
    }
    let hull_volume = polyhedron_mass_properties(&hull.vertices, &hull.faces)?.volume_m3;
    let d_rock = equivalent_diameter(hull_volume);
    let planes = planes(hull);
    let a = LATTICE_FACTOR * le * d_rock;
    let mut best: Option<(TetMesh, MeshQuality)> = None;
    // Up to 4 lattice offsets: the first whose worst element passes is kept, else the best.
    for attempt in 0..4u64 {
        let seed = options
            .seed
            .wrapping_add(attempt.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let mut interior = facet_points(hull, &planes, a);
        let lattice = lattice_points(hull, &planes, a, seed);
        let min_gap2 = (0.5 * a) * (0.5 * a);
        for p in lattice {
            if interior
                .iter()
                .all(|q| dot(sub(p, *q), sub(p, *q)) >= min_gap2)
            {
                interior.push(p);
            }
        }
        let mesh = mesh_points(hull, &planes, interior, &MeshOptions { seed, ..*options })?;
        let q = mesh_quality(&mesh, hull_volume);
        if q.relative_volume_error > 1e-9 {
            return Err(GeometryError::Meshing(format!(
                "element volumes sum to {:e} m^3 but the hull has {:e} m^3",
                q.volume_m3, hull_volume
            )));
        }
        let pass = q.min_radius_ratio >= options.min_radius_ratio;
        // Better: thick enough for the dilation first, then the larger worst radius ratio
        // (the inradius floor only ranks the offsets tried; it does not ask for more).
        let thick = |q: &MeshQuality| q.min_inradius_m > options.min_inradius_m;
        if best
            .as_ref()
            .is_none_or(|(_, b)| (thick(&q), q.min_radius_ratio) > (thick(b), b.min_radius_ratio))
        {
            best = Some((mesh, q));
        }
        if pass {
            break;
        }
    }
    best.ok_or_else(|| GeometryError::Meshing("no mesh produced".into()))
}

/// Largest element count [`mesh_convex_to_count`] accepts: beyond it Bowyer-Watson on
/// one rock takes minutes and the request is far from any DEM rock (the paper's is 123).
pub const MAX_ELEMENT_COUNT: usize = 100_000;

/// Relative tolerance within which [`mesh_convex_to_count`] must meet the count (±10 %).
pub const ELEMENT_COUNT_TOLERANCE: f64 = 0.10;

/// The count search stops at the first mesh within this relative distance of the count
/// (or one element, whichever is more) that passes the quality targets.
const COUNT_STOP_TOLERANCE: f64 = 0.04;

/// Most meshes tried by the count search.
const COUNT_SEARCH_TRIES: usize = 14;

/// Range of the lattice parameter l_e searched for a count.
const COUNT_SEARCH_LE: (f64, f64) = (0.005, 0.95);

/// Element count of generated rocks against l_e, fitted at l_e = 0.22 and 0.12:
/// `N ≈ COUNT_SURFACE + COUNT_PER_CUBE / l_e³` (the hull vertices and facet points give a
/// floor); the first guess of the count search inverts it.
const COUNT_PER_CUBE: f64 = 0.41;
/// See [`COUNT_PER_CUBE`].
const COUNT_SURFACE: f64 = 36.0;

/// A mesh sized by its element count, from [`mesh_convex_to_count`].
#[derive(Debug, Clone, PartialEq)]
pub struct CountedMesh {
    /// The mesh.
    pub mesh: TetMesh,
    /// Its quality figures (`quality.elements` is the achieved count).
    pub quality: MeshQuality,
    /// The element count asked for.
    pub requested_elements: usize,
    /// The relative element size l_e given to [`mesh_convex`] that produced this mesh
    /// (the mesher's lattice parameter, not a measurement: see
    /// [`MeshQuality::mean_relative_element_size`] for that).
    pub relative_element_size: f64,
    /// Meshes the search made, this one included.
    pub tries: usize,
}

impl CountedMesh {
    /// `(achieved − requested) / requested`.
    pub fn relative_count_error(&self) -> f64 {
        (self.quality.elements as f64 - self.requested_elements as f64)
            / self.requested_elements as f64
    }
}

/// Tetrahedral mesh of a convex polyhedron with about `elements` elements: meets the
/// count within [`ELEMENT_COUNT_TOLERANCE`] (±10 %) or fails.
///
/// **Search.** [`mesh_convex`] has no direct count control (the count of a Delaunay mesh
/// of a lattice is a step function of the spacing, not monotone in detail), so the
/// relative element size `options.relative_element_size` is ignored and l_e is searched:
/// the first guess inverts `N ≈ 36 + 0.41 / l_e³` (generated rocks), then secant steps on `ln N(ln l_e)` (slope
/// clamped to [−6, −1], −3 when two counts are equal) inside the bracket of the l_e values
/// that gave too many and too few elements (geometric bisection when a step leaves it), at
/// most 14 meshes. It stops at the first mesh within 4 % of the count (or one element)
/// that passes the quality targets (radius ratio, and inradius above
/// `options.min_inradius_m`: set it to r_d); otherwise the kept mesh is, among those within
/// ±10 %, the one that passes them with the count nearest N (ties: the first found), else
/// the nearest count. Every step is a pure function of the hull, N and the
/// options, so the result is deterministic.
///
/// Errors: `elements` = 0 or above [`MAX_ELEMENT_COUNT`]
/// ([`GeometryError::InvalidParameter`] naming `elements`), a count outside the hull's
/// reachable range or not met within ±10 % ([`GeometryError::ElementCountUnreachable`],
/// with the nearest count found), and [`mesh_convex`]'s errors.
pub fn mesh_convex_to_count(
    hull: &ConvexPolyhedron,
    elements: usize,
    options: &MeshOptions,
) -> Result<CountedMesh> {
    if elements == 0 || elements > MAX_ELEMENT_COUNT {
        return Err(GeometryError::InvalidParameter {
            name: "elements",
            value: elements as f64,
            expected: "an element count between 1 and 100000",
        });
    }
    let target = elements as f64;
    let (le_min, le_max) = COUNT_SEARCH_LE;
    let mut tried: Vec<(f64, TetMesh, MeshQuality)> = Vec::new();
    // Bracket: the largest l_e known to give too many elements, the smallest too few.
    let mut too_many: Option<f64> = None;
    let mut too_few: Option<f64> = None;
    let mut le = (COUNT_PER_CUBE / (target - COUNT_SURFACE).max(0.25 * target))
        .cbrt()
        .clamp(le_min, le_max);
    let passes = |q: &MeshQuality| passes_quality(q, options);
    // Close enough to stop searching: within 4 % (at least one element).
    let close = |q: &MeshQuality| {
        (q.elements as f64 - target).abs() <= (COUNT_STOP_TOLERANCE * target).max(1.0)
    };
    for _ in 0..COUNT_SEARCH_TRIES {
        let (mesh, q) = mesh_convex(
            hull,
            &MeshOptions {
                relative_element_size: le,
                ..*options
            },
        )?;
        let n = q.elements;
        tried.push((le, mesh, q));
        if close(&q) && passes(&q) {
            break;
        }
        if n > elements {
            too_many = Some(too_many.map_or(le, |b: f64| b.max(le)));
        } else if n < elements {
            too_few = Some(too_few.map_or(le, |b: f64| b.min(le)));
        }
        // Out of range: the coarsest lattice still gives too many, the finest too few.
        if (n > elements && le >= le_max) || (n < elements && le <= le_min) {
            break;
        }
        // Secant slope of ln N against ln l_e from the last two tries.
        let slope = match tried.len() {
            0 | 1 => -3.0,
            k => {
                let (l0, _, q0) = &tried[k - 2];
                let (l1, _, q1) = &tried[k - 1];
                let dn = (q1.elements as f64 / q0.elements as f64).ln();
                let dl = (l1 / l0).ln();
                if dn == 0.0 || dl == 0.0 {
                    -3.0
                } else {
                    (dn / dl).clamp(-6.0, -1.0)
                }
            }
        };
        let step = le * (target / n.max(1) as f64).powf(1.0 / slope);
        let mut next = step.clamp(le_min, le_max);
        if let (Some(lo), Some(hi)) = (too_many, too_few) {
            // lo gave too many elements, hi too few; a step outside (lo, hi) is replaced
            // by the geometric midpoint.
            let (a, b) = (lo.min(hi), lo.max(hi));
            if !(next > a && next < b) {
                next = (a * b).sqrt();
            }
            if b / a - 1.0 < 1e-4 {
                break;
            }
        }
        if tried.iter().any(|(l, _, _)| (l / next - 1.0).abs() < 1e-9) {
            break;
        }
        le = next;
    }
    let tries = tried.len();
    let miss = |q: &MeshQuality| (q.elements as f64 - target).abs();
    let within = |q: &MeshQuality| miss(q) <= ELEMENT_COUNT_TOLERANCE * target;
    // Key: (within ±10 %, passes the radius ratio, nearest count); the first of equals.
    let best = tried
        .into_iter()
        .enumerate()
        .min_by(|(i, a), (j, b)| {
            (!within(&a.2), !passes(&a.2), miss(&a.2), *i)
                .partial_cmp(&(!within(&b.2), !passes(&b.2), miss(&b.2), *j))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .map(|(_, t)| t)
        .ok_or_else(|| GeometryError::Meshing("no mesh produced".into()))?;
    let (le, mesh, quality) = best;
    if !within(&quality) {
        return Err(GeometryError::ElementCountUnreachable {
            requested: elements,
            nearest: quality.elements,
            relative_element_size: le,
            tries,
        });
    }
    Ok(CountedMesh {
        mesh,
        quality,
        requested_elements: elements,
        relative_element_size: le,
        tries,
    })
}

fn mesh_points(
    hull: &ConvexPolyhedron,
    planes: &[(Point, f64)],
    mut interior: Vec<Point>,
    options: &MeshOptions,
) -> Result<TetMesh> {
    let nh = hull.vertices.len();
    let centre = hull.vertices.iter().fold([0.0; 3], |acc, p| {
        [0, 1, 2].map(|k| acc[k] + p[k] / nh as f64)
    });
    let mut best: Option<(f64, Vec<Point>, Vec<[u32; 4]>)> = None;
    for _round in 0..6 {
        let mut points = hull.vertices.clone();
        points.extend_from_slice(&interior);
        let mut tets = delaunay(&points, options.seed)
            .ok_or_else(|| GeometryError::Meshing("Delaunay insertion failed".into()))?;
        improve_by_flips(&points, &mut tets, options.min_radius_ratio, 20);
        smooth_free_vertices(&mut points, &tets, nh, options.min_radius_ratio, 5);
        improve_by_flips(&points, &mut tets, options.min_radius_ratio, 20);
        interior.copy_from_slice(&points[nh..]);
        // Sliver repair on what flips left: drop the interior corners of bad elements;
        // under a bad element of four hull vertices, add a point inside the rock so that
        // the next round's flips can replace it by cones from that point.
        let mut drop = vec![false; interior.len()];
        let mut add: Vec<Point> = Vec::new();
        let mut worst = f64::INFINITY;
        for t in &tets {
            let p = t.map(|v| points[v as usize]);
            let rr = radius_ratio(&p);
            worst = worst.min(rr);
            if rr >= options.min_radius_ratio {
                continue;
            }
            if t.iter().any(|&v| v as usize >= nh) {
                for &v in t {
                    if v as usize >= nh {
                        drop[v as usize - nh] = true;
                    }
                }
            } else {
                let c = [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k] + p[3][k]) / 4.0);
                let longest = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
                    .iter()
                    .map(|&(i, j)| norm(sub(p[i], p[j])))
                    .fold(0.0, f64::max);
                // Inward directions: towards the hull's vertex mean, and against the
                // outward normal of the sliver's flattest hull-face pair (the direction
                // from the sliver to the nearest interior).
                let to_centre = sub(centre, c);
                let mut dirs = vec![to_centre];
                let mut nsum = [0.0; 3];
                for &(n, d) in planes {
                    if p.iter()
                        .filter(|q| (d - dot(n, **q)).abs() <= 1e-9 * longest)
                        .count()
                        >= 3
                    {
                        nsum = [nsum[0] - n[0], nsum[1] - n[1], nsum[2] - n[2]];
                    }
                }
                dirs.push(nsum);
                'candidates: for dir in dirs {
                    let len = norm(dir);
                    if len == 0.0 {
                        continue;
                    }
                    for f in [0.35, 0.5, 0.25, 0.7, 0.15] {
                        let depth = (f * longest).min(0.8 * norm(to_centre));
                        let q = [0, 1, 2].map(|k| c[k] + dir[k] / len * depth);
                        let inside = planes.iter().all(|&(n, d)| d - dot(n, q) >= 0.1 * depth);
                        let apart = interior
                            .iter()
                            .chain(&add)
                            .all(|x| norm(sub(*x, q)) >= 0.25 * depth);
                        if inside && apart {
                            add.push(q);
                            break 'candidates;
                        }
                    }
                }
            }
        }
        let better = best.as_ref().is_none_or(|(b, _, _)| worst > *b);
        if better {
            best = Some((worst, points, tets));
        }
        if worst >= options.min_radius_ratio || (add.is_empty() && !drop.contains(&true)) {
            break;
        }
        let mut k = 0;
        interior.retain(|_| {
            k += 1;
            !drop[k - 1]
        });
        interior.extend(add);
    }
    let (_, points, tets) =
        best.ok_or_else(|| GeometryError::Meshing("no mesh produced".into()))?;
    finish(points, tets)
}

/// Compacts the node list to the used points and checks orientation.
fn finish(points: Vec<Point>, tets: Vec<[u32; 4]>) -> Result<TetMesh> {
    let mut remap = vec![u32::MAX; points.len()];
    let mut nodes = Vec::new();
    let mut out = Vec::with_capacity(tets.len());
    for t in tets {
        let c = t.map(|v| points[v as usize]);
        if orient3d(c[0], c[1], c[2], c[3]) <= 0.0 {
            return Err(GeometryError::Meshing(
                "inverted element after Delaunay".into(),
            ));
        }
        out.push(t.map(|v| {
            let v = v as usize;
            if remap[v] == u32::MAX {
                remap[v] = nodes.len() as u32;
                nodes.push(points[v]);
            }
            remap[v]
        }));
    }
    Ok(TetMesh { nodes, tets: out })
}

/// Meshes many rocks in parallel (rayon); rock i uses seed `options.seed + i`, so the
/// result is the same whatever the thread count.
pub fn mesh_many(
    rocks: &[ConvexPolyhedron],
    options: &MeshOptions,
) -> Vec<Result<(TetMesh, MeshQuality)>> {
    use rayon::prelude::*;
    rocks
        .par_iter()
        .enumerate()
        .map(|(i, r)| {
            mesh_convex(
                r,
                &MeshOptions {
                    seed: options.seed.wrapping_add(i as u64),
                    ..*options
                },
            )
        })
        .collect()
}

/// [`mesh_convex_to_count`] for many rocks in parallel (rayon); rock i uses seed
/// `options.seed + i`, so the result is the same whatever the thread count.
pub fn mesh_many_to_count(
    rocks: &[ConvexPolyhedron],
    elements: usize,
    options: &MeshOptions,
) -> Vec<Result<CountedMesh>> {
    use rayon::prelude::*;
    rocks
        .par_iter()
        .enumerate()
        .map(|(i, r)| {
            mesh_convex_to_count(
                r,
                elements,
                &MeshOptions {
                    seed: options.seed.wrapping_add(i as u64),
                    ..*options
                },
            )
        })
        .collect()
}
