//! Rainflow counting: the ASTM E1049-85 examples, an independent reference (Python `rainflow`
//! 3.3.0), and property tests. Values are compared exactly: counting only pairs sample values,
//! so range |a − b| and mean ½(a + b) are bit-identical to any implementation that pairs the
//! same samples.

use krossa_fatigue::{Cycle, FatigueError, Residue, rainflow, reversals};
use proptest::prelude::*;
use std::collections::BTreeMap;

const ASTM: [f64; 9] = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0];

fn cy(range: f64, mean: f64, count: f64, start: usize, end: usize) -> Cycle {
    Cycle {
        range,
        mean,
        count,
        start,
        end,
    }
}

/// Total count per distinct range, sorted by range.
fn counts_by_range(cycles: &[Cycle]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut sorted = cycles.to_vec();
    sorted.sort_by(|a, b| a.range.total_cmp(&b.range));
    for c in sorted {
        match out.last_mut() {
            Some((r, n)) if *r == c.range => *n += c.count,
            _ => out.push((c.range, c.count)),
        }
    }
    out
}

#[test]
fn astm_example_half_cycles() {
    // ASTM E1049-85 Fig. 6 / Table 4 (three-point counting, §5.4.4).
    let cycles = rainflow(&ASTM, Residue::Half).unwrap();
    assert_eq!(
        counts_by_range(&cycles),
        vec![(3.0, 0.5), (4.0, 1.5), (6.0, 0.5), (8.0, 1.0), (9.0, 0.5)]
    );
    // Means and turning-point indices, in counting order.
    assert_eq!(
        cycles,
        vec![
            cy(3.0, -0.5, 0.5, 0, 1),
            cy(4.0, -1.0, 0.5, 1, 2),
            cy(4.0, 1.0, 1.0, 4, 5),
            cy(8.0, 1.0, 0.5, 2, 3),
            cy(9.0, 0.5, 0.5, 3, 6),
            cy(8.0, 0.0, 0.5, 6, 7),
            cy(6.0, 1.0, 0.5, 7, 8),
        ]
    );
}

#[test]
fn astm_example_repeating_block() {
    // ASTM E1049-85 §5.4.5 (Fig. 7): the same history as a repeating block → 3, 4, 7, 9, one
    // cycle each. The block starts at the maximum 5 (sample 3); the end −2 (sample 8) and the
    // start −2 (sample 0) form one plateau, whose reversal is its last sample, 0.
    let cycles = rainflow(&ASTM, Residue::Repeat).unwrap();
    assert_eq!(
        cycles,
        vec![
            cy(4.0, 1.0, 1.0, 4, 5),
            cy(3.0, -0.5, 1.0, 0, 1),
            cy(7.0, 0.5, 1.0, 7, 2),
            cy(9.0, 0.5, 1.0, 3, 6),
        ]
    );
}

#[test]
fn reversals_of_astm_example_with_non_reversals_added() {
    // Monotone points and plateaus added to the ASTM history; reversals at the plateau ends.
    let s = [
        -2.0, 0.0, 1.0, 1.0, -3.0, 5.0, 5.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0,
    ];
    assert_eq!(reversals(&s), vec![0, 3, 4, 7, 8, 9, 10, 11, 12]);
    assert_eq!(reversals(&ASTM), (0..9).collect::<Vec<_>>());
}

#[test]
fn degenerate_signals() {
    assert!(rainflow(&[], Residue::Half).unwrap().is_empty());
    assert!(rainflow(&[1.0], Residue::Half).unwrap().is_empty());
    assert!(rainflow(&[1.0], Residue::Repeat).unwrap().is_empty());
    // Constant: first and last samples are the reversals, one zero half cycle; a repeating
    // constant block has no cycles.
    assert_eq!(
        rainflow(&[2.0; 4], Residue::Half).unwrap(),
        vec![cy(0.0, 2.0, 0.5, 0, 3)]
    );
    assert!(rainflow(&[2.0; 4], Residue::Repeat).unwrap().is_empty());
    // A single ramp: one half cycle; repeated, one full cycle (the ramp and the jump back).
    assert_eq!(
        rainflow(&[0.0, 1.0, 2.0], Residue::Half).unwrap(),
        vec![cy(2.0, 1.0, 0.5, 0, 2)]
    );
    assert_eq!(
        rainflow(&[0.0, 1.0, 2.0], Residue::Repeat).unwrap(),
        vec![cy(2.0, 1.0, 1.0, 2, 0)]
    );
}

