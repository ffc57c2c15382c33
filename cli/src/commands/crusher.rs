//! `krossa crusher info|run|demo`: the cone crusher end to end, from falling rocks to
//! the main shaft's life.
//!
//! `run` writes, into a live run directory (like `krossa run`: whole files atomically,
//! records append-only and flushed per sample, checkpoints rotated):
//! - `mantle_loads.csv`: the mantle's force and moment about the pivot, interval means at
//!   f_s, in `loads`' record format (`krossa shaft --loads` reads it unchanged);
//! - `chamber.csv`: power, throughput, hold-up, fed and discharged mass, bodies,
//!   elements, rigid rocks and broken springs at f_s;
//! - `wall_loads.csv`, VTU frames (`bodies_NNNNN.vtu` with `rock_id`, `fragment_id`,
//!   velocity; `mantle_`/`concave_`/`spider_NNNNN.vtu` with wear) and `.pvd` collections;
//! - `checkpoint.msgpack` (+ `.prev`): world and crusher state;
//! - at the end: `product_psd.csv`, `product.csv`, `wear_profile.csv`, `summary.json`,
//!   and the chain on the mantle record (shaft stress, spectra, scalogram, rainflow,
//!   EN 1993-1-9 detail 160, one year) in `DIR/shaft/`.

use anyhow::{Context, Result};
use glam::DVec3;
use krossa_crusher::{ChamberSample, Crusher, CrusherScenario};
use krossa_dem::{BackendKind, RunDriver, RunOutcome, RunSink, Schedule, WallLoad, World};
use serde::Serialize;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::commands::chain::run_case;
use crate::commands::run::{CHECKPOINT, CHECKPOINT_PREV, RunDir, open_samples, read_checkpoint};
use crate::interrupt::{self, Interrupted};
use crate::output::{OutDir, write_atomic, write_rotated};
use crate::pipeline;

/// The built-in demo scenarios (embedded).
pub const DEMO_HALF: &str = include_str!("../../../crusher/scenarios/demo-half-feed.toml");
/// The even-feed demo.
pub const DEMO_FULL: &str = include_str!("../../../crusher/scenarios/demo-full-feed.toml");

/// File of the mantle-load record.
pub const MANTLE_LOADS: &str = "mantle_loads.csv";
/// File of the chamber record.
pub const CHAMBER: &str = "chamber.csv";

/// `krossa crusher` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum CrusherCommand {
    /// Print the resolved set-up (CSS, OSS, throw, speed, time step, feed...) as JSON.
    Info {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
    /// Run a crusher scenario, then the shaft and fatigue chain on its mantle record.
    Run(crate::commands::run::RunArgs),
    /// Compare two finished runs: table (Markdown, JSON) and Figures 9-11, power, hold-up,
    /// product PSD and wear plots.
    Compare(super::crusher_compare::CompareArgs),
    /// Run both built-in demos (the paper's one-sided 16 kg/s and even 32 kg/s feeds, scaled
    /// to 4 and 8 kg/s among other things to run on two cores) and compare them.
    Demo {
        /// Output directory (`half-feed/`, `full-feed/`, `compare.md`).
        #[arg(long, default_value = "out/crusher-demo")]
        out: PathBuf,
        /// Worker threads (0 = all cores).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// The backend that steps both demos, `cpu` (default) or `gpu`.
        #[arg(long)]
        backend: Option<BackendKind>,
    },
}

/// Arguments of `krossa crusher`.
#[derive(Debug, Clone, clap::Args)]
pub struct CrusherArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: CrusherCommand,
}

fn load(path: &Path) -> Result<(CrusherScenario, Crusher)> {
    let text = pipeline::read_text(path)?;
    load_text(&text, path)
}

