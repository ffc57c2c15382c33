//! Continuous wavelet transform with the complex Morlet wavelet, through the FFT.
//!
//! The wavelet is PyWavelets' `cmor(B, C)`:
//! ψ(t) = (πB)^(−1/2) exp(2πiCt) exp(−t²/B), whose Fourier transform is
//! ψ̂(ω) = ∫ψ(t) e^(−iωt) dt = exp(−B(ω − 2πC)²/4) (peak 1 at ω = 2πC).
//!
//! With L1 normalisation the transform at scale s (seconds) is
//!
//! ```text
//! W(s, τ) = (1/s) ∫ x(t) ψ*((t − τ)/s) dt   ⇔   Ŵ(s, ω) = X(ω) ψ̂(sω)
//! ```
//!
//! so a sine A cos(2πf₀t) gives |W| = (A/2)·exp(−π²BC²(f₀/f − 1)²) at
//! f = C/s: **A/2 on the ridge**, whatever the frequency. A frequency f in Hz
//! is the scale s = C/f seconds, i.e. C/(f·dt) samples (f = C/(s·dt)).
//!
//! Computation: the signal is zero-padded (by 5 e-folding widths of the
//! widest wavelet, capped at 4n) to a power of two N, transformed once, and
//! for each frequency multiplied by ψ̂(sω_k) and inverse-transformed:
//! O(F·N log N) instead of the O(F·n²) of a direct convolution.
//!
//! Cone of influence (Torrence & Compo 1998): the e-folding time of the
//! wavelet power |ψ(t/s)|² ∝ exp(−2t²/(Bs²)) for a spike at an edge, i.e.
//! the time at which it has dropped by e⁻²: τ_e = s√B = √B·C/f. Values
//! closer than τ_e to either end of the record are affected by the zero
//! padding: for a steady signal the padding removes ½erfc(d/τ_e) of the
//! wavelet's weight at distance d from an end, 8 % at d = τ_e and 0.23 % at
//! d = 2τ_e. [`Scalogram::coi_s`] holds τ_e per frequency;
//! [`Scalogram::coi_min_frequency_hz`] gives, per time sample, the lowest
//! frequency that is clear of the edges.
//!
//! **Invariant:** `magnitude[i][j]` is |W| at `frequency_hz[i]` and
//! `time_s[j]`; frequencies keep the caller's order.

use rustfft::{FftPlanner, num_complex::Complex};

use crate::LoadsError;
use crate::welch::{check_signal, require_positive};

/// Parameters of the complex Morlet wavelet cmor(B, C).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MorletParams {
    /// Bandwidth B (dimensionless, in the wavelet's own time unit): larger B
    /// is a longer wavelet, finer in frequency and coarser in time.
    pub bandwidth: f64,
    /// Centre frequency C of the wavelet at scale 1.
    pub center: f64,
}

impl Default for MorletParams {
    /// `cmor1.5-1.0`, the common PyWavelets choice.
    fn default() -> Self {
        Self {
            bandwidth: 1.5,
            center: 1.0,
        }
    }
}

/// Number of e-folding widths (√B·s) of zero padding after the signal.
const PAD_EFOLDINGS: f64 = 5.0;
/// Spectrum factors exp(x) with x below this are taken as zero (e^−50 ≈ 2e−22).
const NEGLIGIBLE_EXPONENT: f64 = -50.0;

/// A scalogram: |W| over frequency and time.
#[derive(Debug, Clone, PartialEq)]
pub struct Scalogram {
    /// Sample times j·dt (s), starting at 0: add the record's start time if needed.
    pub time_s: Vec<f64>,
    /// Analysed frequencies (Hz), in the caller's order.
    pub frequency_hz: Vec<f64>,
    /// |W(f, t)|, `[frequency][time]`, in the signal's unit (L1 normalisation).
    pub magnitude: Vec<Vec<f64>>,
    /// Cone of influence: e-folding time √B·C/f per frequency (s). A value at
    /// time t is clear of the record's edges when both t − t₀ and t_end − t
    /// are at least `coi_s[i]`.
    pub coi_s: Vec<f64>,
    /// The wavelet used.
    pub wavelet: MorletParams,
}

impl Scalogram {
    /// `true` when `magnitude[frequency_index][time_index]` is clear of the
    /// edge effects (outside the cone of influence); `false` for indices out
    /// of range.
    pub fn is_reliable(&self, frequency_index: usize, time_index: usize) -> bool {
        let (Some(&coi), Some(&t), Some(&t0), Some(&t1)) = (
            self.coi_s.get(frequency_index),
            self.time_s.get(time_index),
            self.time_s.first(),
            self.time_s.last(),
        ) else {
            return false;
        };
        (t - t0).min(t1 - t) >= coi
    }

    /// Per time sample, the lowest frequency clear of the edges,
    /// √B·C / (distance to the nearer end) (Hz); infinite at the two ends.
    /// The curve of the cone of influence on a frequency–time plot.
    pub fn coi_min_frequency_hz(&self) -> Vec<f64> {
        let (Some(&t0), Some(&t1)) = (self.time_s.first(), self.time_s.last()) else {
            return Vec::new();
        };
        let efold_hz_s = self.wavelet.bandwidth.sqrt() * self.wavelet.center;
        self.time_s
            .iter()
            .map(|&t| efold_hz_s / (t - t0).min(t1 - t))
            .collect()
    }
}

