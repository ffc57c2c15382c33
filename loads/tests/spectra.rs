//! Welch PSD and Morlet scalogram: analytic properties.

use krossa_loads::{
    MorletParams, Scaling, WelchParams, cwt_morlet, hann_periodic, log_frequencies, peak_near,
    welch,
};
use std::f64::consts::{PI, TAU};

mod common;
use common::noise;

const FS_HZ: f64 = 500.0;
const ECCENTRIC_HZ: f64 = 4.83;

fn sine(amplitude: f64, frequency_hz: f64, seconds: f64) -> Vec<f64> {
    let n = (seconds * FS_HZ).round() as usize;
    (0..n)
        .map(|i| amplitude * (TAU * frequency_hz * i as f64 / FS_HZ).sin())
        .collect()
}

#[test]
fn psd_of_the_eccentric_sine_peaks_at_its_frequency() {
    let x = sine(50e6, ECCENTRIC_HZ, 12.0);
    let psd = welch(&x, FS_HZ, &WelchParams::default()).unwrap();
    let df = psd.resolution_hz();
    assert!((df - FS_HZ / 2048.0).abs() < 1e-12);
    let peak = peak_near(&psd.frequency_hz, &psd.value, ECCENTRIC_HZ, 1.0).unwrap();
    // The peak bin is the one nearest 4.83 Hz (bins 0.244 Hz wide).
    assert!(
        (peak.frequency_hz - ECCENTRIC_HZ).abs() <= df / 2.0,
        "{peak:?}"
    );
    // And it is the global maximum of the spectrum.
    let max = psd.value.iter().copied().fold(0.0, f64::max);
    assert_eq!(peak.value, max);
}

#[test]
fn spectrum_scaling_reads_half_the_squared_amplitude_at_a_bin_centre() {
    // A sine exactly on bin 40 of a 2048-point segment: the Hann window puts
    // A²/2 in bin 40 and A²/8 in bins 39 and 41 (exact up to rounding, since
    // the sine is periodic in every segment).
    let amplitude = 3.0;
    let f = 40.0 * FS_HZ / 2048.0;
    let x = sine(amplitude, f, 2048.0 * 4.0 / FS_HZ);
    let params = WelchParams {
        scaling: Scaling::Spectrum,
        ..WelchParams::default()
    };
    let psd = welch(&x, FS_HZ, &params).unwrap();
    let a2 = amplitude * amplitude;
    assert!((psd.value[40] - a2 / 2.0).abs() < 1e-9 * a2);
    assert!((psd.value[39] - a2 / 8.0).abs() < 1e-9 * a2);
    assert!((psd.value[41] - a2 / 8.0).abs() < 1e-9 * a2);
    assert!(psd.value[45] < 1e-12 * a2);
}

#[test]
fn parseval_exact_identity_for_the_windowed_segments() {
    // Σ_k P_k·Δf = mean over segments of Σ(w(x − x̄))²/Σw², exactly (the
    // one-sided doubling restores the full two-sided sum for a real signal).
    let x: Vec<f64> = noise(3000, 1).iter().map(|v| 2.0 + 0.5 * v).collect();
    for (nperseg, noverlap) in [(256, None), (255, Some(100)), (1000, Some(0))] {
        let psd = welch(
            &x,
            FS_HZ,
            &WelchParams {
                nperseg,
                noverlap,
                scaling: Scaling::Density,
            },
        )
        .unwrap();
        let integral: f64 = psd.value.iter().sum::<f64>() * FS_HZ / nperseg as f64;
        let w = hann_periodic(nperseg);
        let w2: f64 = w.iter().map(|v| v * v).sum();
        let step = nperseg - noverlap.unwrap_or(nperseg / 2);
        let segments = (x.len() - (nperseg - step)) / step;
        let mut expected = 0.0;
        for j in 0..segments {
            let seg = &x[j * step..j * step + nperseg];
            let mean = seg.iter().sum::<f64>() / nperseg as f64;
            expected += seg
                .iter()
                .zip(&w)
                .map(|(v, wi)| ((v - mean) * wi).powi(2))
                .sum::<f64>()
                / w2;
        }
        expected /= segments as f64;
        assert!(
            (integral - expected).abs() < 1e-12 * expected,
            "nperseg {nperseg}: {integral} vs {expected}"
        );
    }
}

#[test]
fn parseval_integral_of_the_psd_is_the_variance() {
    // White noise σ = 2 plus a sine of amplitude 3 and a mean of 10:
    // variance 4 + 9/2 = 8.5. With 2¹⁷ samples and nperseg 256 (~1000
    // segments) the estimate scatters by ~0.5 %; removing each segment's mean
    // biases it low by ~1/256 of the noise power. Tolerance 3 %.
    let n = 1 << 17;
    let x: Vec<f64> = noise(n, 42)
        .iter()
        .enumerate()
        .map(|(i, v)| 10.0 + 2.0 * v + 3.0 * (TAU * 37.3 * i as f64 / FS_HZ).sin())
        .collect();
    let psd = welch(
        &x,
        FS_HZ,
        &WelchParams {
            nperseg: 256,
            ..WelchParams::default()
        },
    )
    .unwrap();
    let integral: f64 = psd.value.iter().sum::<f64>() * psd.resolution_hz();
    assert!(
        (integral - 8.5).abs() < 0.03 * 8.5,
        "∫PSD df = {integral}, variance 8.5"
    );
}

