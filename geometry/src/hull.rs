//! Convex hull of a point set (quickhull, written here).
//!
//! Why not parry3d: parry3d 0.31 works in f32 (a 100 mm rock would be rounded to ~10 nm,
//! and every volume downstream would inherit it) and its quickhull decides visibility
//! with a floating tolerance, which fails on exactly coplanar or duplicated scan points.
//! This quickhull is f64 and decides every visibility with the exact `orient3d`
//! predicate, so duplicates and coplanar points are handled by construction: a point is
//! added only when it is strictly outside a face.
//!
//! **Invariant:** the output faces are outward, every output vertex is a hull vertex
//! (strictly extreme or on the hull boundary), and every input point is inside or on the
//! hull (exact).
//!
//! Points on a hull face or edge are dropped (not strictly outside), so coplanar hull
//! facets come out triangulated over their extreme vertices only.

use crate::error::{GeometryError, Result};
use crate::predicates::orient3d;
use crate::types::{ConvexPolyhedron, Point, check_finite, cross, dot, norm, sub};

const NONE: u32 = u32::MAX;

struct Face {
    v: [u32; 3],
    /// Neighbour across edge `(v[i], v[(i + 1) % 3])`.
    nb: [u32; 3],
    normal: Point,
    outside: Vec<u32>,
    alive: bool,
}

fn make_face(points: &[Point], v: [u32; 3]) -> Face {
    let a = points[v[0] as usize];
    let n = cross(sub(points[v[1] as usize], a), sub(points[v[2] as usize], a));
    Face {
        v,
        nb: [NONE; 3],
        normal: n,
        outside: Vec::new(),
        alive: true,
    }
}

/// Outside by more than `tol` (float distance) and strictly outside (exact).
fn outside_by(points: &[Point], f: &Face, p: Point, tol: f64) -> bool {
    if tol > 0.0 {
        let d = dot(f.normal, sub(p, points[f.v[0] as usize]));
        if d <= tol * norm(f.normal) {
            return false;
        }
    }
    outside_of(points, f, p)
}

fn outside_of(points: &[Point], f: &Face, p: Point) -> bool {
    orient3d(
        points[f.v[0] as usize],
        points[f.v[1] as usize],
        points[f.v[2] as usize],
        p,
    ) > 0.0
}

/// Convex hull of `points`. `context` names the points (a file name) in errors.
///
/// Errors: a non-finite coordinate, fewer than 4 distinct points, or all points coplanar.
pub fn convex_hull(points: &[Point], context: &str) -> Result<ConvexPolyhedron> {
    simplified_hull(points, 0.0, context)
}