#[test]
fn non_finite_sample_is_rejected_with_its_index() {
    let mut s = vec![0.0, 1.0, -1.0, 2.0];
    s[2] = f64::NAN;
    for residue in [Residue::Half, Residue::Repeat] {
        match rainflow(&s, residue) {
            Err(FatigueError::NonFiniteSample { index: 2, value }) => assert!(value.is_nan()),
            other => panic!("expected NonFiniteSample at 2, got {other:?}"),
        }
    }
    s[2] = 0.5;
    s[3] = f64::NEG_INFINITY;
    let err = rainflow(&s, Residue::Half).unwrap_err();
    assert_eq!(
        err,
        FatigueError::NonFiniteSample {
            index: 3,
            value: f64::NEG_INFINITY
        }
    );
    assert!(err.to_string().contains("sample 3"));
}

// ---------------------------------------------------------------------------------------------
// Reference: Python `rainflow` 3.3.0 `extract_cycles` (see tests/data/make_rainflow_reference.py).

fn read_column_file(path: &str) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    text.lines()
        .skip(1)
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn reference_case(name: &str) -> (Vec<f64>, Vec<Cycle>) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");
    let signal = read_column_file(&format!("{dir}/{name}_signal.csv"))
        .iter()
        .map(|row| row[0].parse().unwrap())
        .collect();
    let cycles = read_column_file(&format!("{dir}/{name}_cycles.csv"))
        .iter()
        .map(|r| {
            cy(
                r[0].parse().unwrap(),
                r[1].parse().unwrap(),
                r[2].parse().unwrap(),
                r[3].parse().unwrap(),
                r[4].parse().unwrap(),
            )
        })
        .collect();
    (signal, cycles)
}

#[test]
fn matches_python_rainflow_on_float_random_walk() {
    let (signal, expected) = reference_case("float_walk_sine");
    assert!(expected.len() > 200);
    assert_eq!(rainflow(&signal, Residue::Half).unwrap(), expected);
}

#[test]
fn matches_python_rainflow_on_integer_walk_with_plateaus_and_ties() {
    let (signal, expected) = reference_case("integer_walk");
    assert!(signal.windows(2).filter(|w| w[0] == w[1]).count() > 100);
    assert!(expected.len() > 100);
    assert_eq!(rainflow(&signal, Residue::Half).unwrap(), expected);
}

// ---------------------------------------------------------------------------------------------
// Properties.

/// Signals of continuous values.
fn float_signal() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-1.0e3..1.0e3f64, 2..200)
}

/// Integer-valued signals: plateaus and exactly equal ranges (ties) are common.
fn integer_signal() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec((-6i32..=6).prop_map(f64::from), 2..200)
}

fn any_signal() -> impl Strategy<Value = Vec<f64>> {
    prop_oneof![float_signal(), integer_signal()]
}

/// (range, mean, count) in counting order: what must survive edits that move indices.
fn values(cycles: &[Cycle]) -> Vec<(f64, f64, f64)> {
    cycles.iter().map(|c| (c.range, c.mean, c.count)).collect()
}

fn sorted_range_mean(cycles: &[Cycle]) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = cycles.iter().map(|c| (c.range, c.mean)).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    v
}

fn max_minus_min(s: &[f64]) -> f64 {
    let max = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = s.iter().copied().fold(f64::INFINITY, f64::min);
    max - min
}

fn total_variation(s: &[f64]) -> f64 {
    s.windows(2).map(|w| (w[1] - w[0]).abs()).sum()
}

