//! Local mesh improvement by 2-3 and 3-2 flips, greedy on the worst radius ratio.
//!
//! The Delaunay mesh of a convex rock keeps flat tetrahedra of four hull vertices under
//! nearly flat hull edges (their circumspheres are centred outside the rock, so no
//! interior point removes them). A flip replaces tetrahedra by others covering exactly
//! the same region (a 2-3 flip splits the union of two tetrahedra sharing a face along
//! the segment joining their apexes; a 3-2 flip is the reverse), so volume and boundary
//! are unchanged. A flip is taken only when it raises the smaller radius ratio of the
//! tetrahedra it touches and every new tetrahedron is strictly positive (exact).

use std::collections::HashMap;

use crate::mesher::radius_ratio;
use crate::predicates::orient3d;
use crate::types::Point;

fn rr(points: &[Point], t: &[u32; 4]) -> f64 {
    radius_ratio(&t.map(|v| points[v as usize]))
}

/// Orders `t` positively; `None` if flat or inverted beyond repair.
fn positive(points: &[Point], t: [u32; 4]) -> Option<[u32; 4]> {
    let c = t.map(|v| points[v as usize]);
    let o = orient3d(c[0], c[1], c[2], c[3]);
    if o > 0.0 {
        Some(t)
    } else if o < 0.0 {
        Some([t[1], t[0], t[2], t[3]])
    } else {
        None
    }
}

fn face_key(t: &[u32; 4], k: usize) -> [u32; 3] {
    let mut f = [0u32; 3];
    let mut j = 0;
    for (i, &v) in t.iter().enumerate() {
        if i != k {
            f[j] = v;
            j += 1;
        }
    }
    f.sort_unstable();
    f
}

/// Improves `tets` in place until no flip raises the worst radius ratio below `target`
/// (or `max_passes` passes).
pub(crate) fn improve_by_flips(
    points: &[Point],
    tets: &mut Vec<[u32; 4]>,
    target: f64,
    max_passes: usize,
) {
    for _ in 0..max_passes {
        let quality: Vec<f64> = tets.iter().map(|t| rr(points, t)).collect();
        let mut bad: Vec<usize> = (0..tets.len()).filter(|&t| quality[t] < target).collect();
        if bad.is_empty() {
            return;
        }
        bad.sort_by(|&a, &b| quality[a].total_cmp(&quality[b]));
        let mut faces: HashMap<[u32; 3], [u32; 2]> = HashMap::with_capacity(tets.len() * 2);
        for (i, t) in tets.iter().enumerate() {
            for k in 0..4 {
                faces
                    .entry(face_key(t, k))
                    .and_modify(|e| e[1] = i as u32)
                    .or_insert([i as u32, u32::MAX]);
            }
        }
        let mut dead = vec![false; tets.len()];
        let mut added: Vec<[u32; 4]> = Vec::new();
        let mut changed = false;
        for &t in &bad {
            if dead[t] {
                continue;
            }
            let tt = tets[t];
            let mut done = false;
            // 2-3 flips across each face.
            for k in 0..4 {
                let key = face_key(&tt, k);
                let Some(&[a, b]) = faces.get(&key) else {
                    continue;
                };
                let u = if a as usize == t { b } else { a };
                if u == u32::MAX || dead[u as usize] {
                    continue;
                }
                let ut = tets[u as usize];
                let apex_t = tt[k];
                let Some(&apex_u) = ut.iter().find(|v| !key.contains(v)) else {
                    continue;
                };
                let old = quality[t].min(quality[u as usize]);
                let cand = [
                    [apex_t, apex_u, key[0], key[1]],
                    [apex_t, apex_u, key[1], key[2]],
                    [apex_t, apex_u, key[2], key[0]],
                ];
                let new: Option<Vec<[u32; 4]>> =
                    cand.iter().map(|&c| positive(points, c)).collect();
                let Some(new) = new else { continue };
                // The three must tile the union: segment apex_t–apex_u crosses the face.
                let [p, q, r] = key.map(|v| points[v as usize]);
                let (x, y) = (points[apex_t as usize], points[apex_u as usize]);
                let s = [
                    orient3d(p, q, x, y),
                    orient3d(q, r, x, y),
                    orient3d(r, p, x, y),
                ];
                if !(s.iter().all(|&v| v > 0.0) || s.iter().all(|&v| v < 0.0)) {
                    continue;
                }
                let q_new = new
                    .iter()
                    .map(|c| rr(points, c))
                    .fold(f64::INFINITY, f64::min);
                if q_new > old {
                    dead[t] = true;
                    dead[u as usize] = true;
                    added.extend(new);
                    done = true;
                    break;
                }
            }
            if done {
                changed = true;
                continue;
            }
            // 3-2 flips removing an edge of degree 3.
            'edges: for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
                let (eu, ew) = (tt[i], tt[j]);
                let ring: Vec<usize> = (0..tets.len())
                    .filter(|&s| !dead[s] && tets[s].contains(&eu) && tets[s].contains(&ew))
                    .collect();
                if ring.len() != 3 {
                    continue;
                }
                let mut others: Vec<u32> = ring
                    .iter()
                    .flat_map(|&s| tets[s].into_iter().filter(|&v| v != eu && v != ew))
                    .collect();
                others.sort_unstable();
                // A closed ring of three has three opposite vertices, each used twice.
                if others.len() != 6
                    || others[0] != others[1]
                    || others[2] != others[3]
                    || others[4] != others[5]
                {
                    continue;
                }
                let (x, y, z) = (others[0], others[2], others[4]);
                let [px, py, pz] = [x, y, z].map(|v| points[v as usize]);
                let su = orient3d(px, py, pz, points[eu as usize]);
                let sw = orient3d(px, py, pz, points[ew as usize]);
                if su * sw >= 0.0 {
                    continue;
                }
                let Some(n1) = positive(points, [x, y, z, eu]) else {
                    continue;
                };
                let Some(n2) = positive(points, [x, y, z, ew]) else {
                    continue;
                };
                let old = ring
                    .iter()
                    .map(|&s| quality[s])
                    .fold(f64::INFINITY, f64::min);
                if rr(points, &n1).min(rr(points, &n2)) > old {
                    for &s in &ring {
                        dead[s] = true;
                    }
                    added.push(n1);
                    added.push(n2);
                    changed = true;
                    break 'edges;
                }
            }
        }
        if !changed {
            return;
        }
        let mut kept: Vec<[u32; 4]> = tets
            .iter()
            .zip(&dead)
            .filter(|(_, d)| !**d)
            .map(|(t, _)| *t)
            .collect();
        kept.extend(added);
        *tets = kept;
    }
}
