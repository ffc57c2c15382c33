//! Mass properties of tetrahedra and closed triangulated polyhedra.
//!
//! The second moment of a tetrahedron with corners `v_i` about the origin is
//! `C = V/20 (Σ v_i v_iᵀ + s sᵀ)`, `s = Σ v_i` (exact for a linear simplex). Taken about the
//! centroid, `s = 0`. The inertia tensor is `I = tr(C) 𝟙 − C`. A closed, consistently
//! oriented surface is split into signed tetrahedra from a reference point (the vertex
//! mean, for round-off), whose contributions are summed and then moved to the centroid
//! (parallel-axis theorem). Everything is computed per unit density (volume moments, m⁵);
//! multiply by ρ for kg m².
//!
//! In krossa, mass and inertia of an element are those of its tetrahedron (not of the
//! dilated core ⊕ sphere): the dilated element tiles the rock again, so the two agree to
//! O(r_d / element size).

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, UnitQuaternion, Vector3};

use crate::error::{GeometryError, Result};
use crate::types::{Point, check_finite};

/// Volume, centroid and inertia tensor about the centroid of a homogeneous solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Volume, m³.
    pub volume_m3: f64,
    /// Centroid (centre of mass of the homogeneous solid), m.
    pub centroid_m: Vector3<f64>,
    /// Inertia tensor about the centroid per unit density, m⁵ (× ρ gives kg m²).
    pub inertia_per_density_m5: Matrix3<f64>,
}

/// Principal moments and axes of an inertia tensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrincipalInertia {
    /// Principal moments per unit density, ascending, m⁵.
    pub moments_per_density_m5: Vector3<f64>,
    /// Rotation whose columns are the principal axes (right-handed): body frame → world.
    /// `inertia = R diag(moments) Rᵀ`.
    pub axes: Rotation3<f64>,
}

impl PrincipalInertia {
    /// The body-to-world orientation as a unit quaternion.
    pub fn orientation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_rotation_matrix(&self.axes)
    }
}

impl MassProperties {
    /// Mass for a density, kg.
    pub fn mass_kg(&self, density_kg_m3: f64) -> f64 {
        self.volume_m3 * density_kg_m3
    }

    /// Inertia tensor about the centroid for a density, kg m².
    pub fn inertia_kg_m2(&self, density_kg_m3: f64) -> Matrix3<f64> {
        self.inertia_per_density_m5 * density_kg_m3
    }

    /// Inertia tensor per unit density about an arbitrary point, m⁵ (parallel-axis theorem).
    pub fn inertia_per_density_about_m5(&self, point_m: Vector3<f64>) -> Matrix3<f64> {
        let d = self.centroid_m - point_m;
        self.inertia_per_density_m5
            + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * self.volume_m3
    }

    /// Principal moments (ascending) and right-handed principal axes.
    pub fn principal(&self) -> PrincipalInertia {
        principal_of(&self.inertia_per_density_m5)
    }

    /// Mass properties of the union of disjoint solids (e.g. all elements of a rock).
    /// Returns `None` for an empty list or a zero total volume.
    pub fn combine(parts: &[MassProperties]) -> Option<MassProperties> {
        let volume: f64 = parts.iter().map(|p| p.volume_m3).sum();
        if parts.is_empty() || volume == 0.0 {
            return None;
        }
        let centroid = parts
            .iter()
            .fold(Vector3::zeros(), |acc, p| acc + p.centroid_m * p.volume_m3)
            / volume;
        let inertia = parts.iter().fold(Matrix3::zeros(), |acc, p| {
            acc + p.inertia_per_density_about_m5(centroid)
        });
        Some(MassProperties {
            volume_m3: volume,
            centroid_m: centroid,
            inertia_per_density_m5: inertia,
        })
    }
}

