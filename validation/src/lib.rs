//! # krossa-validation
//!
//! Checks of the whole model against laboratory tests: the Brazilian disc test
//! ([`run_brazilian`]), calibration of a bond parameter to a target tensile strength
//! ([`calibrate_secant`]) and time-step / mesh convergence tables ([`run_convergence`]).
//!
//! **Invariant:** every study is a sequence of full, deterministic runs of the CPU engine;
//! nothing is fitted or interpolated between runs.

mod brazilian;
mod disc;
mod error;
mod study;

pub use brazilian::{
    BrazilianConfig, BrazilianResult, MAX_DISC_ELEMENTS, MAX_THREADS, brazilian_stable_time_step_s,
    run_brazilian,
};
pub use disc::disc_mesh;
pub use error::{Result, ValidationError};
pub use study::{
    CalibrationStep, ConvergenceRow, Refinement, calibrate_normal_strength, calibrate_secant,
    convergence_rows, run_convergence,
};
