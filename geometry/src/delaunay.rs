//! Bowyer-Watson Delaunay tetrahedralisation with exact predicates.
//!
//! Points are inserted into a super-tetrahedron whose corners lie 10⁵ point-set extents
//! away, so only tetrahedra whose circumradius exceeds ~10⁵ extents could be lost at the
//! hull (such a tetrahedron is flat to 1e-5 and would be a sliver anyway); the mesher
//! checks the volume sum against the hull afterwards. Point location is a visibility
//! walk; the cavity is grown by exact `insphere`, so no flat element can be created inside
//! the point set (a point coplanar with a cavity face and inside its circumcircle is inside
//! the sphere of the neighbour too).
//!
//! **Invariant:** every output tetrahedron is positively oriented (exact `orient3d` > 0).

use crate::predicates::{insphere, orient3d};
use crate::types::Point;

const NONE: u32 = u32::MAX;
/// Local faces: face k is opposite corner k, outward (corner k on its negative side).
use crate::adjacency::TET_FACES as FACE;

struct Tri {
    pts: Vec<Point>,
    tets: Vec<[u32; 4]>,
    nbs: Vec<[u32; 4]>,
    alive: Vec<bool>,
    last: u32,
    mark: Vec<u32>,
    generation: u32,
}

impl Tri {
    fn corners(&self, t: u32) -> [Point; 4] {
        self.tets[t as usize].map(|v| self.pts[v as usize])
    }

    /// Walks from `self.last` to a tetrahedron containing `p` (inside or on its boundary).
    fn locate(&self, p: Point, rng: &mut u64) -> Option<u32> {
        let mut t = self.last;
        let mut steps = 0usize;
        'walk: loop {
            steps += 1;
            if steps > 4 * self.tets.len() + 100 {
                return None;
            }
            let c = self.corners(t);
            *rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let start = (*rng >> 62) as usize;
            for i in 0..4 {
                let k = (start + i) % 4;
                let f = FACE[k];
                // p beyond face k (on the side away from corner k)?
                if orient3d(c[f[0]], c[f[1]], c[f[2]], p) > 0.0 {
                    let n = self.nbs[t as usize][k];
                    if n == NONE {
                        return None;
                    }
                    t = n;
                    continue 'walk;
                }
            }
            return Some(t);
        }
    }

    fn insert(&mut self, vi: u32, rng: &mut u64) -> bool {
        let p = self.pts[vi as usize];
        let Some(start) = self.locate(p, rng) else {
            return false;
        };
        let c = self.corners(start);
        if insphere(c[0], c[1], c[2], c[3], p) <= 0.0 {
            return false; // duplicate of a corner
        }
        self.generation += 1;
        let g = self.generation;
        self.mark.resize(self.tets.len(), 0);
        let mut cavity = vec![start];
        self.mark[start as usize] = g;
        let mut i = 0;
        let mut boundary: Vec<(u32, usize, u32)> = Vec::new(); // (cavity tet, face k, outside nb)
        while i < cavity.len() {
            let t = cavity[i];
            i += 1;
            for k in 0..4 {
                let n = self.nbs[t as usize][k];
                if n != NONE && self.mark[n as usize] == g {
                    continue;
                }
                let conflict = n != NONE && {
                    let d = self.corners(n);
                    insphere(d[0], d[1], d[2], d[3], p) > 0.0
                };
                if conflict {
                    self.mark[n as usize] = g;
                    cavity.push(n);
                } else {
                    boundary.push((t, k, n));
                }
            }
        }
        // Every boundary face must see p strictly on the inner side (star-shaped cavity).
        for &(t, k, _) in &boundary {
            let c = self.corners(t);
            let f = FACE[k];
            if orient3d(c[f[0]], c[f[1]], c[f[2]], p) >= 0.0 {
                return false;
            }
        }
        for &t in &cavity {
            self.alive[t as usize] = false;
        }
        let first = self.tets.len() as u32;
        let mut edges: Vec<([u32; 2], u32, usize)> = Vec::with_capacity(boundary.len() * 3);
        for (j, &(t, k, n)) in boundary.iter().enumerate() {
            let mut tet = self.tets[t as usize];
            tet[k] = vi;
            let nt = first + j as u32;
            let mut nb = [NONE; 4];
            nb[k] = n;
            if n != NONE {
                let slot = self.nbs[n as usize].iter().position(|&x| x == t);
                if let Some(s) = slot {
                    self.nbs[n as usize][s] = nt;
                }
            }
            // The three faces through p: face m (m ≠ k) is opposite corner m and contains
            // the two boundary corners other than m.
            for m in 0..4 {
                if m == k {
                    continue;
                }
                let mut e = [NONE; 2];
                let mut q = 0;
                for (s, &v) in tet.iter().enumerate() {
                    if s != m && s != k {
                        e[q] = v;
                        q += 1;
                    }
                }
                e.sort_unstable();
                edges.push((e, nt, m));
            }
            self.tets.push(tet);
            self.nbs.push(nb);
            self.alive.push(true);
        }
        edges.sort_unstable_by_key(|x| x.0);
        for w in edges.chunks(2) {
            if w.len() == 2 && w[0].0 == w[1].0 {
                self.nbs[w[0].1 as usize][w[0].2] = w[1].1;
                self.nbs[w[1].1 as usize][w[1].2] = w[0].1;
            }
        }
        self.last = first;
        true
    }
}

