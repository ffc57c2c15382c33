//! # krossa-validation
//!
//! Checks of the whole model against laboratory tests: the Brazilian disc test
//! ([`run_brazilian`]), calibration of a bond parameter to a target tensile strength
//! ([`calibrate_normal_strength`]: by default σ̄ with C and the fracture energies scaled
//! along, searched by [`calibrate_proportional`]; σ̄ alone by [`calibrate_bracketed`]:
//! bracketing, then Illinois) and time-step, mesh and platen-speed convergence tables
//! ([`run_convergence`]).
//!
//! **Invariant:** every study is a sequence of full, deterministic runs of the CPU engine;
//! nothing is fitted or interpolated between runs.

mod brazilian;
mod disc;
mod error;
mod study;

pub use brazilian::{
    BrazilianConfig, BrazilianResult, DEFAULT_PLATEN_RAMP_S, DEFAULT_PLATEN_SPEED_M_S,
    ElementOutline, FailureCensus, MAX_DISC_ELEMENTS, MAX_THREADS, ModeCounts, RegionCensus,
    brazilian_stable_time_step_s, run_brazilian, run_brazilian_on,
};
pub use disc::disc_mesh;
pub use error::{Result, ValidationError};
pub use study::{
    CalibrationScaling, CalibrationStep, ConvergenceRow, MESH_LEVELS, Refinement,
    calibrate_bracketed, calibrate_normal_strength, calibrate_proportional, convergence_rows,
    run_convergence,
};
