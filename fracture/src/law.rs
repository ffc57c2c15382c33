//! The node-spring bond law: one pure function of the spring's state and its relative
//! displacement and velocity, no allocation, plain `f64` arithmetic, so that the WGSL
//! twin (`law.wgsl`, [`crate::LAW_WGSL`]) is a line-by-line transcription in f32.
//!
//! Per unit area (PHYSICS.md, Bonds), with `⟨x⟩ = max(x, 0)`:
//!
//! - intact: `t_n = K_n u_n + β K_n v_n`, `t_s = K_s u_s + β K_s v_s`;
//! - onset (elastic tractions, tension positive): `t_n ≥ σ̄` or `|t_s| ≥ C − μ_b t_n`;
//!   record `δ_0 = sqrt(⟨u_n⟩² + |u_s|²)`, `T_0 = (K_n⟨u_n⟩² + K_s|u_s|²) / δ_0` and the
//!   mixity `G_s/G_T = K_s|u_s|² / (K_n⟨u_n⟩² + K_s|u_s|²)`;
//! - B-K: `G_c = G_Ic + (G_IIc − G_Ic)(G_s/G_T)^η`; final opening `δ_f = 2 G_c / T_0`;
//! - **energy cap** (no snap-back): onset is also reached when the *cohesive* elastic
//!   energy per area `W_c = ½(K_n⟨u_n⟩² + τ_c²/K_s)` reaches `G_c(m)/ρ` at the current
//!   mixity `m`, with `ρ = min_softening_ratio ≥ 1` and `τ_c = ⟨K_s|u_s| − μ_b⟨−t_n⟩⟩` the
//!   shear traction above the Mohr-Coulomb line's frictional reserve (so `τ_c = K_s|u_s|`
//!   unless the spring is compressed); so `W_c,0 ≤ G_c/ρ` and, at `t_n ≥ 0`,
//!   `δ_f = 2G_c/T_0 ≥ ρ δ_0` always;
//! - softening: `D = δ_f(δ_max − δ_0) / (δ_max(δ_f − δ_0))`, clamped to `[0, 1]`, never
//!   decreasing; `t = (1 − D) K u` (secant), except a closing normal part `u_n < 0`, which
//!   keeps `K_n u_n`; no damping once softening has begun ("damping while intact");
//! - broken when `D ≥ D_break`: no tension and no shear from then on; closed (`u_n < 0`)
//!   it still pushes, `t_n = K_n u_n`, undamped, until its face is released to the
//!   contact law (*Closed cracks*, below; the release is [`crate::BondSet`]'s).
//!
//! **`T_0` choice.** PHYSICS.md writes `T_0 = sqrt(⟨t_n⟩² + |t_s|²)`. We use the traction
//! that is work-conjugate to the effective opening, `T_0 = 2 W_0 / δ_0` with `W_0` the
//! elastic energy per area at onset. The two are *identical* whenever `K_s = K_n` (the
//! default) and in both pure modes; where `K_s ≠ K_n` in mixed mode only the conjugate form
//! makes the work to separation equal `G_c` and makes "`δ_f ≤ δ_0` ⇔ the elastic energy at
//! onset exceeds `G_c`" (the snap-back statement of PHYSICS.md) true. Proof: along a
//! proportional path `(1 − D) δ = δ_0 (δ_f − δ)/(δ_f − δ_0)` is linear in δ, so the work is
//! `K_eff · δ_0 δ_f / 2 = T_0 δ_f / 2 = G_c` with `K_eff δ_0 = T_0`.
//!
//! **Why the energy cap (replacing "snap-back: break at onset").** With the stiffness
//! `K = E_b/(2 r_d)` of a 1 mm core gap, a spring whose onset traction exceeds
//! `√(2 G_c K)` (10.2 MPa in mode I, 21.2 MPa in mode II for Table 1 at r_d = 0.5 mm) would
//! store more elastic energy at onset than it may dissipate, `½T_0δ_0 > G_c`: no softening
//! branch exists (`δ_f ≤ δ_0`). Breaking such a spring at onset removes `½T_0δ_0` (1.7 kJ/m²
//! in pure shear for Table 1, twice G_IIc) in one step, and the sudden loss of its force
//! drives the dynamic, brittle cascade that made the Brazilian strength *fall* as σ̄ rose.
//! The cap is the crack-band remedy (Bažant & Oh, Matériaux et Constructions 16 (1983)
//! 155–177: where the element is too large for the material's characteristic length, the
//! strength is reduced so that the energy dissipated stays `G_c`): the onset traction is
//! reduced to `√(2 G_c K / ρ)` where the strength criterion would come later. Every spring
//! then softens over `δ_f/δ_0 ≥ ρ` and dissipates exactly `G_c` (work to separation = `G_c`
//! in every mode, B-K in mixed mode). The onset is labelled by its cause
//! ([`OnsetMode`]): tension cut-off, Mohr-Coulomb shear, or the energy cap, so a user sees
//! how many springs the cap governs. The first step past the cap overshoots by at most one
//! displacement increment; `δ_f = max(2G_c/T_0, ρ δ_0)` keeps the law well defined there.
//!
//! **Why the cap leaves out the frictional reserve.** The Mohr-Coulomb line
//! `|t_s| = C + μ_b|t_n|` has a cohesive part `C` and a frictional part `μ_b|t_n|`. Only
//! the cohesive part is what `G_c` pays for: the frictional part is not lost when the bond
//! breaks but carried by the contact law's friction between the two faces from then on. A
//! cap on the whole elastic energy would bound a compressed spring's shear strength by
//! `√(2 G_IIc K_s/ρ)` (21.2 MPa for Table 1) *whatever the compression*, below `C` = 30 MPa
//! already at `t_n = 0`: under the platens of the Brazilian test, where the disc is
//! compressed and sheared, those springs then failed first and the disc crushed at the
//! platens instead of splitting (measured: 366 capped breaks in the platen zones at the peak,
//! kinetic/elastic energy 0.69, no split by 8 mm). Capping `τ_c` instead keeps the
//! compressive strengthening of Mohr-Coulomb, `√(2 G_IIc K_s/ρ) + μ_b|t_n|`; the default
//! disc then splits (two fragments of 49 and 41 %, kinetic/elastic 3e-3 at the peak;
//! Table 1's β, 1 m/s). Where
//! `t_n ≥ 0` nothing changes, so the pure-mode and B-K invariants hold as before. A spring
//! capped under compression stores, beyond `G_c/ρ`, the elastic energy of its frictional
//! reserve, `½(T_s,0² − τ_c,0²)/K_s`; it softens over `δ_f = ρ δ_0` and so dissipates
//! `ρ W_0 ≥ G_c`, the excess standing for the frictional work under that compression.
//!
//! **Energy left at the break.** A spring breaking at `D_break < 1` still carries
//! `T ≈ (1 − D_break)(δ_f/δ_0) T_0`, so it releases `G_c` less roughly `((1 − D_break)δ_f/δ_0)² G_c`
//! (0.08% for the paper's mode I, 2% for a ductile δ_f/δ_0 = 18); `D_break = 1` releases
//! `G_c` exactly.
//!
//! **Closed cracks.** A face that breaks while compressed used to hand its compression to
//! the contact law at once: the pair, no longer bonded, became a Hertz contact (E* of the
//! rock, 40.5 GPa for 76 GPa) at the overlap the bond springs had been compressed to. The
//! bonds are far softer (K_n = E_b/(2 r_d) = 2.6e11 Pa/m: a face of 15 mm² at 15 MPa
//! compression closes by 58 µm and carries 225 N) than Hertz at that overlap (six vertex
//! contacts of 530 N each), so every such break added elastic energy, about ten times the
//! spring's: on the default disc scaled to σ̄ = 4.5 MPa the elements' kinetic energy grew
//! to 600 J where the platens had done 10 J of work, and the disc shattered into 2,560
//! pieces; with the contacts of broken faces switched off the same run stayed bounded.
//! So a broken spring keeps the intact spring's compression (no force jump at the break)
//! and the pair stays off the contact list until its face opens (every spring at
//! `u_n ≥ 0`, where the Hertz overlap is zero and the hand-over is continuous) or moves so
//! far that its springs no longer describe it (half a node patch, or a 30° tilt); then
//! [`crate::BondSet`] releases the face to the contact law and no longer evaluates it. A
//! closed broken face carries no shear: friction on a closed crack starts with the contact
//! law at the release. `[bond] closed_cracks = false` keeps the old hand-over at the break
//! (the law then returns no traction for a broken spring): the paper's crusher scenarios
//! set it, since in their chamber (bond stiffness / 10) the closed-crack springs, far
//! softer than the Hertz contact, let crushed elements sink into each other and the later
//! hand-over ejected some from the machine (the demo lost 1 and 3 elements, 0 before).
//! That is a gap: a contact law consistent with the bonds for formerly bonded pairs would
//! close it.
//!
//! **Invariant:** the damage of a spring never decreases, and a broken spring stays broken
//! with no tension and no shear traction.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::material::SpringLaw;

