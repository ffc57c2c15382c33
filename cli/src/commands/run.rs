//! `krossa run SCENARIO.toml --out DIR [--resume CHECKPOINT]`: runs a DEM scenario on the
//! CPU backend along the run driver's schedule ([`krossa_dem::RunDriver`]).
//!
//! Run directory: `bodies_NNNNN.vtu` and `<wall>_NNNNN.vtu` frames with `bodies.pvd` and
//! `<wall>.pvd` collections (open the .pvd files in ParaView), `wall_loads.csv` (force
//! and moment of each wall about its reference point, averaged over each 1/f_s
//! interval), `checkpoint.msgpack` (and the one before it, `checkpoint.prev.msgpack`) at
//! the checkpoint interval, at the end and on Ctrl-C, and `summary.json` at the end.
//!
//! **The run directory is live, not staged.** Other commands write through
//! [`crate::output::OutDir`] (everything appears at the end, or nothing); a long run
//! must leave usable, resumable outputs when it is killed, so its directory is written
//! as it goes:
//! - whole files (frames, collections, summary) are written atomically (temporary file,
//!   then rename), so each is the old or the new version, never half written;
//! - `wall_loads.csv` is append-only: each sample's row is written whole and flushed
//!   when the sample is taken, so a killed run leaves a readable file up to its last
//!   sample (at worst a last row cut short, which a resume drops);
//! - checkpoints rotate by rename (new file synced, current → `.prev`, new → current),
//!   so a kill during a write never leaves none.
//!
//! **Resume** (`--resume DIR/checkpoint.msgpack`): the checkpoint must come from a run
//! of the same scenario (its content hash; comments, formatting, `threads` and
//! `duration_s` may differ, so a run can be extended). The outputs are continued, not
//! restarted: rows of `wall_loads.csv` after the checkpoint's time (and a cut-short last
//! row) are dropped by truncating the file, and new rows appended; the `.pvd`
//! collections are rebuilt from the frames on disk up to the checkpoint's time; frame
//! numbers continue from the checkpoint's step. The physics continues bit for bit, so
//! every file of a killed and resumed run equals the uninterrupted run's, except the
//! wall-clock fields of `summary.json` (`wall_seconds`, `element_steps_per_s`).

use anyhow::{Context, Result, bail};
use glam::DVec3;
use krossa_dem::{
    BackendKind, CheckpointHeader, RunDriver, RunOutcome, RunSink, Scenario, Schedule, VtuEncoding,
    WallLoad, WallSeries, World, build_world,
};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::interrupt::{self, Interrupted};
use crate::output::{write_atomic, write_rotated};
use crate::progress::Progress;

/// File name of the current checkpoint in a run directory.
pub const CHECKPOINT: &str = "checkpoint.msgpack";
/// File name of the checkpoint before it.
pub const CHECKPOINT_PREV: &str = "checkpoint.prev.msgpack";
/// File name of the wall-load samples.
pub const WALL_LOADS: &str = "wall_loads.csv";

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
    /// Continue from a checkpoint written by a run of the same scenario (e.g.
    /// DIR/checkpoint.msgpack); the outputs in --out are continued.
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Write the VTU frames as ASCII text instead of zlib-compressed binary.
    #[arg(long)]
    pub ascii_vtu: bool,
    /// The backend that steps the run, `cpu` or `gpu` (overrides the scenario's
    /// `backend`; the run names it and the GPU's adapter on stderr; `WGPU_ADAPTER_NAME`
    /// picks the adapter).
    #[arg(long)]
    pub backend: Option<BackendKind>,
}

/// The streaming writer of a run directory: the driver's sink.
pub(crate) struct RunDir {
    out: PathBuf,
    wall_names: Vec<String>,
    time_step_s: f64,
    frame_every_steps: u64,
    /// Frames listed in the collections: (time, index).
    frames: Vec<(f64, u64)>,
    samples: fs::File,
    pub(crate) progress: Progress,
    /// The step this invocation started at.
    first_step: u64,
    /// How the VTU frames are encoded.
    encoding: VtuEncoding,
}

