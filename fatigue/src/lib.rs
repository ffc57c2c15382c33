//! # krossa-fatigue
//!
//! From a stress signal to fatigue damage and life: rainflow counting (ASTM E1049-85), range
//! histograms and rainflow matrices, and the EN 1993-1-9 fatigue strength curves with
//! Palmgren-Miner damage, the damage-equivalent range Δσ_E,2, extrapolation of a record to an
//! operating time, and the direct + shear interaction check. The crate knows nothing about
//! crushers, DEM or shafts: it sees a slice of samples in Pa.
//!
//! ## Rainflow ([`reversals`], [`rainflow`], [`rainflow_into`])
//!
//! Turning points are extracted (plateaus count once, at their last sample; points on monotone
//! runs are dropped; the first and last sample are turning points), then counted by the
//! three-point rule of ASTM E1049-85 §5.4.4: with X the newest range and Y the one before it,
//! while X ≥ Y, Y is counted — as a half cycle (count 0.5, discarding the starting point) if it
//! contains the starting point, else as a full cycle (discarding both its points). The residue is
//! either counted as half cycles ([`Residue::Half`]) or closed as a repeating block
//! ([`Residue::Repeat`]: rotated to start and end at the absolute maximum and counted by §5.4.5,
//! all cycles full). Range |x_a − x_b| and mean ½(x_a + x_b) are exact, no load classes.
//! Cycles, with their start and end indices, are bit-identical to the Python `rainflow` 3.3.0
//! package's `extract_cycles` (reference data in `tests/data/`, plateaus and ties included).
//!
//! **Invariant:** with [`Residue::Half`], Σ 2·count·range equals the total variation
//! Σ|x_{i+1} − x_i| of the signal, and Σ 2·count equals the number of turning points minus one.
//!
//! **Invariant:** the largest counted range equals max − min of the signal.
//!
//! **Invariant:** with [`Residue::Repeat`], the cycles are exactly what counting the record three
//! times over adds to counting it twice over (tested), and none is a half cycle.
//!
//! Speed: one pass, blocks of 1024 samples, a branch-free turning-point scan and the counting
//! stack; no allocation per sample beyond the output. `cargo bench -p krossa-fatigue --bench
//! rainflow` prints samples/s for a 10⁷-sample record.
//!
//! ## Histograms ([`range_histogram`], [`rainflow_matrix`], [`exceedance_spectrum`])
//!
//! Explicit edges or a bin width; bins `[e_i, e_{i+1})`, the last one closed. A cycle outside
//! explicit edges is an error, never dropped.
//!
//! ## EN 1993-1-9 ([`Ec3Curve`], [`DetailCategory`])
//!
//! Direct stress (categories 160 … 36): N = 2·10⁶ (Δσ_C/Δσ)³ for Δσ ≥ Δσ_D = (2/5)^(1/3) Δσ_C,
//! N = 5·10⁶ (Δσ_D/Δσ)⁵ for Δσ_L ≤ Δσ < Δσ_D with Δσ_L = (5/100)^(1/5) Δσ_D, no damage below
//! Δσ_L. Shear (100, 80): N = 2·10⁶ (Δτ_C/Δτ)⁵ down to Δτ_L = (2/100)^(1/5) Δτ_C. Design values:
//! Δσ_C,d = k_s Δσ_C/γ_Mf, and ranges are multiplied by γ_Ff.
//!
//! Miner: D = Σ n_i/N_i. Equivalent range at n_ref cycles on the reference slope m (3 direct,
//! 5 shear): Δσ_E = Δσ_C,d/γ_Ff · (D·2·10⁶/n_ref)^(1/m).
//!
//! **Invariant:** (γ_Ff Δσ_E,2/Δσ_C,d)^m = D, so the checks (8.2) and (8.3) are Miner sums.
//!
//! ## Life ([`assess`], [`interaction_check`])
//!
//! A record of length T with damage D_T: D over an operating time t is D_T·t/T, and the life is
//! T/D_T (in years of 365.25 days of continuous operation).
//!
//! **Invariant:** no function panics on user input; every failure is a [`FatigueError`].
//!
//! ## Example
//!
//! ```
//! use krossa_fatigue::{DetailCategory, Ec3Curve, Residue, SECONDS_PER_YEAR, assess, rainflow};
//!
//! // A 1 s record of stress in Pa (here the ASTM E1049 example history, in 10 MPa).
//! let stress: Vec<f64> = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]
//!     .iter()
//!     .map(|x| x * 10.0e6)
//!     .collect();
//! let cycles = rainflow(&stress, Residue::Half)?;
//! let curve = Ec3Curve::new(DetailCategory::parse("160")?).with_gamma_mf(1.35)?;
//! let life = assess(&cycles, &curve, 1.0, SECONDS_PER_YEAR)?;
//! assert_eq!(life.max_range_pa, 90.0e6);
//! assert!(life.damage_operating > 1.0 && life.life_years < 1.0);
//! # Ok::<(), krossa_fatigue::FatigueError>(())
//! ```

mod ec3;
mod error;
mod histogram;
mod life;
mod rainflow;

pub use ec3::{
    DIRECT_CATEGORIES_MPA, DetailCategory, Ec3Curve, N_C, N_D, N_L, SHEAR_CATEGORIES_MPA,
    StressKind,
};
pub use error::FatigueError;
pub use histogram::{
    Bins, Histogram, MAX_BINS, MAX_MATRIX_CELLS, RainflowMatrix, exceedance_spectrum,
    rainflow_matrix, range_histogram,
};
pub use life::{InteractionCheck, LifeAssessment, SECONDS_PER_YEAR, assess, interaction_check};
pub use rainflow::{Cycle, Residue, rainflow, rainflow_into, reversals};
