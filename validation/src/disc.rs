//! A structured tetrahedral mesh of a disc, for the Brazilian test.
//!
//! Why not `geometry::mesh_convex`: a thin polygonal prism has many hull vertices on two
//! rims, and Delaunay meshing of such a hull leaves slivers between the rims (radius ratio
//! ≈ 0.01, inradius ≈ 0.1 mm for a 50 mm disc) that cannot be dilated by a useful r_d. The
//! test needs uniform, well-shaped elements whose size is one number (for the mesh
//! convergence study), which a structured mesh gives directly.
//!
//! **Method.** In the disc plane, rings k = 1..n_r at radius R k / n_r with 6k nodes each
//! (plus the centre) are joined by walking consecutive rings by angle (6 n_r² nearly
//! equilateral triangles). The triangulation is extruded through n_z layers; each prism is
//! split into three tetrahedra by the vertex-index rule (each quad side gets the diagonal
//! from its lower-index bottom node to its higher-index top node), which makes the split
//! conforming across prisms. The disc axis is z, the loading direction y.
//!
//! **Orientation: the platens bear on a facet.** The rim is a 6 n_r-gon with a node at
//! angle 0. For odd n_r the loaded diameter (±y) meets the rim at the middle of a facet;
//! for even n_r it would meet a node, and a platen on one column of nodes loads the disc
//! differently from one on a facet of width 2πR/(6 n_r): the mesh study alternated with
//! the parity (measured, default material, 576, 900, 1944 and 2646 elements: 8970 N on a
//! node, 12491 N on a facet, 10211 N on a node, 10405 N on a facet). So even-n_r meshes
//! are turned about z by half a rim facet, π/(6 n_r), and every disc bears on a facet.
//! The parity still shows in the interior's structure (turned, with closed cracks:
//! 11267, 12540, 10196 and 10402 N; the 3-layer discs of 3 to 7 rings give 12013, 11149,
//! 11810, 10196 and 10402 N, odd and even ring counts each falling on their own).
//!
//! **Invariant:** every tetrahedron is positively oriented, and the mesh is conforming
//! (every interior face shared by exactly two elements).

use krossa_geometry::{Point, TetMesh, signed_tet_volume};

/// Structured mesh of a disc of radius `radius_m` and thickness `thickness_m`, centred at
/// the origin with its axis along z: `rings` radial divisions, `layers` through the
/// thickness; `6 rings² · layers · 3` elements; both ends of the y diameter at the middle
/// of a rim facet (module docs).
pub fn disc_mesh(radius_m: f64, thickness_m: f64, rings: usize, layers: usize) -> TetMesh {
    // 2-D nodes: centre, then ring by ring, counter-clockwise from angle 0.
    let mut flat: Vec<[f64; 2]> = vec![[0.0, 0.0]];
    let mut ring_start = vec![0usize];
    for k in 1..=rings {
        ring_start.push(flat.len());
        let r = radius_m * k as f64 / rings as f64;
        for j in 0..6 * k {
            let a = std::f64::consts::TAU * j as f64 / (6 * k) as f64;
            flat.push([r * a.cos(), r * a.sin()]);
        }
    }
    let ring = |k: usize, j: usize| -> u32 {
        if k == 0 {
            0
        } else {
            (ring_start[k] + j % (6 * k)) as u32
        }
    };
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for k in 1..=rings {
        let (n_in, n_out) = (if k == 1 { 1 } else { 6 * (k - 1) }, 6 * k);
        if k == 1 {
            for j in 0..6 {
                triangles.push([0, ring(1, j), ring(1, j + 1)]);
            }
            continue;
        }
        // Merge-walk both rings by angle: advance the ring whose next node comes first.
        let (mut i, mut j) = (0usize, 0usize);
        while i < n_in || j < n_out {
            let next_in = (i + 1) as f64 / n_in as f64;
            let next_out = (j + 1) as f64 / n_out as f64;
            if j < n_out && (i >= n_in || next_out <= next_in) {
                triangles.push([ring(k - 1, i), ring(k, j), ring(k, j + 1)]);
                j += 1;
            } else {
                triangles.push([ring(k - 1, i), ring(k, j), ring(k - 1, i + 1)]);
                i += 1;
            }
        }
    }
    // Even rings: turn by half a rim facet so that ±y meets a facet's middle.
    if rings.is_multiple_of(2) {
        let (sin, cos) = (std::f64::consts::PI / (6 * rings) as f64).sin_cos();
        for p in &mut flat {
            *p = [cos * p[0] - sin * p[1], sin * p[0] + cos * p[1]];
        }
    }
    let n2 = flat.len();
    let mut nodes: Vec<Point> = Vec::with_capacity(n2 * (layers + 1));
    for l in 0..=layers {
        let z = -0.5 * thickness_m + thickness_m * l as f64 / layers as f64;
        nodes.extend(flat.iter().map(|p| [p[0], p[1], z]));
    }
    let mut tets = Vec::with_capacity(3 * triangles.len() * layers);
    for l in 0..layers {
        let (bottom, top) = ((l * n2) as u32, ((l + 1) * n2) as u32);
        for tri in &triangles {
            let mut s = *tri;
            s.sort_unstable();
            let [p, q, r] = s;
            for mut t in [
                [p + bottom, q + bottom, r + bottom, r + top],
                [p + bottom, q + bottom, q + top, r + top],
                [p + bottom, p + top, q + top, r + top],
            ] {
                let c = t.map(|i| nodes[i as usize]);
                if signed_tet_volume(c[0], c[1], c[2], c[3]) < 0.0 {
                    t.swap(2, 3);
                }
                tets.push(t);
            }
        }
    }
    TetMesh { nodes, tets }
}