/// Inner approximation of the convex hull: quickhull that ignores points less than
/// `tolerance_m` outside the current face, so every hull vertex is an input point and
/// (up to the quickhull order) no input point lies more than ~`tolerance_m` outside the
/// result. `tolerance_m = 0` is the exact hull. This is how a scan of millions of points
/// becomes a hull coarse enough to mesh at l_e = 0.22.
pub fn simplified_hull(
    points: &[Point],
    tolerance_m: f64,
    context: &str,
) -> Result<ConvexPolyhedron> {
    if !(tolerance_m >= 0.0 && tolerance_m.is_finite()) {
        return Err(GeometryError::InvalidParameter {
            name: "tolerance_m",
            value: tolerance_m,
            expected: "a finite tolerance >= 0 m",
        });
    }
    check_finite(points, context)?;
    let degenerate = |reason: String| GeometryError::Degenerate {
        context: context.to_string(),
        reason,
    };
    if points.len() < 4 {
        return Err(degenerate(format!("only {} points", points.len())));
    }
    // Initial simplex from extreme points.
    let mut ext = [0usize; 6];
    for (i, p) in points.iter().enumerate() {
        for k in 0..3 {
            if p[k] < points[ext[2 * k]][k] {
                ext[2 * k] = i;
            }
            if p[k] > points[ext[2 * k + 1]][k] {
                ext[2 * k + 1] = i;
            }
        }
    }
    let mut best = (0.0, 0, 0);
    for &i in &ext {
        for &j in &ext {
            let d = norm(sub(points[i], points[j]));
            if d > best.0 {
                best = (d, i, j);
            }
        }
    }
    let (extent, i0, i1) = best;
    if extent == 0.0 {
        return Err(degenerate("all points coincide".into()));
    }
    let dir = sub(points[i1], points[i0]);
    let mut i2 = NONE as usize;
    let mut best_d = 0.0;
    for (i, p) in points.iter().enumerate() {
        let d = norm(cross(dir, sub(*p, points[i0])));
        if d > best_d {
            best_d = d;
            i2 = i;
        }
    }
    if i2 == NONE as usize {
        return Err(degenerate("all points are collinear".into()));
    }
    let mut i3 = NONE as usize;
    let mut best_v = 0.0f64;
    for (i, p) in points.iter().enumerate() {
        let o = orient3d(points[i0], points[i1], points[i2], *p);
        if o != 0.0 {
            let v = crate::types::signed_tet_volume(points[i0], points[i1], points[i2], *p).abs();
            if i3 == NONE as usize || v > best_v {
                best_v = v;
                i3 = i;
            }
        }
    }
    if i3 == NONE as usize {
        return Err(degenerate("all points are coplanar".into()));
    }
    let (i0, i1, i2, i3) = (i0 as u32, i1 as u32, i2 as u32, i3 as u32);
    // Positive orientation of (i0, i1, i2, i3).
    let (i1, i2) = if orient3d(
        points[i0 as usize],
        points[i1 as usize],
        points[i2 as usize],
        points[i3 as usize],
    ) > 0.0
    {
        (i1, i2)
    } else {
        (i2, i1)
    };
    let mut faces: Vec<Face> = [[i1, i2, i3], [i0, i3, i2], [i0, i1, i3], [i0, i2, i1]]
        .into_iter()
        .map(|v| make_face(points, v))
        .collect();
    link_all(&mut faces);
    for (i, &p) in points.iter().enumerate() {
        let i = i as u32;
        if [i0, i1, i2, i3].contains(&i) {
            continue;
        }
        if let Some(f) = faces
            .iter_mut()
            .find(|f| outside_by(points, f, p, tolerance_m))
        {
            f.outside.push(i);
        }
    }
    let mut stack: Vec<u32> = (0..4)
        .filter(|&f| !faces[f as usize].outside.is_empty())
        .collect();
    let mut visible: Vec<u32> = Vec::new();
    let mut horizon: Vec<(u32, u32, u32)> = Vec::new(); // (a, b, face beyond)
    let mut bfs: Vec<u32> = Vec::new();
    let mut new_faces: Vec<u32> = Vec::new();
    let mut orphans: Vec<u32> = Vec::new();
    let mut mark: Vec<u32> = Vec::new(); // per face: generation of the visible marking
    let mut generation = 0u32;
    while let Some(fi) = stack.pop() {
        let f = &faces[fi as usize];
        if !f.alive || f.outside.is_empty() {
            continue;
        }
        // Farthest outside point (floating distance; the choice only orders the work).
        let a = points[f.v[0] as usize];
        let (mut apex, mut dmax) = (f.outside[0], f64::MIN);
        for &q in &f.outside {
            let d = dot(f.normal, sub(points[q as usize], a));
            if d > dmax {
                dmax = d;
                apex = q;
            }
        }
        let p = points[apex as usize];
        // Visible region by flood fill from fi, exact visibility.
        generation += 1;
        mark.resize(faces.len(), 0);
        visible.clear();
        horizon.clear();
        bfs.clear();
        bfs.push(fi);
        mark[fi as usize] = generation;
        while let Some(g) = bfs.pop() {
            visible.push(g);
            for k in 0..3 {
                let h = faces[g as usize].nb[k];
                if mark[h as usize] == generation {
                    continue;
                }
                if outside_of(points, &faces[h as usize], p) {
                    mark[h as usize] = generation;
                    bfs.push(h);
                }
            }
        }
        for &g in &visible {
            let fg = &faces[g as usize];
            for k in 0..3 {
                let h = fg.nb[k];
                if mark[h as usize] != generation {
                    horizon.push((fg.v[k], fg.v[(k + 1) % 3], h));
                }
            }
        }
        // New faces (a, b, apex) over the horizon edges.
        new_faces.clear();
        for &(ea, eb, beyond) in &horizon {
            let idx = faces.len() as u32;
            let mut nf = make_face(points, [ea, eb, apex]);
            nf.nb[0] = beyond;
            let bf = &mut faces[beyond as usize];
            for k in 0..3 {
                if bf.v[k] == eb && bf.v[(k + 1) % 3] == ea {
                    bf.nb[k] = idx;
                }
            }
            faces.push(nf);
            new_faces.push(idx);
        }
        // Link new faces to each other: edge (b, apex) of face (a, b) meets edge
        // (apex, b) of the face whose horizon edge starts at b.
        for &nf in &new_faces {
            let b = faces[nf as usize].v[1];
            let a = faces[nf as usize].v[0];
            let next = new_faces
                .iter()
                .copied()
                .find(|&g| faces[g as usize].v[0] == b);
            let prev = new_faces
                .iter()
                .copied()
                .find(|&g| faces[g as usize].v[1] == a);
            match (next, prev) {
                (Some(n), Some(pv)) => {
                    faces[nf as usize].nb[1] = n;
                    faces[nf as usize].nb[2] = pv;
                }
                _ => {
                    return Err(GeometryError::Meshing(
                        "convex hull: horizon is not a closed loop".into(),
                    ));
                }
            }
        }
        // Reassign outside points of the visible faces.
        orphans.clear();
        for &g in &visible {
            let fg = &mut faces[g as usize];
            fg.alive = false;
            orphans.append(&mut fg.outside);
        }
        for &q in &orphans {
            if q == apex {
                continue;
            }
            let pq = points[q as usize];
            if let Some(&g) = new_faces
                .iter()
                .find(|&&g| outside_by(points, &faces[g as usize], pq, tolerance_m))
            {
                faces[g as usize].outside.push(q);
            }
        }
        for &g in &new_faces {
            if !faces[g as usize].outside.is_empty() {
                stack.push(g);
            }
        }
    }
    // Compact.
    let mut remap = vec![NONE; points.len()];
    let mut vertices = Vec::new();
    let mut out_faces = Vec::new();
    for f in faces.iter().filter(|f| f.alive) {
        let t = f.v.map(|v| {
            let v = v as usize;
            if remap[v] == NONE {
                remap[v] = vertices.len() as u32;
                vertices.push(points[v]);
            }
            remap[v]
        });
        out_faces.push(t);
    }
    Ok(ConvexPolyhedron {
        vertices,
        faces: out_faces,
    })
}