/// Delaunay tetrahedra of `points` (indices into `points`), or `None` on an internal failure.
/// Duplicated points are skipped.
pub(crate) fn delaunay(points: &[Point], seed: u64) -> Option<Vec<[u32; 4]>> {
    let n = points.len();
    let mut lo = [f64::MAX; 3];
    let mut hi = [f64::MIN; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let centre = [
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.5 * (lo[2] + hi[2]),
    ];
    let extent = (0..3)
        .map(|k| hi[k] - lo[k])
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let s = 1e5 * extent;
    let mut pts = points.to_vec();
    pts.push([centre[0] + s, centre[1] + s, centre[2] + s]);
    pts.push([centre[0] + s, centre[1] - s, centre[2] - s]);
    pts.push([centre[0] - s, centre[1] + s, centre[2] - s]);
    pts.push([centre[0] - s, centre[1] - s, centre[2] + s]);
    let sup = [n as u32, n as u32 + 1, n as u32 + 2, n as u32 + 3];
    let first = if orient3d(
        pts[sup[0] as usize],
        pts[sup[1] as usize],
        pts[sup[2] as usize],
        pts[sup[3] as usize],
    ) > 0.0
    {
        sup
    } else {
        [sup[0], sup[2], sup[1], sup[3]]
    };
    let mut tri = Tri {
        pts,
        tets: vec![first],
        nbs: vec![[NONE; 4]],
        alive: vec![true],
        last: 0,
        mark: Vec::new(),
        generation: 0,
    };
    // Insertion order: a spatial sort (by cells of a coarse grid, snake order) keeps walks short.
    let mut order: Vec<u32> = (0..n as u32).collect();
    let cell = |p: Point, k: usize| (((p[k] - lo[k]) / extent * 4.0) as i64).clamp(0, 3);
    order.sort_by_key(|&i| {
        let p = points[i as usize];
        let (x, y, z) = (cell(p, 0), cell(p, 1), cell(p, 2));
        let y = if x % 2 == 1 { 3 - y } else { y };
        let z = if (x * 4 + y) % 2 == 1 { 3 - z } else { z };
        (x, y, z, i)
    });
    let mut rng = seed ^ 0x9E37_79B9_7F4A_7C15;
    for &i in &order {
        if !tri.insert(i, &mut rng) {
            // Either a duplicate (skipped on purpose) or a failure; duplicates have a
            // coincident point earlier in the set.
            let p = points[i as usize];
            let dup = order
                .iter()
                .take_while(|&&j| j != i)
                .any(|&j| points[j as usize] == p);
            if !dup {
                return None;
            }
        }
        // Keep the walk start alive.
        if !tri.alive[tri.last as usize] {
            tri.last = tri.alive.iter().rposition(|&a| a).unwrap_or(0) as u32;
        }
    }
    let out: Vec<[u32; 4]> = tri
        .tets
        .iter()
        .zip(&tri.alive)
        .filter(|&(t, &a)| a && t.iter().all(|&v| (v as usize) < n))
        .map(|(t, _)| *t)
        .collect();
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::signed_tet_volume;

    /// Cube corners plus centre: the tetrahedra fill the unit cube exactly (volume 1 to
    /// 1e-15), all positive, and the empty-sphere property holds for every point.
    #[test]
    fn delaunay_fills_cube_and_is_delaunay() {
        let mut pts: Vec<Point> = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        pts.push([0.5, 0.5, 0.5]);
        pts.push([0.2, 0.7, 0.4]);
        pts.push([0.2, 0.7, 0.4]); // duplicate
        let tets = delaunay(&pts, 1).unwrap();
        let mut vol = 0.0;
        for t in &tets {
            let c = t.map(|v| pts[v as usize]);
            let v = signed_tet_volume(c[0], c[1], c[2], c[3]);
            assert!(v > 0.0);
            vol += v;
            for p in &pts {
                assert!(insphere(c[0], c[1], c[2], c[3], *p) <= 0.0);
            }
        }
        assert!((vol - 1.0).abs() < 1e-15, "{vol}");
    }
}
