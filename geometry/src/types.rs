//! Core geometric types: points, triangle surfaces, convex polyhedra and tetrahedral meshes.

use crate::error::{GeometryError, Result};

/// A point or vector in metres, `[x, y, z]`.
pub type Point = [f64; 3];

pub(crate) fn sub(a: Point, b: Point) -> Point {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn add(a: Point, b: Point) -> Point {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub(crate) fn scale(a: Point, s: f64) -> Point {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub(crate) fn dot(a: Point, b: Point) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn cross(a: Point, b: Point) -> Point {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub(crate) fn norm(a: Point) -> f64 {
    dot(a, a).sqrt()
}

/// Signed volume of the tetrahedron `(a, b, c, d)`, `(b - a) × (c - a) · (d - a) / 6`:
/// positive for the crate's positive orientation.
pub fn signed_tet_volume(a: Point, b: Point, c: Point, d: Point) -> f64 {
    dot(cross(sub(b, a), sub(c, a)), sub(d, a)) / 6.0
}

/// A triangulated surface (a scan, a hull, a wall). Triangles index `vertices`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions, m.
    pub vertices: Vec<Point>,
    /// Triangles as vertex indices; outward normals are counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Checks that every index is in range and every coordinate is finite.
    pub fn validate(&self, context: &str) -> Result<()> {
        check_finite(&self.vertices, context)?;
        let n = self.vertices.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            if tri.iter().any(|&i| i as usize >= n) {
                return Err(GeometryError::InvalidMesh(format!(
                    "{context}: triangle {t} references a vertex out of range {tri:?} (have {n} vertices)"
                )));
            }
        }
        Ok(())
    }
}

/// A closed convex polyhedron with triangulated, outward-oriented faces.
///
/// **Invariant:** every vertex is used by a face; faces are counter-clockwise seen from
/// outside, so `(b - a) × (c - a)` is the outward normal.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ConvexPolyhedron {
    /// Vertex positions, m.
    pub vertices: Vec<Point>,
    /// Outward-oriented triangular faces as vertex indices.
    pub faces: Vec<[u32; 3]>,
}

impl ConvexPolyhedron {
    /// The polyhedron as a plain triangle surface.
    pub fn to_trimesh(&self) -> TriMesh {
        TriMesh {
            vertices: self.vertices.clone(),
            triangles: self.faces.clone(),
        }
    }

    /// Unique undirected edges `(i, j)` with `i < j`, sorted.
    pub fn edges(&self) -> Vec<[u32; 2]> {
        let mut edges: Vec<[u32; 2]> = self
            .faces
            .iter()
            .flat_map(|f| [[f[0], f[1]], [f[1], f[2]], [f[2], f[0]]])
            .map(|[a, b]| if a < b { [a, b] } else { [b, a] })
            .collect();
        edges.sort_unstable();
        edges.dedup();
        edges
    }

    /// Volume, centroid and inertia (see [`crate::polyhedron_mass_properties`]).
    pub fn mass_properties(&self) -> Result<crate::MassProperties> {
        crate::mass::polyhedron_mass_properties(&self.vertices, &self.faces)
    }

    /// Uniformly scaled and translated copy: `x' = centre + factor (x - centre)`.
    pub fn scaled_about(&self, centre: Point, factor: f64) -> ConvexPolyhedron {
        ConvexPolyhedron {
            vertices: self
                .vertices
                .iter()
                .map(|&v| add(centre, scale(sub(v, centre), factor)))
                .collect(),
            faces: self.faces.clone(),
        }
    }
}

/// A tetrahedral mesh: the elements of one rock.
///
/// **Invariant:** every tetrahedron is positively oriented,
/// `(n1 - n0) × (n2 - n0) · (n3 - n0) > 0`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TetMesh {
    /// Node positions, m.
    pub nodes: Vec<Point>,
    /// Tetrahedra as node indices.
    pub tets: Vec<[u32; 4]>,
}

impl TetMesh {
    /// The four corner positions of tetrahedron `t`.
    pub fn tet_points(&self, t: usize) -> [Point; 4] {
        let k = self.tets[t];
        [
            self.nodes[k[0] as usize],
            self.nodes[k[1] as usize],
            self.nodes[k[2] as usize],
            self.nodes[k[3] as usize],
        ]
    }

    /// Signed volume of tetrahedron `t`, m³.
    pub fn tet_volume(&self, t: usize) -> f64 {
        let [a, b, c, d] = self.tet_points(t);
        signed_tet_volume(a, b, c, d)
    }

    /// Sum of the element volumes, m³.
    pub fn volume(&self) -> f64 {
        (0..self.tets.len()).map(|t| self.tet_volume(t)).sum()
    }

    /// Checks indices, finiteness and positive orientation of every element.
    pub fn validate(&self) -> Result<()> {
        check_finite(&self.nodes, "tetrahedral mesh")?;
        let n = self.nodes.len();
        for (t, tet) in self.tets.iter().enumerate() {
            if tet.iter().any(|&i| i as usize >= n) {
                return Err(GeometryError::InvalidMesh(format!(
                    "tetrahedron {t} references a node out of range {tet:?} (have {n} nodes)"
                )));
            }
            let v = self.tet_volume(t);
            if v <= 0.0 {
                return Err(GeometryError::InvalidMesh(format!(
                    "tetrahedron {t} {tet:?} is inverted or flat (signed volume {v:e} m^3)"
                )));
            }
        }
        Ok(())
    }
}

/// Errors on the first non-finite coordinate.
pub(crate) fn check_finite(points: &[Point], context: &str) -> Result<()> {
    match points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        Some(index) => Err(GeometryError::NonFiniteCoordinate {
            context: context.to_string(),
            index,
            value: points[index],
        }),
        None => Ok(()),
    }
}