/// Phase of a node spring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[repr(u32)]
pub enum SpringPhase {
    /// Below the onset criterion: linear elastic and damped.
    #[default]
    Intact = 0,
    /// Past onset: bilinear softening, damage `D ∈ [0, D_break)`.
    Softening = 1,
    /// Broken: no traction.
    Broken = 2,
}

/// History of one node spring (everything the law needs besides the kinematics).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SpringState {
    /// Current phase.
    pub phase: SpringPhase,
    /// Damage D ∈ [0, 1]; never decreases.
    pub damage: f64,
    /// Effective opening at onset δ_0, m (0 until onset).
    pub delta_0_m: f64,
    /// Final opening δ_f = 2 G_c / T_0, m (0 until onset).
    pub delta_f_m: f64,
    /// Largest effective opening reached since onset δ_max, m.
    pub delta_max_m: f64,
    /// Effective traction at onset T_0, Pa (0 until onset).
    pub traction_0_pa: f64,
    /// Mixed-mode toughness G_c from the mixity at onset, J/m² (0 until onset).
    pub g_c_j_m2: f64,
    /// The criterion that started softening ([`OnsetMode::None`] until onset).
    #[serde(default)]
    pub onset: OnsetMode,
}

impl SpringState {
    /// The state as the WGSL `SpringState` struct of `law.wgsl` (8 × 32-bit words: the
    /// phase as u32, then the f32 fields in declaration order, the onset mode as u32).
    pub fn to_wgsl_words(&self) -> [u32; 8] {
        [
            self.phase as u32,
            (self.damage as f32).to_bits(),
            (self.delta_0_m as f32).to_bits(),
            (self.delta_f_m as f32).to_bits(),
            (self.delta_max_m as f32).to_bits(),
            (self.traction_0_pa as f32).to_bits(),
            (self.g_c_j_m2 as f32).to_bits(),
            self.onset as u32,
        ]
    }

