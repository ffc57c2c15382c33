//! The crate's one error type.

use crate::ec3::StressKind;

/// Everything that can go wrong in `krossa-fatigue`. Every variant carries the offending value so
/// that a caller (the CLI) can name it without re-deriving it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FatigueError {
    /// A signal sample is NaN or infinite; rainflow counting needs finite values.
    #[error("sample {index} of the signal is {value}, not a finite number")]
    NonFiniteSample {
        /// Zero-based index of the first offending sample.
        index: usize,
        /// The offending value (NaN or ±inf).
        value: f64,
    },
    /// The requested EN 1993-1-9 detail category does not exist for this kind of stress.
    #[error("unknown {kind} detail category {requested:?}; valid categories are {valid}")]
    UnknownCategory {
        /// Direct (Δσ) or shear (Δτ) stress, as far as it could be told from the request.
        kind: StressKind,
        /// The category as requested (number or text).
        requested: String,
        /// The valid categories for that kind, ready to print (e.g. "160, 140, …, 36").
        valid: String,
    },
    /// The residue option is neither "half" nor "repeat".
    #[error("unknown residue option {requested:?}; valid options are \"half\" and \"repeat\"")]
    UnknownResidue {
        /// The text given.
        requested: String,
    },
    /// A partial factor γ_Ff or γ_Mf is not a finite number ≥ 1.
    #[error("partial factor {name} = {value} must be a finite number >= 1")]
    InvalidPartialFactor {
        /// Which factor ("gamma_ff" or "gamma_mf").
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// The size-effect factor k_s is not a finite number in (0, 1].
    #[error("size factor k_s = {value} must be a finite number in (0, 1]")]
    InvalidSizeFactor {
        /// The rejected value.
        value: f64,
    },
    /// Histogram bins are ill-formed (non-positive width, fewer than two edges, edges not
    /// finite or not strictly increasing).
    #[error("invalid bins: {reason}")]
    InvalidBins {
        /// What is wrong, in words.
        reason: String,
    },
    /// A cycle's range or mean lies outside the explicit bin edges (cycles are never dropped
    /// silently).
    #[error("cycle {quantity} {value} lies outside the bin edges [{low}, {high}]")]
    OutsideBins {
        /// "range" or "mean".
        quantity: &'static str,
        /// The value that does not fit.
        value: f64,
        /// First edge.
        low: f64,
        /// Last edge.
        high: f64,
    },
    /// The bins asked for are too many to allocate.
    #[error("{count} bins requested, more than the limit of {limit}")]
    TooManyBins {
        /// Number of bins (or matrix cells) that the request would need.
        count: f64,
        /// The limit.
        limit: usize,
    },
    /// A duration (record or operating time) is not finite, or not positive where it must be.
    #[error("{name} = {value} s must be a finite number {requirement}")]
    InvalidDuration {
        /// Which duration ("record_seconds" or "operating_seconds").
        name: &'static str,
        /// The rejected value in seconds.
        value: f64,
        /// The requirement, in words ("> 0" or ">= 0").
        requirement: &'static str,
    },
    /// A stress range or cycle number given as an argument is not finite and non-negative
    /// (or not positive where a reference cycle number is required).
    #[error("{name} = {value} must be a finite number {requirement}")]
    InvalidArgument {
        /// Which argument.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The requirement, in words.
        requirement: &'static str,
    },
    /// A curve of the wrong stress kind was passed (e.g. a shear curve as the direct curve of
    /// the interaction check).
    #[error("expected a {expected} stress curve, got a {found} stress curve")]
    WrongStressKind {
        /// The kind the argument must have.
        expected: StressKind,
        /// The kind it had.
        found: StressKind,
    },
}
