//! `krossa run SCENARIO.toml --out DIR`: runs a DEM scenario on the CPU backend.
//!
//! Run directory: `bodies_NNNNN.vtu` and `<wall>_NNNNN.vtu` frames with `bodies.pvd` and
//! `<wall>.pvd` collections (open the .pvd files in ParaView), `wall_loads.csv` (force
//! and moment of each wall about its reference point, averaged over each 1/f_s
//! interval), `checkpoint.json` at the checkpoint interval and at the end, and
//! `summary.json`. Every file is written atomically (temporary file + rename), so an
//! interrupted run leaves complete files and a checkpoint to resume from.

use anyhow::{Context, Result, bail};
use krossa_dem::{Backend, CpuBackend, Scenario, VtuEncoding, WallSeries, World, build_world};
use std::path::{Path, PathBuf};

use crate::output::write_atomic;

/// Arguments of `krossa run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (overrides the scenario; 0 = all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Continue from a checkpoint written by a run of the same scenario.
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Write the VTU frames as ASCII text instead of zlib-compressed binary.
    #[arg(long)]
    pub ascii_vtu: bool,
}

fn write_frame(
    out: &Path,
    world: &mut World,
    frame: usize,
    frames: &mut Vec<(f64, usize)>,
    encoding: VtuEncoding,
) -> Result<()> {
    let t = world.time_s();
    write_atomic(
        &out.join(format!("bodies_{frame:05}.vtu")),
        &krossa_dem::bodies_vtu(world, encoding)?,
    )?;
    let forces = world.take_triangle_forces();
    for (w, wall) in world.walls().iter().enumerate() {
        let bytes = krossa_dem::wall_vtu(world, w, &forces[w], encoding);
        write_atomic(&out.join(format!("{}_{frame:05}.vtu", wall.name)), &bytes)?;
    }
    frames.push((t, frame));
    let list = |stem: &str| -> Vec<(f64, String)> {
        frames
            .iter()
            .map(|&(t, k)| (t, format!("{stem}_{k:05}.vtu")))
            .collect()
    };
    write_atomic(
        &out.join("bodies.pvd"),
        krossa_dem::pvd_collection(&list("bodies")).as_bytes(),
    )?;
    for wall in world.walls() {
        let pvd = krossa_dem::pvd_collection(&list(&wall.name));
        write_atomic(&out.join(format!("{}.pvd", wall.name)), pvd.as_bytes())?;
    }
    Ok(())
}

/// Runs `krossa run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.scenario)
        .with_context(|| format!("cannot read {}", args.scenario.display()))?;
    let scenario =
        Scenario::from_toml(&text).with_context(|| format!("{}", args.scenario.display()))?;
    let mut world =
        build_world(&scenario).with_context(|| format!("{}", args.scenario.display()))?;
    if let Some(path) = &args.resume {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        world
            .restore_checkpoint(&bytes)
            .with_context(|| format!("{}", path.display()))?;
    }
    if let Some((dt, dt_c)) = world.time_step_warning() {
        eprintln!("warning: time step {dt:e} s exceeds the stable estimate {dt_c:e} s");
    }
    let threads = args.threads.unwrap_or(scenario.threads);
    let mut cpu = CpuBackend::new(threads)?;
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;

    let dt = world.config().time_step_s;
    let steps_of = |interval_s: f64| ((interval_s / dt).round() as u64).max(1);
    let o = &scenario.output;
    if !(o.sample_rate_hz > 0.0 && o.vtk_interval_s > 0.0) {
        bail!("output.sample_rate_hz and output.vtk_interval_s must be positive");
    }
    let sample_every = steps_of(1.0 / o.sample_rate_hz);
    let frame_every = steps_of(o.vtk_interval_s);
    let checkpoint_every = o.checkpoint_interval_s.map(steps_of);
    let total = (scenario.duration_s / dt).round() as u64;
    let first_step = world.state().step;

    let encoding = if args.ascii_vtu {
        VtuEncoding::Ascii
    } else {
        VtuEncoding::default()
    };
    let mut series = WallSeries::new(&world);
    let mut frames = Vec::new();
    let mut frame = (first_step / frame_every) as usize;
    if first_step == 0 {
        write_frame(out, &mut world, frame, &mut frames, encoding)?;
        frame += 1;
    }
    let started = std::time::Instant::now();
    let mut step = first_step;
    let mut next_report = 0.1;
    while step < total {
        let next = |every: u64| (step / every + 1) * every;
        let mut target = next(sample_every).min(next(frame_every)).min(total);
        if let Some(c) = checkpoint_every {
            target = target.min(next(c));
        }
        cpu.advance(&mut world, target - step)?;
        step = target;
        if step % sample_every == 0 {
            series.sample(&mut world);
        }
        if step % frame_every == 0 {
            write_frame(out, &mut world, frame, &mut frames, encoding)?;
            frame += 1;
        }
        if checkpoint_every.is_some_and(|c| step % c == 0) {
            write_atomic(&out.join("checkpoint.json"), &world.checkpoint_bytes()?)?;
        }
        let done = (step - first_step) as f64 / (total - first_step).max(1) as f64;
        if done >= next_report {
            eprintln!("t = {:.4} s ({:.0}%)", world.time_s(), 100.0 * done);
            next_report += 0.1;
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    write_atomic(&out.join("wall_loads.csv"), series.to_csv().as_bytes())?;
    write_atomic(&out.join("checkpoint.json"), &world.checkpoint_bytes()?)?;
    let ev = world.state().events;
    let active = world.bodies().active.iter().filter(|a| **a).count();
    let steps_run = step - first_step;
    let summary = serde_json::json!({
        "scenario": args.scenario.display().to_string(),
        "backend": cpu.name(),
        "threads": cpu.threads(),
        "time_s": world.time_s(),
        "steps": steps_run,
        "time_step_s": dt,
        "stable_time_step_s": world.stable_time_step(),
        "bodies": world.bodies().len(),
        "active_bodies": active,
        "left_domain": ev.left_domain,
        "core_penetrations": ev.core_penetrations,
        "broad_phase_rebuilds": ev.rebuilds,
        "wall_seconds": seconds,
        "element_steps_per_s": world.bodies().len() as f64 * steps_run as f64 / seconds.max(1e-12),
    });
    let mut text = serde_json::to_string_pretty(&summary)?;
    text.push('\n');
    write_atomic(&out.join("summary.json"), text.as_bytes())?;
    if ev.left_domain > 0 || ev.core_penetrations > 0 {
        eprintln!(
            "note: {} bodies left the domain, {} core interpenetrations (see summary.json)",
            ev.left_domain, ev.core_penetrations
        );
    }
    println!("{}", out.display());
    Ok(())
}