    /// Inverse of [`Self::to_wgsl_words`] (an unknown phase word reads as broken).
    pub fn from_wgsl_words(w: [u32; 8]) -> Self {
        let f = |k: usize| f64::from(f32::from_bits(w[k]));
        Self {
            phase: match w[0] {
                0 => SpringPhase::Intact,
                1 => SpringPhase::Softening,
                _ => SpringPhase::Broken,
            },
            damage: f(1),
            delta_0_m: f(2),
            delta_f_m: f(3),
            delta_max_m: f(4),
            traction_0_pa: f(5),
            g_c_j_m2: f(6),
            onset: OnsetMode::from_word(w[7]),
        }
    }
}

/// What happened to a spring in one evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u32)]
pub enum SpringEvent {
    /// Nothing changed phase.
    #[default]
    None = 0,
    /// The onset criterion was met; softening began.
    Onset = 1,
    /// The damage reached `D_break`: broken (possibly in the same evaluation as the onset,
    /// which [`SpringResponse::onset`] then reports).
    Broken = 3,
}

/// Which criterion started a spring's softening.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash, Serialize, Deserialize)]
#[repr(u32)]
pub enum OnsetMode {
    /// No onset (yet).
    #[default]
    None = 0,
    /// Tension cut-off `t_n ≥ σ̄`.
    Tension = 1,
    /// Mohr-Coulomb shear `|t_s| ≥ C − μ_b t_n`.
    Shear = 2,
    /// The energy cap `W ≥ G_c(m)/ρ` (reached before the strength criterion).
    EnergyCap = 3,
}