/// Inserts, after sample `i` for each selected `i`, either a copy of it (a plateau) or a point
/// strictly between it and its successor (a point on a monotone segment; several are inserted
/// in monotone order).
fn with_non_reversals(s: &[f64], picks: &[(usize, bool, f64)]) -> Vec<f64> {
    let mut out = Vec::with_capacity(s.len() + picks.len());
    for (i, &x) in s.iter().enumerate() {
        out.push(x);
        let here = picks.iter().filter(|p| p.0 % s.len() == i);
        let duplicates = here.clone().filter(|p| p.1 || i + 1 == s.len()).count();
        out.extend(std::iter::repeat_n(x, duplicates));
        if i + 1 == s.len() {
            continue;
        }
        let next = s[i + 1];
        let mut fractions: Vec<f64> = here.filter(|p| !p.1).map(|p| p.2).collect();
        fractions.sort_by(f64::total_cmp);
        for t in fractions {
            let between = x + t * (next - x);
            let previous = *out.last().unwrap_or(&x);
            let monotone = (previous <= between && between < next && x < next)
                || (previous >= between && between > next && x > next);
            if monotone {
                out.push(between);
            }
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn largest_range_is_max_minus_min(s in any_signal()) {
        for residue in [Residue::Half, Residue::Repeat] {
            let cycles = rainflow(&s, residue).unwrap();
            let largest = cycles.iter().map(|c| c.range).fold(0.0, f64::max);
            prop_assert_eq!(largest, max_minus_min(&s));
        }
    }

    #[test]
    fn non_reversal_points_change_nothing(
        s in any_signal(),
        picks in prop::collection::vec((0usize..1000, any::<bool>(), 0.01..0.99f64), 0..40),
    ) {
        let edited = with_non_reversals(&s, &picks);
        for residue in [Residue::Half, Residue::Repeat] {
            let a = rainflow(&s, residue).unwrap();
            let b = rainflow(&edited, residue).unwrap();
            prop_assert_eq!(values(&a), values(&b));
        }
    }

    #[test]
    fn scaling_scales_ranges(s in float_signal(), c in 0.01..100.0f64, k in -20i32..20) {
        // Powers of two scale exactly: identical cycle structure, bit-exact values.
        let p = 2f64.powi(k);
        let a = rainflow(&s, Residue::Half).unwrap();
        let b = rainflow(&s.iter().map(|x| p * x).collect::<Vec<_>>(), Residue::Half).unwrap();
        prop_assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            prop_assert_eq!((p * x.range, p * x.mean, x.count, x.start, x.end),
                            (y.range, y.mean, y.count, y.start, y.end));
        }
        // Any c > 0: same structure on continuous values (ties have probability ~0), ranges
        // scaled to within a few rounding errors of the signal's magnitude.
        let b = rainflow(&s.iter().map(|x| c * x).collect::<Vec<_>>(), Residue::Half).unwrap();
        prop_assert_eq!(a.len(), b.len());
        let tol = 1e-13 * c * max_minus_min(&s).max(1e-300) + 1e-12 * c * 1e3;
        for (x, y) in a.iter().zip(&b) {
            prop_assert!((c * x.range - y.range).abs() <= tol, "{} vs {}", c * x.range, y.range);
            prop_assert_eq!((x.count, x.start, x.end), (y.count, y.start, y.end));
        }
    }

    #[test]
    fn negation_mirrors_means(s in any_signal()) {
        let a = rainflow(&s, Residue::Half).unwrap();
        let b = rainflow(&s.iter().map(|x| -x).collect::<Vec<_>>(), Residue::Half).unwrap();
        prop_assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            prop_assert_eq!((x.range, -x.mean, x.count, x.start, x.end),
                            (y.range, y.mean, y.count, y.start, y.end));
        }
    }

    #[test]
    fn half_counting_conserves_excursions(s in any_signal()) {
        // Every excursion between consecutive reversals is counted once: a half cycle is one
        // excursion, a full cycle two. Hence Σ 2·count = reversals − 1 exactly, and
        // Σ 2·count·range = total variation (to summation rounding).
        let cycles = rainflow(&s, Residue::Half).unwrap();
        let excursions: f64 = cycles.iter().map(|c| 2.0 * c.count).sum();
        prop_assert_eq!(excursions, (reversals(&s).len() - 1) as f64);
        let tv = total_variation(&s);
        let counted: f64 = cycles.iter().map(|c| 2.0 * c.count * c.range).sum();
        prop_assert!((counted - tv).abs() <= 1e-12 * tv.max(1.0), "{counted} vs {tv}");
    }

    #[test]
    fn repeat_closes_everything(s in any_signal()) {
        // Closed history: all cycles full, and their ranges add up to half the total variation
        // of one period (the junction from the last to the first sample included).
        let cycles = rainflow(&s, Residue::Repeat).unwrap();
        prop_assert!(cycles.iter().all(|c| c.count == 1.0));
        let tv = total_variation(&s) + (s[0] - s[s.len() - 1]).abs();
        let counted: f64 = cycles.iter().map(|c| 2.0 * c.range).sum();
        prop_assert!((counted - tv).abs() <= 1e-12 * tv.max(1.0), "{counted} vs {tv}");
    }

    #[test]
    fn repeat_is_invariant_under_rotation_of_the_block(s in any_signal(), shift in 0usize..1000) {
        let shift = shift % s.len();
        let mut rotated = s[shift..].to_vec();
        rotated.extend_from_slice(&s[..shift]);
        let a = rainflow(&s, Residue::Repeat).unwrap();
        let b = rainflow(&rotated, Residue::Repeat).unwrap();
        prop_assert_eq!(sorted_range_mean(&a), sorted_range_mean(&b));
    }

    #[test]
    fn cycles_pair_reversals(s in any_signal()) {
        let rev = reversals(&s);
        prop_assert_eq!(rev[0], 0);
        prop_assert_eq!(*rev.last().unwrap(), s.len() - 1);
        for c in rainflow(&s, Residue::Half).unwrap() {
            prop_assert!(c.start < c.end);
            prop_assert!(rev.binary_search(&c.start).is_ok() && rev.binary_search(&c.end).is_ok());
            prop_assert_eq!(c.range, (s[c.start] - s[c.end]).abs());
            prop_assert_eq!(c.mean, 0.5 * (s[c.start] + s[c.end]));
        }
    }

    #[test]
    fn reversals_alternate(s in any_signal()) {
        let rev = reversals(&s);
        let vals: Vec<f64> = rev.iter().map(|&i| s[i]).collect();
        if vals.len() > 2 || vals.first() != vals.last() {
            for w in vals.windows(3) {
                prop_assert!((w[1] - w[0]) * (w[2] - w[1]) < 0.0, "{:?}", w);
            }
            for w in vals.windows(2) {
                prop_assert!(w[0] != w[1]);
            }
        }
    }
}

