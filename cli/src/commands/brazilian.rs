//! `krossa brazilian`: the Brazilian disc test (force-displacement curve, tensile
//! strength, broken bonds, fragments, VTK frames), optional calibration of the bond normal
//! strength to a target tensile strength, and time-step or mesh convergence tables.

use crate::output::OutDir;
use crate::plot::{LinePlot, Series, render};
use anyhow::{Context, Result};
use krossa_validation::{
    BrazilianConfig, BrazilianResult, ConvergenceRow, Refinement, calibrate_normal_strength,
    run_brazilian, run_convergence,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Which convergence study to run.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ConvergenceArg {
    /// dt ∈ {4, 2, 1, 0.5} × the reference step.
    Dt,
    /// Three element sizes.
    Mesh,
}

/// Arguments of `krossa brazilian`.
#[derive(Debug, Clone, clap::Args)]
pub struct BrazilianArgs {
    /// Test configuration TOML (keys of `BrazilianConfig`, bond material under `[bond]`);
    /// default: D = 50 mm, t = 25 mm, the paper's Table 1 bonds.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Calibrate the bond normal strength so that the tensile strength is this value, Pa.
    #[arg(long)]
    pub calibrate_to_pa: Option<f64>,
    /// Run a convergence study in the time step or the element size.
    #[arg(long, value_enum)]
    pub convergence: Option<ConvergenceArg>,
    /// Write a VTK frame every this many curve samples (0: none).
    #[arg(long, default_value_t = 50)]
    pub frame_every: usize,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Write the VTU frames as ASCII text instead of zlib-compressed binary.
    #[arg(long)]
    pub ascii_vtu: bool,
}

fn read_config(args: &BrazilianArgs) -> Result<BrazilianConfig> {
    let cfg = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            toml::from_str(&text).with_context(|| format!("{}", path.display()))?
        }
        None => BrazilianConfig::default(),
    };
    cfg.validate()?;
    Ok(cfg)
}

fn summary_json(cfg: &BrazilianConfig, r: &BrazilianResult) -> serde_json::Value {
    serde_json::json!({
        "peak_force_n": r.peak_force_n,
        "peak_displacement_m": r.peak_displacement_m,
        "tensile_strength_pa": r.tensile_strength_pa,
        "diameter_m": r.diameter_m,
        "thickness_m": r.thickness_m,
        "broken_bonds": r.broken_bonds,
        "snap_back_springs": r.snap_back_springs,
        "damage_broken_springs": r.damage_broken_springs,
        "fragments": r.fragments,
        "large_fragments": r.large_fragments,
        "kinetic_to_elastic_at_peak": r.kinetic_to_elastic_at_peak,
        "elements": r.elements,
        "time_step_s": r.time_step_s,
        "stable_time_step_s": r.stable_time_step_s,
        "steps": r.steps,
        "wall_time_s": r.wall_time_s,
        "element_steps_per_s": r.element_steps_per_s(),
        "normal_strength_pa": cfg.bond.normal_strength_pa,
        "platen_speed_m_s": cfg.platen_speed_m_s,
    })
}

fn write_convergence(
    out: &mut OutDir,
    kind: ConvergenceArg,
    rows: &[ConvergenceRow],
) -> Result<()> {
    let column = match kind {
        ConvergenceArg::Dt => "time_step_s",
        ConvergenceArg::Mesh => "elements",
    };
    let mut csv = format!("{column},peak_force_n,relative_error\n");
    for r in rows {
        writeln!(
            csv,
            "{},{},{}",
            r.parameter, r.peak_force_n, r.relative_error
        )?;
    }
    out.add("convergence.csv", csv)?;
    out.add_json("convergence.json", &rows)?;
    // The finest run has zero error by definition: plot the others.
    let coarse = &rows[..rows.len().saturating_sub(1)];
    let x: Vec<f64> = coarse.iter().map(|r| r.parameter).collect();
    let y: Vec<f64> = coarse.iter().map(|r| r.relative_error).collect();
    render(
        out,
        "convergence",
        &LinePlot {
            title: "Brazilian test: peak force against the finest run".into(),
            x_label: match kind {
                ConvergenceArg::Dt => "time step (s)".into(),
                ConvergenceArg::Mesh => "elements".into(),
            },
            y_label: "relative error of the peak force".into(),
            series: vec![Series {
                name: "|F − F_finest| / F_finest".into(),
                x: &x,
                y: &y,
            }],
            log_x: true,
            log_y: true,
            ..Default::default()
        },
    )
}

