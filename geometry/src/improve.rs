//! Local mesh improvement by flips (2-3 and edge removal), greedy on the worst radius ratio.
//!
//! The Delaunay mesh of a convex rock keeps flat tetrahedra of four hull vertices under
//! nearly flat hull edges (their circumspheres are centred outside the rock, so no
//! interior point removes them). A flip replaces tetrahedra by others covering exactly
//! the same region (a 2-3 flip splits the union of two tetrahedra sharing a face along
//! the segment joining their apexes; a 3-2 flip is the reverse), so volume and boundary
//! are unchanged. A flip is taken only when it raises the smaller radius ratio of the
//! tetrahedra it touches and every new tetrahedron is strictly positive (exact).
//!
//! Edge removal (Shewchuk, "Two discrete optimization algorithms for the topological
//! improvement of tetrahedral meshes"): the ring of tetrahedra around an interior edge
//! `uw` is replaced by the two cones from `u` and `w` over a triangulation of the ring
//! polygon; all triangulations of rings up to 9 vertices are tried and the best valid one
//! kept. This removes the flat tetrahedra under nearly flat hull edges, which a 2-3 flip
//! cannot (their apexes do not see each other through the shared face).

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
            // Edge removal (3-2, 4-4, 5-6, ... flips) of each edge of the bad element.
            for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
                if let Some((ring, new)) = edge_removal(points, tets, &dead, &quality, tt[i], tt[j])
                {
                    for &s in &ring {
                        dead[s] = true;
                    }
                    added.extend(new);
                    changed = true;
                    break;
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

/// All triangulations of the polygon `lo..=hi` (as index triples), at most 9 vertices.
fn triangulations(
    lo: usize,
    hi: usize,
    memo: &mut HashMap<(usize, usize), Vec<Vec<[usize; 3]>>>,
) -> Vec<Vec<[usize; 3]>> {
    if hi - lo < 2 {
        return vec![Vec::new()];
    }
    if let Some(v) = memo.get(&(lo, hi)) {
        return v.clone();
    }
    let mut out = Vec::new();
    for k in lo + 1..hi {
        let left = triangulations(lo, k, memo);
        let right = triangulations(k, hi, memo);
        for l in &left {
            for r in &right {
                let mut t = l.clone();
                t.extend_from_slice(r);
                t.push([lo, k, hi]);
                out.push(t);
            }
        }
    }
    memo.insert((lo, hi), out.clone());
    out
}

/// Best edge-removal retriangulation of the ring around edge `(u, w)`, if it raises the
/// worst radius ratio of the ring. Returns the ring's tetrahedra and the new ones.
fn edge_removal(
    points: &[Point],
    tets: &[[u32; 4]],
    dead: &[bool],
    quality: &[f64],
    u: u32,
    w: u32,
) -> Option<(Vec<usize>, Vec<[u32; 4]>)> {
    let ring: Vec<usize> = (0..tets.len())
        .filter(|&s| !dead[s] && tets[s].contains(&u) && tets[s].contains(&w))
        .collect();
    if ring.len() < 3 || ring.len() > 9 {
        return None;
    }
    // Opposite pairs; a closed ring is one cycle through them.
    let pairs: Vec<[u32; 2]> = ring
        .iter()
        .map(|&s| {
            let mut o = [u32::MAX; 2];
            let mut k = 0;
            for &v in &tets[s] {
                if v != u && v != w {
                    o[k] = v;
                    k += 1;
                }
            }
            o
        })
        .collect();
    let mut order = vec![pairs[0][0], pairs[0][1]];
    let mut used = vec![false; pairs.len()];
    used[0] = true;
    while order.len() < pairs.len() + 1 {
        let last = order[order.len() - 1];
        let next = (0..pairs.len()).find(|&k| !used[k] && pairs[k].contains(&last))?;
        used[next] = true;
        let p = pairs[next];
        order.push(if p[0] == last { p[1] } else { p[0] });
    }
    if order[order.len() - 1] != order[0] {
        return None; // open ring: the edge is on the boundary
    }
    order.pop();
    // Orient the ring so that (u, w, r_i, r_{i+1}) are positive.
    let pu = points[u as usize];
    let pw = points[w as usize];
    if orient3d(pu, pw, points[order[0] as usize], points[order[1] as usize]) < 0.0 {
        order.reverse();
    }
    let old_min = ring
        .iter()
        .map(|&s| quality[s])
        .fold(f64::INFINITY, f64::min);
    let old_volume: f64 = ring.iter().map(|&s| volume(points, &tets[s])).sum();
    let mut memo = HashMap::new();
    let mut best: Option<(f64, Vec<[u32; 4]>)> = None;
    for tri in triangulations(0, order.len() - 1, &mut memo) {
        let mut new = Vec::with_capacity(2 * tri.len());
        let mut q = f64::INFINITY;
        let mut ok = true;
        for t in &tri {
            let [a, b, c] = t.map(|k| order[k]);
            // With (u, w, r_i, r_i+1) positive, the ring runs clockwise seen from u.
            for tet in [[a, c, b, u], [a, b, c, w]] {
                let p = tet.map(|v| points[v as usize]);
                if orient3d(p[0], p[1], p[2], p[3]) <= 0.0 {
                    ok = false;
                    break;
                }
                q = q.min(radius_ratio(&p));
                new.push(tet);
            }
            if !ok {
                break;
            }
        }
        if !ok || q <= old_min || best.as_ref().is_some_and(|(bq, _)| *bq >= q) {
            continue;
        }
        let new_volume: f64 = new.iter().map(|t| volume(points, t)).sum();
        if (new_volume - old_volume).abs() > 1e-12 * old_volume.abs() {
            continue;
        }
        best = Some((q, new));
    }
    best.map(|(_, new)| (ring, new))
}

fn volume(points: &[Point], t: &[u32; 4]) -> f64 {
    let p = t.map(|v| points[v as usize]);
    crate::types::signed_tet_volume(p[0], p[1], p[2], p[3])
}

/// Moves free (interior) vertices `first_free..` of bad elements to raise the worst
/// radius ratio of their incident elements: candidates along the way to the mean of
/// their neighbours and small deterministic perturbations; a move is kept only if every
/// incident element stays strictly positive (exact) and the worst ratio rises.
pub(crate) fn smooth_free_vertices(
    points: &mut [Point],
    tets: &[[u32; 4]],
    first_free: usize,
    target: f64,
    passes: usize,
) {
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); points.len()];
    for (i, t) in tets.iter().enumerate() {
        for &v in t {
            incident[v as usize].push(i);
        }
    }
    let worst_of = |points: &[Point], list: &[usize]| -> f64 {
        list.iter()
            .map(|&s| rr(points, &tets[s]))
            .fold(f64::INFINITY, f64::min)
    };
    let valid = |points: &[Point], list: &[usize]| -> bool {
        list.iter().all(|&s| {
            let p = tets[s].map(|v| points[v as usize]);
            orient3d(p[0], p[1], p[2], p[3]) > 0.0
        })
    };
    for pass in 0..passes {
        let mut moved = false;
        for v in first_free..points.len() {
            let list = &incident[v];
            if list.is_empty() {
                continue;
            }
            let old = worst_of(points, list);
            if old >= target {
                continue;
            }
            let mut nbr = [0.0; 3];
            let mut count = 0.0;
            let mut scale = 0.0f64;
            for &s in list {
                for &u in &tets[s] {
                    if u as usize != v {
                        let q = points[u as usize];
                        nbr = [nbr[0] + q[0], nbr[1] + q[1], nbr[2] + q[2]];
                        count += 1.0;
                        scale = scale.max(crate::types::norm(crate::types::sub(q, points[v])));
                    }
                }
            }
            let nbr = nbr.map(|x| x / count);
            let here = points[v];
            let mut best = (old, here);
            let mut candidates: Vec<Point> = [1.0, 0.5, 0.25]
                .iter()
                .map(|&f| [0, 1, 2].map(|k| here[k] + f * (nbr[k] - here[k])))
                .collect();
            let mut state = (v as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ pass as u64;
            for _ in 0..12 {
                let d = [0, 1, 2].map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2 * scale
                });
                candidates.push([here[0] + d[0], here[1] + d[1], here[2] + d[2]]);
            }
            for c in candidates {
                points[v] = c;
                if valid(points, list) {
                    let q = worst_of(points, list);
                    if q > best.0 {
                        best = (q, c);
                    }
                }
            }
            points[v] = best.1;
            moved |= best.1 != here;
        }
        if !moved {
            return;
        }
    }
}
