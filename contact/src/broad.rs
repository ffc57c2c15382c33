//! Broad phase: a uniform cell grid over bounding spheres with a Verlet skin.
//!
//! Bounding spheres are centred on the body-frame origin (the centre of mass), so a body
//! that only rotates never invalidates the list: the list holds every pair whose spheres
//! are closer than the skin, and stays valid until something has moved more than half
//! the skin. The grid is rebuilt from scratch each time (counting sort by cell), which is
//! simple, deterministic (pairs come out sorted by (i, j)) and cheap next to the narrow
//! phase.

use glam::DVec3;

use crate::wall::{PosedWall, WallMesh, triangle_distance};

/// Appends every pair (i < j) of active spheres with |c_i − c_j| < r_i + r_j + margin to
/// `out`, sorted by (i, j). Non-finite centres are skipped (the caller reports them).
pub fn sphere_pairs(
    centers: &[DVec3],
    radii: &[f64],
    active: &[bool],
    margin: f64,
    out: &mut Vec<[u32; 2]>,
) {
    let n = centers.len();
    let r_max = (0..n)
        .filter(|&i| active[i])
        .map(|i| radii[i])
        .fold(0.0f64, f64::max);
    let h = 2.0 * r_max + margin;
    if h.is_nan() || h <= 0.0 || n == 0 {
        return;
    }
    let cell = |c: DVec3| -> [i64; 3] {
        let q = (c / h).floor();
        [q.x as i64, q.y as i64, q.z as i64]
    };
    let mut keyed: Vec<([i64; 3], u32)> = (0..n)
        .filter(|&i| active[i] && centers[i].is_finite())
        .map(|i| (cell(centers[i]), i as u32))
        .collect();
    keyed.sort_unstable();
    let mut neigh: Vec<u32> = Vec::new();
    for i in 0..n {
        if !active[i] || !centers[i].is_finite() {
            continue;
        }
        let ci = cell(centers[i]);
        neigh.clear();
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let key = [ci[0] + dx, ci[1] + dy, ci[2] + dz];
                    let start = keyed.partition_point(|(k, _)| *k < key);
                    for &(k, j) in &keyed[start..] {
                        if k != key {
                            break;
                        }
                        let j_us = j as usize;
                        if j_us <= i {
                            continue;
                        }
                        let reach = radii[i] + radii[j_us] + margin;
                        if (centers[i] - centers[j_us]).length_squared() < reach * reach {
                            neigh.push(j);
                        }
                    }
                }
            }
        }
        neigh.sort_unstable();
        out.extend(neigh.iter().map(|&j| [i as u32, j]));
    }
}

/// Appends every (body, triangle) pair of active spheres within `margin` of a triangle of
/// a posed wall (brute force with a bounding-sphere reject per triangle), sorted by body.
pub fn triangle_pairs(
    centers: &[DVec3],
    radii: &[f64],
    active: &[bool],
    mesh: &WallMesh,
    posed: &PosedWall,
    margin: f64,
    out: &mut Vec<[u32; 2]>,
) {
    let spheres: Vec<(DVec3, f64)> = mesh
        .triangles()
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| posed.vertices[i as usize]);
            let m = (a + b + c) / 3.0;
            let r = (a - m).length().max((b - m).length()).max((c - m).length());
            (m, r)
        })
        .collect();
    for i in 0..centers.len() {
        if !active[i] || !centers[i].is_finite() {
            continue;
        }
        let reach = radii[i] + margin;
        for (t, &(m, r)) in spheres.iter().enumerate() {
            if (centers[i] - m).length() >= reach + r {
                continue;
            }
            if triangle_distance(mesh, posed, t, centers[i]) < reach {
                out.push([i as u32, t as u32]);
            }
        }
    }
}

/// Largest displacement between two position lists (NaN-safe: non-finite counts as ∞).
pub fn max_displacement(reference: &[DVec3], current: &[DVec3]) -> f64 {
    reference
        .iter()
        .zip(current)
        .map(|(a, b)| {
            let d = (*a - *b).length();
            if d.is_finite() { d } else { f64::INFINITY }
        })
        .fold(0.0, f64::max)
}