impl RunDir {
    /// Opens the run directory `out` (created, stale temporaries removed) for `world`
    /// along `schedule`: `wall_loads.csv` new or, on resume (`resume_time` set), cut
    /// after the checkpoint's time; the collections rebuilt from the frames on disk.
    pub(crate) fn open(
        out: &Path,
        world: &World,
        schedule: &Schedule,
        resume_time: Option<f64>,
        ascii_vtu: bool,
        label: &str,
    ) -> Result<Self> {
        fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        remove_stale_temporaries(out)?;
        let first_step = world.state().step;
        let dt = world.config().time_step_s;
        let frame_every_steps = schedule.frame_every_steps.unwrap_or(u64::MAX);
        let series = WallSeries::new(world);
        let samples = open_samples(&out.join(WALL_LOADS), &series.csv_header(), resume_time)?;
        let mut sink = RunDir {
            out: out.to_path_buf(),
            wall_names: world.walls().iter().map(|w| w.name.clone()).collect(),
            time_step_s: dt,
            frame_every_steps,
            frames: Vec::new(),
            samples,
            progress: Progress::new(
                label,
                schedule.end_step.saturating_sub(first_step),
                world.bodies().len() as u64,
            ),
            first_step,
            encoding: if ascii_vtu {
                VtuEncoding::Ascii
            } else {
                VtuEncoding::default()
            },
        };
        if resume_time.is_some()
            && let Some(last) = schedule.last_frame_until(first_step)
        {
            // The frames of the run so far that are on disk, at their schedule times.
            for k in 0..=last {
                if sink.path(&format!("bodies_{k:05}.vtu")).exists() {
                    let t = dt * (k * sink.frame_every_steps) as f64;
                    sink.frames.push((t, k));
                }
            }
            sink.write_collections()?;
        }
        Ok(sink)
    }

    pub(crate) fn path(&self, name: &str) -> PathBuf {
        self.out.join(name)
    }

    fn write_collections(&self) -> Result<()> {
        let list = |stem: &str| -> Vec<(f64, String)> {
            self.frames
                .iter()
                .map(|&(t, k)| (t, format!("{stem}_{k:05}.vtu")))
                .collect()
        };
        write_atomic(
            &self.path("bodies.pvd"),
            krossa_dem::pvd_collection(&list("bodies")).as_bytes(),
        )?;
        for name in &self.wall_names {
            let pvd = krossa_dem::pvd_collection(&list(name));
            write_atomic(&self.path(&format!("{name}.pvd")), pvd.as_bytes())?;
        }
        Ok(())
    }
}

impl RunSink for RunDir {
    type Error = anyhow::Error;

    fn sample(&mut self, world: &World, loads: &[WallLoad]) -> Result<()> {
        let row = WallSeries::csv_row(world.time_s(), loads);
        self.samples
            .write_all(row.as_bytes())
            .and_then(|()| self.samples.flush())
            .with_context(|| format!("cannot append to {}", self.path(WALL_LOADS).display()))
    }

    fn frame(&mut self, world: &World, index: u64, triangle_forces_n: &[Vec<DVec3>]) -> Result<()> {
        write_atomic(
            &self.path(&format!("bodies_{index:05}.vtu")),
            &krossa_dem::bodies_vtu(world, self.encoding)?,
        )?;
        for (w, name) in self.wall_names.iter().enumerate() {
            let forces = triangle_forces_n.get(w).map_or(&[][..], Vec::as_slice);
            write_atomic(
                &self.path(&format!("{name}_{index:05}.vtu")),
                &krossa_dem::wall_vtu(world, w, forces, self.encoding),
            )?;
        }
        self.frames.retain(|&(_, k)| k < index);
        self.frames.push((world.time_s(), index));
        self.write_collections()
    }

    fn checkpoint(&mut self, _world: &World, bytes: &[u8]) -> Result<()> {
        write_rotated(&self.path(CHECKPOINT), &self.path(CHECKPOINT_PREV), bytes)
    }

