//! Welch PSD against `scipy.signal.welch` (reference data made by
//! `tests/data/make_reference.py`, committed next to it).

use krossa_loads::{Scaling, WelchParams, welch};
use serde::Deserialize;
use std::collections::HashMap;

#[derive(Deserialize)]
struct Reference {
    scipy: String,
    signals: HashMap<String, Vec<f64>>,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    name: String,
    signal: String,
    fs_hz: f64,
    nperseg: usize,
    noverlap: Option<usize>,
    scaling: String,
    frequency_hz: Vec<f64>,
    value: Vec<f64>,
}

/// Relative tolerance the issue asks for. The FFTs differ (rustfft vs
/// pocketfft) only in rounding, ~1e-15 relative on these noisy signals whose
/// every bin is far above rounding level.
const RELATIVE: f64 = 1e-9;

#[test]
fn welch_matches_scipy_on_every_reference_case() {
    let text = include_str!("data/welch_reference.json");
    let reference: Reference = serde_json::from_str(text).expect("reference JSON parses");
    assert!(!reference.scipy.is_empty());
    assert_eq!(reference.cases.len(), 8, "all reference cases present");
    for case in &reference.cases {
        let signal = &reference.signals[&case.signal];
        let params = WelchParams {
            nperseg: case.nperseg,
            noverlap: case.noverlap,
            scaling: match case.scaling.as_str() {
                "density" => Scaling::Density,
                "spectrum" => Scaling::Spectrum,
                other => panic!("unknown scaling {other}"),
            },
        };
        let psd = welch(signal, case.fs_hz, &params).expect("welch runs");
        assert_eq!(
            psd.frequency_hz.len(),
            case.frequency_hz.len(),
            "{}: bin count",
            case.name
        );
        for (k, (&ours, &theirs)) in psd.frequency_hz.iter().zip(&case.frequency_hz).enumerate() {
            assert!(
                (ours - theirs).abs() <= RELATIVE * theirs.abs().max(1e-300),
                "{}: frequency bin {k}: {ours} vs scipy {theirs}",
                case.name
            );
        }
        for (k, (&ours, &theirs)) in psd.value.iter().zip(&case.value).enumerate() {
            assert!(
                (ours - theirs).abs() <= RELATIVE * theirs.abs(),
                "{}: value bin {k}: {ours} vs scipy {theirs} (rel {:e})",
                case.name,
                (ours - theirs).abs() / theirs.abs()
            );
        }
    }
}