#[test]
fn short_signal_clips_nperseg_like_scipy() {
    let x = noise(700, 3);
    let psd = welch(&x, FS_HZ, &WelchParams::default()).unwrap();
    assert_eq!(psd.frequency_hz.len(), 700 / 2 + 1);
}

fn scalogram_frequencies() -> Vec<f64> {
    log_frequencies(1.0, 20.0, 120)
}

#[test]
fn scalogram_ridge_of_the_eccentric_sine_is_at_its_frequency_with_half_the_amplitude() {
    let amplitude = 80e6;
    let x = sine(amplitude, ECCENTRIC_HZ, 12.0);
    let freqs = scalogram_frequencies();
    let wavelet = MorletParams::default();
    let sc = cwt_morlet(&x, 1.0 / FS_HZ, &freqs, &wavelet).unwrap();
    assert_eq!(sc.magnitude.len(), freqs.len());
    assert_eq!(sc.magnitude[0].len(), x.len());

    // Grid index nearest 4.83 Hz and the local step there.
    let nearest = (0..freqs.len())
        .min_by(|&a, &b| {
            (freqs[a] - ECCENTRIC_HZ)
                .abs()
                .total_cmp(&(freqs[b] - ECCENTRIC_HZ).abs())
        })
        .unwrap();
    let step = freqs[nearest + 1] - freqs[nearest];
    let mut checked = 0;
    for j in (0..x.len()).step_by(25) {
        let ridge = (0..freqs.len())
            .max_by(|&a, &b| sc.magnitude[a][j].total_cmp(&sc.magnitude[b][j]))
            .unwrap();
        if !sc.is_reliable(ridge, j) {
            continue;
        }
        checked += 1;
        assert!(
            (freqs[ridge] - ECCENTRIC_HZ).abs() <= step,
            "t = {} s: ridge at {} Hz",
            sc.time_s[j],
            freqs[ridge]
        );
        // Amplitude away from the edges: at distance d from an end, the zero
        // padding removes ½erfc(d/τ_e) of the wavelet's weight (8 % at the
        // cone's edge d = τ_e, 0.23 % at d = 2τ_e), so check at d ≥ 2τ_e.
        let t = sc.time_s[j];
        let edge_distance = t.min(sc.time_s[x.len() - 1] - t);
        if edge_distance < 2.0 * sc.coi_s[ridge] {
            continue;
        }
        // On the grid the ridge is at most half a log-step (1.3 %) off 4.83 Hz,
        // which costs exp(−π²BC²·0.013²) = 0.3 % of A/2: tolerance 1 %.
        let m = sc.magnitude[ridge][j];
        assert!(
            (m - amplitude / 2.0).abs() < 0.01 * amplitude / 2.0,
            "t = {t} s: |W| = {m}"
        );
    }
    assert!(checked > 200, "only {checked} reliable samples checked");
}

#[test]
fn scalogram_magnitude_follows_the_wavelet_spectrum_off_the_ridge() {
    // |W(f)| = (A/2)·exp(−π²BC²(f₀/f − 1)²) for a sine at f₀ (module docs),
    // in the middle of the record: tolerance 1e-6 relative to A/2.
    let amplitude = 1.0;
    let x = sine(amplitude, ECCENTRIC_HZ, 12.0);
    let freqs = [3.0, 4.0, 4.83, 5.5, 7.0];
    let wavelet = MorletParams {
        bandwidth: 2.0,
        center: 1.5,
    };
    let sc = cwt_morlet(&x, 1.0 / FS_HZ, &freqs, &wavelet).unwrap();
    let mid = x.len() / 2;
    for (i, &f) in freqs.iter().enumerate() {
        let ratio = ECCENTRIC_HZ / f - 1.0;
        let expected = 0.5
            * amplitude
            * (-PI * PI * wavelet.bandwidth * wavelet.center.powi(2) * ratio * ratio).exp();
        assert!(
            (sc.magnitude[i][mid] - expected).abs() < 1e-6,
            "{f} Hz: {} vs {expected}",
            sc.magnitude[i][mid]
        );
    }
}