    fn progress(&mut self, done_steps: u64, _total_steps: u64) {
        let t = self.time_step_s * (self.first_step + done_steps) as f64;
        self.progress.update(done_steps, &format!("t = {t:.4} s"));
    }

    fn stop_requested(&mut self) -> bool {
        interrupt::requested()
    }
}

/// Prepares `wall_loads.csv` for appending: a new file with the header, or, on resume,
/// the existing file with its header checked and every row after `resume_time_s` (and a
/// last row cut short by a kill) cut off.
pub(crate) fn open_samples(
    path: &Path,
    header: &str,
    resume_time_s: Option<f64>,
) -> Result<fs::File> {
    let keep = match (resume_time_s, path.exists()) {
        (Some(t_resume), true) => {
            let text = fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
            Some(rows_to_keep(path, &text, header, t_resume)?)
        }
        _ => None,
    };
    match keep {
        Some(len) => {
            let file = fs::OpenOptions::new()
                .append(true)
                .open(path)
                .with_context(|| format!("cannot open {}", path.display()))?;
            file.set_len(len as u64)
                .with_context(|| format!("cannot truncate {}", path.display()))?;
            Ok(file)
        }
        None => {
            let mut file = fs::File::create(path)
                .with_context(|| format!("cannot create {}", path.display()))?;
            file.write_all(header.as_bytes())
                .and_then(|()| file.flush())
                .with_context(|| format!("cannot write {}", path.display()))?;
            Ok(file)
        }
    }
}

/// The byte length of `text` (a `wall_loads.csv`) that holds its header and the rows up
/// to `t_resume` (times compare exactly: rows hold shortest round-trip numbers).
fn rows_to_keep(path: &Path, text: &[u8], header: &str, t_resume: f64) -> Result<usize> {
    if !text.starts_with(header.as_bytes()) {
        let first = text.split(|&b| b == b'\n').next().unwrap_or_default();
        bail!(
            "{} line 1: expected the header of this scenario's walls `{}`, found `{}`",
            path.display(),
            header.trim_end(),
            String::from_utf8_lossy(first)
        );
    }
    let mut offset = header.len();
    let mut line_no = 1;
    while offset < text.len() {
        line_no += 1;
        let Some(len) = text[offset..].iter().position(|&b| b == b'\n') else {
            // A row cut short by a kill: dropped.
            break;
        };
        let line = &text[offset..offset + len];
        let field = line.split(|&b| b == b',').next().unwrap_or_default();
        let t: f64 = std::str::from_utf8(field)
            .ok()
            .and_then(|s| s.parse().ok())
            .with_context(|| {
                format!(
                    "{} line {line_no}: expected a time (s) in the first column, found `{}`",
                    path.display(),
                    String::from_utf8_lossy(field)
                )
            })?;
        if t > t_resume {
            break;
        }
        offset += len + 1;
    }
    Ok(offset)
}

/// Removes the temporary files a killed run may have left (`.NAME.tmp-PID`, see
/// [`write_atomic`]).
pub(crate) fn remove_stale_temporaries(out: &Path) -> Result<()> {
    for entry in fs::read_dir(out).with_context(|| format!("cannot list {}", out.display()))? {
        let entry = entry.with_context(|| format!("cannot list {}", out.display()))?;
        let name = entry.file_name().to_string_lossy().to_string();
        let stale = name.starts_with('.')
            && name
                .rsplit_once(".tmp-")
                .is_some_and(|(_, pid)| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()));
        if stale && entry.path().is_file() {
            fs::remove_file(entry.path())
                .with_context(|| format!("cannot remove {}", entry.path().display()))?;
        }
    }
    Ok(())
}

pub(crate) fn read_checkpoint(path: &Path) -> Result<Vec<u8>> {
    fs::read(path).with_context(|| {
        let prev = path.with_file_name(CHECKPOINT_PREV);
        if !path.exists() && prev.exists() {
            format!(
                "cannot read {} (the previous checkpoint {} is there: resume from it)",
                path.display(),
                prev.display()
            )
        } else {
            format!("cannot read {}", path.display())
        }
    })
}

