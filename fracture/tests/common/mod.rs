//! Test meshes: a box meshed by the Kuhn (Freudenthal) triangulation, which is conforming
//! across cells because every cell is split along the same diagonal.

#![allow(dead_code, reason = "each test file uses a different subset")]

use krossa_geometry::{TetMesh, signed_tet_volume};

/// `n[0] × n[1] × n[2]` cells of size `h` from `origin`, 6 positive tetrahedra per cell.
pub fn kuhn_box(n: [usize; 3], h: f64, origin: [f64; 3]) -> TetMesh {
    let id = |i: usize, j: usize, k: usize| (i + (n[0] + 1) * (j + (n[1] + 1) * k)) as u32;
    let mut nodes = Vec::new();
    for k in 0..=n[2] {
        for j in 0..=n[1] {
            for i in 0..=n[0] {
                nodes.push([
                    origin[0] + h * i as f64,
                    origin[1] + h * j as f64,
                    origin[2] + h * k as f64,
                ]);
            }
        }
    }
    let paths = [[1, 3], [1, 5], [2, 3], [2, 6], [4, 5], [4, 6]];
    let mut tets = Vec::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let corner = |c: usize| id(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                for [p, q] in paths {
                    let mut t = [corner(0), corner(p), corner(q), corner(7)];
                    let pts = t.map(|x| nodes[x as usize]);
                    if signed_tet_volume(pts[0], pts[1], pts[2], pts[3]) < 0.0 {
                        t.swap(2, 3);
                    }
                    tets.push(t);
                }
            }
        }
    }
    TetMesh { nodes, tets }
}

/// Moves every interior node by a deterministic pseudo-random offset of up to `amp`
/// (relative to `h`), keeping boundary nodes on the box faces' planes unchanged; for
/// `amp` ≲ 0.15 all Kuhn tets stay positive.
pub fn jitter(mesh: &mut TetMesh, h: f64, amp: f64, seed: u64) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in &mesh.nodes {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    for p in &mut mesh.nodes {
        let interior = (0..3).all(|k| p[k] > lo[k] + 1e-12 && p[k] < hi[k] - 1e-12);
        for c in p.iter_mut() {
            let d = next() * amp * h;
            if interior {
                *c += d;
            }
        }
    }
}