#[test]
fn fft_scalogram_equals_the_direct_convolution_including_the_edges() {
    // W(s, τ) = (1/s) Σ x(t) ψ*((t − τ)/s) dt with the signal zero outside the
    // record: the padded FFT must reproduce it (no wrap-around) at the ends
    // too. Tolerance 1e-9 of the largest |W|.
    let dt = 1.0 / FS_HZ;
    let x: Vec<f64> = noise(1500, 9)
        .iter()
        .enumerate()
        .map(|(i, v)| v + 2.0 * (TAU * 3.0 * i as f64 * dt).cos())
        .collect();
    let wavelet = MorletParams::default();
    let freqs = [2.0, 6.0, 40.0];
    let sc = cwt_morlet(&x, dt, &freqs, &wavelet).unwrap();
    let (b, c) = (wavelet.bandwidth, wavelet.center);
    for (i, &f) in freqs.iter().enumerate() {
        let s = c / f;
        let peak = sc.magnitude[i].iter().copied().fold(0.0, f64::max);
        for &j in &[0usize, 1, 100, 750, 1400, 1499] {
            let tau = j as f64 * dt;
            let (mut re, mut im) = (0.0, 0.0);
            for (m, &xm) in x.iter().enumerate() {
                let u = (m as f64 * dt - tau) / s;
                let envelope = (PI * b).powf(-0.5) * (-u * u / b).exp();
                // ψ* = envelope · exp(−2πiCu)
                re += xm * envelope * (TAU * c * u).cos();
                im -= xm * envelope * (TAU * c * u).sin();
            }
            let direct = (re * re + im * im).sqrt() * dt / s;
            assert!(
                (sc.magnitude[i][j] - direct).abs() < 1e-9 * peak,
                "{f} Hz, sample {j}: fft {} vs direct {direct}",
                sc.magnitude[i][j]
            );
        }
    }
}

#[test]
fn cone_of_influence_is_the_e_folding_time() {
    let x = sine(1.0, ECCENTRIC_HZ, 4.0);
    let wavelet = MorletParams {
        bandwidth: 1.5,
        center: 1.0,
    };
    let freqs = [1.0, 5.0, 25.0];
    let sc = cwt_morlet(&x, 1.0 / FS_HZ, &freqs, &wavelet).unwrap();
    for (i, &f) in freqs.iter().enumerate() {
        assert!((sc.coi_s[i] - 1.5f64.sqrt() / f).abs() < 1e-12);
    }
    // 1 Hz: e-folding 1.22 s, so t = 1 s is affected and t = 2 s is not.
    assert!(!sc.is_reliable(0, 500));
    assert!(sc.is_reliable(0, 1000));
    let coi_f = sc.coi_min_frequency_hz();
    assert!(coi_f[0].is_infinite());
    // Sample 1000 is at t = 2.000 s, 1.998 s from the last sample (3.998 s).
    assert!((coi_f[1000] - 1.5f64.sqrt() / 1.998).abs() < 1e-9);
    assert!(!sc.is_reliable(9, 0));
}

#[test]
fn log_frequencies_are_geometric_and_inclusive() {
    let f = log_frequencies(0.5, 50.0, 5);
    assert_eq!(f.len(), 5);
    assert_eq!(f[0], 0.5);
    assert_eq!(f[4], 50.0);
    for w in f.windows(2) {
        assert!((w[1] / w[0] - 100f64.powf(0.25)).abs() < 1e-12);
    }
    assert_eq!(log_frequencies(2.0, 8.0, 1), vec![2.0]);
    assert!(log_frequencies(2.0, 8.0, 0).is_empty());
    assert!(log_frequencies(0.0, 8.0, 4).is_empty());
    assert!(log_frequencies(9.0, 8.0, 4).is_empty());
}

#[test]
fn peak_near_finds_the_strongest_local_maximum_in_the_window() {
    let f: Vec<f64> = (0..10).map(|i| i as f64).collect();
    let v = [5.0, 1.0, 3.0, 2.0, 4.0, 4.0, 1.0, 0.0, 6.0, 7.0];
    // Window 1..=6: local maxima at 2 (3.0) and 4 (4.0, first of a flat top).
    let p = peak_near(&f, &v, 3.5, 2.5).unwrap();
    assert_eq!((p.index, p.value, p.frequency_hz), (4, 4.0, 4.0));
    // The array's first sample counts when it is not below its neighbour.
    assert_eq!(peak_near(&f, &v, 0.0, 0.5).unwrap().index, 0);
    // A curve rising through the window (7 → 8 → 9) has no peak in 7..=8.
    assert!(peak_near(&f, &v, 7.5, 0.6).is_none());
    assert_eq!(peak_near(&f, &v, 9.0, 0.5).unwrap().index, 9);
    // Mismatched lengths, a NaN window or NaN values give no peak.
    assert!(peak_near(&f, &v[..5], 3.0, 1.0).is_none());
    assert!(peak_near(&f, &v, f64::NAN, 1.0).is_none());
    let nan = [f64::NAN; 10];
    assert!(peak_near(&f, &nan, 3.0, 5.0).is_none());
}
