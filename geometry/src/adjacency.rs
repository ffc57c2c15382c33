//! Face adjacency of a tetrahedral mesh: the shared faces that become bonds, and the
//! boundary faces that form the rock surface.
//!
//! Faces are keyed by their sorted node triple and sorted, so the output order is a pure
//! function of the mesh (deterministic, thread-count independent).
//!
//! **Invariant:** in a valid mesh every face is used by one element (boundary) or two
//! (shared); a third use is an error.

use crate::error::{GeometryError, Result};
use crate::types::{Point, TetMesh, cross, norm, scale, sub};

/// Outward faces of a positively oriented tetrahedron `(0, 1, 2, 3)`, face `k` opposite node `k`.
pub(crate) const TET_FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// A face shared by two elements of one rock: the input of one bond.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SharedFace {
    /// The two elements, `elements[0] < elements[1]`.
    pub elements: [u32; 2],
    /// The three nodes, ordered so that `(n1 − n0) × (n2 − n0)` points from
    /// `elements[0]` into `elements[1]`.
    pub nodes: [u32; 3],
    /// Face area, m².
    pub area_m2: f64,
    /// Unit normal from `elements[0]` towards `elements[1]`.
    pub normal: Point,
}

/// A face used by one element only: part of the rock's surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryFace {
    /// The element.
    pub element: u32,
    /// The three nodes, counter-clockwise seen from outside.
    pub nodes: [u32; 3],
    /// Face area, m².
    pub area_m2: f64,
    /// Unit outward normal.
    pub normal: Point,
}

/// Shared and boundary faces of a tetrahedral mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaceAdjacency {
    /// Faces shared by exactly two elements (bonds), sorted by node triple.
    pub shared: Vec<SharedFace>,
    /// Faces used by one element (the surface), sorted by node triple.
    pub boundary: Vec<BoundaryFace>,
}

impl FaceAdjacency {
    /// Euler characteristic V − E + F of the boundary surface (2 for a sphere-like rock).
    pub fn boundary_euler_characteristic(&self) -> i64 {
        let mut verts: Vec<u32> = self.boundary.iter().flat_map(|f| f.nodes).collect();
        verts.sort_unstable();
        verts.dedup();
        let mut edges: Vec<[u32; 2]> = self
            .boundary
            .iter()
            .flat_map(|f| {
                [
                    [f.nodes[0], f.nodes[1]],
                    [f.nodes[1], f.nodes[2]],
                    [f.nodes[2], f.nodes[0]],
                ]
            })
            .map(|[a, b]| if a < b { [a, b] } else { [b, a] })
            .collect();
        edges.sort_unstable();
        edges.dedup();
        verts.len() as i64 - edges.len() as i64 + self.boundary.len() as i64
    }

    /// The elements bonded to each element (neighbour lists over shared faces).
    pub fn neighbours(&self, element_count: usize) -> Vec<Vec<u32>> {
        let mut out = vec![Vec::new(); element_count];
        for f in &self.shared {
            out[f.elements[0] as usize].push(f.elements[1]);
            out[f.elements[1] as usize].push(f.elements[0]);
        }
        out
    }
}

fn face_geometry(nodes: &[Point], f: [u32; 3]) -> (f64, Point) {
    let a = nodes[f[0] as usize];
    let n = cross(sub(nodes[f[1] as usize], a), sub(nodes[f[2] as usize], a));
    let len = norm(n);
    let unit = if len > 0.0 {
        scale(n, 1.0 / len)
    } else {
        [0.0; 3]
    };
    (0.5 * len, unit)
}

/// Builds the face adjacency of a mesh (elements must be positively oriented for the
/// normals to point the documented way; see [`TetMesh::validate`]).
pub fn face_adjacency(mesh: &TetMesh) -> Result<FaceAdjacency> {
    let n_nodes = mesh.nodes.len();
    let mut faces: Vec<([u32; 3], u32, [u32; 3])> = Vec::with_capacity(mesh.tets.len() * 4);
    for (t, tet) in mesh.tets.iter().enumerate() {
        if tet.iter().any(|&i| i as usize >= n_nodes) {
            return Err(GeometryError::InvalidMesh(format!(
                "tetrahedron {t} references a node out of range {tet:?} (have {n_nodes} nodes)"
            )));
        }
        for lf in TET_FACES {
            let oriented = [tet[lf[0]], tet[lf[1]], tet[lf[2]]];
            let mut key = oriented;
            key.sort_unstable();
            faces.push((key, t as u32, oriented));
        }
    }
    faces.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut adjacency = FaceAdjacency::default();
    let mut i = 0;
    while i < faces.len() {
        let mut j = i + 1;
        while j < faces.len() && faces[j].0 == faces[i].0 {
            j += 1;
        }
        match j - i {
            1 => {
                let (_, element, nodes) = faces[i];
                let (area_m2, normal) = face_geometry(&mesh.nodes, nodes);
                adjacency.boundary.push(BoundaryFace {
                    element,
                    nodes,
                    area_m2,
                    normal,
                });
            }
            2 => {
                // faces[i] has the smaller element; its outward face points into the other.
                let (_, e0, nodes) = faces[i];
                let e1 = faces[i + 1].1;
                let (area_m2, normal) = face_geometry(&mesh.nodes, nodes);
                adjacency.shared.push(SharedFace {
                    elements: [e0, e1],
                    nodes,
                    area_m2,
                    normal,
                });
            }
            k => {
                return Err(GeometryError::InvalidMesh(format!(
                    "face {:?} is used by {k} elements (at most 2 allowed)",
                    faces[i].0
                )));
            }
        }
        i = j;
    }
    Ok(adjacency)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two tetrahedra glued on face (1, 2, 3): one shared face, six boundary faces,
    /// boundary Euler characteristic 2, normal from element 0 to element 1.
    #[test]
    fn two_tets_share_one_face() {
        let mesh = TetMesh {
            nodes: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
            ],
            tets: vec![[0, 1, 2, 3], [4, 1, 3, 2]],
        };
        mesh.validate().unwrap();
        let adj = face_adjacency(&mesh).unwrap();
        assert_eq!(adj.shared.len(), 1);
        assert_eq!(adj.boundary.len(), 6);
        assert_eq!(adj.boundary_euler_characteristic(), 2);
        let f = adj.shared[0];
        assert_eq!(f.elements, [0, 1]);
        let s = 1.0 / 3f64.sqrt();
        // Face x + y + z = 1; element 0 (origin side) to element 1: +(1,1,1)/√3.
        for k in 0..3 {
            assert!((f.normal[k] - s).abs() < 1e-15);
        }
        assert!((f.area_m2 - 3f64.sqrt() / 2.0).abs() < 1e-15);
        assert_eq!(adj.neighbours(2), vec![vec![1], vec![0]]);
        let triple = TetMesh {
            nodes: mesh.nodes.clone(),
            tets: vec![[0, 1, 2, 3], [4, 1, 3, 2], [4, 1, 3, 2]],
        };
        assert!(face_adjacency(&triple).is_err());
    }
}