/// The finest [`simplified_hull`] with at most `max_vertices` vertices: the tolerance
/// starts at 0.1 % of the exact hull's largest bounding-box extent and grows by 25 %
/// steps until the vertex count fits. For meshing a scan at l_e, `max_vertices ≈ 1.2 / l_e²` keeps the
/// surface as fine as the elements (25 at 0.22).
pub fn coarse_hull(
    points: &[Point],
    max_vertices: usize,
    context: &str,
) -> Result<ConvexPolyhedron> {
    let exact = convex_hull(points, context)?;
    if exact.vertices.len() <= max_vertices.max(4) {
        return Ok(exact);
    }
    let mut lo = [f64::MAX; 3];
    let mut hi = [f64::MIN; 3];
    for p in &exact.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let mut tol = 1e-3 * extent;
    loop {
        let h = simplified_hull(&exact.vertices, tol, context)?;
        if h.vertices.len() <= max_vertices.max(4) || tol > extent {
            return Ok(h);
        }
        tol *= 1.25;
    }
}

fn link_all(faces: &mut [Face]) {
    let n = faces.len();
    for i in 0..n {
        for k in 0..3 {
            let (a, b) = (faces[i].v[k], faces[i].v[(k + 1) % 3]);
            for j in 0..n {
                if j == i {
                    continue;
                }
                for m in 0..3 {
                    if faces[j].v[m] == b && faces[j].v[(m + 1) % 3] == a {
                        faces[i].nb[k] = j as u32;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mass::check_closed_oriented;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    fn assert_hull_contains(h: &ConvexPolyhedron, pts: &[Point]) {
        check_closed_oriented(&h.faces).unwrap();
        for f in &h.faces {
            let [a, b, c] = f.map(|i| h.vertices[i as usize]);
            for &p in pts {
                assert!(orient3d(a, b, c, p) <= 0.0, "point outside hull");
            }
        }
    }

    /// Cube corners plus grid points on its faces, duplicates and interior points: the hull
    /// is the 8 corners and 12 triangles, volume 1 (exact to 1e-15).
    #[test]
    fn cube_with_coplanar_and_duplicate_points() {
        let mut pts = Vec::new();
        for i in 0..=4 {
            for j in 0..=4 {
                for k in 0..=4 {
                    pts.push([i as f64 / 4.0, j as f64 / 4.0, k as f64 / 4.0]);
                }
            }
        }
        let copy = pts.clone();
        pts.extend(copy); // every point twice
        let h = convex_hull(&pts, "cube").unwrap();
        assert_eq!(h.vertices.len(), 8);
        assert_eq!(h.faces.len(), 12);
        assert_hull_contains(&h, &pts);
        let m = h.mass_properties().unwrap();
        assert!((m.volume_m3 - 1.0).abs() < 1e-15);
    }

    /// Random points in a ball: closed, outward, contains all points; V − E + F = 2.
    #[test]
    fn random_ball_hull_is_closed_and_contains_points() {
        let mut s = 7u64;
        let mut pts = Vec::new();
        while pts.len() < 2000 {
            let p = [
                2.0 * lcg(&mut s) - 1.0,
                2.0 * lcg(&mut s) - 1.0,
                2.0 * lcg(&mut s) - 1.0,
            ];
            if dot(p, p) < 1.0 {
                pts.push(p);
            }
        }
        let h = convex_hull(&pts, "ball").unwrap();
        assert_hull_contains(&h, &pts);
        let v = h.vertices.len() as i64;
        let e = h.edges().len() as i64;
        assert_eq!(v - e + h.faces.len() as i64, 2);
    }

    /// A simplified hull of a dense noisy sphere: far fewer vertices, every point within
    /// ~tolerance outside it (checked at 2× the tolerance), and an inner approximation.
    #[test]
    fn simplified_hull_of_dense_sphere() {
        let mut s = 3u64;
        let mut pts = Vec::new();
        while pts.len() < 20_000 {
            let p = [
                2.0 * lcg(&mut s) - 1.0,
                2.0 * lcg(&mut s) - 1.0,
                2.0 * lcg(&mut s) - 1.0,
            ];
            let r = dot(p, p).sqrt();
            if r > 0.1 && r < 1.0 {
                pts.push(p.map(|x| x / r));
            }
        }
        let exact = convex_hull(&pts, "s").unwrap();
        let h = simplified_hull(&pts, 0.02, "s").unwrap();
        assert!(
            h.vertices.len() * 10 < exact.vertices.len(),
            "{} vs {}",
            h.vertices.len(),
            exact.vertices.len()
        );
        check_closed_oriented(&h.faces).unwrap();
        let mut worst = 0.0f64;
        for f in &h.faces {
            let [a, b, c] = f.map(|i| h.vertices[i as usize]);
            let n = cross(sub(b, a), sub(c, a));
            for p in &pts {
                worst = worst.max(dot(n, sub(*p, a)) / norm(n));
            }
        }
        assert!(worst < 0.04, "{worst}");
        let v = h.mass_properties().unwrap().volume_m3;
        assert!(v < exact.mass_properties().unwrap().volume_m3);
        assert!(simplified_hull(&pts, -1.0, "s").is_err());
        let c = coarse_hull(&pts, 25, "s").unwrap();
        assert!(
            c.vertices.len() <= 25 && c.vertices.len() >= 8,
            "{}",
            c.vertices.len()
        );
    }

    /// Degenerate inputs are errors naming the context, never panics.
    #[test]
    fn degenerate_inputs() {
        let e = convex_hull(&[[0.0; 3]; 3], "few.stl")
            .unwrap_err()
            .to_string();
        assert!(e.contains("few.stl") && e.contains("4 non-coplanar"), "{e}");
        assert!(convex_hull(&[[1.0, 2.0, 3.0]; 10], "same").is_err());
        let line: Vec<Point> = (0..10).map(|i| [i as f64, 2.0 * i as f64, 0.0]).collect();
        assert!(convex_hull(&line, "line").is_err());
        let plane: Vec<Point> = (0..20)
            .map(|i| [(i % 5) as f64, (i / 5) as f64, 1.0])
            .collect();
        let e = convex_hull(&plane, "plane").unwrap_err().to_string();
        assert!(e.contains("coplanar"), "{e}");
        let nan = [
            [0.0; 3],
            [1.0, 0.0, 0.0],
            [0.0, f64::NAN, 0.0],
            [0.0, 0.0, 1.0],
        ];
        assert!(matches!(
            convex_hull(&nan, "nan"),
            Err(GeometryError::NonFiniteCoordinate { index: 2, .. })
        ));
    }
}
