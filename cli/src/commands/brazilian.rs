//! `krossa brazilian`: the Brazilian disc test (force-displacement curve with measured
//! curves overlaid, tensile strength, the failure census, fragments, a picture of the
//! crack pattern, VTK frames), optional calibration of the bond normal strength to a
//! target tensile strength, and time-step, mesh or platen-speed convergence tables.

use crate::output::OutDir;
use crate::plot::{LinePlot, PALETTE, PolygonMap, Series, render};
use crate::progress::Progress;
use anyhow::{Context, Result, bail};
use krossa_validation::{
    BrazilianConfig, BrazilianResult, CalibrationScaling, ConvergenceRow, FailureCensus,
    Refinement, brazilian_stable_time_step_s, calibrate_normal_strength, run_brazilian_on,
    run_convergence,
};
use plotters::style::RGBColor;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Which convergence study to run.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ConvergenceArg {
    /// dt ∈ {4, 2, 1, 0.5} × the reference step.
    Dt,
    /// Four element sizes (576 to 2646 elements, element volume 4.6x apart).
    Mesh,
    /// Platen speed 1, ½, ¼ × the configured speed.
    Speed,
}

/// What the calibration varies besides the bond normal strength σ̄.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ScalingArg {
    /// C × s and G_Ic, G_IIc × s² with s = σ̄/σ̄₀, and the platen speed and load window × s
    /// (the same test, scaled): the material's brittleness is kept, so any target is
    /// reachable (σ_t nearly proportional to σ̄).
    Similar,
    /// σ̄ alone: σ_t saturates where the energy cap governs (6.53 MPa on the coarse disc).
    NormalStrength,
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
    /// Relative tolerance of the calibration.
    #[arg(long, default_value_t = 0.015)]
    pub tolerance: f64,
    /// Most Brazilian runs a calibration may take (the first run included).
    #[arg(long, default_value_t = 8)]
    pub max_runs: usize,
    /// What the calibration varies along with σ̄.
    #[arg(long, value_enum, default_value = "similar")]
    pub calibrate_scaling: ScalingArg,
    /// Measured curve(s) to overlay: CSV with columns `displacement_m,force_n` (`#` lines
    /// are comments); may be given several times.
    #[arg(long)]
    pub experiment: Vec<PathBuf>,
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
    /// The backend that steps the disc, `cpu` or `gpu` (overrides the configuration's
    /// `backend`).
    #[arg(long)]
    pub backend: Option<krossa_dem::BackendKind>,
}

fn read_config(args: &BrazilianArgs) -> Result<BrazilianConfig> {
    let mut cfg: BrazilianConfig = match &args.config {
        Some(path) => {
            let text = crate::pipeline::read_text(path)?;
            toml::from_str(&text).with_context(|| format!("{}", path.display()))?
        }
        None => BrazilianConfig::default(),
    };
    if let Some(kind) = args.backend {
        cfg.backend = kind;
    }
    match &args.config {
        Some(path) => cfg
            .validate()
            .with_context(|| format!("{}: invalid configuration", path.display()))?,
        None => cfg.validate()?,
    }
    Ok(cfg)
}

/// A measured curve: `(displacement m, force N)` rows and its name (the file stem).
struct Experiment {
    name: String,
    rows: Vec<(f64, f64)>,
}