fn load_text(text: &str, path: &Path) -> Result<(CrusherScenario, Crusher)> {
    let scenario =
        CrusherScenario::from_toml(text).with_context(|| format!("{}", path.display()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let resolved = scenario
        .resolve(base)
        .with_context(|| format!("{}", path.display()))?;
    let crusher = Crusher::new(resolved).with_context(|| format!("{}", path.display()))?;
    Ok((scenario, crusher))
}

/// The driver's sink: the run directory plus the crusher's records.
struct CrusherSink {
    dir: RunDir,
    crusher: Crusher,
    mantle: fs::File,
    chamber: fs::File,
    out: PathBuf,
    error: Option<anyhow::Error>,
}

fn append(file: &mut fs::File, path: &Path, row: &str) -> Result<()> {
    file.write_all(row.as_bytes())
        .and_then(|()| file.flush())
        .with_context(|| format!("cannot append to {}", path.display()))
}

/// One row of the mantle record (`loads`' format: time, F, M about the pivot).
fn mantle_row(t: f64, l: &WallLoad) -> String {
    krossa_loads::record::csv_row(t, l.force_n.to_array(), l.moment_nm.to_array())
}

impl RunSink for CrusherSink {
    type Error = anyhow::Error;

    fn sample(&mut self, world: &World, loads: &[WallLoad]) -> Result<()> {
        self.dir.sample(world, loads)?;
        let t = world.time_s();
        let mantle = loads
            .get(krossa_crusher::MANTLE)
            .copied()
            .unwrap_or_default();
        append(
            &mut self.mantle,
            &self.out.join(MANTLE_LOADS),
            &mantle_row(t, &mantle),
        )?;
        let sample = self.crusher.sample(world, loads);
        self.dir.progress.set_bodies(sample.bodies);
        append(
            &mut self.chamber,
            &self.out.join(CHAMBER),
            &sample.csv_row(),
        )
    }

    fn interact(&mut self, world: &mut World) -> Result<()> {
        self.crusher.interact(world).map_err(anyhow::Error::from)
    }

    fn frame(&mut self, world: &World, index: u64, f: &[Vec<DVec3>]) -> Result<()> {
        self.dir.frame(world, index, f)
    }

    fn checkpoint(&mut self, _world: &World, bytes: &[u8]) -> Result<()> {
        let all = self.crusher.checkpoint_bytes(bytes)?;
        write_rotated(
            &self.out.join(CHECKPOINT),
            &self.out.join(CHECKPOINT_PREV),
            &all,
        )
    }

    fn progress(&mut self, done: u64, total: u64) {
        self.dir.progress(done, total);
    }

    fn stop_requested(&mut self) -> bool {
        self.error.is_some() || interrupt::requested()
    }
}

/// What `summary.json` holds.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct CrusherSummary {
    /// Scenario file.
    pub scenario: String,
    /// Simulated time (s).
    pub time_s: f64,
    /// Steps.
    pub steps: u64,
    /// Mass fed (kg).
    pub fed_mass_kg: f64,
    /// Mass discharged (kg).
    pub discharged_mass_kg: f64,
    /// Mass in the machine at the end (kg).
    pub holdup_mass_kg: f64,
    /// (fed − held up − discharged) / fed.
    pub mass_balance_error: f64,
    /// Rocks fed.
    pub rocks_fed: u64,
    /// Rocks turned into bonded elements.
    pub rocks_broken: u64,
    /// Placements put off because the feed zone was full.
    pub feed_deferred: u64,
    /// Bodies that left the domain (lost).
    pub bodies_lost: u64,
    /// Pieces discharged.
    pub pieces_discharged: usize,
    /// Mean mantle power into the rock (W).
    pub mean_power_w: f64,
    /// Energy put in over the mass fed (kWh/t).
    pub specific_energy_kwh_t: f64,
    /// Mean discharge rate over the run (kg/s).
    pub throughput_kg_s: f64,
    /// Product size at 80 % passing (m; none without product).
    pub p80_m: Option<f64>,
    /// CSS from the posed liners (m).
    pub css_m: f64,
    /// OSS (m).
    pub oss_m: f64,
    /// Eccentric frequency (Hz).
    pub eccentric_hz: f64,
    /// PSD of the horizontal mantle-force magnitude: strongest peak within ±0.5 Hz of the
    /// eccentric frequency over the median PSD in 1–20 Hz.
    pub force_psd_peak_ratio: Option<f64>,
    /// The same for the shaft's stress magnitude.
    pub stress_psd_peak_ratio: Option<f64>,
    /// Miner damage of one year (EN 1993-1-9 detail 160, stress magnitude).
    pub damage_one_year: Option<f64>,
    /// Life (years) at that damage.
    pub life_years: Option<f64>,
    /// Damage of one year per tonne processed in that year.
    pub damage_per_tonne: Option<f64>,
    /// Core interpenetrations counted by the engine.
    pub core_penetrations: u64,
    /// Stable step estimate at the end (s).
    pub stable_time_step_s: Option<f64>,
    /// Where the step is past twice the scenario's estimate: the first rock alone at that
    /// step ([`krossa_crusher::FreeRockTrial`]; onsets there mean numerical breakage).
    #[serde(default)]
    pub free_rock_trial: Option<krossa_crusher::FreeRockTrial>,
    /// Wall-clock seconds of this invocation.
    pub wall_seconds: f64,
}

/// The strongest PSD peak within ±0.5 Hz of `f_hz` over the median PSD in 1–20 Hz.
pub fn peak_ratio(signal: &[f64], fs_hz: f64, f_hz: f64) -> Option<f64> {
    let n = signal.len();
    let nperseg = pipeline::nperseg_for(n, 2048);
    if n < 2 * nperseg {
        return None;
    }
    let params = krossa_loads::WelchParams {
        nperseg,
        ..Default::default()
    };
    let psd = krossa_loads::welch(signal, fs_hz, &params).ok()?;
    let peak = krossa_loads::peak_near(&psd.frequency_hz, &psd.value, f_hz, 0.5)?;
    let median = pipeline::band_median(&psd, (1.0, 20.0));
    Some(peak.value / median).filter(|v| v.is_finite())
}

/// Size at 80 % passing by linear interpolation of a cumulative distribution.
fn p80(psd: &[krossa_fracture::PsdPoint]) -> Option<f64> {
    let mut prev = (0.0, 0.0);
    for p in psd {
        if p.passing_mass_fraction >= 0.8 {
            let (s0, f0) = prev;
            let t = if p.passing_mass_fraction > f0 {
                (0.8 - f0) / (p.passing_mass_fraction - f0)
            } else {
                1.0
            };
            return Some(s0 + t * (p.size_m - s0));
        }
        prev = (p.size_m, p.passing_mass_fraction);
    }
    None
}

/// The fatigue options of the crusher's chain: EN 1993-1-9 detail 160, half-cycle
/// residue, one year of continuous operation.
pub fn detail_160_one_year() -> Result<pipeline::FatigueOptions> {
    Ok(pipeline::FatigueOptions {
        curve: krossa_fatigue::Ec3Curve::new(krossa_fatigue::DetailCategory::parse("160")?),
        residue: krossa_fatigue::Residue::Half,
        operating_seconds: krossa_fatigue::SECONDS_PER_YEAR,
        bin_width_pa: None,
    })
}

/// Runs a crusher scenario into `out`; returns its summary.
pub fn run_scenario(
    text: &str,
    scenario_path: &Path,
    out: &Path,
    threads: Option<usize>,
    resume: Option<&Path>,
    ascii_vtu: bool,
    backend: Option<BackendKind>,
) -> Result<CrusherSummary> {
    let (scenario, mut crusher) = load_text(text, scenario_path)?;
    if let Some(trial) = crusher.info().free_rock_trial
        && trial.unstable()
    {
        let (dt, dt_c) = (scenario.dem.time_step_s, crusher.info().stable_time_step_s);
        eprintln!(
            "warning: {}: dem.time_step_s = {dt:e} s ({:.0}× the stable step estimate \
             {dt_c:e} s, allowed by dem.allow_unstable_time_step) is unstable for these \
             rocks: the first rock's elements alone, spinning and unloaded, reached {} bond \
             onsets and broke {} faces in {} steps{}. Breakage in this run is partly \
             numerical; lower dem.time_step_s (`krossa crusher info` shows the trial)",
            scenario_path.display(),
            dt / dt_c,
            trial.onsets,
            trial.broken_faces,
            trial.steps,
            if trial.non_finite {
                " and went non-finite"
            } else {
                ""
            }
        );
    }
    let schedule = Schedule::new(
        scenario.dem.time_step_s,
        1.0 / scenario.output.sample_rate_hz,
        scenario.output.vtk_interval_s,
        scenario.output.checkpoint_interval_s,
        scenario.duration_s,
    )
    .with_context(|| format!("{}", scenario_path.display()))?;
    let mut world = crusher
        .build_world()
        .with_context(|| format!("{}", scenario_path.display()))?;
    let resume_time = match resume {
        Some(path) => {
            let bytes = read_checkpoint(path)?;
            crusher
                .restore_checkpoint(&mut world, &bytes)
                .with_context(|| {
                    format!(
                        "{}: cannot resume {} from it",
                        path.display(),
                        scenario_path.display()
                    )
                })?;
            eprintln!(
                "resuming from {} at t = {} s",
                path.display(),
                world.time_s()
            );
            Some(world.time_s())
        }
        None => None,
    };
    let backend = backend.unwrap_or(scenario.backend);
    backend
        .check(&world)
        .with_context(|| format!("{}: backend {}", scenario_path.display(), backend.name()))?;
    let mut cpu = crate::progress::announced_backend(backend, threads.unwrap_or(scenario.threads))?;
    interrupt::install()?;
    let dir = RunDir::open(out, &world, &schedule, resume_time, ascii_vtu, "crusher")?;
    let mantle_header = format!("{}\n", krossa_loads::LOAD_COLUMNS.join(","));
    let mantle = open_samples(&out.join(MANTLE_LOADS), &mantle_header, resume_time)?;
    let chamber_header = format!("{}\n", ChamberSample::HEADER);
    let chamber = open_samples(&out.join(CHAMBER), &chamber_header, resume_time)?;
    let mut sink = CrusherSink {
        dir,
        crusher,
        mantle,
        chamber,
        out: out.to_path_buf(),
        error: None,
    };
    let started = std::time::Instant::now();
    let report = RunDriver::new(schedule).run(&mut *cpu, &mut world, &mut sink)?;
    let seconds = started.elapsed().as_secs_f64();
    sink.dir.progress.finish();
    if report.outcome == RunOutcome::Stopped {
        return Err(Interrupted(format!(
            "interrupted at t = {} s; resume with: krossa crusher run {} --out {} --resume {}",
            report.time_s,
            scenario_path.display(),
            out.display(),
            out.join(CHECKPOINT).display()
        ))
        .into());
    }
    let crusher = sink.crusher;
    drop(sink.mantle);
    drop(sink.chamber);
    finish(&scenario, scenario_path, &crusher, &world, out, seconds)
}

fn finish(
    scenario: &CrusherScenario,
    scenario_path: &Path,
    crusher: &Crusher,
    world: &World,
    out: &Path,
    seconds: f64,
) -> Result<CrusherSummary> {
    let info = crusher.info();
    let st = &crusher.state;
    // Product.
    let psd = crusher.product_psd();
    let mut text = String::from(
        "# product size distribution: sieve size (second-largest box side) and passing mass fraction\nsize_m,passing_mass_fraction\n",
    );
    for p in &psd {
        text.push_str(&format!("{},{}\n", p.size_m, p.passing_mass_fraction));
    }
    write_atomic(&out.join("product_psd.csv"), text.as_bytes())?;
    let mut text = String::from("time_s,mass_kg,sieve_size_m,elements\n");
    for p in &st.product {
        text.push_str(&format!(
            "{},{},{},{}\n",
            p.time_s, p.mass_kg, p.sieve_size_m, p.elements
        ));
    }
    write_atomic(&out.join("product.csv"), text.as_bytes())?;
    let mut text = String::from(
        "# liner wear along the height (liners at rest): liner_is_mantle 1 for the mantle, 0 for the concave;\n# Archard wear work per area, area-weighted mean depth, peak interval-mean pressure\nliner_is_mantle,z_low_m,z_high_m,area_m2,work_per_area_j_m2,depth_m,peak_pressure_pa\n",
    );
    for b in crusher.wear_profile(world, 20) {
        let name = u8::from(b.wall == krossa_crusher::MANTLE);
        text.push_str(&format!(
            "{name},{},{},{},{},{},{}\n",
            b.z_low_m, b.z_high_m, b.area_m2, b.work_per_area_j_m2, b.depth_m, b.peak_pressure_pa
        ));
    }
    write_atomic(&out.join("wear_profile.csv"), text.as_bytes())?;
    chamber_picture(crusher, world, out)?;
    // The chain on the mantle record.
    let record = pipeline::read_loads(&out.join(MANTLE_LOADS))?;
    let fs_hz = scenario.output.sample_rate_hz;
    let horizontal: Vec<f64> = record.force_n.iter().map(|f| f[0].hypot(f[1])).collect();
    let force_ratio = peak_ratio(&horizontal, fs_hz, info.eccentric_frequency_hz);
    let shaft = krossa_loads::ShaftModel::default_hydrocone();
    let mut spectral = pipeline::SpectralOptions {
        mark_hz: info.eccentric_frequency_hz,
        ..Default::default()
    };
    spectral.welch.nperseg = pipeline::nperseg_for(record.len(), spectral.welch.nperseg);
    let stress = krossa_loads::shaft_stress(&shaft, &record)?;
    let stress_ratio = peak_ratio(&stress.max_normal_pa, fs_hz, info.eccentric_frequency_hz);
    let fatigue_opts = detail_160_one_year()?;
    let case = run_case(
        &scenario_path
            .file_stem()
            .map_or("crusher".into(), |s| s.to_string_lossy().into_owned()),
        &record,
        None,
        &shaft,
        &spectral,
        &fatigue_opts,
        &out.join("shaft"),
    );
    let (damage, life) = match &case {
        Ok(c) => (Some(c.magnitude.damage_operating), c.magnitude.life_years),
        Err(e) => {
            eprintln!("note: the shaft chain did not run: {e:#}");
            (None, None)
        }
    };
    let holdup = Crusher::holdup_kg(world);
    let year_s = 365.25 * 86400.0;
    let tonnes_per_year = st.fed_mass_kg / world.time_s().max(1e-12) * year_s / 1000.0;
    let summary = CrusherSummary {
        scenario: scenario_path.display().to_string(),
        time_s: world.time_s(),
        steps: world.state().step,
        fed_mass_kg: st.fed_mass_kg,
        discharged_mass_kg: st.discharged_mass_kg,
        holdup_mass_kg: holdup,
        mass_balance_error: if st.fed_mass_kg > 0.0 {
            (st.fed_mass_kg - holdup - st.discharged_mass_kg) / st.fed_mass_kg
        } else {
            0.0
        },
        rocks_fed: st.next_rock,
        rocks_broken: st.rocks_broken,
        feed_deferred: st.deferred,
        bodies_lost: world.state().events.left_domain,
        pieces_discharged: st.product.len(),
        mean_power_w: st.energy_j / world.time_s().max(1e-12),
        specific_energy_kwh_t: if st.fed_mass_kg > 0.0 {
            st.energy_j / 3.6e6 / (st.fed_mass_kg / 1000.0)
        } else {
            0.0
        },
        throughput_kg_s: st.discharged_mass_kg / world.time_s().max(1e-12),
        p80_m: p80(&psd),
        css_m: info.css_m,
        oss_m: info.oss_m,
        eccentric_hz: info.eccentric_frequency_hz,
        force_psd_peak_ratio: force_ratio,
        stress_psd_peak_ratio: stress_ratio,
        damage_one_year: damage,
        life_years: life,
        damage_per_tonne: damage.map(|d| d / tonnes_per_year.max(1e-12)),
        core_penetrations: world.state().events.core_penetrations,
        stable_time_step_s: world.stable_time_step(),
        free_rock_trial: info.free_rock_trial,
        wall_seconds: seconds,
    };
    let mut text = serde_json::to_string_pretty(&summary)?;
    text.push('\n');
    write_atomic(&out.join("summary.json"), text.as_bytes())?;
    Ok(summary)
}

/// 2-D convex hull (monotone chain), counter-clockwise.
fn hull_2d(mut p: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut h: Vec<(f64, f64)> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let pts: Vec<(f64, f64)> = if pass == 0 {
            p.clone()
        } else {
            p.iter().rev().copied().collect()
        };
        for q in pts {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// The chamber at the end of the run as a vertical section through the axis (the x-z
/// plane, bodies whose centre is within 0.12 m of it), the paper's Figure 7: bodies
/// coloured by speed, liners (posed) by Archard wear work. `chamber.png` and `.svg`.
fn chamber_picture(crusher: &Crusher, world: &World, out: &Path) -> Result<()> {
    use crate::plot::{PolygonMap, render, viridis};
    let b = world.bodies();
    let v_max = (0..b.len())
        .filter(|&i| b.active[i])
        .map(|i| b.velocity[i].length())
        .fold(1e-9, f64::max);
    let mut polygons = Vec::new();
    // Liners: the meridian at azimuth 0 and π of each, posed, as thin bands.
    let profile = crusher.wear_profile(world, 20);
    let w_max = profile
        .iter()
        .map(|p| p.work_per_area_j_m2)
        .fold(1e-30, f64::max);
    let t = world.time_s();
    let r = crusher.resolved();
    for (wall, points, offset) in [
        (krossa_crusher::MANTLE, &r.liners.mantle.points, r.offset_z),
        (krossa_crusher::CONCAVE, &r.liners.concave.points, 0.0),
    ] {
        let place = world.walls()[wall].placement(t);
        for side in [1.0, -1.0] {
            let posed: Vec<(f64, f64)> = points
                .iter()
                .map(|p| {
                    let x = place.translation
                        + place.rotation * DVec3::new(side * p[0], 0.0, p[1] + offset);
                    (x.x, x.z)
                })
                .collect();
            for (k, seg) in posed.windows(2).enumerate() {
                let z_mid = 0.5 * (points[k][1] + points[k + 1][1]) + offset;
                let work = profile
                    .iter()
                    .find(|p| p.wall == wall && z_mid >= p.z_low_m && z_mid < p.z_high_m)
                    .map_or(0.0, |p| p.work_per_area_j_m2);
                let colour = if work > 0.0 {
                    viridis(work / w_max)
                } else {
                    plotters::style::RGBColor(120, 120, 120)
                };
                let (a, c) = (seg[0], seg[1]);
                let (dx, dz) = (c.0 - a.0, c.1 - a.1);
                let len = dx.hypot(dz).max(1e-12);
                let (nx, nz) = (-dz / len * 0.006, dx / len * 0.006);
                polygons.push((
                    vec![
                        (a.0 - nx, a.1 - nz),
                        (c.0 - nx, c.1 - nz),
                        (c.0 + nx, c.1 + nz),
                        (a.0 + nx, a.1 + nz),
                    ],
                    colour,
                ));
            }
        }
    }
    for i in (0..b.len()).filter(|&i| b.active[i] && b.position[i].y.abs() < 0.12) {
        let shape = &b.shapes[b.shape[i] as usize];
        let pts: Vec<(f64, f64)> = shape
            .vertices()
            .iter()
            .map(|v| {
                let x = b.position[i] + b.rotation[i] * *v;
                (x.x, x.z)
            })
            .collect();
        polygons.push((hull_2d(pts), viridis(b.velocity[i].length() / v_max)));
    }
    let map = PolygonMap {
        title: format!(
            "Chamber section y = 0 at t = {t:.2} s: bodies by speed (max {v_max:.2} m/s), liners by wear work"
        ),
        x_label: "x (m)".into(),
        y_label: "z (m)".into(),
        polygons,
        legend: vec![
            (viridis(0.0), "slow / no wear".into()),
            (viridis(1.0), format!("{v_max:.2} m/s / {w_max:.3e} J/m²")),
        ],
        window: None,
    };
    let mut dir = OutDir::new(out)?;
    render(&mut dir, "chamber", &map)?;
    dir.commit()?;
    Ok(())
}

fn print_summary(name: &str, s: &CrusherSummary) {
    println!(
        "== {name}: fed {:.1} kg ({} rocks), discharged {:.1} kg, held up {:.1} kg, lost {} bodies",
        s.fed_mass_kg, s.rocks_fed, s.discharged_mass_kg, s.holdup_mass_kg, s.bodies_lost
    );
    println!(
        "   power {:.1} kW, specific energy {:.3} kWh/t, P80 {}",
        s.mean_power_w * 1e-3,
        s.specific_energy_kwh_t,
        s.p80_m.map_or("-".into(), |p| format!("{:.1} mm", p * 1e3))
    );
    let r = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.1}"));
    println!(
        "   PSD peak at {:.2} Hz / median 1-20 Hz: horizontal force {}, shaft stress {}",
        s.eccentric_hz,
        r(s.force_psd_peak_ratio),
        r(s.stress_psd_peak_ratio)
    );
    println!(
        "   one year (detail 160): D = {}, life {} years",
        s.damage_one_year.map_or("-".into(), |d| format!("{d:.3e}")),
        s.life_years.map_or("-".into(), |l| format!("{l:.3e}"))
    );
}

/// Runs `krossa crusher`.
pub fn run(args: &CrusherArgs) -> Result<()> {
    match &args.command {
        CrusherCommand::Info { scenario } => {
            let (_, crusher) = load(scenario)?;
            println!("{}", serde_json::to_string_pretty(crusher.info())?);
            Ok(())
        }
        CrusherCommand::Run(a) => {
            let text = pipeline::read_text(&a.scenario)?;
            let s = run_scenario(
                &text,
                &a.scenario,
                &a.out,
                a.threads,
                a.resume.as_deref(),
                a.ascii_vtu,
                a.backend,
            )?;
            print_summary(&a.scenario.display().to_string(), &s);
            println!("{}", a.out.display());
            Ok(())
        }
        CrusherCommand::Compare(a) => super::crusher_compare::run(a),
        CrusherCommand::Demo {
            out,
            threads,
            backend,
        } => {
            for (name, text) in [("half-feed", DEMO_HALF), ("full-feed", DEMO_FULL)] {
                let path = PathBuf::from(format!("demo-{name}.toml"));
                let dir = out.join(name);
                let s = run_scenario(text, &path, &dir, Some(*threads), None, false, *backend)?;
                print_summary(name, &s);
            }
            let md = super::crusher_compare::compare_dirs(
                &out.join("half-feed"),
                &out.join("full-feed"),
                &out.join("compare"),
            )?;
            print!("{md}");
            println!("wrote {}", out.join("compare").display());
            Ok(())
        }
    }
}
