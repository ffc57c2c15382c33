//! Range histograms and range × mean rainflow matrices of counted cycles.
//!
//! Bin `i` is the half-open interval `[edges[i], edges[i + 1])`, except the last bin, which also
//! holds values equal to the last edge. Counts are sums of [`Cycle::count`], so half cycles add
//! 0.5.

use crate::error::FatigueError;
use crate::rainflow::Cycle;

/// The most bins one axis may have.
pub const MAX_BINS: usize = 1_000_000;
/// The most cells a rainflow matrix may have.
pub const MAX_MATRIX_CELLS: usize = 10_000_000;

/// How to bin a quantity.
#[derive(Clone, Debug, PartialEq)]
pub enum Bins {
    /// Explicit edges: at least two, finite, strictly increasing. A value outside
    /// `[first, last]` is an error ([`FatigueError::OutsideBins`]), never dropped.
    Edges(Vec<f64>),
    /// Bins of this width (finite, > 0) with edges at multiples of the width, covering every
    /// value. Range histograms start at 0; mean bins start at the multiple at or below the
    /// smallest mean. With no cycles the edges are `[0, width]`.
    Width(f64),
}

/// A histogram of cycle ranges.
///
/// **Invariant:** `counts.len() == edges.len() - 1`, and the counts sum to the total cycle count.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Histogram {
    /// Bin edges, strictly increasing.
    pub edges: Vec<f64>,
    /// Cycle count per bin (half cycles count 0.5).
    pub counts: Vec<f64>,
}

/// A rainflow matrix: cycle counts binned by range (rows) and mean (columns).
///
/// **Invariant:** `counts.len() == range_edges.len() - 1` and every row has
/// `mean_edges.len() - 1` entries.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RainflowMatrix {
    /// Range bin edges (rows).
    pub range_edges: Vec<f64>,
    /// Mean bin edges (columns).
    pub mean_edges: Vec<f64>,
    /// `counts[range_bin][mean_bin]`: cycle count.
    pub counts: Vec<Vec<f64>>,
}

/// Histogram of the cycle ranges.
///
/// # Errors
/// [`FatigueError::InvalidBins`], [`FatigueError::TooManyBins`], or
/// [`FatigueError::OutsideBins`] for a range outside explicit edges.
pub fn range_histogram(cycles: &[Cycle], bins: &Bins) -> Result<Histogram, FatigueError> {
    let axis = Axis::resolve(bins, cycles.iter().map(|c| c.range), true, "range")?;
    let mut counts = vec![0.0; axis.bin_count()];
    for c in cycles {
        counts[axis.bin_of(c.range)?] += c.count;
    }
    Ok(Histogram {
        edges: axis.edges,
        counts,
    })
}

/// Rainflow matrix of the cycles: range × mean.
///
/// # Errors
/// As [`range_histogram`], for either axis; [`FatigueError::TooManyBins`] also when the matrix
/// would exceed [`MAX_MATRIX_CELLS`].
pub fn rainflow_matrix(
    cycles: &[Cycle],
    range_bins: &Bins,
    mean_bins: &Bins,
) -> Result<RainflowMatrix, FatigueError> {
    let ranges = Axis::resolve(range_bins, cycles.iter().map(|c| c.range), true, "range")?;
    let means = Axis::resolve(mean_bins, cycles.iter().map(|c| c.mean), false, "mean")?;
    let cells = ranges.bin_count() as f64 * means.bin_count() as f64;
    if cells > MAX_MATRIX_CELLS as f64 {
        return Err(FatigueError::TooManyBins {
            count: cells,
            limit: MAX_MATRIX_CELLS,
        });
    }
    let mut counts = vec![vec![0.0; means.bin_count()]; ranges.bin_count()];
    for c in cycles {
        counts[ranges.bin_of(c.range)?][means.bin_of(c.mean)?] += c.count;
    }
    Ok(RainflowMatrix {
        range_edges: ranges.edges,
        mean_edges: means.edges,
        counts,
    })
}

/// Exceedance (cumulative) spectrum for plotting against an S-N curve: points
/// (n, Δσ) where n is `scale` times the number of cycles with a range ≥ Δσ, one point per
/// distinct range, ranges descending (n ascending). `scale` extrapolates a record, e.g.
/// operating time / record time (the paper's "one year of continuous operation").
///
/// # Errors
/// [`FatigueError::InvalidArgument`] unless `scale` is finite and > 0.
pub fn exceedance_spectrum(cycles: &[Cycle], scale: f64) -> Result<Vec<(f64, f64)>, FatigueError> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(FatigueError::InvalidArgument {
            name: "scale",
            value: scale,
            requirement: "> 0",
        });
    }
    let mut by_range: Vec<(f64, f64)> = cycles.iter().map(|c| (c.range, c.count)).collect();
    by_range.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut total = 0.0;
    for (range, count) in by_range {
        total += count;
        match out.last_mut() {
            Some(last) if last.1 == range => last.0 = total * scale,
            _ => out.push((total * scale, range)),
        }
    }
    Ok(out)
}