#[cfg(test)]
mod tests {
    use super::*;
    use krossa_geometry::{face_adjacency, tet_incentre};

    /// Valid (positive), conforming (boundary = a closed surface of Euler characteristic
    /// 2), and its volume is that of the inscribed 6n_r-gon prism (1e-12).
    #[test]
    fn disc_mesh_is_valid_and_conforming() {
        for (rings, layers) in [(3, 1), (7, 3)] {
            let m = disc_mesh(0.025, 0.025, rings, layers);
            m.validate().unwrap();
            assert_eq!(m.tets.len(), 18 * rings * rings * layers);
            let adj = face_adjacency(&m).unwrap();
            assert_eq!(adj.boundary_euler_characteristic(), 2);
            let n = 6 * rings;
            let polygon =
                0.5 * n as f64 * 0.025f64.powi(2) * (std::f64::consts::TAU / n as f64).sin();
            assert!((m.volume() - polygon * 0.025).abs() < 1e-12 * polygon * 0.025);
            let r_min = (0..m.tets.len())
                .map(|t| tet_incentre(&m.tet_points(t)).1)
                .fold(f64::INFINITY, f64::min);
            assert!(r_min > 0.0);
        }
    }

    /// For every ring count, the rim nodes nearest ±y are the two ends of one facet,
    /// symmetric about the y axis (1e-12 of R): the platens bear on a facet's middle.
    #[test]
    fn the_loaded_diameter_meets_a_rim_facet_in_its_middle() {
        let r = 0.025;
        for rings in 1..=8 {
            let m = disc_mesh(r, 0.01, rings, 1);
            for sign in [1.0, -1.0] {
                let mut rim: Vec<[f64; 2]> = m
                    .nodes
                    .iter()
                    .filter(|p| p[2] < 0.0 && (p[0].hypot(p[1]) - r).abs() < 1e-12)
                    .map(|p| [p[0], p[1]])
                    .collect();
                assert_eq!(rim.len(), 6 * rings);
                rim.sort_by(|a, b| {
                    let d = |p: &[f64; 2]| p[0].hypot(p[1] - sign * r);
                    d(a).total_cmp(&d(b))
                });
                let (a, b) = (rim[0], rim[1]);
                assert!(
                    (a[0] + b[0]).abs() < 1e-12 * r,
                    "rings {rings}: {a:?} {b:?}"
                );
                assert!(
                    (a[1] - b[1]).abs() < 1e-12 * r,
                    "rings {rings}: {a:?} {b:?}"
                );
                assert!(a[0].abs() > 1e-3 * r, "rings {rings}: a node on the axis");
            }
        }
    }
}
