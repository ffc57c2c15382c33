//! Reversal extraction and rainflow counting (ASTM E1049-85 §5.4.4 and §5.4.5).
//!
//! The hot path is one pass over the samples, a block of [`BLOCK`] samples at a time: a
//! vectorisable finiteness check, a branch-free turning-point scan (`for_each_reversal`) that
//! writes the block's reversal indices to a stack buffer, and the three-point [`Counter`], whose
//! stack holds only the points not yet paired. Nothing is allocated per sample apart from pushes
//! onto the output `Vec`. [`ReversalFilter`] is the same turning-point rule one point at a time,
//! used to close a repeating block and as the scan's test oracle.

use crate::error::FatigueError;

/// One counted rainflow cycle (or half cycle).
///
/// `start` and `end` are the sample indices of the two turning points that bound the range, in
/// the order in which they occur in the counted history. For [`Residue::Repeat`] the counted
/// history wraps round the end of the record, so a cycle closed across the wrap has
/// `end < start`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Cycle {
    /// Stress (or load) range |x_start − x_end|, exact (no class quantisation).
    pub range: f64,
    /// Mean ½(x_start + x_end).
    pub mean: f64,
    /// 1.0 for a full cycle, 0.5 for a half cycle.
    pub count: f64,
    /// Sample index of the first turning point of the range.
    pub start: usize,
    /// Sample index of the second turning point of the range.
    pub end: usize,
}

/// What to do with the residue: the turning points left unpaired at the end of the record.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Residue {
    /// ASTM E1049-85 §5.4.4: the residue is counted as half cycles (count 0.5).
    #[default]
    Half,
    /// The record is one block of a repeating history (ASTM E1049-85 §5.4.5): the turning points
    /// are rotated to start (and end) at the absolute maximum and counted as a closed history, so
    /// every cycle is a full cycle.
    Repeat,
}

impl std::str::FromStr for Residue {
    type Err = FatigueError;

    /// `"half"` or `"repeat"` (case ignored), as [`fmt::Display`](std::fmt::Display) writes them.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text.trim().to_ascii_lowercase().as_str() {
            "half" => Ok(Self::Half),
            "repeat" => Ok(Self::Repeat),
            _ => Err(FatigueError::UnknownResidue {
                requested: text.to_string(),
            }),
        }
    }
}

impl std::fmt::Display for Residue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Half => "half",
            Self::Repeat => "repeat",
        })
    }
}

/// A turning point: value and sample index.
#[derive(Clone, Copy, Debug)]
struct Point {
    value: f64,
    index: usize,
}

/// Streaming turning-point detector.
///
/// A sample is a reversal when the signal changes direction there; equal neighbours (plateaus)
/// are skipped, so a plateau at a turn yields one reversal, at the plateau's **last** sample
/// (the sample just before the signal leaves it; the convention of the Python `rainflow`
/// package). Points on a monotone run are not reversals. The first and the last sample are
/// reversals by definition; the caller emits them.
struct ReversalFilter {
    /// The latest sample seen: the candidate reversal.
    prev: Point,
    /// Direction of the last non-zero step: +1 rising, −1 falling, 0 none yet.
    direction: i8,
}

impl ReversalFilter {
    #[inline(always)]
    fn new(first: Point) -> Self {
        Self {
            prev: first,
            direction: 0,
        }
    }

    /// Feed the next point; returns the previous point if the signal turned there.
    #[inline(always)]
    fn push(&mut self, p: Point) -> Option<Point> {
        let turned = if p.value > self.prev.value {
            let turned = self.direction < 0;
            self.direction = 1;
            turned
        } else if p.value < self.prev.value {
            let turned = self.direction > 0;
            self.direction = -1;
            turned
        } else {
            false
        };
        let candidate = self.prev;
        self.prev = p;
        turned.then_some(candidate)
    }

    /// The last point fed (the closing reversal).
    #[inline(always)]
    fn last(&self) -> Point {
        self.prev
    }
}

#[inline(always)]
fn cycle(a: Point, b: Point, count: f64) -> Cycle {
    Cycle {
        range: (a.value - b.value).abs(),
        mean: 0.5 * (a.value + b.value),
        count,
        start: a.index,
        end: b.index,
    }
}

