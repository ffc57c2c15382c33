//! The one error type of the crate.

/// Everything that can go wrong in `krossa-loads`.
///
/// Every variant names what was wrong (the sample index, the key or the
/// parameter) and what was expected, so a caller can turn it into a message
/// that points at the offending line of an input file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoadsError {
    /// Two columns of one series have different lengths.
    #[error("`{column}` has {found} samples, expected {expected} (the length of `time_s`)")]
    LengthMismatch {
        /// The column whose length differs.
        column: &'static str,
        /// The length it should have.
        expected: usize,
        /// The length it has.
        found: usize,
    },
    /// A series or signal is shorter than the operation needs.
    #[error("{what} has {found} samples, at least {required} are needed")]
    TooFewSamples {
        /// What was too short (`"load series"`, `"signal"`, ...).
        what: &'static str,
        /// Its length.
        found: usize,
        /// The least length accepted.
        required: usize,
    },
    /// A NaN or infinite value in an input column.
    #[error("`{column}` is not finite at sample {index} (value {value})")]
    NonFinite {
        /// The column (`"time_s"`, `"force_n[0]"`, `"signal"`, ...).
        column: &'static str,
        /// Zero-based sample index.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Time does not strictly increase.
    #[error("time is not strictly increasing at sample {index}: {time_s} s follows {previous_s} s")]
    NonMonotonicTime {
        /// Zero-based index of the sample whose time is not after its predecessor's.
        index: usize,
        /// Time of sample `index - 1`.
        previous_s: f64,
        /// Time of sample `index`.
        time_s: f64,
    },
    /// Time steps are not uniform (spectra need a constant sample interval).
    #[error(
        "irregular sampling at sample {index}: interval {interval_s} s, expected {expected_s} s \
         within a relative tolerance of {relative_tolerance}"
    )]
    IrregularTime {
        /// Zero-based index of the sample that ends the irregular interval.
        index: usize,
        /// The interval `t[index] - t[index - 1]`.
        interval_s: f64,
        /// The median interval of the whole series.
        expected_s: f64,
        /// The relative tolerance that was exceeded.
        relative_tolerance: f64,
    },
    /// The time between two samples is too large to be an `f64` (times near
    /// ±1.8e308 s), so no sample interval exists.
    #[error(
        "the time from {from_s} s to {to_s} s (sample {index}) is not a finite number of seconds"
    )]
    TimeOverflow {
        /// Zero-based index of the later sample.
        index: usize,
        /// Time of the earlier sample (the one before, or the first).
        from_s: f64,
        /// Time of sample `index`.
        to_s: f64,
    },
    /// A load record's text (see [`LoadSeries::from_csv_str`](crate::LoadSeries::from_csv_str))
    /// is not valid at a line of it.
    #[error("line {line}: {message}")]
    Csv {
        /// 1-based line of the text, comment and blank lines counted; the line
        /// after the last for an early end of the text.
        line: usize,
        /// What is wrong, naming the column where one is at fault.
        message: String,
    },
    /// A shaft-model key has a value outside its valid range.
    #[error("shaft key `{key}` = {found}: expected {expected}")]
    InvalidShaft {
        /// The key as written in the shaft file (`"inner_diameter_m"`, ...).
        key: &'static str,
        /// What the key must satisfy.
        expected: String,
        /// The value found.
        found: f64,
    },
    /// A parameter of a spectral routine is outside its valid range.
    #[error("parameter `{name}` = {found}: expected {expected}")]
    InvalidParameter {
        /// The parameter (`"nperseg"`, `"fs_hz"`, `"bandwidth"`, ...).
        name: &'static str,
        /// What the parameter must satisfy.
        expected: String,
        /// The value found, as text.
        found: String,
    },
}
