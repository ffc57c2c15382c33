//! # krossa-geometry
//!
//! Everything a rock is before it moves: mesh I/O, convex hull, tetrahedral meshing,
//! dilation, mass properties, face adjacency and the rock shape generator. It knows
//! nothing of time stepping; `contact`, `fracture` and `dem` build on its types.
//!
//! | module | owns |
//! |---|---|
//! | `types` | [`TetMesh`] (nodes + positively oriented tetrahedra), [`ConvexPolyhedron`], [`TriMesh`] |
//! | `mass` | volume, centroid, inertia about the centroid, principal moments/axes ([`MassProperties`]) |
//! | `hull` | exact-predicate quickhull ([`convex_hull`]), tolerance and vertex-budget hulls for scans |
//! | `mesher` (+ `delaunay`, `improve`) | [`mesh_convex`]: Delaunay + BCC interior lattice + flips/smoothing/Steiner repair; [`mesh_convex_to_count`]: the same to a target element count |
//! | `dilation` | element cores shrunk by r_d about the incentre ([`dilate`]) |
//! | `adjacency` | shared faces (bonds) and boundary faces ([`face_adjacency`]) |
//! | `rock` | seeded crushed-aggregate generator ([`generate_rock`]), feed PSD sampler |
//! | `io` | STL/OBJ/PLY in, MSH 2.2/4.1 in/out, VTU and STL out |
//!
//! ## Math
//!
//! - Tetrahedron second moment about its centroid `C = V/20 Σ (v_i − c)(v_i − c)ᵀ`,
//!   inertia `I = tr(C) 𝟙 − C`; closed surfaces by signed tetrahedra from a reference
//!   point plus the parallel-axis theorem. Values are per unit density (m⁵) and scale by ρ.
//!   Element mass/inertia are the tetrahedron's (equal to the dilated element's to O(r_d)).
//! - Relative element size `l_e = mean_e (6V_e/π)^{1/3} / (6V/π)^{1/3}` (PHYSICS.md);
//!   radius ratio `3 r_in / R_circ`.
//! - Dilation: core = tetrahedron scaled about its incentre by `(r_in − r_d)/r_in`.
//!
//! ## Invariants
//!
//! **Invariant:** every [`TetMesh`] element is positively oriented,
//! `(n1 − n0) × (n2 − n0) · (n3 − n0) > 0` (exact predicate), and a generated mesh's
//! element volumes sum to its hull volume to 1e-9 relative.
//!
//! **Invariant:** [`ConvexPolyhedron`] faces are outward (counter-clockwise seen from outside).
//!
//! **Invariant:** every face of a mesh is shared by two elements (a bond, normal from
//! `elements[0]` into `elements[1]`) or is a boundary face of one; never three.
//!
//! **Invariant:** every random choice takes a seed; the same inputs give bit-identical
//! rocks and meshes whatever the thread count.
//!
//! **Invariant:** bad input is an error naming the file, the place and what was
//! expected ([`GeometryError`]); nothing panics on input.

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
    CountedMesh, ELEMENT_COUNT_TOLERANCE, MAX_ELEMENT_COUNT, MeshOptions, MeshQuality,
    circumradius, equivalent_diameter, mesh_convex, mesh_convex_to_count, mesh_many,
    mesh_many_to_count, mesh_quality, radius_ratio,
};
pub use predicates::{insphere, orient3d};
pub use rock::{RockShape, SizeDistribution, fair_hull, generate_rock, principal_extents};
pub use types::{ConvexPolyhedron, Point, TetMesh, TriMesh, signed_tet_volume};
