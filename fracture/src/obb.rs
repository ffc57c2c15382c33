//! Oriented bounding boxes for sieve sizes.
//!
//! A fragment passes a square mesh opening of side s when its second-largest extent
//! (across the best orientation) is ≤ s; we take the second-largest side of an
//! approximately minimum-volume oriented bounding box of its vertices.
//!
//! The box: for each candidate *thickness* direction d — the three principal axes of the
//! vertex covariance (PCA) and up to [`MAX_FACE_DIRECTIONS`] distinct normals of the
//! fragment's surface faces, largest total area first — project onto the plane ⊥ d and take
//! the exact minimum-area rectangle of the projected convex hull (one side flush with a
//! hull edge, Freeman-Shapira); keep the box of least volume. This is exact whenever the
//! optimum has a face flush with a surface face of the fragment (always for box- and
//! prism-shaped pieces) and never worse than the PCA box. Written by hand: it is a few
//! dozen lines and needs only the vertices (no hull library on the hot path).

use glam::DVec3;
use nalgebra::{Matrix3, SymmetricEigen};

/// At most this many surface-normal directions are tried (besides the 3 PCA axes).
pub const MAX_FACE_DIRECTIONS: usize = 16;

/// Directions closer than this (|cos| above) are merged.
const SAME_DIRECTION_COS: f64 = 0.99985; // ~1°

