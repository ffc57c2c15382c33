//! The scalogram against PyWavelets' `cwt` with the same cmor(B, C) wavelet
//! (reference made by `tests/data/make_reference.py`). This pins the wavelet
//! definition (ψ = (πB)^(−1/2) e^(2πiCt) e^(−t²/B)) and f = C/(s·dt): a
//! different bandwidth or centre convention would miss by far more than the
//! tolerance off the ridges.

use krossa_loads::{MorletParams, cwt_morlet};
use serde::Deserialize;
use std::f64::consts::TAU;

#[derive(Deserialize)]
struct Reference {
    dt_s: f64,
    samples: usize,
    bandwidth: f64,
    center: f64,
    frequencies_hz: Vec<f64>,
    sample_indices: Vec<usize>,
    magnitude_over_sqrt_scale: Vec<Vec<f64>>,
}

#[test]
fn scalogram_matches_pywt_divided_by_the_square_root_of_the_scale() {
    let reference: Reference =
        serde_json::from_str(include_str!("data/cwt_pywt_reference.json")).unwrap();
    let x: Vec<f64> = (0..reference.samples)
        .map(|j| {
            let t = j as f64 * reference.dt_s;
            2.0 * (TAU * 4.83 * t).cos() + (TAU * 17.0 * t).sin()
        })
        .collect();
    let wavelet = MorletParams {
        bandwidth: reference.bandwidth,
        center: reference.center,
    };
    let sc = cwt_morlet(&x, reference.dt_s, &reference.frequencies_hz, &wavelet).unwrap();
    // pywt samples the wavelet through its integral on a 1024-point grid, an
    // error of < 0.5 % of the local value where the response is not tiny:
    // tolerance 1 % of the value plus 1e-3 (0.1 % of the larger tone's A/2).
    for (i, row) in reference.magnitude_over_sqrt_scale.iter().enumerate() {
        for (&j, &theirs) in reference.sample_indices.iter().zip(row) {
            let ours = sc.magnitude[i][j];
            assert!(
                (ours - theirs).abs() <= 0.01 * theirs + 1e-3,
                "{} Hz, sample {j}: ours {ours}, pywt/√s {theirs}",
                reference.frequencies_hz[i]
            );
        }
    }
}
