//! krossa-contact: contact detection and contact force laws for dilated convex polyhedra.
//!
//! A body is a convex core (a tetrahedral element or a rigid rock hull of up to ~64 faces)
//! dilated by a sphere of radius r: the body is core ⊕ sphere(r). Two bodies touch where
//! the distance d between their cores is below r_a + r_b; the overlap is
//! δ = r_a + r_b − d, the normal runs along the closest points from a to b, and the contact
//! point lies halfway between the dilated surfaces.
//!
//! This crate owns
//! - [`ConvexShape`]: a core in its body frame (coplanar input triangles merged into true
//!   polygonal faces);
//! - the narrow phase [`body_contacts`] by closest features: one contact per vertex within
//!   range (exact closest point on the other core) and one per edge pair with interior
//!   closest points inside both edges' normal cones, so face-to-face contact has several
//!   contact points and no feature pair is counted twice;
//! - [`PosedCores`]: every body's core posed in the world frame once per step (flat
//!   per-chunk arrays with the compact topology beside them) for [`posed_contacts`], the
//!   same narrow phase without per-pair transforms, and [`posed_contacts_cached`],
//!   which carries a [`PairCache`] from step to step: a separating edge-pair axis per
//!   non-touching pair (the pair is skipped while that axis still separates the cores by
//!   the range) and, for two tetrahedra, each vertex's closest feature (taken without a
//!   search while the vertex lies inside that feature's Voronoi region by a margin);
//!   the contacts never depend on the cache. Two tetrahedra take an unrolled path;
//!   vertices and edges beyond range of one face plane are skipped by bit masks, and
//!   edge pairs are screened by their Gauss-map arcs before the segment test;
//! - walls: [`WallMesh`] triangle meshes and [`wall_contacts`];
//! - the broad phase ([`sphere_pairs`], [`triangle_pairs`]) with a Verlet skin: a cell
//!   grid over bounding spheres, and for walls a grid of binned triangles that each body
//!   queries over its reach box (O(bodies + triangles + candidates));
//! - the contact history store [`PairHistory`], keyed by (pair, feature pair), carried
//!   over every rebuild;
//! - the force laws ([`ContactLaw`]): Hertz normal force
//!   F_n = 4/3 E* √R* δ^{3/2} with R* = r (vertex contacts) or (r_a + r_b)/4 (edge-edge,
//!   r_d/2 for equal radii), viscous damping c = 2ζ√(m* k) with ζ calibrated so that a
//!   Hertz impact rebounds with the set restitution (shared over the feature contacts of
//!   a pair), a tangential history spring k_t = κ k_n projected onto the tangent plane each
//!   step and capped by μ_s F_n, net tension clipped to zero.
//!
//! **Invariant:** every law is a plain function of scalars and 3-vectors (no allocation,
//! no branches on data layout), so its WGSL twin mirrors it line by line.
//!
//! **Invariant:** contacts of a pair come out sorted by feature key, and pair lists sorted
//! by pair, so every result is independent of thread count.
//!
//! **Invariant:** the broad-phase grids only propose candidates; the exact tests decide,
//! so [`triangle_pairs`] equals the brute force over all (body, triangle) pairs, order
//! included.
//!
//! **Invariant:** one narrow phase: [`body_contacts`] poses both cores and calls the code
//! [`posed_contacts`] runs, and a posed core is a pure function of shape and pose.
//!
//! **Invariant:** a witness only skips pairs the narrow phase would find no contact for (a
//! separation of range (1 + 1e-9) along the axis), so results never depend on it and it
//! is not part of any checkpoint.
//!
//! **Invariant:** one contact per feature pair: a vertex contact is keyed by the vertex
//! (its closest feature on the other body may change without losing the history), an
//! edge-edge contact by the two edges.

mod broad;
mod history;
mod law;
mod narrow;
mod pair;
mod posed;
mod shape;
mod wall;

pub use broad::{max_displacement, sphere_pairs, triangle_pairs};
pub use history::{HistoryEntry, PairHistory, lookup, matching_pairs};
pub use law::{
    ContactKinematics, ContactLaw, ContactParams, Material, damping_coefficient,
    damping_ratio_for_restitution, hertz_normal, normal_force, restitution_of_damping_ratio,
    tangential_force,
};
pub use narrow::{
    FeatureContact, KIND_EDGE_EDGE, KIND_VERTEX_A, KIND_VERTEX_B, NO_WITNESS, NarrowScratch,
    PairCache, Pose, body_contacts, core_distance, feature_key, posed_contacts,
    posed_contacts_cached,
};
pub use pair::{PairForce, RigidMotion, resolve_pair};
pub use posed::{POSED_CHUNK, PosedBuffer, PosedChunk, PosedCore, PosedCores};
pub use shape::{Closest, ConvexShape, Edge, Face, Feature, SidePlane};
pub use wall::{
    PosedWall, TriangleFeature, WallContact, WallEdge, WallMesh, WallScratch, closest_on_triangle,
    triangle_distance, wall_contacts,
};

/// WGSL source of the contact laws (`hertz_normal`, `damping_coefficient`,
/// `normal_force`, `tangential_force`, `contact_force_scaled`, `velocity_at` and the
/// `ContactLaw` / `ContactKinematics` / `ContactForce` structs), in f32, the twin of
/// `law.rs` line for line, for the GPU backend to prepend to its contact kernels. Layout:
/// [`ContactLaw::to_wgsl_f32`].
pub const LAW_WGSL: &str = include_str!("law.wgsl");

/// The f64 variant of [`LAW_WGSL`] (the GPU backend's precision): the same text with every
/// `f32` read as `f64`, so the two cannot drift apart. Layout: [`ContactLaw::to_wgsl_f64`].
pub fn law_wgsl_f64() -> String {
    LAW_WGSL.replace("f32", "f64")
}

/// Errors of the contact crate.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ContactError {
    /// The vertices and faces do not describe a closed convex core.
    #[error("invalid convex shape: {reason}")]
    InvalidShape {
        /// What is wrong.
        reason: String,
    },
    /// The wall triangles are malformed.
    #[error("invalid wall mesh: {reason}")]
    InvalidWall {
        /// What is wrong.
        reason: String,
    },
    /// A law parameter is out of range.
    #[error("invalid contact parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
}
