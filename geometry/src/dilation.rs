//! Dilation: each element's core is its tetrahedron with all four faces moved inward by
//! the dilation radius r_d. For a tetrahedron this is a scaling about the incentre by
//! `(r − r_d)/r`, r the inradius. The element is core ⊕ sphere(r_d), which tiles the rock
//! again (up to rounded edges).
//!
//! **Invariant:** an element whose inradius is ≤ r_d is an error naming the element and
//! the sizes, never a silent clamp.

use crate::error::{GeometryError, Result};
use crate::types::{Point, TetMesh, add, cross, norm, scale, signed_tet_volume, sub};

/// Incentre and inradius of a tetrahedron: `c = Σ A_i p_i / Σ A_i` (A_i the area of the
/// face opposite corner i), `r = 3V / Σ A_i`.
pub fn tet_incentre(p: &[Point; 4]) -> (Point, f64) {
    let area = |a: Point, b: Point, c: Point| 0.5 * norm(cross(sub(b, a), sub(c, a)));
    let areas = [
        area(p[1], p[2], p[3]),
        area(p[0], p[2], p[3]),
        area(p[0], p[1], p[3]),
        area(p[0], p[1], p[2]),
    ];
    let total: f64 = areas.iter().sum();
    let mut c = [0.0; 3];
    for k in 0..4 {
        c = add(c, scale(p[k], areas[k] / total));
    }
    let volume = signed_tet_volume(p[0], p[1], p[2], p[3]).abs();
    (c, 3.0 * volume / total)
}

/// The core of one element, with the sizes it was built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DilatedElement {
    /// Core corners (the tetrahedron shrunk about its incentre), m, same order as the element.
    pub core: [Point; 4],
    /// Incentre, m.
    pub incentre_m: Point,
    /// Inradius of the original tetrahedron, m.
    pub inradius_m: f64,
}

/// Core of one tetrahedron for dilation radius `dilation_m`; `element` only names it in errors.
pub fn dilate_tet(p: &[Point; 4], dilation_m: f64, element: usize) -> Result<DilatedElement> {
    let (c, r) = tet_incentre(p);
    if r.is_nan() || r <= dilation_m {
        return Err(GeometryError::ElementTooThin {
            element,
            inradius_m: r,
            dilation_m,
        });
    }
    let factor = (r - dilation_m) / r;
    Ok(DilatedElement {
        core: p.map(|v| add(c, scale(sub(v, c), factor))),
        incentre_m: c,
        inradius_m: r,
    })
}

/// Cores of every element of a mesh. `dilation_m` must be ≥ 0 and finite.
pub fn dilate(mesh: &TetMesh, dilation_m: f64) -> Result<Vec<DilatedElement>> {
    if !dilation_m.is_finite() || dilation_m < 0.0 {
        return Err(GeometryError::InvalidParameter {
            name: "dilation_m",
            value: dilation_m,
            expected: "a finite radius >= 0 m",
        });
    }
    (0..mesh.tets.len())
        .map(|t| dilate_tet(&mesh.tet_points(t), dilation_m, t))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::dot;

    /// Right-corner tetrahedron (0, e_x, e_y, e_z): r = 1/(3 + √3). Each core face lies
    /// exactly r_d inside the original face (checked by plane distances, 1e-14).
    #[test]
    fn core_faces_move_inward_by_rd() {
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let (c, r) = tet_incentre(&p);
        let expect = 1.0 / (3.0 + 3f64.sqrt());
        assert!((r - expect).abs() < 1e-15);
        assert!(c.iter().all(|ck| (ck - expect).abs() < 1e-15));
        let rd = 0.05;
        let d = dilate_tet(&p, rd, 0).unwrap();
        // Face z = 0 of the original: the core's corners 0, 1, 2 lie at z = rd.
        for k in 0..3 {
            assert!((d.core[k][2] - rd).abs() < 1e-14);
        }
        // Slanted face x + y + z = 1: core face distance to it is rd.
        let n = [1.0 / 3f64.sqrt(); 3];
        for k in 1..4 {
            let dist = (1.0 - dot(d.core[k], [1.0; 3])) * n[0];
            assert!((dist - rd).abs() < 1e-14);
        }
    }

    /// Inradius ≤ r_d is an error naming the element; negative r_d is rejected.
    #[test]
    fn too_thin_is_an_error() {
        let mesh = TetMesh {
            nodes: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            tets: vec![[0, 1, 2, 3]],
        };
        let err = dilate(&mesh, 0.3).unwrap_err();
        match err {
            GeometryError::ElementTooThin {
                element,
                dilation_m,
                ..
            } => {
                assert_eq!(element, 0);
                assert_eq!(dilation_m, 0.3);
            }
            e => panic!("unexpected {e}"),
        }
        assert!(err_text(&mesh).contains("element 0"));
        assert!(dilate(&mesh, -1.0).is_err());
        assert_eq!(dilate(&mesh, 0.0).unwrap()[0].core, mesh.tet_points(0));
    }

    fn err_text(mesh: &TetMesh) -> String {
        dilate(mesh, 0.5).unwrap_err().to_string()
    }
}
