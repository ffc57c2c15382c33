//! `krossa shaft`: mantle loads → main-shaft stress, PSD and scalogram.

use crate::output::OutDir;
use crate::pipeline::{self, SpectralOptions};
use anyhow::Result;
use std::path::PathBuf;

/// Welch and wavelet options shared by `shaft`, `spectrum` and `chain`.
#[derive(Debug, Clone, clap::Args)]
pub struct SpectralArgs {
    /// Welch segment length (samples); ≥ 2048 resolves 4.83 Hz at 500 Hz.
    #[arg(long, default_value_t = 2048)]
    pub nperseg: usize,
    /// Welch overlap (samples); default nperseg / 2.
    #[arg(long)]
    pub noverlap: Option<usize>,
    /// PSD scaling.
    #[arg(long, value_enum, default_value = "density")]
    pub scaling: ScalingArg,
    /// Frequency to mark and look for (eccentric frequency), Hz.
    #[arg(long, default_value_t = 290.0 / 60.0, allow_negative_numbers = true)]
    pub eccentric_hz: f64,
}

/// PSD scaling as scipy names it.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ScalingArg {
    /// Power spectral density (unit²/Hz).
    Density,
    /// Power spectrum (unit²).
    Spectrum,
}

impl SpectralArgs {
    /// The pipeline options these arguments select.
    pub fn options(&self) -> Result<SpectralOptions> {
        if !(self.eccentric_hz.is_finite() && self.eccentric_hz > 0.0) {
            anyhow::bail!(
                "--eccentric-hz: expected a positive frequency, got {}",
                self.eccentric_hz
            );
        }
        let mut o = SpectralOptions::default();
        o.welch.nperseg = self.nperseg;
        o.welch.noverlap = self.noverlap;
        o.welch.scaling = match self.scaling {
            ScalingArg::Density => krossa_loads::Scaling::Density,
            ScalingArg::Spectrum => krossa_loads::Scaling::Spectrum,
        };
        o.mark_hz = self.eccentric_hz;
        Ok(o)
    }
}

/// Arguments of `krossa shaft`.
#[derive(Debug, Clone, clap::Args)]
pub struct ShaftArgs {
    /// Mantle-load CSV: time_s,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm (moments about the pivot).
    #[arg(long)]
    pub loads: PathBuf,
    /// Shaft model TOML (default: the built-in Hydrocone shaft; see `krossa example shaft`).
    #[arg(long)]
    pub shaft: Option<PathBuf>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Spectral options.
    #[command(flatten)]
    pub spectral: SpectralArgs,
}

/// Runs `krossa shaft`.
pub fn run(args: &ShaftArgs) -> Result<()> {
    let opts = args.spectral.options()?;
    let shaft = match &args.shaft {
        Some(p) => pipeline::read_shaft(p)?,
        None => krossa_loads::ShaftModel::default_hydrocone(),
    };
    let record = pipeline::read_loads(&args.loads)?;
    let result = pipeline::shaft_stage(&record, &shaft, &opts)?;
    let mut out = OutDir::new(&args.out)?;
    let label = args
        .loads
        .file_stem()
        .map_or("loads".into(), |s| s.to_string_lossy().into_owned());
    pipeline::write_shaft(&mut out, &result, &opts, &label)?;
    out.add_json("shaft_summary.json", &result.summary)?;
    let files = out.commit()?;
    let s = &result.summary;
    println!(
        "{} samples at {} Hz; stress magnitude peak {:.1} MPa, mean {:.1} MPa",
        s.samples,
        s.rate_hz,
        s.max_normal_peak_pa * 1e-6,
        s.max_normal_mean_pa * 1e-6
    );
    if let (Some(f), Some(p)) = (s.psd_peak_near_eccentric_hz, s.psd_peak_prominence) {
        println!("PSD peak at {f:.3} Hz, {p:.1} x the median PSD level (1-50 Hz)");
    }
    println!("wrote {} files to {}", files.len(), args.out.display());
    Ok(())
}