/// Reads a measured curve (`displacement_m,force_n`, `#` comment lines, any column
/// order); errors name the file and its line (comment and blank lines counted).
fn read_experiment(path: &Path) -> Result<Experiment> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read experiment curve {}", path.display()))?;
    let file = path.display();
    let mut header: Option<(usize, usize)> = None;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let Some((d, f)) = header else {
            let find = |name: &str| cells.iter().position(|c| *c == name);
            match (find("displacement_m"), find("force_n")) {
                (Some(d), Some(f)) => header = Some((d, f)),
                (d, _) => bail!(
                    "{file}:{n}: expected a header with columns `displacement_m` and `force_n`,                      found `{line}` (missing `{}`)",
                    if d.is_none() {
                        "displacement_m"
                    } else {
                        "force_n"
                    }
                ),
            }
            continue;
        };
        let cell = |k: usize, name: &str| -> Result<f64> {
            let c = cells.get(k).with_context(|| {
                format!("{file}:{n}: the row has {} cells, no `{name}`", cells.len())
            })?;
            let v: f64 = c
                .parse()
                .with_context(|| format!("{file}:{n}: `{name}` = `{c}` is not a number"))?;
            if !v.is_finite() {
                bail!("{file}:{n}: `{name}` = {c}: expected a finite number");
            }
            Ok(v)
        };
        rows.push((cell(d, "displacement_m")?, cell(f, "force_n")?));
    }
    if header.is_none() {
        bail!("{file}: no header line `displacement_m,force_n`");
    }
    if rows.is_empty() {
        bail!("{file}: no data rows after the header");
    }
    Ok(Experiment {
        name: path
            .file_stem()
            .map_or_else(|| file.to_string(), |s| s.to_string_lossy().into_owned()),
        rows,
    })
}

fn census_json(c: &FailureCensus) -> serde_json::Value {
    serde_json::to_value(c).unwrap_or(serde_json::Value::Null)
}