/// `n` frequencies from `f_min` to `f_max` (both included), evenly spaced in
/// log f. Empty when `n == 0` or the bounds are not finite with
/// 0 < f_min ≤ f_max; `[f_min]` when `n == 1`.
pub fn log_frequencies(f_min: f64, f_max: f64, n: usize) -> Vec<f64> {
    if n == 0 || !(f_min.is_finite() && f_max.is_finite() && f_min > 0.0 && f_max >= f_min) {
        return Vec::new();
    }
    if n == 1 {
        return vec![f_min];
    }
    let ratio = (f_max / f_min).ln();
    let mut out: Vec<f64> = (0..n)
        .map(|i| f_min * (ratio * i as f64 / (n - 1) as f64).exp())
        .collect();
    out[n - 1] = f_max;
    out
}

/// CWT scalogram of `signal` (sample interval `dt_s`) at `frequencies_hz`
/// with cmor(B, C) and L1 normalisation (see the module docs).
///
/// Errors: fewer than 2 samples or a non-finite sample; `dt_s` not finite
/// and positive; B or C not finite and positive; no frequencies, or one
/// that is not finite, not positive, or above the Nyquist frequency 1/(2dt).
pub fn cwt_morlet(
    signal: &[f64],
    dt_s: f64,
    frequencies_hz: &[f64],
    params: &MorletParams,
) -> Result<Scalogram, LoadsError> {
    check_signal(signal)?;
    require_positive("dt_s", dt_s)?;
    require_positive("bandwidth", params.bandwidth)?;
    require_positive("center", params.center)?;
    if frequencies_hz.is_empty() {
        return Err(LoadsError::InvalidParameter {
            name: "frequencies_hz",
            expected: "at least one frequency".into(),
            found: "none".into(),
        });
    }
    let nyquist_hz = 0.5 / dt_s;
    if let Some(&bad) = frequencies_hz
        .iter()
        .find(|f| !(f.is_finite() && **f > 0.0 && **f <= nyquist_hz))
    {
        return Err(LoadsError::InvalidParameter {
            name: "frequencies_hz",
            expected: format!("frequencies in (0, {nyquist_hz}] Hz (the Nyquist frequency)"),
            found: bad.to_string(),
        });
    }

    let n = signal.len();
    let (bandwidth, center) = (params.bandwidth, params.center);
    let f_min = frequencies_hz.iter().copied().fold(f64::INFINITY, f64::min);
    let widest_efold_samples = bandwidth.sqrt() * center / (f_min * dt_s);
    let pad = (PAD_EFOLDINGS * widest_efold_samples)
        .ceil()
        .min(4.0 * n as f64) as usize;
    let len = (n + pad).next_power_of_two();

    let mut planner = FftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(len);
    let inverse = planner.plan_fft_inverse(len);
    let mut spectrum: Vec<Complex<f64>> = signal
        .iter()
        .map(|&x| Complex::new(x, 0.0))
        .chain(std::iter::repeat(Complex::new(0.0, 0.0)))
        .take(len)
        .collect();
    let mut scratch = vec![
        Complex::new(0.0, 0.0);
        forward
            .get_inplace_scratch_len()
            .max(inverse.get_inplace_scratch_len())
    ];
    forward.process_with_scratch(&mut spectrum, &mut scratch);

    // Angular frequency of bin k, negative above len/2.
    let d_omega = std::f64::consts::TAU / (len as f64 * dt_s);
    let omega: Vec<f64> = (0..len)
        .map(|k| {
            let signed = if k <= len / 2 {
                k as f64
            } else {
                k as f64 - len as f64
            };
            signed * d_omega
        })
        .collect();

    let two_pi_c = std::f64::consts::TAU * center;
    let inv_len = 1.0 / len as f64;
    let mut buffer = vec![Complex::new(0.0, 0.0); len];
    let mut magnitude = Vec::with_capacity(frequencies_hz.len());
    for &f in frequencies_hz {
        let scale_s = center / f;
        for ((b, &x), &w) in buffer.iter_mut().zip(&spectrum).zip(&omega) {
            let d = scale_s * w - two_pi_c;
            let exponent = -0.25 * bandwidth * d * d;
            *b = if exponent > NEGLIGIBLE_EXPONENT {
                x * (exponent.exp() * inv_len)
            } else {
                Complex::new(0.0, 0.0)
            };
        }
        inverse.process_with_scratch(&mut buffer, &mut scratch);
        magnitude.push(buffer[..n].iter().map(|c| c.norm()).collect());
    }

    Ok(Scalogram {
        time_s: (0..n).map(|j| j as f64 * dt_s).collect(),
        frequency_hz: frequencies_hz.to_vec(),
        magnitude,
        coi_s: frequencies_hz
            .iter()
            .map(|f| bandwidth.sqrt() * center / f)
            .collect(),
        wavelet: *params,
    })
}
