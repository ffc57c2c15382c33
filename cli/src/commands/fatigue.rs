//! `krossa fatigue`: rainflow + EN 1993-1-9 damage and life of a stress signal.

use crate::output::OutDir;
use crate::pipeline::{self, FatigueOptions};
use crate::table::Table;
use anyhow::{Result, bail};
use krossa_fatigue as fatigue;
use std::path::PathBuf;

/// Residue handling on the command line.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ResidueArg {
    /// ASTM E1049-85: the residue counts as half cycles.
    Half,
    /// The record repeats: close the residue (restart at the absolute maximum).
    Repeat,
}

/// S-N curve and extrapolation options shared by `fatigue` and `chain`.
#[derive(Debug, Clone, clap::Args)]
pub struct CurveArgs {
    /// EN 1993-1-9 detail category: 160 140 125 112 100 90 80 71 63 56 50 45 40 36 (direct stress),
    /// or shear categories written with a t suffix: 100t 80t.
    #[arg(long, default_value = "160")]
    pub detail: String,
    /// Partial factor for fatigue strength γ_Mf (1.00 / 1.15 / 1.35).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub gamma_mf: f64,
    /// Partial factor for the stress ranges γ_Ff.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub gamma_ff: f64,
    /// Size factor k_s on Δσ_C.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub size_factor: f64,
    /// Residue handling.
    #[arg(long, value_enum, default_value = "half")]
    pub residue: ResidueArg,
    /// Operating time the record is extrapolated to (h); default one year of continuous operation.
    #[arg(long, default_value_t = 8766.0, allow_negative_numbers = true)]
    pub operating_hours: f64,
    /// Histogram bin width (Pa); default about 1/40 of the largest range.
    #[arg(long, allow_negative_numbers = true)]
    pub bin_width_pa: Option<f64>,
}

impl CurveArgs {
    /// The fatigue options these arguments select.
    pub fn options(&self) -> Result<FatigueOptions> {
        let category = fatigue::DetailCategory::parse(&self.detail)
            .map_err(|e| anyhow::anyhow!("--detail: {e}"))?;
        let curve = fatigue::Ec3Curve::new(category)
            .with_gamma_mf(self.gamma_mf)
            .map_err(|e| anyhow::anyhow!("--gamma-mf: {e}"))?
            .with_gamma_ff(self.gamma_ff)
            .map_err(|e| anyhow::anyhow!("--gamma-ff: {e}"))?
            .with_size_factor(self.size_factor)
            .map_err(|e| anyhow::anyhow!("--size-factor: {e}"))?;
        if !(self.operating_hours.is_finite() && self.operating_hours > 0.0) {
            bail!(
                "--operating-hours: expected a positive number of hours, got {}",
                self.operating_hours
            );
        }
        if let Some(w) = self.bin_width_pa
            && !(w.is_finite() && w > 0.0)
        {
            bail!("--bin-width-pa: expected a positive width in Pa, got {w}");
        }
        Ok(FatigueOptions {
            curve,
            residue: match self.residue {
                ResidueArg::Half => fatigue::Residue::Half,
                ResidueArg::Repeat => fatigue::Residue::Repeat,
            },
            operating_seconds: self.operating_hours * 3600.0,
            bin_width_pa: self.bin_width_pa,
        })
    }
}

/// Arguments of `krossa fatigue`.
#[derive(Debug, Clone, clap::Args)]
pub struct FatigueArgs {
    /// Stress CSV (e.g. `stress.csv` from `krossa shaft`), uniformly sampled.
    #[arg(long)]
    pub stress: PathBuf,
    /// Column to evaluate (e.g. max_normal_pa).
    #[arg(long, required_unless_present = "all_points")]
    pub column: Option<String>,
    /// Evaluate every circumference column (normal_*deg_pa) and report the worst point.
    #[arg(long)]
    pub all_points: bool,
    /// Name of the time column.
    #[arg(long, default_value = "time_s")]
    pub time_column: String,
    /// Curve options.
    #[command(flatten)]
    pub curve: CurveArgs,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `krossa fatigue`.
pub fn run(args: &FatigueArgs) -> Result<()> {
    let opts = args.curve.options()?;
    let table = Table::read(&args.stress)?;
    let (_, dt) = table.uniform_time(&args.time_column)?;
    let record_seconds = table.rows() as f64 * dt;
    let mut signals: Vec<(String, &[f64])> = Vec::new();
    if args.all_points {
        for (name, col) in table.headers.iter().zip(&table.columns) {
            if pipeline::is_point_column(name) {
                signals.push((name.clone(), col));
            }
        }
        if signals.is_empty() {
            bail!(
                "{}: --all-points: no circumference columns (normal_<angle>deg_pa); columns are: {}",
                args.stress.display(),
                table.headers.join(", ")
            );
        }
    }
    if let Some(name) = &args.column
        && !signals.iter().any(|(n, _)| n == name)
    {
        signals.push((name.clone(), table.column(name)?));
    }
    let result = pipeline::fatigue_stage(&signals, record_seconds, &opts)
        .map_err(|e| anyhow::anyhow!("{}: {e:#}", args.stress.display()))?;
    let mut out = OutDir::new(&args.out)?;
    pipeline::write_fatigue(&mut out, &result, &opts, &result.summary.column)?;
    out.commit()?;
    print_summary(&result.summary);
    println!(
        "wrote cycles.csv, histogram.csv, summary.json, sn_curve.png/.svg to {}",
        args.out.display()
    );
    Ok(())
}

/// Prints the headline of a fatigue summary.
pub fn print_summary(s: &pipeline::FatigueSummary) {
    let life = s
        .life_years
        .map_or("infinite (no damaging cycle)".to_string(), |y| {
            format!("{y:.3} years")
        });
    println!(
        "{}: {:.1} cycles in {:.2} s, max range {:.1} MPa; detail {} (γMf {}, γFf {}); D(record) = {:.3e}, D({:.0} h) = {:.3e}, Δσ_E,2e6 = {:.2} MPa, life {life}",
        s.column,
        s.cycle_count,
        s.record_seconds,
        s.max_range_pa * 1e-6,
        s.detail_category,
        s.gamma_mf,
        s.gamma_ff,
        s.damage_record,
        s.operating_hours,
        s.damage_operating,
        s.equivalent_range_2e6_pa * 1e-6,
    );
}