/// Extents of the box, descending, m. `face_normals`: (normal, area) of the surface faces
/// (any sign, any length > 0). Fewer than one point gives zeros.
pub fn box_extents(points: &[DVec3], face_normals: &[(DVec3, f64)]) -> [f64; 3] {
    if points.is_empty() {
        return [0.0; 3];
    }
    let mean = points.iter().copied().sum::<DVec3>() / points.len() as f64;
    let mut cov = Matrix3::<f64>::zeros();
    for p in points {
        let d = *p - mean;
        let v = nalgebra::Vector3::new(d.x, d.y, d.z);
        cov += v * v.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let mut candidates: Vec<DVec3> = (0..3)
        .map(|k| {
            let c = eig.eigenvectors.column(k);
            DVec3::new(c[0], c[1], c[2])
        })
        .filter_map(|d| d.try_normalize())
        .collect();
    let mut merged: Vec<(DVec3, f64)> = Vec::new();
    let mut sorted: Vec<(DVec3, f64)> = face_normals
        .iter()
        .filter_map(|&(n, a)| n.try_normalize().map(|u| (u, a)))
        .collect();
    sorted.sort_by(|x, y| y.1.total_cmp(&x.1));
    for (n, a) in sorted {
        match merged
            .iter_mut()
            .find(|(m, _)| m.dot(n).abs() >= SAME_DIRECTION_COS)
        {
            Some(entry) => entry.1 += a,
            None => merged.push((n, a)),
        }
    }
    merged.sort_by(|x, y| y.1.total_cmp(&x.1));
    candidates.extend(merged.iter().take(MAX_FACE_DIRECTIONS).map(|(n, _)| *n));
    let mut best: Option<(f64, [f64; 3])> = None;
    for d in candidates {
        let (e1, e2) = d.any_orthonormal_pair();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut flat: Vec<[f64; 2]> = Vec::with_capacity(points.len());
        for p in points {
            let h = p.dot(d);
            lo = lo.min(h);
            hi = hi.max(h);
            flat.push([p.dot(e1), p.dot(e2)]);
        }
        let (w1, w2) = min_area_rectangle(&mut flat);
        let dims = [hi - lo, w1, w2];
        let volume = dims[0] * dims[1] * dims[2];
        if best.is_none_or(|(v, _)| volume < v) {
            best = Some((volume, dims));
        }
    }
    let mut dims = best.map_or([0.0; 3], |(_, d)| d);
    dims.sort_by(|a, b| b.total_cmp(a));
    dims
}

/// Side lengths of the minimum-area rectangle enclosing 2-D points (reorders `pts`).
fn min_area_rectangle(pts: &mut [[f64; 2]]) -> (f64, f64) {
    let hull = convex_hull_2d(pts);
    if hull.len() < 3 {
        // Collinear (or one point): the segment's length and zero width.
        let len = hull
            .windows(2)
            .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
            .sum::<f64>();
        return (len, 0.0);
    }
    let mut best = (f64::INFINITY, 0.0, 0.0);
    for i in 0..hull.len() {
        let a = hull[i];
        let b = hull[(i + 1) % hull.len()];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt();
        if len == 0.0 {
            continue;
        }
        let (ux, uy) = (dx / len, dy / len);
        let (mut s_lo, mut s_hi, mut t_lo, mut t_hi) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in &hull {
            let s = p[0] * ux + p[1] * uy;
            let t = -p[0] * uy + p[1] * ux;
            s_lo = s_lo.min(s);
            s_hi = s_hi.max(s);
            t_lo = t_lo.min(t);
            t_hi = t_hi.max(t);
        }
        let area = (s_hi - s_lo) * (t_hi - t_lo);
        if area < best.0 {
            best = (area, s_hi - s_lo, t_hi - t_lo);
        }
    }
    (best.1, best.2)
}

/// Andrew's monotone chain; counter-clockwise hull without collinear points.
fn convex_hull_2d(pts: &mut [[f64; 2]]) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let chain = |iter: &mut dyn Iterator<Item = [f64; 2]>| {
        let mut out: Vec<[f64; 2]> = Vec::new();
        for p in iter {
            while out.len() >= 2 && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0.0 {
                out.pop();
            }
            out.push(p);
        }
        out.pop();
        out
    };
    let mut hull = chain(&mut pts.iter().copied());
    hull.extend(chain(&mut pts.iter().rev().copied()));
    hull.dedup();
    if hull.is_empty() {
        hull.extend(pts.first().copied());
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;

    fn box_corners(a: f64, b: f64, c: f64, q: DQuat, t: DVec3) -> Vec<DVec3> {
        (0..8)
            .map(|i| {
                let p = DVec3::new(
                    a * (i & 1) as f64,
                    b * ((i >> 1) & 1) as f64,
                    c * ((i >> 2) & 1) as f64,
                );
                t + q * p
            })
            .collect()
    }

    /// A rotated 3 × 2 × 1 box with its face normals: extents (3, 2, 1) to 1e-12; the
    /// sieve size (second extent) is 2. Without normals, PCA alone still finds it
    /// (distinct principal moments).
    #[test]
    fn rotated_box_is_recovered() {
        let q = DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 0.7);
        let pts = box_corners(3.0, 2.0, 1.0, q, DVec3::new(5.0, -1.0, 2.0));
        let normals: Vec<(DVec3, f64)> = [DVec3::X, DVec3::Y, DVec3::Z]
            .iter()
            .map(|&n| (q * n, 1.0))
            .collect();
        for face_normals in [&normals[..], &[]] {
            let e = box_extents(&pts, face_normals);
            for (got, want) in e.iter().zip([3.0, 2.0, 1.0]) {
                assert!((got - want).abs() < 1e-12, "{e:?}");
            }
        }
    }

    /// A 1 × 1 × 0.5 slab (two equal principal moments): the in-plane PCA axes are
    /// arbitrary, but the minimum-area rectangle in the plane ⊥ the thin axis is exact.
    #[test]
    fn square_slab_needs_no_face_normals() {
        let q = DQuat::from_rotation_z(0.4);
        let pts = box_corners(1.0, 1.0, 0.5, q, DVec3::ZERO);
        let e = box_extents(&pts, &[]);
        assert!(
            (e[0] - 1.0).abs() < 1e-12 && (e[1] - 1.0).abs() < 1e-12,
            "{e:?}"
        );
        assert!((e[2] - 0.5).abs() < 1e-12, "{e:?}");
    }
}