/// Runs `krossa brazilian`.
pub fn run(args: &BrazilianArgs) -> Result<()> {
    let cfg = read_config(args)?;
    let mut out = OutDir::new(&args.out)?;
    let mut frames: Vec<(f64, String)> = Vec::new();
    let mut frame_error: Option<anyhow::Error> = None;
    let r = run_brazilian(&cfg, |world, k| {
        if args.frame_every > 0 && k % args.frame_every == 0 && frame_error.is_none() {
            let name = format!("frame_{:05}.vtu", frames.len());
            let encoding = if args.ascii_vtu {
                krossa_dem::VtuEncoding::Ascii
            } else {
                krossa_dem::VtuEncoding::default()
            };
            let written = krossa_dem::bodies_vtu(world, encoding)
                .map_err(anyhow::Error::from)
                .and_then(|bytes| out.add(&name, bytes));
            match written {
                Ok(()) => frames.push((world.time_s(), name)),
                Err(e) => frame_error = Some(e),
            }
        }
    })?;
    if let Some(e) = frame_error {
        return Err(e);
    }
    if !frames.is_empty() {
        out.add("frames.pvd", krossa_dem::pvd_collection(&frames))?;
    }
    let mut csv = String::from("displacement_m,force_n\n");
    for (d, f) in &r.curve {
        writeln!(csv, "{d},{f}")?;
    }
    out.add("curve.csv", csv)?;
    out.add_json("summary.json", &summary_json(&cfg, &r))?;
    let d_mm: Vec<f64> = r.curve.iter().map(|c| c.0 * 1e3).collect();
    let f_kn: Vec<f64> = r.curve.iter().map(|c| c.1 * 1e-3).collect();
    render(
        &mut out,
        "curve",
        &LinePlot {
            title: format!(
                "Brazilian disc D = {} mm, t = {} mm: σ_t = {:.2} MPa",
                cfg.diameter_m * 1e3,
                cfg.thickness_m * 1e3,
                r.tensile_strength_pa * 1e-6
            ),
            x_label: "platen approach (mm)".into(),
            y_label: "force (kN)".into(),
            series: vec![Series {
                name: "platen force".into(),
                x: &d_mm,
                y: &f_kn,
            }],
            hlines: vec![(
                r.peak_force_n * 1e-3,
                format!("peak {:.2} kN", r.peak_force_n * 1e-3),
            )],
            ..Default::default()
        },
    )?;
    println!(
        "peak force {:.1} N at {:.3} mm: tensile strength {:.3} MPa; {} bonds broken ({} springs by snap-back), {} fragments ({} with >= 5% of the mass); kinetic/elastic energy at the peak {:.2e}",
        r.peak_force_n,
        r.peak_displacement_m * 1e3,
        r.tensile_strength_pa * 1e-6,
        r.broken_bonds,
        r.snap_back_springs,
        r.fragments,
        r.large_fragments,
        r.kinetic_to_elastic_at_peak
    );
    println!(
        "{} elements, dt {:.3e} s (stable {:.3e} s), {} steps in {:.1} s: {:.3e} element-steps/s",
        r.elements,
        r.time_step_s,
        r.stable_time_step_s,
        r.steps,
        r.wall_time_s,
        r.element_steps_per_s()
    );
    if let Some(target) = args.calibrate_to_pa {
        let steps = calibrate_normal_strength(&cfg, target, 8)?;
        let mut csv =
            String::from("iteration,normal_strength_pa,tensile_strength_pa,relative_error\n");
        for (k, s) in steps.iter().enumerate() {
            writeln!(
                csv,
                "{k},{},{},{}",
                s.parameter, s.tensile_strength_pa, s.relative_error
            )?;
            println!(
                "calibration {k}: normal strength {:.4} MPa -> tensile strength {:.4} MPa ({:+.2}%)",
                s.parameter * 1e-6,
                s.tensile_strength_pa * 1e-6,
                100.0 * s.relative_error
            );
        }
        out.add("calibration.csv", csv)?;
        out.add_json("calibration.json", &steps)?;
    }
    if let Some(kind) = args.convergence {
        let rows = run_convergence(
            &cfg,
            match kind {
                ConvergenceArg::Dt => Refinement::TimeStep,
                ConvergenceArg::Mesh => Refinement::Mesh,
            },
        )?;
        println!("parameter,peak_force_n,relative_error");
        for r in &rows {
            println!(
                "{:.4e},{:.2},{:.4e}",
                r.parameter, r.peak_force_n, r.relative_error
            );
        }
        write_convergence(&mut out, kind, &rows)?;
    }
    let files = out.commit()?;
    println!("wrote {} files to {}", files.len(), args.out.display());
    Ok(())
}