/// Validated, concrete bin edges for one quantity.
struct Axis {
    edges: Vec<f64>,
    quantity: &'static str,
}

impl Axis {
    fn resolve(
        bins: &Bins,
        values: impl Iterator<Item = f64>,
        anchor_at_zero: bool,
        quantity: &'static str,
    ) -> Result<Self, FatigueError> {
        let edges = match bins {
            Bins::Edges(edges) => {
                validate_edges(edges)?;
                edges.clone()
            }
            Bins::Width(width) => uniform_edges(*width, values, anchor_at_zero, quantity)?,
        };
        Ok(Self { edges, quantity })
    }

    fn bin_count(&self) -> usize {
        self.edges.len() - 1
    }

    fn bin_of(&self, value: f64) -> Result<usize, FatigueError> {
        let low = self.edges[0];
        let high = self.edges[self.edges.len() - 1];
        if !(value >= low && value <= high) {
            return Err(FatigueError::OutsideBins {
                quantity: self.quantity,
                value,
                low,
                high,
            });
        }
        // Number of edges <= value, at least 1 since value >= edges[0].
        let at_or_below = self.edges.partition_point(|&e| e <= value);
        Ok((at_or_below - 1).min(self.bin_count() - 1))
    }
}

fn validate_edges(edges: &[f64]) -> Result<(), FatigueError> {
    let reason = if edges.len() < 2 {
        format!("{} edge(s) given, at least 2 needed", edges.len())
    } else if let Some(bad) = edges.iter().find(|e| !e.is_finite()) {
        format!("edge {bad} is not finite")
    } else if let Some(w) = edges.windows(2).find(|w| w[0] >= w[1]) {
        format!("edges not strictly increasing at {} >= {}", w[0], w[1])
    } else if edges.len() - 1 > MAX_BINS {
        return Err(FatigueError::TooManyBins {
            count: (edges.len() - 1) as f64,
            limit: MAX_BINS,
        });
    } else {
        return Ok(());
    };
    Err(FatigueError::InvalidBins { reason })
}

fn uniform_edges(
    width: f64,
    values: impl Iterator<Item = f64>,
    anchor_at_zero: bool,
    quantity: &'static str,
) -> Result<Vec<f64>, FatigueError> {
    if !(width.is_finite() && width > 0.0) {
        return Err(FatigueError::InvalidBins {
            reason: format!("bin width {width} must be a finite number > 0"),
        });
    }
    let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        if !v.is_finite() {
            return Err(FatigueError::InvalidBins {
                reason: format!("cycle {quantity} {v} is not finite"),
            });
        }
        min = min.min(v);
        max = max.max(v);
    }
    if min > max {
        // No cycles.
        return Ok(vec![0.0, width]);
    }
    let mut first = if anchor_at_zero {
        0.0f64.min((min / width).floor())
    } else {
        (min / width).floor()
    };
    let bins = (max / width).floor() - first + 1.0;
    if bins.is_nan() || bins > MAX_BINS as f64 {
        return Err(FatigueError::TooManyBins {
            count: bins,
            limit: MAX_BINS,
        });
    }
    // Rounding of k·width may put an edge an ulp on the wrong side of min or max: widen.
    while first * width > min {
        first -= 1.0;
    }
    let mut edges: Vec<f64> = (0..=bins as usize)
        .map(|i| (first + i as f64) * width)
        .collect();
    while edges[edges.len() - 1] <= max {
        let next = (first + edges.len() as f64) * width;
        edges.push(next);
    }
    Ok(edges)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(range: f64, mean: f64, count: f64) -> Cycle {
        Cycle {
            range,
            mean,
            count,
            start: 0,
            end: 1,
        }
    }

    #[test]
    fn width_bins_cover_boundary_values() {
        // 0.3 / 0.1 rounds below 3; the edges must still enclose every value.
        let cycles = [c(0.3, -0.3, 1.0), c(0.7, 0.0, 0.5), c(0.0, 0.25, 0.5)];
        let h = range_histogram(&cycles, &Bins::Width(0.1)).unwrap();
        assert_eq!(h.counts.len(), h.edges.len() - 1);
        assert_eq!(h.edges[0], 0.0);
        assert!(*h.edges.last().unwrap() > 0.7);
        assert_eq!(h.counts.iter().sum::<f64>(), 2.0);
        for cy in &cycles {
            let i = h.edges.partition_point(|&e| e <= cy.range) - 1;
            assert!(h.counts[i] > 0.0);
        }
    }
}