/// Eigen-decomposition of a symmetric 3×3 tensor: ascending moments, right-handed axes.
pub fn principal_of(inertia: &Matrix3<f64>) -> PrincipalInertia {
    let eig = SymmetricEigen::new(*inertia);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let moments = Vector3::new(
        eig.eigenvalues[order[0]],
        eig.eigenvalues[order[1]],
        eig.eigenvalues[order[2]],
    );
    let e0: Vector3<f64> = eig.eigenvectors.column(order[0]).normalize();
    let e1: Vector3<f64> = eig.eigenvectors.column(order[1]).normalize();
    // Third axis from the cross product: right-handed and orthonormal by construction.
    let e2 = e0.cross(&e1).normalize();
    let e1 = e2.cross(&e0);
    let m = Matrix3::from_columns(&[e0, e1, e2]);
    PrincipalInertia {
        moments_per_density_m5: moments,
        axes: Rotation3::from_matrix_unchecked(m),
    }
}

fn v3(p: Point) -> Vector3<f64> {
    Vector3::new(p[0], p[1], p[2])
}

/// Second moment `V/20 (Σ v vᵀ + s sᵀ)` of the tetrahedron `(0, a, b, c)` about the origin,
/// with signed volume `volume`.
fn second_moment_origin_tet(
    a: Vector3<f64>,
    b: Vector3<f64>,
    c: Vector3<f64>,
    volume: f64,
) -> Matrix3<f64> {
    let s = a + b + c;
    (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose())
        * (volume / 20.0)
}

fn inertia_from_second_moment(c: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * c.trace() - c
}

/// Mass properties of one tetrahedron (any orientation; the volume is its absolute value).
pub fn tetrahedron_mass_properties(corners: &[Point; 4]) -> MassProperties {
    let p = corners.map(v3);
    let centroid = (p[0] + p[1] + p[2] + p[3]) / 4.0;
    let r = p.map(|x| x - centroid);
    let volume = ((p[1] - p[0]).cross(&(p[2] - p[0])).dot(&(p[3] - p[0])) / 6.0).abs();
    let c = r
        .iter()
        .fold(Matrix3::zeros(), |acc, x| acc + x * x.transpose())
        * (volume / 20.0);
    MassProperties {
        volume_m3: volume,
        centroid_m: centroid,
        inertia_per_density_m5: inertia_from_second_moment(&c),
    }
}

/// Mass properties of the solid bounded by a closed, consistently oriented triangle
/// surface (convex or not). Every directed edge must be matched by exactly one reversed
/// edge (closed, consistently oriented, manifold), else an error. An inward-oriented
/// surface (negative signed volume) is accepted and treated as its outward twin.
pub fn polyhedron_mass_properties(
    vertices: &[Point],
    triangles: &[[u32; 3]],
) -> Result<MassProperties> {
    check_finite(vertices, "polyhedron")?;
    let n = vertices.len();
    if n == 0 || triangles.is_empty() {
        return Err(GeometryError::NotASolid { volume_m3: 0.0 });
    }
    if let Some(t) = triangles
        .iter()
        .position(|t| t.iter().any(|&i| i as usize >= n))
    {
        return Err(GeometryError::InvalidMesh(format!(
            "triangle {t} references a vertex out of range {:?} (have {n} vertices)",
            triangles[t]
        )));
    }
    check_closed_oriented(triangles)?;
    let origin = vertices
        .iter()
        .fold(Vector3::zeros(), |acc, &v| acc + v3(v))
        / n as f64;
    let mut volume = 0.0;
    let mut first = Vector3::zeros();
    let mut second = Matrix3::zeros();
    let mut scale = 0.0f64;
    for tri in triangles {
        let a = v3(vertices[tri[0] as usize]) - origin;
        let b = v3(vertices[tri[1] as usize]) - origin;
        let c = v3(vertices[tri[2] as usize]) - origin;
        let v = a.cross(&b).dot(&c) / 6.0;
        scale = scale.max(a.norm()).max(b.norm()).max(c.norm());
        volume += v;
        first += (a + b + c) * (v / 4.0);
        second += second_moment_origin_tet(a, b, c, v);
    }
    // A closed surface of extent L has |V| well above round-off of L³.
    if volume.abs() <= 1e-12 * scale.powi(3) {
        return Err(GeometryError::NotASolid { volume_m3: volume });
    }
    if volume < 0.0 {
        volume = -volume;
        first = -first;
        second = -second;
    }
    let centroid_rel = first / volume;
    // Shift the second moment from the reference point to the centroid.
    let second_c = second - centroid_rel * centroid_rel.transpose() * volume;
    Ok(MassProperties {
        volume_m3: volume,
        centroid_m: centroid_rel + origin,
        inertia_per_density_m5: inertia_from_second_moment(&second_c),
    })
}