/// Cycle counts per exact (range, mean) of half-mode counting of `s` repeated `k` times.
fn counts_of_repeats(s: &[f64], k: usize) -> BTreeMap<(u64, u64), f64> {
    let repeated: Vec<f64> = (0..k).flat_map(|_| s.iter().copied()).collect();
    let mut counts = BTreeMap::new();
    for c in rainflow(&repeated, Residue::Half).unwrap() {
        // + 0.0 folds −0.0 into +0.0.
        *counts
            .entry((c.range.to_bits(), (c.mean + 0.0).to_bits()))
            .or_insert(0.0) += c.count;
    }
    counts
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn repeat_equals_one_more_block_of_plain_counting(s in any_signal()) {
        // Independent of the rotation: counting the record three times over, with ASTM half
        // cycles, adds to the count of twice over exactly one period of the repeating history.
        let three = counts_of_repeats(&s, 3);
        let mut extra = counts_of_repeats(&s, 2);
        for count in extra.values_mut() {
            *count = -*count;
        }
        for (key, count) in three {
            *extra.entry(key).or_insert(0.0) += count;
        }
        extra.retain(|key, count| *count != 0.0 && f64::from_bits(key.0) > 0.0);
        let mut expected = BTreeMap::new();
        for c in rainflow(&s, Residue::Repeat).unwrap() {
            if c.range > 0.0 {
                *expected.entry((c.range.to_bits(), (c.mean + 0.0).to_bits())).or_insert(0.0) += 1.0;
            }
        }
        prop_assert_eq!(extra, expected);
    }
}