/// Three-point rainflow stack.
///
/// With `HALF = true` this is ASTM E1049-85 §5.4.4 (a range that contains the starting point
/// is counted as a half cycle and the starting point discarded); with `HALF = false` it is the
/// simplified method for repeating histories §5.4.5 (every closed range is a full cycle; only
/// valid on a history that starts and ends at its absolute maximum or minimum).
///
/// **Invariant:** after every `push`, the ranges between consecutive stack points strictly
/// decrease from the bottom of the stack to its top.
struct Counter<const HALF: bool> {
    stack: Vec<Point>,
}

impl<const HALF: bool> Counter<HALF> {
    fn new() -> Self {
        Self {
            stack: Vec::with_capacity(64),
        }
    }

    #[inline(always)]
    fn push(&mut self, p: Point, out: &mut Vec<Cycle>) {
        self.stack.push(p);
        while let [.., x1, x2, x3] = self.stack[..] {
            let range_x = (x3.value - x2.value).abs();
            let range_y = (x2.value - x1.value).abs();
            if range_x < range_y {
                return;
            }
            let n = self.stack.len();
            if HALF && n == 3 {
                // Y contains the starting point: half cycle, discard the starting point.
                out.push(cycle(x1, x2, 0.5));
                self.stack[0] = x2;
                self.stack[1] = x3;
                self.stack.truncate(2);
            } else {
                // Count Y as one cycle; discard its peak and valley.
                out.push(cycle(x1, x2, 1.0));
                self.stack[n - 3] = x3;
                self.stack.truncate(n - 2);
            }
        }
    }

    /// Count what is left as half cycles (§5.4.4 residue).
    fn finish_half(self, out: &mut Vec<Cycle>) {
        out.extend(self.stack.windows(2).map(|w| cycle(w[0], w[1], 0.5)));
    }
}

/// Samples per block of the reversal scan: the finiteness check and the branch-free turning
/// point detection run over one block (in L1) before its reversals are counted.
const BLOCK: usize = 1024;

/// Index of the first non-finite sample of `block`, if any (vectorisable fast path).
#[inline(always)]
fn first_non_finite(block: &[f64]) -> Option<usize> {
    if block.iter().fold(true, |ok, x| ok & x.is_finite()) {
        None
    } else {
        block.iter().position(|x| !x.is_finite())
    }
}

/// Sample indices of the turning points (reversals) of `signal`.
///
/// The first and the last sample are always reversals (a single sample gives `[0]`, an empty
/// signal nothing). An interior sample is a reversal when the signal changes direction there;
/// points on a monotone run are skipped, and a plateau at a turn counts once, at its last
/// sample. Consecutive reversals therefore strictly alternate between peaks and valleys, except
/// that a constant signal gives `[0, n − 1]`.
///
/// Non-finite samples are not rejected here (the result is then unspecified, but there is no
/// panic); [`rainflow`] rejects them.
pub fn reversals(signal: &[f64]) -> Vec<usize> {
    let mut out = Vec::new();
    // Without the finiteness check the scan cannot fail.
    let _ = for_each_reversal::<false>(signal, |indices| out.extend_from_slice(indices));
    out
}

/// Calls `emit` with the sample indices of the reversals of `signal` (see [`reversals`]), in
/// order, a block at a time (one call per block keeps the caller's counting loop inlined). With
/// `CHECK`, stops at the first non-finite sample and returns its index (reversals before it may
/// have been emitted).
///
/// Same rule as [`ReversalFilter`], written branch-free over blocks. The candidate reversal at
/// sample j is always sample j − 1 (on a plateau, the latest sample of it), so only its index is
/// stored, at every sample, and the write position advances only at a turn: the unpredictable
/// direction changes of a noisy signal cost no mispredicted branches. The direction state is
/// one bool, seeded from the first step that leaves the starting value. A block without equal
/// neighbours (the usual case for measured or simulated stress) takes a shorter loop in which a
/// turn is just a change of the step direction.
#[inline(always)]
fn for_each_reversal<const CHECK: bool>(
    signal: &[f64],
    mut emit: impl FnMut(&[usize]),
) -> Result<(), usize> {
    let Some(&first) = signal.first() else {
        return Ok(());
    };
    if CHECK && !first.is_finite() {
        return Err(0);
    }
    emit(&[0]);
    let last = signal.len() - 1;
    if last == 0 {
        return Ok(());
    }
    // Seed: the direction of the first step away from the starting value (a leading plateau
    // is no turn). A constant signal has no such step; any seed works.
    let mut rising = signal
        .iter()
        .find(|&&x| x != first)
        .is_some_and(|&x| x > first);
    let mut found_at = [0usize; BLOCK];
    let mut prev = first;
    let mut base = 1;
    for block in signal[1..].chunks(BLOCK) {
        if CHECK && let Some(offset) = first_non_finite(block) {
            return Err(base + offset);
        }
        let mut found = 0;
        let plateau_free = block[0] != prev
            && block
                .iter()
                .zip(&block[1..])
                .fold(true, |free, (a, b)| free & (a != b));
        if plateau_free {
            // No two equal neighbours: every step is up or down, and a turn is a change of it.
            for (offset, &x) in block.iter().enumerate() {
                let up = x > prev;
                found_at[found & (BLOCK - 1)] = base + offset - 1;
                found += usize::from(up != rising);
                rising = up;
                prev = x;
            }
        } else {
            for (offset, &x) in block.iter().enumerate() {
                let up = x > prev;
                let down = x < prev;
                let turned = (rising & down) | (!rising & up);
                // Index of the previous sample, the candidate.
                found_at[found & (BLOCK - 1)] = base + offset - 1;
                found += usize::from(turned);
                rising = up | (rising & !down);
                prev = x;
            }
        }
        emit(&found_at[..found]);
        base += block.len();
    }
    emit(&[last]);
    Ok(())
}

