//! `krossa chain`: the whole signal-to-life chain in one command, by default
//! on the built-in synthetic records of both feeding cases.

use crate::commands::fatigue::{CurveArgs, print_summary};
use crate::commands::shaft::SpectralArgs;
use crate::example::{FeedCase, SyntheticSpec, synthetic, to_csv};
use crate::output::OutDir;
use crate::pipeline::{self, FatigueSummary, ShaftSummary};
use anyhow::Result;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Which built-in cases to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CaseArg {
    /// One-sided feed.
    OneSided,
    /// Even feed.
    Even,
    /// Both, with a comparison.
    Both,
}

/// Arguments of `krossa chain`.
#[derive(Debug, Clone, clap::Args)]
pub struct ChainArgs {
    /// A mantle-load CSV to use instead of the built-in synthetic records.
    #[arg(long)]
    pub loads: Option<PathBuf>,
    /// Built-in case(s) to run when no --loads is given.
    #[arg(long, value_enum, default_value = "both")]
    pub case: CaseArg,
    /// Seed of the built-in records' noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Shaft model TOML (default: built-in Hydrocone shaft).
    #[arg(long)]
    pub shaft: Option<PathBuf>,
    /// Spectral options.
    #[command(flatten)]
    pub spectral: SpectralArgs,
    /// Curve options.
    #[command(flatten)]
    pub curve: CurveArgs,
    /// Output directory (one sub-directory per case).
    #[arg(long, default_value = "out/chain")]
    pub out: PathBuf,
}

/// One case's headline.
#[derive(Debug, Clone, Serialize)]
pub struct CaseReport {
    /// Case name.
    pub case: String,
    /// Where its files are.
    pub dir: PathBuf,
    /// Shaft stage.
    pub shaft: ShaftSummary,
    /// Fatigue of the stress magnitude (the paper's signal).
    pub magnitude: FatigueSummary,
    /// Fatigue at the worst circumference point.
    pub worst_point: FatigueSummary,
}

/// Runs one record through shaft and fatigue, writing `dir`.
pub fn run_case(
    name: &str,
    record: &krossa_loads::LoadSeries,
    loads_csv: Option<&str>,
    shaft: &krossa_loads::ShaftModel,
    spectral: &pipeline::SpectralOptions,
    fatigue_opts: &pipeline::FatigueOptions,
    dir: &Path,
) -> Result<CaseReport> {
    let result = pipeline::shaft_stage(record, shaft, spectral)?;
    let dt = record.sample_interval_s()?;
    let record_seconds = record.len() as f64 * dt;
    let stress = &result.stress;
    let magnitude = pipeline::fatigue_stage(
        &[("max_normal_pa".to_string(), &stress.max_normal_pa)],
        record_seconds,
        fatigue_opts,
    )?;
    let points: Vec<(String, &[f64])> = stress
        .theta_rad
        .iter()
        .zip(&stress.normal_pa)
        .map(|(t, s)| (pipeline::point_column(*t), s.as_slice()))
        .collect();
    let worst = pipeline::fatigue_stage(&points, record_seconds, fatigue_opts)?;

    let mut out = OutDir::new(dir)?;
    if let Some(csv) = loads_csv {
        out.add("loads.csv", csv)?;
    }
    pipeline::write_shaft(&mut out, &result, spectral, name)?;
    pipeline::write_fatigue(&mut out, &magnitude, fatigue_opts, name)?;
    out.add_json("summary_all_points.json", &worst.summary)?;
    out.add_json("shaft_summary.json", &result.summary)?;
    out.commit()?;
    Ok(CaseReport {
        case: name.to_string(),
        dir: dir.to_path_buf(),
        shaft: result.summary,
        magnitude: magnitude.summary,
        worst_point: worst.summary,
    })
}

/// Runs `krossa chain`.
pub fn run(args: &ChainArgs) -> Result<()> {
    let spectral = args.spectral.options()?;
    let fatigue_opts = args.curve.options()?;
    let shaft = match &args.shaft {
        Some(p) => pipeline::read_shaft(p)?,
        None => krossa_loads::ShaftModel::default_hydrocone(),
    };
    let mut reports = Vec::new();
    if let Some(path) = &args.loads {
        let record = pipeline::read_loads(path)?;
        let name = path
            .file_stem()
            .map_or("loads".into(), |s| s.to_string_lossy().into_owned());
        reports.push(run_case(
            &name,
            &record,
            None,
            &shaft,
            &spectral,
            &fatigue_opts,
            &args.out.join(&name),
        )?);
    } else {
        let cases: &[FeedCase] = match args.case {
            CaseArg::OneSided => &[FeedCase::OneSided],
            CaseArg::Even => &[FeedCase::Even],
            CaseArg::Both => &[FeedCase::OneSided, FeedCase::Even],
        };
        for &case in cases {
            let spec = SyntheticSpec::new(case, args.seed);
            let record = synthetic(&spec);
            record.validate()?;
            let csv = to_csv(&spec, &record);
            let label = format!("{} (synthetic)", case.name());
            let mut report = run_case(
                &label,
                &record,
                Some(&csv),
                &shaft,
                &spectral,
                &fatigue_opts,
                &args.out.join(case.name()),
            )?;
            report.case = case.name().to_string();
            reports.push(report);
        }
    }
    let mut out = OutDir::new(&args.out)?;
    out.add_json("report.json", &reports)?;
    out.commit()?;
    for r in &reports {
        println!("== {} -> {}", r.case, r.dir.display());
        let s = &r.shaft;
        print!(
            "   stress magnitude: peak {:.1} MPa, mean {:.1} MPa",
            s.max_normal_peak_pa * 1e-6,
            s.max_normal_mean_pa * 1e-6
        );
        match (s.psd_peak_near_eccentric_hz, s.psd_peak_prominence) {
            (Some(f), Some(p)) => println!("; PSD peak {f:.2} Hz at {p:.0} x the median level"),
            _ => println!("; no PSD peak near {:.2} Hz", s.eccentric_hz),
        }
        print!("   ");
        print_summary(&r.magnitude);
        print!("   ");
        print_summary(&r.worst_point);
    }
    println!("wrote {}", args.out.join("report.json").display());
    Ok(())
}
