//! `krossa spectrum`: Welch PSD of columns of any uniformly sampled CSV.

use crate::commands::shaft::SpectralArgs;
use crate::output::OutDir;
use crate::plot::{self, LinePlot, Series};
use crate::table::Table;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `krossa spectrum`.
#[derive(Debug, Clone, clap::Args)]
pub struct SpectrumArgs {
    /// CSV file with a time column and the signals.
    #[arg(long)]
    pub signal: PathBuf,
    /// Column(s) to analyse (repeat the flag for several).
    #[arg(long, required = true)]
    pub column: Vec<String>,
    /// Name of the time column (uniform sampling, seconds).
    #[arg(long, default_value = "time_s")]
    pub time_column: String,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Spectral options.
    #[command(flatten)]
    pub spectral: SpectralArgs,
}

/// Runs `krossa spectrum`.
pub fn run(args: &SpectrumArgs) -> Result<()> {
    let opts = args.spectral.options()?;
    let table = Table::read(&args.signal)?;
    let (_, dt) = table.uniform_time(&args.time_column)?;
    let mut psds = Vec::new();
    for name in &args.column {
        let x = table.column(name)?;
        let p = krossa_loads::welch(x, 1.0 / dt, &opts.welch)
            .map_err(|e| anyhow::anyhow!("{}: column '{name}': {e}", args.signal.display()))?;
        psds.push((name.clone(), p));
    }
    let freq = psds[0].1.frequency_hz.clone();
    let mut s = String::from("frequency_hz");
    for (name, _) in &psds {
        s.push(',');
        s.push_str(name);
    }
    s.push('\n');
    for (i, f) in freq.iter().enumerate() {
        let _ = write!(s, "{f}");
        for (_, p) in &psds {
            let _ = write!(s, ",{}", p.value[i]);
        }
        s.push('\n');
    }
    let mut out = OutDir::new(&args.out)?;
    out.add("psd.csv", s)?;
    let series: Vec<Series> = psds
        .iter()
        .map(|(name, p)| Series {
            name: name.clone(),
            x: &p.frequency_hz[1..],
            y: &p.value[1..],
        })
        .collect();
    plot::render(
        &mut out,
        "psd",
        &LinePlot {
            title: format!("Welch PSD of {}", args.signal.display()),
            x_label: "frequency (Hz)".into(),
            y_label: "PSD".into(),
            series,
            vlines: vec![(opts.mark_hz, format!("{:.2} Hz", opts.mark_hz))],
            log_y: true,
            ..Default::default()
        },
    )?;
    out.commit()?;
    for (name, p) in &psds {
        if let Some(peak) = krossa_loads::peak_near(&p.frequency_hz, &p.value, opts.mark_hz, 0.5) {
            println!(
                "{name}: strongest peak near {:.2} Hz at {:.3} Hz ({:.4e})",
                opts.mark_hz, peak.frequency_hz, peak.value
            );
        }
    }
    println!("wrote {}", args.out.join("psd.csv").display());
    Ok(())
}