fn checked<T>(result: Result<T, usize>, signal: &[f64]) -> Result<T, FatigueError> {
    result.map_err(|index| FatigueError::NonFiniteSample {
        index,
        value: signal[index],
    })
}

/// Rainflow-count `signal` (ASTM E1049-85), exact values.
///
/// Cycles come out in the order in which they close; the residue (for [`Residue::Half`]) comes
/// last, from the oldest point on. Ranges of 0 occur only for a constant signal (one half
/// cycle between the first and the last sample, as ASTM's "first and last points are
/// reversals" implies; none with [`Residue::Repeat`]).
///
/// With [`Residue::Repeat`] the reversals are rotated to start at the first occurrence of the
/// absolute maximum, the block is closed by that maximum again (the junction between the last
/// and the first sample is treated as the signal continues into the next block, so it may merge
/// or drop reversals), and counted by §5.4.5: all cycles are full and the residue is empty.
///
/// # Errors
/// [`FatigueError::NonFiniteSample`] naming the first NaN or infinite sample.
pub fn rainflow(signal: &[f64], residue: Residue) -> Result<Vec<Cycle>, FatigueError> {
    let mut out = Vec::new();
    rainflow_into(signal, residue, &mut out)?;
    Ok(out)
}

/// [`rainflow`] appending to `out`: reusing one buffer over many signals (e.g. every point
/// round a shaft section) saves the allocation and first-touch page faults of a fresh `Vec`.
///
/// # Errors
/// As [`rainflow`]; on error `out` holds what was appended before the offending sample.
pub fn rainflow_into(
    signal: &[f64],
    residue: Residue,
    out: &mut Vec<Cycle>,
) -> Result<(), FatigueError> {
    match residue {
        Residue::Half => rainflow_half(signal, out),
        Residue::Repeat => rainflow_repeat(signal, out),
    }
}

fn rainflow_half(signal: &[f64], out: &mut Vec<Cycle>) -> Result<(), FatigueError> {
    let mut counter = Counter::<true>::new();
    checked(
        for_each_reversal::<true>(signal, |indices| {
            for &index in indices {
                let value = signal[index];
                counter.push(Point { value, index }, out);
            }
        }),
        signal,
    )?;
    counter.finish_half(out);
    Ok(())
}