impl OnsetMode {
    /// Every mode that is an onset, in declaration order.
    pub const ONSETS: [OnsetMode; 3] = [OnsetMode::Tension, OnsetMode::Shear, OnsetMode::EnergyCap];

    /// A short snake-case name (for tables and JSON keys).
    pub fn name(self) -> &'static str {
        match self {
            OnsetMode::None => "none",
            OnsetMode::Tension => "tension",
            OnsetMode::Shear => "shear",
            OnsetMode::EnergyCap => "energy_cap",
        }
    }

    fn from_word(w: u32) -> Self {
        match w {
            1 => OnsetMode::Tension,
            2 => OnsetMode::Shear,
            3 => OnsetMode::EnergyCap,
            _ => OnsetMode::None,
        }
    }
}

/// Tractions of one node spring (per unit area; times A_i they are the force on element
/// `a`, the opposite on `b`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpringResponse {
    /// Normal traction t_n (tension positive, including damping), Pa.
    pub t_n_pa: f64,
    /// Shear traction vector t_s (including damping), Pa.
    pub t_s_pa: DVec3,
    /// Elastic (recoverable) energy stored per area, ½(t_n u_n + t_s·u_s) without the
    /// damping part, J/m².
    pub energy_j_m2: f64,
    /// Phase change in this evaluation.
    pub event: SpringEvent,
    /// The onset criterion met in this evaluation ([`OnsetMode::None`] if none was).
    pub onset: OnsetMode,
}

/// Damage of a softening spring at largest opening `delta_max` (bilinear law, clamped).
#[inline]
pub fn bilinear_damage(delta_0_m: f64, delta_f_m: f64, delta_max_m: f64) -> f64 {
    if delta_max_m >= delta_f_m {
        return 1.0;
    }
    if delta_max_m <= delta_0_m {
        return 0.0;
    }
    (delta_f_m * (delta_max_m - delta_0_m) / (delta_max_m * (delta_f_m - delta_0_m)))
        .clamp(0.0, 1.0)
}

/// Benzeggagh-Kenane mixed-mode toughness `G_Ic + (G_IIc − G_Ic) m^η`, `m = G_s/G_T ∈ [0, 1]`.
#[inline]
pub fn bk_toughness(law: &SpringLaw, shear_fraction: f64) -> f64 {
    law.g_ic_j_m2
        + (law.g_iic_j_m2 - law.g_ic_j_m2) * shear_fraction.clamp(0.0, 1.0).powf(law.bk_eta)
}

/// The onset criterion on elastic tractions: tension cut-off or Mohr-Coulomb.
#[inline]
pub fn onset_reached(law: &SpringLaw, t_n_pa: f64, t_s_mag_pa: f64) -> bool {
    t_n_pa >= law.normal_strength_pa
        || t_s_mag_pa >= law.cohesion_pa - law.internal_friction * t_n_pa
}

/// The energy cap: `W ρ ≥ G_c(m)` with `twice_w_n = K_n⟨u_n⟩²`, `twice_w_s = τ_c²/K_s`
/// (twice the cohesive elastic energies per area; `τ_c` the shear traction above the
/// frictional reserve `μ_b⟨−t_n⟩`, see the module docs). A cheap bound (`W ρ` below the smaller pure-mode
/// toughness) decides most calls without the B-K power.
#[inline]
pub fn energy_cap_reached(law: &SpringLaw, twice_w_n: f64, twice_w_s: f64) -> bool {
    let twice_w = twice_w_n + twice_w_s;
    let w_rho = 0.5 * twice_w * law.min_softening_ratio;
    w_rho >= law.g_ic_j_m2.min(law.g_iic_j_m2)
        && twice_w > 0.0
        && w_rho >= bk_toughness(law, twice_w_s / twice_w)
}

