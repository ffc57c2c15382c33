//! Welch power spectral density, the way `scipy.signal.welch` computes it.
//!
//! For a signal x of length n, segment length L (`nperseg`), overlap O
//! (`noverlap`, default ⌊L/2⌋) and step S = L − O:
//!
//! 1. if n < L, L is clipped to n (scipy warns and does the same), and the
//!    default overlap is taken from the clipped L;
//! 2. segments j = 0 … ⌊(n − O)/S⌋ − 1 start at jS (no padding, no boundary
//!    extension: scipy's `welch` defaults);
//! 3. each segment has its own mean removed (`detrend='constant'`), is
//!    multiplied by the periodic Hann window w_i = ½ − ½cos(2πi/L) and
//!    transformed by an L-point FFT (nfft = nperseg);
//! 4. P_k = |X_k|²·c, c = 1/(f_s Σw²) (`density`, unit²/Hz) or 1/(Σw)²
//!    (`spectrum`, unit²); bins 1 … L/2 − 1 (even L) or 1 … ⌊L/2⌋ (odd L)
//!    are doubled (one-sided);
//! 5. the segment spectra are averaged (mean); f_k = k f_s / L.
//!
//! **Invariant:** same parameters, same result as scipy to ~1e-12 relative
//! (pinned at 1e-9 by `tests/welch_scipy.rs` against committed references).

use rustfft::{FftPlanner, num_complex::Complex};

use crate::LoadsError;

/// PSD scaling, as scipy's `scaling` argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scaling {
    /// Power spectral density (unit²/Hz): ∫P df ≈ variance.
    #[default]
    Density,
    /// Power spectrum (unit²): a sine of amplitude A centred on a bin reads
    /// A²/2 in that bin (and A²/8 in each neighbour: the Hann window's leakage).
    Spectrum,
}

/// Welch parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WelchParams {
    /// Segment length (samples). Clipped to the signal length when longer.
    pub nperseg: usize,
    /// Overlap between segments (samples); `None` = ⌊nperseg/2⌋ (50 %).
    pub noverlap: Option<usize>,
    /// Density or spectrum scaling.
    pub scaling: Scaling,
}

/// Default segment length: at 500 Hz, 2048 samples give a bin of 0.244 Hz,
/// fine enough to resolve the 4.83 Hz eccentric frequency.
pub const DEFAULT_NPERSEG: usize = 2048;

impl Default for WelchParams {
    fn default() -> Self {
        Self {
            nperseg: DEFAULT_NPERSEG,
            noverlap: None,
            scaling: Scaling::Density,
        }
    }
}

/// A one-sided spectrum.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Psd {
    /// Bin frequencies k f_s / L, k = 0 … ⌊L/2⌋ (Hz).
    pub frequency_hz: Vec<f64>,
    /// PSD (unit²/Hz) or power spectrum (unit²) per bin.
    pub value: Vec<f64>,
}

impl Psd {
    /// Bin width f_s / L (Hz); 0 for fewer than two bins.
    pub fn resolution_hz(&self) -> f64 {
        match self.frequency_hz.as_slice() {
            [first, second, ..] => second - first,
            _ => 0.0,
        }
    }
}

/// The periodic Hann window of length `n` (scipy `get_window('hann', n)`).
pub fn hann_periodic(n: usize) -> Vec<f64> {
    let len = n as f64;
    (0..n)
        .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / len).cos())
        .collect()
}

/// Welch PSD of `signal` sampled at `fs_hz` (see the module docs).
///
/// Errors: fewer than 2 samples, a non-finite sample (named by index),
/// `fs_hz` not finite and positive, `nperseg < 2`, `noverlap ≥ nperseg`
/// (after clipping nperseg to the signal length).
pub fn welch(signal: &[f64], fs_hz: f64, params: &WelchParams) -> Result<Psd, LoadsError> {
    check_signal(signal)?;
    require_positive("fs_hz", fs_hz)?;
    if params.nperseg < 2 {
        return Err(LoadsError::InvalidParameter {
            name: "nperseg",
            expected: "at least 2".into(),
            found: params.nperseg.to_string(),
        });
    }
    let nperseg = params.nperseg.min(signal.len());
    let noverlap = params.noverlap.unwrap_or(nperseg / 2);
    if noverlap >= nperseg {
        return Err(LoadsError::InvalidParameter {
            name: "noverlap",
            expected: format!("less than nperseg ({nperseg}, after clipping to the signal length)"),
            found: noverlap.to_string(),
        });
    }
    let step = nperseg - noverlap;
    let segments = (signal.len() - noverlap) / step;

    let window = hann_periodic(nperseg);
    let scale = match params.scaling {
        Scaling::Density => 1.0 / (fs_hz * window.iter().map(|w| w * w).sum::<f64>()),
        Scaling::Spectrum => 1.0 / window.iter().sum::<f64>().powi(2),
    };

    let fft = FftPlanner::<f64>::new().plan_fft_forward(nperseg);
    let mut buffer = vec![Complex::new(0.0, 0.0); nperseg];
    let mut scratch = vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()];
    let bins = nperseg / 2 + 1;
    let mut sum = vec![0.0; bins];
    for j in 0..segments {
        let segment = &signal[j * step..j * step + nperseg];
        let mean = segment.iter().sum::<f64>() / nperseg as f64;
        for ((b, &x), &w) in buffer.iter_mut().zip(segment).zip(&window) {
            *b = Complex::new((x - mean) * w, 0.0);
        }
        fft.process_with_scratch(&mut buffer, &mut scratch);
        for (s, b) in sum.iter_mut().zip(&buffer) {
            *s += b.norm_sqr();
        }
    }

    let last_doubled = if nperseg.is_multiple_of(2) {
        bins - 1
    } else {
        bins
    };
    let value = sum
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let one_sided = if k >= 1 && k < last_doubled { 2.0 } else { 1.0 };
            s * scale * one_sided / segments as f64
        })
        .collect();
    let frequency_hz = (0..bins)
        .map(|k| k as f64 * fs_hz / nperseg as f64)
        .collect();
    Ok(Psd {
        frequency_hz,
        value,
    })
}

/// `value` must be finite and positive; the error names the parameter.
pub(crate) fn require_positive(name: &'static str, value: f64) -> Result<(), LoadsError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(LoadsError::InvalidParameter {
            name,
            expected: "a finite positive number".into(),
            found: value.to_string(),
        })
    }
}

/// At least two samples, all finite.
pub(crate) fn check_signal(signal: &[f64]) -> Result<(), LoadsError> {
    if signal.len() < 2 {
        return Err(LoadsError::TooFewSamples {
            what: "signal",
            found: signal.len(),
            required: 2,
        });
    }
    if let Some((index, &value)) = signal.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(LoadsError::NonFinite {
            column: "signal",
            index,
            value,
        });
    }
    Ok(())
}
