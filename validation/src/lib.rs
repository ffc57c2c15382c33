//! # krossa-validation
//!
//! Checks of the whole model against laboratory tests: the Brazilian disc test
//! ([`run_brazilian`]), calibration of a bond parameter to a target tensile strength
//! ([`calibrate_secant`]) and time-step / mesh convergence tables ([`convergence_table`]).

mod brazilian;
mod disc;
mod error;

pub use brazilian::{BrazilianConfig, BrazilianResult, run_brazilian};
pub use disc::disc_mesh;
pub use error::{Result, ValidationError};
