//! Exact geometric predicates (Shewchuk's adaptive arithmetic via the `robust` crate),
//! in the crate's orientation convention.

use crate::types::Point;

fn c(p: Point) -> robust::Coord3D<f64> {
    robust::Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

/// Sign-exact `6 × signed_tet_volume(a, b, c, d)`: positive when `d` lies on the side that
/// `(b − a) × (c − a)` points to. (Shewchuk's `orient3d` has the opposite sign.)
pub fn orient3d(a: Point, b: Point, cc: Point, d: Point) -> f64 {
    -robust::orient3d(c(a), c(b), c(cc), c(d))
}

/// Sign-exact in-sphere test for a positively oriented tetrahedron `(a, b, c, d)` (crate
/// convention): positive when `e` is strictly inside its circumsphere, zero when cospherical.
pub fn insphere(a: Point, b: Point, cc: Point, d: Point, e: Point) -> f64 {
    // Shewchuk needs his positive orientation, which is ours with two corners swapped.
    robust::insphere(c(a), c(cc), c(b), c(d), c(e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::signed_tet_volume;

    /// Signs agree with the crate's signed volume; insphere sees the centre inside and a far
    /// point outside; exactly coplanar and cospherical points give 0.
    #[test]
    fn conventions() {
        let (a, b, cc, d) = (
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        );
        assert!(signed_tet_volume(a, b, cc, d) > 0.0);
        assert!(orient3d(a, b, cc, d) > 0.0);
        assert!(orient3d(a, cc, b, d) < 0.0);
        assert_eq!(orient3d(a, b, cc, [0.3, 0.3, 0.0]), 0.0);
        assert!(insphere(a, b, cc, d, [0.25, 0.25, 0.25]) > 0.0);
        assert!(insphere(a, b, cc, d, [3.0, 3.0, 3.0]) < 0.0);
        assert_eq!(insphere(a, b, cc, d, [1.0, 1.0, 1.0]), 0.0);
    }
}
