//! # krossa-fracture
//!
//! Breakage of bonded rocks: the face bonds between the elements of a rock (one node spring
//! at each node of each shared face), their cohesive damage law, the fragments they leave,
//! and the breakable trigger that turns a rigid rock into its bonded elements. The `dem`
//! crate schedules these; it does not re-implement them.
//!
//! ## The node-spring law ([`node_spring_response`])
//!
//! Per shared face of area `A_F`, each node spring has tributary area `A_i = A_F/3`,
//! stiffness per area `K_n = E_b / L_b` (`L_b = 2 r_d`, the core gap) and `K_s = ratio·K_n`.
//! Tractions `t_n = K_n u_n`, `t_s = K_s u_s` plus `β K v_rel` damping while intact. Onset
//! (tension positive): `t_n ≥ σ̄` or `|t_s| ≥ C − μ_b t_n`. At onset the effective opening
//! `δ_0 = sqrt(⟨u_n⟩² + |u_s|²)`, traction `T_0` and the Benzeggagh-Kenane toughness
//! `G_c = G_Ic + (G_IIc − G_Ic)(G_s/G_T)^η` fix the bilinear softening `δ_f = 2 G_c/T_0`,
//! `D = δ_f(δ_max − δ_0)/(δ_max(δ_f − δ_0))`; tractions `(1 − D) K u` (secant), a closing
//! normal part at full stiffness; a spring breaks at `D ≥ D_break`. Work to separation per
//! area = `G_c` exactly, in every mode: an **energy cap** starts softening, at the latest,
//! when the stored cohesive energy per area reaches `G_c/ρ` (`ρ = min_softening_ratio ≥
//! 1`), so no spring ever stores more than it may dissipate and none snaps back (`δ_f ≥ ρ
//! δ_0`). With Table 1 at r_d = 0.5 mm the cap is `√(2 G_c K/ρ)`: 10.2 MPa in mode I and
//! 21.2 MPa in mode II for ρ = 1 — the crack-band remedy for bonds too brittle for their
//! length. Under compression the cap leaves out the Mohr-Coulomb line's frictional reserve
//! `μ_b|t_n|` (the contact friction carries it once the bond is gone), so compressed shear
//! onsets at `√(2 G_IIc K_s/ρ) + μ_b|t_n|` (the law's module docs give the reasoning and
//! the Brazilian measurement behind it). Each onset records its cause ([`OnsetMode`]).
//!
//! **Closed cracks.** A broken spring carries no tension and no shear, but closed it pushes
//! as the intact spring did, and its face stays off the contact list until it opens or
//! moves too far for its springs ([`BondSet`]'s *Release*): handing a compressed face to the
//! Hertz contact at once made energy (the contact is ten times stiffer than the bonds at
//! that overlap; the law's module docs give the measurement).
//!
//! **Invariant:** damage never decreases; a broken spring carries no tension and no shear.
//!
//! **Invariant:** a face bond is broken exactly when its three springs are, and two elements
//! are [`BondSet::is_bonded`] (no contact between them) until it is released, which only a
//! broken face is.
//!
//! **Invariant:** [`BondSet::accumulate`] is bit-identical whatever the thread count (per-face
//! records reduced in face order).
//!
//! **Invariant:** [`BreakableRock::break_into_elements`] conserves linear and angular
//! momentum to round-off (the rigid rock's mass properties are built from its elements).
//!
//! ## Fragments
//!
//! Connected components over unbroken bonds ([`FragmentTracker`], lazily rebuilt per
//! touched fragment); sieve size = second-largest side of an oriented bounding box
//! ([`obb`]).
//!
//! ## Use from a DEM step
//!
//! `krossa-dem` wires this crate in: `World::add_bonded_rock` (a mesh becomes bonded
//! elements), `World::break_rock` (the breakable trigger for a rigid body), bond forces in
//! every force evaluation, bonded pairs filtered out of the contact candidates
//! ([`BondSet::is_bonded`]), released faces re-admitted to contact, bond stiffness in the
//! stable step. By hand:
//!
//! ```text
//! let law = material.spring_law(r_d)?;                 // validates, K_n = E_b / 2 r_d
//! let rock = BreakableRock::from_mesh(&mesh, rho)?;      // elements + rigid rock
//! let frames = rock.element_frames_mesh();
//! let mut bonds = BondSet::build(law, &[BondedRock { mesh: &mesh, first_element, frames: &frames }])?;
//! // each force evaluation, after positions/velocities are known:
//! let report = bonds.accumulate(&BodyStates { .. }, &mut forces, &mut torques)?;
//! fragments.on_faces_broken(&bonds, &report.broken_faces);
//! // contact filter: skip pairs with bonds.is_bonded(a, b)
//! ```

mod bonds;
mod error;
mod fragments;
mod law;
mod material;
pub mod obb;
mod trigger;

pub use bonds::{
    BodyStates, BondSet, BondStepReport, BondTotals, BondedRock, ElementFrame, FaceBond, NO_FACE,
    PARALLEL_MIN_FACES,
};
pub use error::{FractureError, Result};
pub use fragments::{Fragment, FragmentSize, FragmentTracker, PsdPoint, size_distribution};
pub use law::{
    OnsetMode, SpringEvent, SpringPhase, SpringResponse, SpringState, bilinear_damage,
    bk_toughness, energy_cap_reached, node_spring_response, onset_reached,
};
pub use material::{BondMaterial, DEFAULT_DAMPING_BETA_S, MIN_SOFTENING_RATIO_DEFAULT, SpringLaw};
/// WGSL source of the node-spring law (`node_spring_response` and its helpers, the
/// `SpringLaw` / `SpringState` / `SpringResponse` structs), for the GPU backend to prepend
/// to its bond kernel. Layouts: [`SpringLaw::to_wgsl_f32`], [`SpringState::to_wgsl_words`].
pub const LAW_WGSL: &str = include_str!("law.wgsl");

/// The f64 variant of [`LAW_WGSL`], for adapters with 64-bit shader floats (the GPU
/// backend's precision, see `krossa-dem`'s `gpu` module): the same text with every `f32`
/// read as `f64`, so the two cannot drift apart. One exception, stated: SPIR-V's extended
/// instruction set has no 64-bit `pow`, so the B-K mixity power `(G_s/G_T)^η` is
/// evaluated in f32 (`krossa_pow_f64`: a relative error of order 1e-7 in the mixed-mode
/// part of G_c, set once per spring at onset); everything else is f64 arithmetic, line
/// for line the Rust law.
pub fn law_wgsl_f64() -> String {
    let mut s = LAW_WGSL
        .replace("f32", "f64")
        .replace("pow(", "krossa_pow_f64(");
    s.push_str(
        "\n// No 64-bit pow in SPIR-V's GLSL.std.450: the one power of the law in single precision.\n\
         fn krossa_pow_f64(x: f64, y: f64) -> f64 {\n    \
         return f64(pow(f32(x), f32(y)));\n}\n",
    );
    s
}

pub use trigger::{BodyState, BreakTrigger, BreakableRock, ElementBody};
