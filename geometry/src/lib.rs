//! # krossa-geometry
//!
//! Everything a rock is before it moves: mesh I/O, convex hull, tetrahedral meshing,
//! dilation, mass properties, face adjacency and the rock shape generator.
//!
//! ## Mass properties
//!
//! Tetrahedron second moment about its centroid `C = V/20 Σ (v_i − c)(v_i − c)ᵀ`, inertia
//! `I = tr(C) 𝟙 − C`; polyhedra by signed tetrahedra from a reference point plus the
//! parallel-axis theorem. Values are per unit density (m⁵) and scale by ρ.
//!
//! **Invariant:** every [`TetMesh`] element is positively oriented,
//! `(n1 − n0) × (n2 − n0) · (n3 − n0) > 0`.
//!
//! **Invariant:** [`ConvexPolyhedron`] faces are outward (counter-clockwise seen from outside).

mod adjacency;
mod delaunay;
mod dilation;
mod error;
mod hull;
mod improve;
mod io;
mod mass;
mod mesher;
mod predicates;
mod rock;
mod types;

pub use adjacency::{BoundaryFace, FaceAdjacency, SharedFace, face_adjacency};
pub use dilation::{DilatedElement, dilate, dilate_tet, tet_incentre};
pub use error::{GeometryError, Result};
pub use hull::{coarse_hull, convex_hull, simplified_hull};
pub use io::{
    MshMesh, MshVersion, msh_string, read_msh, read_obj, read_ply, read_stl, read_surface,
    stl_bytes, vtu_string, write_msh, write_stl, write_vtu,
};
pub use mass::{
    MassProperties, PrincipalInertia, polyhedron_mass_properties, principal_of,
    tetrahedron_mass_properties,
};
pub use mesher::{
    MeshOptions, MeshQuality, circumradius, equivalent_diameter, mesh_convex, mesh_many,
    mesh_quality, radius_ratio,
};
pub use predicates::{insphere, orient3d};
pub use rock::{RockShape, SizeDistribution, fair_hull, generate_rock, principal_extents};
pub use types::{ConvexPolyhedron, Point, TetMesh, TriMesh, signed_tet_volume};