/// Runs `krossa run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let text = crate::pipeline::read_text(&args.scenario)?;
    let scenario =
        Scenario::from_toml(&text).with_context(|| format!("{}", args.scenario.display()))?;
    let schedule =
        Schedule::of_scenario(&scenario).with_context(|| format!("{}", args.scenario.display()))?;
    let mut world =
        build_world(&scenario).with_context(|| format!("{}", args.scenario.display()))?;
    let resume_time = match &args.resume {
        Some(path) => {
            let bytes = read_checkpoint(path)?;
            world.restore_checkpoint(&bytes).with_context(|| {
                format!(
                    "{}: cannot resume {} from it",
                    path.display(),
                    args.scenario.display()
                )
            })?;
            let header = CheckpointHeader::read(&bytes)?;
            eprintln!(
                "resuming from {} at t = {} s (step {})",
                path.display(),
                header.time_s,
                header.step
            );
            Some(world.time_s())
        }
        None => None,
    };
    if let Some((dt, dt_c)) = world.time_step_warning() {
        eprintln!("warning: time step {dt:e} s exceeds the stable estimate {dt_c:e} s");
    }
    let threads = args.threads.unwrap_or(scenario.threads);
    let kind = args.backend.unwrap_or(scenario.backend);
    kind.check(&world)
        .with_context(|| format!("{}: backend {}", args.scenario.display(), kind.name()))?;
    let mut cpu = crate::progress::announced_backend(kind, threads)?;
    let out = &args.out;
    interrupt::install()?;

    let dt = world.config().time_step_s;
    let mut sink = RunDir::open(out, &world, &schedule, resume_time, args.ascii_vtu, "run")?;

    let started = std::time::Instant::now();
    let report = RunDriver::new(schedule).run(&mut *cpu, &mut world, &mut sink)?;
    let seconds = started.elapsed().as_secs_f64();
    sink.progress.finish();
    if report.outcome == RunOutcome::Stopped {
        return Err(Interrupted(format!(
            "interrupted at t = {} s; resume with: krossa run {} --out {} --resume {}",
            report.time_s,
            args.scenario.display(),
            out.display(),
            out.join(CHECKPOINT).display()
        ))
        .into());
    }
    let ev = world.state().events;
    let active = world.bodies().active.iter().filter(|a| **a).count();
    let steps_run = report.last_step - report.first_step;
    let summary = serde_json::json!({
        "scenario": args.scenario.display().to_string(),
        "backend": cpu.name(),
        "time_s": world.time_s(),
        "steps": world.state().step,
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

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "time_s,box_fx_n\n";

    #[test]
    fn resume_keeps_rows_up_to_the_checkpoint_and_drops_a_cut_row() {
        let p = Path::new("wall_loads.csv");
        let text = b"time_s,box_fx_n\n2e-3,1e0\n4e-3,2e0\n6e-3,3e0\n8e-3,4";
        assert_eq!(
            rows_to_keep(p, text, HEADER, 4e-3).unwrap(),
            HEADER.len() + 18
        );
        assert_eq!(rows_to_keep(p, text, HEADER, 0.0).unwrap(), HEADER.len());
        // Everything complete is kept; the cut-short last row is not.
        assert_eq!(rows_to_keep(p, text, HEADER, 1.0).unwrap(), text.len() - 6);
    }

    #[test]
    fn resume_refuses_another_header_or_a_bad_row() {
        let p = Path::new("wall_loads.csv");
        let e = rows_to_keep(p, b"time_s,drum_fx_n\n", HEADER, 1.0).unwrap_err();
        assert!(e.to_string().contains("line 1: expected the header"), "{e}");
        let e = rows_to_keep(p, b"time_s,box_fx_n\n1e-3,0\nx,0\n", HEADER, 1.0).unwrap_err();
        assert!(e.to_string().contains("line 3: expected a time"), "{e}");
    }
}
