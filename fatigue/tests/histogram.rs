//! Range histograms and rainflow matrices. Counts are sums of 0.5 and 1.0, exact in f64.

use krossa_fatigue::{
    Bins, Cycle, FatigueError, Residue, exceedance_spectrum, rainflow, rainflow_matrix,
    range_histogram,
};

const ASTM: [f64; 9] = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0];

#[test]
fn astm_histogram_with_explicit_edges() {
    let cycles = rainflow(&ASTM, Residue::Half).unwrap();
    // Ranges 3: 0.5, 4: 1.5, 6: 0.5, 8: 1.0, 9: 0.5; 9 is the closed last edge.
    let h = range_histogram(&cycles, &Bins::Edges(vec![0.0, 3.5, 5.0, 8.0, 9.0])).unwrap();
    assert_eq!(h.edges, vec![0.0, 3.5, 5.0, 8.0, 9.0]);
    assert_eq!(h.counts, vec![0.5, 1.5, 0.5, 1.5]);
}

#[test]
fn astm_histogram_with_width() {
    let cycles = rainflow(&ASTM, Residue::Half).unwrap();
    let h = range_histogram(&cycles, &Bins::Width(2.0)).unwrap();
    // Edges at multiples of 2 from 0, the last one above the largest range 9.
    assert_eq!(h.edges, vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
    assert_eq!(h.counts, vec![0.0, 0.5, 1.5, 0.5, 1.5]);
    let total: f64 = cycles.iter().map(|c| c.count).sum();
    assert_eq!(h.counts.iter().sum::<f64>(), total);
}

#[test]
fn astm_rainflow_matrix() {
    let cycles = rainflow(&ASTM, Residue::Repeat).unwrap();
    // Repeat: (4, 1.0), (3, −0.5), (7, 0.5), (9, 0.5).
    let m = rainflow_matrix(&cycles, &Bins::Width(5.0), &Bins::Width(1.0)).unwrap();
    assert_eq!(m.range_edges, vec![0.0, 5.0, 10.0]);
    assert_eq!(m.mean_edges, vec![-1.0, 0.0, 1.0, 2.0]);
    assert_eq!(m.counts, vec![vec![1.0, 0.0, 1.0], vec![0.0, 2.0, 0.0]]);
}

#[test]
fn empty_cycles_give_one_empty_bin() {
    let h = range_histogram(&[], &Bins::Width(10.0)).unwrap();
    assert_eq!((h.edges, h.counts), (vec![0.0, 10.0], vec![0.0]));
}

#[test]
fn bad_bins_are_rejected() {
    let c = [Cycle {
        range: 5.0,
        mean: 1.0,
        count: 1.0,
        start: 0,
        end: 1,
    }];
    for bins in [
        Bins::Width(0.0),
        Bins::Width(-1.0),
        Bins::Width(f64::NAN),
        Bins::Edges(vec![]),
        Bins::Edges(vec![1.0]),
        Bins::Edges(vec![0.0, 2.0, 2.0]),
        Bins::Edges(vec![0.0, f64::INFINITY]),
    ] {
        assert!(
            matches!(
                range_histogram(&c, &bins),
                Err(FatigueError::InvalidBins { .. })
            ),
            "{bins:?}"
        );
    }
    assert_eq!(
        range_histogram(&c, &Bins::Edges(vec![0.0, 4.0])),
        Err(FatigueError::OutsideBins {
            quantity: "range",
            value: 5.0,
            low: 0.0,
            high: 4.0
        })
    );
    assert!(matches!(
        rainflow_matrix(&c, &Bins::Width(1.0), &Bins::Edges(vec![2.0, 3.0])),
        Err(FatigueError::OutsideBins {
            quantity: "mean",
            ..
        })
    ));
    assert!(matches!(
        range_histogram(&c, &Bins::Width(1e-12)),
        Err(FatigueError::TooManyBins { .. })
    ));
    // 5e5 range bins × 1e5 mean bins: each axis allowed, the matrix too large.
    let spread = [c[0], Cycle { mean: 2.0, ..c[0] }];
    assert!(matches!(
        rainflow_matrix(&spread, &Bins::Width(1e-5), &Bins::Width(1e-5)),
        Err(FatigueError::TooManyBins { .. })
    ));
}

#[test]
fn astm_exceedance_spectrum() {
    let cycles = rainflow(&ASTM, Residue::Half).unwrap();
    // Ranges 9: 0.5, 8: 1.0, 6: 0.5, 4: 1.5, 3: 0.5 → cumulative 0.5, 1.5, 2, 3.5, 4; ×2.
    assert_eq!(
        exceedance_spectrum(&cycles, 2.0).unwrap(),
        vec![(1.0, 9.0), (3.0, 8.0), (4.0, 6.0), (7.0, 4.0), (8.0, 3.0)]
    );
    assert!(exceedance_spectrum(&cycles, 0.0).is_err());
    assert!(exceedance_spectrum(&[], 1.0).unwrap().is_empty());
}