fn summary_json(cfg: &BrazilianConfig, r: &BrazilianResult) -> serde_json::Value {
    serde_json::json!({
        "peak_force_n": r.peak_force_n,
        "peak_displacement_m": r.peak_displacement_m,
        "peak_sample_force_n": r.peak_sample_force_n,
        "load_window_m": cfg.load_window_m,
        "max_force_n": r.max_force_n,
        "failure_drop_fraction": cfg.failure_drop_fraction,
        "tensile_strength_pa": r.tensile_strength_pa,
        "diameter_m": r.diameter_m,
        "thickness_m": r.thickness_m,
        "broken_bonds": r.broken_bonds,
        "broken_springs": r.broken_springs,
        "tension_onsets": r.tension_onsets,
        "shear_onsets": r.shear_onsets,
        "energy_cap_onsets": r.energy_cap_onsets,
        "fragments": r.fragments,
        "large_fragments": r.large_fragments,
        "largest_fragment_mass_fractions": r.largest_fragment_mass_fractions,
        "split": r.split,
        "census_at_peak": census_json(&r.census_at_peak),
        "census_after_peak": r.census_after_peak.as_ref().map(census_json),
        "census_at_end": census_json(&r.census_at_end),
        "kinetic_to_elastic_at_peak": r.kinetic_to_elastic_at_peak,
        "elements": r.elements,
        "time_step_s": r.time_step_s,
        "stable_time_step_s": r.stable_time_step_s,
        "steps": r.steps,
        "wall_time_s": r.wall_time_s,
        "element_steps_per_s": r.element_steps_per_s(),
        "normal_strength_pa": cfg.bond.normal_strength_pa,
        "platen_speed_m_s": cfg.platen_speed_m_s,
        "platen_ramp_s": cfg.platen_ramp_s,
        "failure_speed_fraction": cfg.failure_speed_fraction,
        "slow_from_fraction": cfg.slow_from_fraction,
        "first_pass_peak_force_n": r.first_pass_peak_force_n,
        "slowed_from_approach_m": r.slowed_from_approach_m,
        "slowed_from_force_n": r.slowed_from_force_n,
        "discarded_steps": r.discarded_steps,
        "restarts": r.restarts,
        "partial_cracks": r.partial_cracks,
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
        ConvergenceArg::Speed => "platen_speed_m_s",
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
                ConvergenceArg::Speed => "platen speed (m/s)".into(),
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

/// The crack pattern: every element's core projected on the disc plane, the largest
/// fragments in the palette's colours, the rest grey; back layers first.
fn crack_picture(out: &mut OutDir, cfg: &BrazilianConfig, r: &BrazilianResult) -> Result<()> {
    let mut order: Vec<usize> = (0..r.final_elements.len()).collect();
    order.sort_by(|&a, &b| r.final_elements[a].z_m.total_cmp(&r.final_elements[b].z_m));
    let grey = RGBColor(190, 190, 190);
    let colour = |rank: usize| PALETTE.get(rank).copied().unwrap_or(grey);
    // The view: the disc and a margin of a quarter diameter; elements flung farther are
    // left out of the picture and counted in the legend.
    let half = 0.75 * cfg.diameter_m * 1e3;
    let inside = |p: &[f64; 2]| p[0].abs() * 1e3 <= half && p[1].abs() * 1e3 <= half;
    let mut outside = 0usize;
    let polygons = order
        .iter()
        .filter(|&&i| {
            let keep = r.final_elements[i].polygon_m.iter().all(inside);
            outside += usize::from(!keep);
            keep
        })
        .map(|&i| {
            let e = &r.final_elements[i];
            (
                e.polygon_m
                    .iter()
                    .map(|p| (p[0] * 1e3, p[1] * 1e3))
                    .collect(),
                colour(e.fragment_rank.min(PALETTE.len())),
            )
        })
        .collect();
    let mut legend: Vec<(RGBColor, String)> = r
        .largest_fragment_mass_fractions
        .iter()
        .take(PALETTE.len())
        .enumerate()
        .map(|(k, f)| {
            (
                PALETTE[k],
                format!("fragment {} ({:.1} % of the mass)", k + 1, 100.0 * f),
            )
        })
        .collect();
    if r.fragments > PALETTE.len() {
        legend.push((
            grey,
            format!("{} smaller fragments", r.fragments - PALETTE.len()),
        ));
    }
    if outside > 0 {
        legend.push((
            RGBColor(255, 255, 255),
            format!("{outside} elements flung out of this view"),
        ));
    }
    render(
        out,
        "crack_pattern",
        &PolygonMap {
            title: format!(
                "Brazilian disc D = {} mm after {:.2} mm of approach: {} fragments{}",
                cfg.diameter_m * 1e3,
                r.curve.last().map_or(0.0, |c| c.0 * 1e3),
                r.fragments,
                if r.split { ", split" } else { "" }
            ),
            x_label: "x (mm)".into(),
            y_label: "y (mm), the loading axis".into(),
            polygons,
            legend,
            window: Some([-half, half, -half, half]),
        },
    )
}

fn print_census(label: &str, c: &FailureCensus) {
    let parts: Vec<String> = c
        .regions
        .iter()
        .map(|g| {
            format!(
                "{} {}/{}/{} softening, {}/{}/{} broken",
                g.region,
                g.softening.tension,
                g.softening.shear,
                g.softening.energy_cap,
                g.broken.tension,
                g.broken.shear,
                g.broken.energy_cap
            )
        })
        .collect();
    println!(
        "  {label} ({:.3} mm, {:.0} N; tension/shear/energy-cap onsets): {}",
        c.approach_m * 1e3,
        c.force_n,
        parts.join("; ")
    );
}

/// Runs `krossa brazilian`.
pub fn run(args: &BrazilianArgs) -> Result<()> {
    let cfg = read_config(args)?;
    // Every input is checked before anything runs or is written.
    let experiments = args
        .experiment
        .iter()
        .map(|p| read_experiment(p))
        .collect::<Result<Vec<_>>>()?;
    if let Some(t) = args.calibrate_to_pa
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--calibrate-to-pa {t}: expected a finite tensile strength > 0 (Pa)");
    }
    if !(args.tolerance > 0.0 && args.tolerance < 0.5) {
        bail!(
            "--tolerance {}: expected a value in (0, 0.5)",
            args.tolerance
        );
    }
    if args.max_runs < 2 {
        bail!("--max-runs {}: expected at least 2", args.max_runs);
    }
    let mut out = OutDir::new(&args.out)?;
    let mut frames: Vec<(f64, String)> = Vec::new();
    let mut frame_error: Option<anyhow::Error> = None;
    // The bar's total is the run to `max_approach_m`; a run that splits the disc ends
    // sooner, so its ETA is an upper bound.
    let dt = match cfg.time_step_s {
        Some(dt) => dt,
        None => cfg.time_step_fraction * brazilian_stable_time_step_s(&cfg)?,
    };
    let t_max = 0.5 * cfg.max_approach_m / cfg.platen_speed_m_s
        + cfg.platen_gap_m / cfg.platen_speed_m_s
        + 0.5 * cfg.platen_ramp_s;
    let elements = 18 * cfg.rings * cfg.rings * cfg.layers;
    let mut backend = crate::progress::announced_backend(cfg.backend, cfg.threads)?;
    let mut progress = Progress::new("brazilian", (t_max / dt) as u64, elements as u64);
    let r = run_brazilian_on(&cfg, &mut *backend, |world, k| {
        progress.update(
            world.state().step,
            &format!("t = {:.3} ms", world.time_s() * 1e3),
        );
        // The failure pass restarts from an earlier state: its frames replace the first
        // pass's from there on.
        while frames.last().is_some_and(|(t, _)| *t >= world.time_s()) {
            if let Some((_, name)) = frames.pop() {
                out.remove(&name);
            }
        }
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
    progress.finish();
    if let Some(e) = frame_error {
        return Err(e);
    }
    if !frames.is_empty() {
        out.add("frames.pvd", krossa_dem::pvd_collection(&frames))?;
    }
    let mut csv = String::from("displacement_m,force_n,load_reading_n\n");
    for ((d, f), reading) in r.curve.iter().zip(&r.load_reading_n) {
        writeln!(csv, "{d},{f},{reading}")?;
    }
    out.add("curve.csv", csv)?;
    out.add_json("summary.json", &summary_json(&cfg, &r))?;
    let d_mm: Vec<f64> = r.curve.iter().map(|c| c.0 * 1e3).collect();
    let f_kn: Vec<f64> = r.curve.iter().map(|c| c.1 * 1e-3).collect();
    let reading_kn: Vec<f64> = r.load_reading_n.iter().map(|f| f * 1e-3).collect();
    let measured: Vec<(String, Vec<f64>, Vec<f64>)> = experiments
        .iter()
        .map(|e| {
            (
                format!("measured: {}", e.name),
                e.rows.iter().map(|r| r.0 * 1e3).collect(),
                e.rows.iter().map(|r| r.1 * 1e-3).collect(),
            )
        })
        .collect();
    let mut series = vec![
        Series {
            name: "simulated platen force".into(),
            x: &d_mm,
            y: &f_kn,
        },
        Series {
            name: format!("load reading ({} µm window)", cfg.load_window_m * 1e6),
            x: &d_mm,
            y: &reading_kn,
        },
    ];
    series.extend(measured.iter().map(|(name, x, y)| Series {
        name: name.clone(),
        x,
        y,
    }));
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
            series,
            hlines: vec![(
                r.peak_force_n * 1e-3,
                format!("peak {:.2} kN", r.peak_force_n * 1e-3),
            )],
            ..Default::default()
        },
    )?;
    crack_picture(&mut out, &cfg, &r)?;
    println!(
        "peak force {:.1} N at {:.3} mm: tensile strength {:.3} MPa; {} bonds broken; onsets {} tension, {} shear, {} energy cap; {} fragments, largest {}{}; kinetic/elastic energy at the peak {:.2e}",
        r.peak_force_n,
        r.peak_displacement_m * 1e3,
        r.tensile_strength_pa * 1e-6,
        r.broken_bonds,
        r.tension_onsets,
        r.shear_onsets,
        r.energy_cap_onsets,
        r.fragments,
        r.largest_fragment_mass_fractions
            .iter()
            .take(3)
            .map(|f| format!("{:.1} %", 100.0 * f))
            .collect::<Vec<_>>()
            .join(", "),
        if r.split { " (split)" } else { " (not split)" },
        r.kinetic_to_elastic_at_peak
    );
    print_census("at the peak", &r.census_at_peak);
    if let Some(c) = &r.census_after_peak {
        print_census("after the peak", c);
    }
    print_census("at the end", &r.census_at_end);
    if let (Some(first), Some(from), Some(at)) = (
        r.first_pass_peak_force_n,
        r.slowed_from_approach_m,
        r.slowed_from_force_n,
    ) {
        println!(
            "two speeds: first pass at {} m/s peaked at {:.1} N; failure pass at {} m/s from {:.3} mm ({:.1} N); {} of the steps discarded; {} restart(s)",
            cfg.platen_speed_m_s,
            first,
            cfg.platen_speed_m_s * cfg.failure_speed_fraction,
            from * 1e3,
            at,
            r.discarded_steps,
            r.restarts
        );
    }
    for c in &r.partial_cracks {
        println!(
            "partial crack: the reading fell from {:.1} N at {:.3} mm to {:.1} N at {:.3} mm; the disc, still whole, carried more again at {:.3} mm",
            c.peak_force_n,
            c.peak_approach_m * 1e3,
            c.failed_at_force_n,
            c.failed_at_approach_m * 1e3,
            c.carried_again_at_approach_m * 1e3
        );
    }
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
        // The run above is the calibration's first point.
        let first = r.tensile_strength_pa;
        let scaling = match args.calibrate_scaling {
            ScalingArg::Similar => CalibrationScaling::Similar,
            ScalingArg::NormalStrength => CalibrationScaling::NormalStrength,
        };
        let steps = calibrate_normal_strength(
            &cfg,
            target,
            args.tolerance,
            args.max_runs,
            Some(first),
            scaling,
            |k, x, result| match result {
                None if k > 0 => eprintln!(
                    "calibration run {}/{} at most: normal strength {:.4} MPa",
                    k + 1,
                    args.max_runs,
                    x * 1e-6
                ),
                Some(sigma) if k > 0 => eprintln!(
                    "calibration run {}: normal strength {:.4} MPa -> tensile strength {:.4} MPa \
                     ({:+.2}% of the target)",
                    k + 1,
                    x * 1e-6,
                    sigma * 1e-6,
                    100.0 * (sigma - target) / target
                ),
                _ => {}
            },
        )?;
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
        // The calibrated test as a configuration `--config` reads back (and whose `[bond]`
        // table a DEM or crusher scenario takes).
        let last = steps
            .last()
            .map_or(cfg.bond.normal_strength_pa, |s| s.parameter);
        let calibrated = scaling.apply(&cfg, last);
        let b = &calibrated.bond;
        println!(
            "calibrated bond ({scaling:?} scaling): normal strength {:.4} MPa, cohesion {:.4} MPa, \
             G_Ic {:.2} J/m2, G_IIc {:.2} J/m2 -> calibrated.toml",
            b.normal_strength_pa * 1e-6,
            b.cohesion_pa * 1e-6,
            b.g_ic_j_m2,
            b.g_iic_j_m2
        );
        let toml_text = toml::to_string_pretty(&calibrated)
            .context("cannot write the calibrated configuration as TOML")?;
        out.add(
            "calibrated.toml",
            format!(
                "# krossa brazilian --calibrate-to-pa {target:e} ({scaling:?} scaling): \
                 sigma_t {:.4e} Pa\n{toml_text}",
                steps.last().map_or(f64::NAN, |s| s.tensile_strength_pa)
            ),
        )?;
        out.add("calibration.csv", csv)?;
        out.add_json(
            "calibration.json",
            &serde_json::json!({
                "scaling": scaling,
                "steps": steps,
                "bond": &calibrated.bond,
            }),
        )?;
    }
    if let Some(kind) = args.convergence {
        let levels = match kind {
            ConvergenceArg::Dt => 4,
            ConvergenceArg::Mesh => krossa_validation::MESH_LEVELS.len(),
            ConvergenceArg::Speed => 3,
        };
        let rows = run_convergence(
            &cfg,
            match kind {
                ConvergenceArg::Dt => Refinement::TimeStep,
                ConvergenceArg::Mesh => Refinement::Mesh,
                ConvergenceArg::Speed => Refinement::Speed,
            },
            |k, c| {
                eprintln!(
                    "convergence run {}/{levels}: rings {}, layers {}, platen speed {} m/s, dt {}",
                    k + 1,
                    c.rings,
                    c.layers,
                    c.platen_speed_m_s,
                    c.time_step_s
                        .map_or_else(|| "auto".to_string(), |dt| format!("{dt:.3e} s"))
                );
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