fn rainflow_repeat(signal: &[f64], out: &mut Vec<Cycle>) -> Result<(), FatigueError> {
    let mut indices = Vec::new();
    checked(
        for_each_reversal::<true>(signal, |found| indices.extend_from_slice(found)),
        signal,
    )?;
    if indices.len() < 2 {
        return Ok(());
    }
    let point = |index: usize| Point {
        value: signal[index],
        index,
    };
    // First occurrence of the absolute maximum (samples are finite: total order).
    let mut k = 0;
    for (i, &index) in indices.iter().enumerate() {
        if signal[index] > signal[indices[k]] {
            k = i;
        }
    }
    let start = point(indices[k]);
    let mut counter = Counter::<false>::new();
    counter.push(start, out);
    let mut filter = ReversalFilter::new(start);
    let rotated = indices[k + 1..]
        .iter()
        .chain(&indices[..k])
        .chain(std::iter::once(&start.index));
    for &index in rotated {
        if let Some(r) = filter.push(point(index)) {
            counter.push(r, out);
        }
    }
    // The closing maximum pairs off everything; only it remains (two equal points for a
    // constant signal).
    counter.push(filter.last(), out);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_found_across_blocks() {
        let mut s = vec![0.0; 3 * BLOCK];
        assert_eq!(for_each_reversal::<true>(&s, |_| {}), Ok(()));
        s[BLOCK + 500] = f64::NAN;
        s[BLOCK + 700] = f64::INFINITY;
        assert_eq!(for_each_reversal::<true>(&s, |_| {}), Err(BLOCK + 500));
        s[0] = f64::NEG_INFINITY;
        assert_eq!(for_each_reversal::<true>(&s, |_| {}), Err(0));
    }

    fn streaming_reversals(s: &[f64]) -> Vec<usize> {
        let Some(&value) = s.first() else {
            return Vec::new();
        };
        let mut expected = vec![0];
        let mut filter = ReversalFilter::new(Point { value, index: 0 });
        for (index, &value) in s.iter().enumerate().skip(1) {
            if let Some(p) = filter.push(Point { value, index }) {
                expected.push(p.index);
            }
        }
        if s.len() > 1 {
            expected.push(s.len() - 1);
        }
        expected
    }

    #[test]
    fn block_scan_agrees_with_streaming_filter() {
        // Longer than a block, with plateaus (runs of 5) across block boundaries.
        let s: Vec<f64> = (0..5000u32)
            .map(|i| f64::from((i / 5) * 7919 % 13 / 3))
            .collect();
        let expected = streaming_reversals(&s);
        assert!(expected.len() > 100);
        assert_eq!(reversals(&s), expected);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 64, failure_persistence: None, ..Default::default()
        })]
        #[test]
        fn block_scan_agrees_with_streaming_filter_on_random_signals(
            s in proptest::collection::vec(-3i8..=3, 0..3000),
            run in 1usize..8,
        ) {
            // Small integer values in runs: plateaus, also at the start and across blocks.
            let s: Vec<f64> = s.iter().flat_map(|&v| std::iter::repeat_n(f64::from(v), run)).collect();
            proptest::prop_assert_eq!(reversals(&s), streaming_reversals(&s));
        }

        #[test]
        fn block_scan_agrees_on_mostly_plateau_free_signals(
            s in proptest::collection::vec(-1.0e3..1.0e3f64, 0..5000),
            plateaus in proptest::collection::vec(0usize..5000, 0..3),
        ) {
            // Continuous values (the plateau-free fast path) with a few plateaus inserted, so
            // that both paths and the switches between them are exercised.
            let mut s = s;
            for &at in &plateaus {
                if at < s.len() {
                    let v = s[at];
                    s.insert(at, v);
                }
            }
            proptest::prop_assert_eq!(reversals(&s), streaming_reversals(&s));
        }
    }

    #[test]
    fn residue_text_round_trips() {
        for r in [Residue::Half, Residue::Repeat] {
            assert_eq!(r.to_string().parse::<Residue>(), Ok(r));
        }
        assert_eq!(" Repeat ".parse::<Residue>(), Ok(Residue::Repeat));
        assert!(matches!(
            "full".parse::<Residue>(),
            Err(FatigueError::UnknownResidue { .. })
        ));
    }

    #[test]
    fn reversals_of_short_signals() {
        assert!(reversals(&[]).is_empty());
        assert_eq!(reversals(&[3.0]), vec![0]);
        assert_eq!(reversals(&[3.0, 3.0]), vec![0, 1]);
        assert_eq!(reversals(&[0.0, 1.0, 2.0]), vec![0, 2]);
        // Plateau at a peak: its last sample; plateau on a monotone run: nothing.
        assert_eq!(reversals(&[0.0, 2.0, 2.0, 2.0, 0.0]), vec![0, 3, 4]);
        assert_eq!(reversals(&[0.0, 1.0, 1.0, 2.0, 0.0]), vec![0, 3, 4]);
        // Plateau at the start stays at sample 0, plateau at the end at the last sample.
        assert_eq!(reversals(&[1.0, 1.0, 0.0, 0.0]), vec![0, 3]);
    }
}
