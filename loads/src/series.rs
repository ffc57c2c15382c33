//! Mantle load series: time, force and moment about the pivot.

use crate::LoadsError;

/// Relative tolerance on the sample interval for [`LoadSeries::sample_interval_s`].
pub const SAMPLE_INTERVAL_TOLERANCE: f64 = 1e-6;

/// Mantle load history: the resultant force on the mantle and its moment
/// about the pivot, in the world frame (z up along the crusher axis).
///
/// This is exactly what a DEM code (ours or another) samples: the sum of all
/// contact forces on the mantle, and the sum of their moments about the pivot
/// point `(0, 0, pivot_z_m)` of the [`ShaftModel`](crate::ShaftModel).
///
/// **Invariant:** built through [`LoadSeries::new`], the columns have equal
/// lengths (≥ 2), every value is finite and time strictly increases. The
/// fields are public for reading; functions that take a series re-check it
/// ([`LoadSeries::validate`]) rather than trust hand-built values.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadSeries {
    /// Sample times (s).
    pub time_s: Vec<f64>,
    /// Mantle force `[Fx, Fy, Fz]` (N), world frame.
    pub force_n: Vec<[f64; 3]>,
    /// Mantle moment about the pivot `[Mx, My, Mz]` (N·m), world frame.
    pub moment_nm: Vec<[f64; 3]>,
}

const FORCE_COLUMNS: [&str; 3] = ["force_n[0]", "force_n[1]", "force_n[2]"];
const MOMENT_COLUMNS: [&str; 3] = ["moment_nm[0]", "moment_nm[1]", "moment_nm[2]"];

impl LoadSeries {
    /// Builds a series after checking it (see [`LoadSeries::validate`]).
    pub fn new(
        time_s: Vec<f64>,
        force_n: Vec<[f64; 3]>,
        moment_nm: Vec<[f64; 3]>,
    ) -> Result<Self, LoadsError> {
        let series = Self {
            time_s,
            force_n,
            moment_nm,
        };
        series.validate()?;
        Ok(series)
    }

    /// Checks the invariant: equal lengths, at least 2 samples, all values
    /// finite, time strictly increasing. Errors name the column and the
    /// zero-based sample index.
    pub fn validate(&self) -> Result<(), LoadsError> {
        let n = self.time_s.len();
        if self.force_n.len() != n {
            return Err(LoadsError::LengthMismatch {
                column: "force_n",
                expected: n,
                found: self.force_n.len(),
            });
        }
        if self.moment_nm.len() != n {
            return Err(LoadsError::LengthMismatch {
                column: "moment_nm",
                expected: n,
                found: self.moment_nm.len(),
            });
        }
        if n < 2 {
            return Err(LoadsError::TooFewSamples {
                what: "load series",
                found: n,
                required: 2,
            });
        }
        for (index, ((&t, f), m)) in self
            .time_s
            .iter()
            .zip(&self.force_n)
            .zip(&self.moment_nm)
            .enumerate()
        {
            if !t.is_finite() {
                return Err(LoadsError::NonFinite {
                    column: "time_s",
                    index,
                    value: t,
                });
            }
            for axis in 0..3 {
                if !f[axis].is_finite() {
                    return Err(LoadsError::NonFinite {
                        column: FORCE_COLUMNS[axis],
                        index,
                        value: f[axis],
                    });
                }
                if !m[axis].is_finite() {
                    return Err(LoadsError::NonFinite {
                        column: MOMENT_COLUMNS[axis],
                        index,
                        value: m[axis],
                    });
                }
            }
            if index > 0 {
                let previous_s = self.time_s[index - 1];
                if t <= previous_s {
                    return Err(LoadsError::NonMonotonicTime {
                        index,
                        previous_s,
                        time_s: t,
                    });
                }
            }
        }
        Ok(())
    }

    /// The constant sample interval (s): the mean interval
    /// `(t_last − t_first)/(n − 1)`, after checking that every interval is
    /// within [`SAMPLE_INTERVAL_TOLERANCE`] (relative) of the median
    /// interval (and that no interval overflows to infinity). The error names
    /// the sample that ends the first irregular interval.
    pub fn sample_interval_s(&self) -> Result<f64, LoadsError> {
        self.validate()?;
        uniform_interval_s(&self.time_s)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// `true` when the series holds no samples (never for a validated series).
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Time from the first to the last sample (s).
    pub fn duration_s(&self) -> f64 {
        match (self.time_s.first(), self.time_s.last()) {
            (Some(first), Some(last)) => last - first,
            _ => 0.0,
        }
    }
}

/// Checks that `time_s` (strictly increasing, ≥ 2 samples) is uniform and
/// returns its mean interval, which is finite: an interval or a span too
/// large for an `f64` is [`LoadsError::TimeOverflow`].
pub(crate) fn uniform_interval_s(time_s: &[f64]) -> Result<f64, LoadsError> {
    let n = time_s.len();
    if n < 2 {
        return Err(LoadsError::TooFewSamples {
            what: "time column",
            found: n,
            required: 2,
        });
    }
    for (offset, pair) in time_s.windows(2).enumerate() {
        if !(pair[1] - pair[0]).is_finite() {
            return Err(LoadsError::TimeOverflow {
                index: offset + 1,
                from_s: pair[0],
                to_s: pair[1],
            });
        }
    }
    if !(time_s[n - 1] - time_s[0]).is_finite() {
        return Err(LoadsError::TimeOverflow {
            index: n - 1,
            from_s: time_s[0],
            to_s: time_s[n - 1],
        });
    }
    // The reference is the median interval, so that one irregular step is
    // blamed on the sample where it happens (a mean would be pulled by it);
    // the lower median, so that of two intervals the first is the reference
    // and the later sample is blamed, as a reader of the file expects.
    let mut intervals: Vec<f64> = time_s.windows(2).map(|p| p[1] - p[0]).collect();
    let middle = (intervals.len() - 1) / 2;
    let median_s = *intervals.select_nth_unstable_by(middle, f64::total_cmp).1;
    for (offset, pair) in time_s.windows(2).enumerate() {
        let interval_s = pair[1] - pair[0];
        if (interval_s - median_s).abs() > SAMPLE_INTERVAL_TOLERANCE * median_s.abs() {
            return Err(LoadsError::IrregularTime {
                index: offset + 1,
                interval_s,
                expected_s: median_s,
                relative_tolerance: SAMPLE_INTERVAL_TOLERANCE,
            });
        }
    }
    let expected_s = (time_s[n - 1] - time_s[0]) / (n - 1) as f64;
    Ok(expected_s)
}