/// A broken spring: no tension, no shear; closed (`u_n < 0`) it pushes as the intact
/// spring does, `t_n = K_n u_n`, undamped (module docs: *Closed cracks*).
#[inline]
fn broken_response(
    law: &SpringLaw,
    u_n: f64,
    event: SpringEvent,
    onset: OnsetMode,
) -> SpringResponse {
    let closed = if law.closed_cracks { u_n.min(0.0) } else { 0.0 };
    let t_n = law.k_n_pa_m * closed;
    SpringResponse {
        t_n_pa: t_n,
        t_s_pa: DVec3::ZERO,
        energy_j_m2: 0.5 * t_n * closed,
        event,
        onset,
    }
}

/// Evaluates one node spring and advances its state.
///
/// `u_n`, `u_s`: relative displacement of `b`'s material point from `a`'s, normal part
/// (opening > 0) and tangential vector (⊥ n); `v_n`, `v_s`: the same split of the
/// relative velocity. Pure apart from `state`; no allocation.
#[inline]
pub fn node_spring_response(
    law: &SpringLaw,
    state: &mut SpringState,
    u_n: f64,
    u_s: DVec3,
    v_n: f64,
    v_s: DVec3,
) -> SpringResponse {
    if state.phase == SpringPhase::Broken {
        return broken_response(law, u_n, SpringEvent::None, OnsetMode::None);
    }
    let k_n = law.k_n_pa_m;
    let k_s = law.k_s_pa_m;
    let open = u_n.max(0.0);
    let us2 = u_s.length_squared();
    let delta = (open * open + us2).sqrt();
    let mut event = SpringEvent::None;
    let mut onset_now = OnsetMode::None;
    if state.phase == SpringPhase::Intact {
        let t_n = k_n * u_n;
        let w_n = k_n * open * open;
        let w_s = k_s * us2;
        // The cap bounds the cohesive energy only: under compression the frictional
        // reserve μ_b|t_n| of the Mohr-Coulomb line is not part of it.
        let t_s_mag = k_s * us2.sqrt();
        let t_coh = (t_s_mag - law.internal_friction * (-t_n).max(0.0)).max(0.0);
        let capped = energy_cap_reached(law, w_n, t_coh * t_coh / k_s);
        let onset = delta > 0.0 && (capped || onset_reached(law, t_n, t_s_mag));
        if !onset {
            let beta = law.damping_beta_s;
            return SpringResponse {
                t_n_pa: t_n + beta * k_n * v_n,
                t_s_pa: u_s * k_s + v_s * (beta * k_s),
                energy_j_m2: 0.5 * (k_n * u_n * u_n + k_s * us2),
                event,
                onset: OnsetMode::None,
            };
        }
        let w_t = w_n + w_s;
        let t_0 = w_t / delta;
        let g_c = bk_toughness(law, w_s / w_t);
        // ≥ ρ δ_0 by the cap; the max only absorbs the overshoot of the step that crossed it.
        let delta_f = (2.0 * g_c / t_0).max(law.min_softening_ratio * delta);
        state.delta_0_m = delta;
        state.delta_f_m = delta_f;
        state.delta_max_m = delta;
        state.traction_0_pa = t_0;
        state.g_c_j_m2 = g_c;
        state.onset = if capped {
            OnsetMode::EnergyCap
        } else if t_n >= law.normal_strength_pa {
            OnsetMode::Tension
        } else {
            OnsetMode::Shear
        };
        onset_now = state.onset;
        state.phase = SpringPhase::Softening;
        event = SpringEvent::Onset;
    }
    if delta > state.delta_max_m {
        state.delta_max_m = delta;
    }
    let d = bilinear_damage(state.delta_0_m, state.delta_f_m, state.delta_max_m);
    if d > state.damage {
        state.damage = d;
    }
    if state.damage >= law.d_break {
        state.phase = SpringPhase::Broken;
        return broken_response(law, u_n, SpringEvent::Broken, onset_now);
    }
    let keep = 1.0 - state.damage;
    let t_n = if u_n < 0.0 {
        k_n * u_n
    } else {
        keep * k_n * u_n
    };
    let t_s = u_s * (keep * k_s);
    SpringResponse {
        t_n_pa: t_n,
        t_s_pa: t_s,
        energy_j_m2: 0.5 * (t_n * u_n + t_s.dot(u_s)),
        event,
        onset: onset_now,
    }
}
