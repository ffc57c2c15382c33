//! # krossa-loads: mantle loads → main-shaft stress → spectra
//!
//! This crate owns the step from the mantle force and moment about the pivot
//! (sampled by a DEM code, ours or another, or measured) to the stress
//! signals of the main shaft, and their spectra: the counterparts of the
//! paper's Figures 9 (stress against time, power spectrum) and 10 (scalogram).
//! It knows nothing of DEM and nothing of fatigue: time series in, time
//! series and spectra out.
//!
//! ## Pipeline
//!
//! 1. [`LoadSeries`]: time, mantle force **F** and moment **M** about the pivot.
//!    The load record is its text form, one CSV format for the crusher that
//!    writes it and the shaft chain that reads it: `#` comment lines, the
//!    header [`LOAD_COLUMNS`] (`time_s,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm`,
//!    any order, other columns ignored), uniformly sampled rows;
//!    [`LoadSeries::from_csv_str`] reads it with errors naming the line and
//!    column, [`LoadSeries::to_csv_string`] writes it so that it reads back
//!    bit for bit (format and errors in the [`record`] module docs).
//! 2. [`ShaftModel`]: the shaft as a beam on the crusher axis, radial support
//!    at the spider bushing (top), radial support at the eccentric bushing and
//!    the axial step bearing (bottom). [`reactions`] by statics, then the cut
//!    at the section under the mantle seating: [`section_forces`] gives the
//!    axial force N, shear V, bending moment M_b = (M_x, M_y), torque T.
//! 3. [`shaft_stress`]: at K points round the circumference (default 36),
//!    σ(θ, t) = N/A + (M_x sin θ − M_y cos θ)/W, τ = T/W_p, with
//!    W = π(D⁴ − d⁴)/(32D), W_p = 2W; the largest σ over θ (the paper's
//!    "stress magnitude"), N/A + |M_b|/W, and the von Mises stress.
//! 4. [`welch`]: Welch PSD as `scipy.signal.welch` computes it (Hann window,
//!    constant detrend, one-sided, density or spectrum scaling).
//! 5. [`cwt_morlet`]: CWT scalogram with cmor(B, C), L1 normalisation
//!    (|W| = A/2 on the ridge of a sine of amplitude A), f = C/(s·dt), cone
//!    of influence, through rustfft.
//! 6. [`peak_near`]: the strongest peak near a given frequency (the eccentric
//!    frequency, 4.83 Hz at 290 rpm).
//!
//! Sign conventions and the statics are written out in the [`shaft`] module
//! docs. A beam finite-element model (faer, several supports, stepped
//! diameter) is out of scope for now: two supports make the shaft statically
//! determinate.
//!
//! **Invariant:** SI units throughout (s, N, N·m, m, Pa, Hz); every input is
//! checked and errors name the sample index, key or parameter; nothing panics
//! on user input, prints or exits.
//!
//! **Invariant:** the mantle load acts above the analysed section: the
//! section forces come from the supports below the cut alone.
//!
//! **Invariant:** [`welch`] matches `scipy.signal.welch` (same parameters) to
//! 1e-9 relative, pinned by committed reference data
//! (`tests/data/make_reference.py`); [`cwt_morlet`] matches PyWavelets'
//! `cwt` with the same `cmor(B, C)` divided by √(scale in samples) (pywt's
//! L2-like normalisation) to 1 %, pywt's own discretisation error.

mod cwt;
mod error;
mod peak;
pub mod record;
mod series;
pub mod shaft;
mod welch;

pub use cwt::{MorletParams, Scalogram, cwt_morlet, log_frequencies};
pub use error::LoadsError;
pub use peak::{Peak, peak_near};
pub use record::LOAD_COLUMNS;
pub use series::{LoadSeries, SAMPLE_INTERVAL_TOLERANCE};
pub use shaft::{
    DEFAULT_POINTS, MAX_POINTS, Reactions, SectionForces, SectionResultant, ShaftModel,
    StressSeries, reactions, section_forces, section_resultant, shaft_stress,
};
pub use welch::{DEFAULT_NPERSEG, Psd, Scaling, WelchParams, hann_periodic, welch};