/// Errors unless every directed edge `(i, j)` occurs once and `(j, i)` occurs once.
pub(crate) fn check_closed_oriented(triangles: &[[u32; 3]]) -> Result<()> {
    let mut directed: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .collect();
    directed.sort_unstable();
    if let Some(w) = directed.windows(2).find(|w| w[0] == w[1]) {
        return Err(GeometryError::InvalidMesh(format!(
            "edge {:?} is used twice in the same direction: surface not consistently oriented or not manifold",
            w[0]
        )));
    }
    if let Some(&(a, b)) = directed
        .iter()
        .find(|&&(a, b)| directed.binary_search(&(b, a)).is_err())
    {
        return Err(GeometryError::InvalidMesh(format!(
            "edge ({a}, {b}) has no reversed twin: surface is not closed"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(side: f64, offset: Point) -> (Vec<Point>, Vec<[u32; 3]>) {
        let mut v = Vec::new();
        for i in 0..8 {
            v.push([
                offset[0] + side * (i & 1) as f64,
                offset[1] + side * ((i >> 1) & 1) as f64,
                offset[2] + side * ((i >> 2) & 1) as f64,
            ]);
        }
        // Outward (counter-clockwise from outside) faces of the unit cube, 2 triangles each.
        let quads = [
            [0, 2, 3, 1], // z = 0
            [4, 5, 7, 6], // z = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
        ];
        let mut t = Vec::new();
        for q in quads {
            t.push([q[0], q[1], q[2]]);
            t.push([q[0], q[2], q[3]]);
        }
        (v, t)
    }

    fn regular_tet(edge: f64) -> [Point; 4] {
        let s = edge / (2.0 * 2f64.sqrt());
        [[s, s, s], [s, -s, -s], [-s, s, -s], [-s, -s, s]]
    }

    /// Cube of side a: V = a³, I = V a²/6 on every axis, off-diagonals 0. Tolerance: 1e-12
    /// relative (a handful of f64 sums).
    #[test]
    fn cube_matches_analytic() {
        let a = 0.1;
        let (v, t) = cube(a, [1.0, -2.0, 3.0]);
        let m = polyhedron_mass_properties(&v, &t).unwrap();
        assert!((m.volume_m3 - a.powi(3)).abs() < 1e-12 * a.powi(3));
        let c = Vector3::new(1.0 + a / 2.0, -2.0 + a / 2.0, 3.0 + a / 2.0);
        assert!((m.centroid_m - c).norm() < 1e-12);
        let i = a.powi(5) / 6.0;
        for r in 0..3 {
            for k in 0..3 {
                let expect = if r == k { i } else { 0.0 };
                assert!(
                    (m.inertia_per_density_m5[(r, k)] - expect).abs() < 1e-10 * i,
                    "({r},{k})"
                );
            }
        }
        let p = m.principal();
        assert!((p.moments_per_density_m5 - Vector3::repeat(i)).norm() < 1e-10 * i);
        assert!((p.axes.matrix().determinant() - 1.0).abs() < 1e-12);
        // kg: density 2700 → m = 2.7 kg, I = m a²/6.
        assert!((m.mass_kg(2700.0) - 2.7).abs() < 1e-12);
        assert!((m.inertia_kg_m2(2700.0)[(0, 0)] - 2.7 * a * a / 6.0).abs() < 1e-14);
    }

    /// Inward-oriented cube: same properties; open surface: error.
    #[test]
    fn orientation_and_open_surface() {
        let (v, t) = cube(1.0, [0.0; 3]);
        let flipped: Vec<[u32; 3]> = t.iter().map(|f| [f[0], f[2], f[1]]).collect();
        let a = polyhedron_mass_properties(&v, &t).unwrap();
        let b = polyhedron_mass_properties(&v, &flipped).unwrap();
        assert!((a.volume_m3 - b.volume_m3).abs() < 1e-14);
        assert!((a.inertia_per_density_m5 - b.inertia_per_density_m5).norm() < 1e-14);
        // A surface with half its triangles reversed has zero signed volume.
        let mixed: Vec<[u32; 3]> = t
            .iter()
            .enumerate()
            .map(|(k, f)| if k % 4 < 2 { *f } else { [f[0], f[2], f[1]] })
            .collect();
        assert!(matches!(
            polyhedron_mass_properties(&v, &mixed),
            Err(GeometryError::InvalidMesh(_))
        ));
        // An open surface (one triangle removed) is not a solid.
        assert!(polyhedron_mass_properties(&v, &t[1..]).is_err());
        assert!(polyhedron_mass_properties(&v, &[]).is_err());
        let nan = vec![[f64::NAN, 0.0, 0.0]; 8];
        assert!(polyhedron_mass_properties(&nan, &t).is_err());
        assert!(polyhedron_mass_properties(&v, &[[0, 1, 99]]).is_err());
    }

    /// Regular tetrahedron of edge a: V = a³/(6√2), I = m a²/20 on every axis (isotropic).
    /// Checked for the single-tet formula and via its 4 faces as a polyhedron; 1e-12.
    #[test]
    fn regular_tetrahedron_matches_analytic() {
        let a = 0.05;
        let p = regular_tet(a);
        let v = a.powi(3) / (6.0 * 2f64.sqrt());
        let i = v * a * a / 20.0;
        let single = tetrahedron_mass_properties(&p);
        let faces = [[0u32, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let poly = polyhedron_mass_properties(&p, &faces).unwrap();
        for m in [single, poly] {
            assert!((m.volume_m3 - v).abs() < 1e-12 * v);
            assert!(m.centroid_m.norm() < 1e-15);
            assert!((m.inertia_per_density_m5 - Matrix3::identity() * i).norm() < 1e-12 * i);
        }
    }

    /// A box a×b×c split into 6 tetrahedra (Kuhn): combined = analytic box,
    /// I_x = V (b² + c²)/12 etc. Principal moments ascending with the right axes.
    #[test]
    fn combined_tets_give_box() {
        let (a, b, c) = (0.3, 0.2, 0.1);
        let corner = |i: usize| {
            [
                a * (i & 1) as f64,
                b * ((i >> 1) & 1) as f64,
                c * ((i >> 2) & 1) as f64,
            ]
        };
        // Kuhn triangulation of the cube along the 0-7 diagonal.
        let paths = [[1, 3], [1, 5], [2, 3], [2, 6], [4, 5], [4, 6]];
        let parts: Vec<MassProperties> = paths
            .iter()
            .map(|&[p, q]| {
                tetrahedron_mass_properties(&[corner(0), corner(p), corner(q), corner(7)])
            })
            .collect();
        let m = MassProperties::combine(&parts).unwrap();
        let v = a * b * c;
        assert!((m.volume_m3 - v).abs() < 1e-14);
        let expect = Vector3::new(
            v * (b * b + c * c) / 12.0,
            v * (a * a + c * c) / 12.0,
            v * (a * a + b * b) / 12.0,
        );
        for k in 0..3 {
            assert!((m.inertia_per_density_m5[(k, k)] - expect[k]).abs() < 1e-12 * expect[k]);
        }
        let p = m.principal();
        // Smallest moment about x (longest side a), largest about z.
        assert!((p.moments_per_density_m5[0] - expect[0]).abs() < 1e-12 * expect[0]);
        assert!((p.moments_per_density_m5[2] - expect[2]).abs() < 1e-12 * expect[2]);
        assert!(p.axes.matrix().column(0).x.abs() > 1.0 - 1e-9);
        assert!(p.axes.matrix().column(2).z.abs() > 1.0 - 1e-9);
        // R diag(moments) Rᵀ reproduces the tensor.
        let r = p.axes.matrix();
        let back = r * Matrix3::from_diagonal(&p.moments_per_density_m5) * r.transpose();
        assert!((back - m.inertia_per_density_m5).norm() < 1e-12 * expect[2]);
        assert!(MassProperties::combine(&[]).is_none());
    }
}
