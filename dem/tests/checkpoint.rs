//! The checkpoint file and the run driver: compact (each distinct core once), versioned,
//! tied to its scenario, never a panic on a damaged file (seeded mutations), and a run
//! stopped, checkpointed and resumed by the driver produces the uninterrupted run's
//! samples, frames and checkpoints.

mod common;

use common::*;
use glam::{DQuat, DVec3};
use krossa_dem::{
    BodyInit, CHECKPOINT_HEADER_LEN, CheckpointHeader, CpuBackend, DemError, FeedSpec, RunDriver,
    RunOutcome, RunSink, Scenario, Schedule, ShapeKind, WallLoad, WallMotion, WallSpec, World,
    build_world, fnv1a64,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn pour(count: usize) -> Scenario {
    Scenario {
        duration_s: 0.02,
        threads: 1,
        backend: Default::default(),
        seed: 11,
        density_kg_m3: 2700.0,
        dilation_radius_m: 1e-3,
        dem: soft_config(-0.2, 0.4),
        output: Default::default(),
        walls: vec![WallSpec::Box {
            name: "box".into(),
            min_m: DVec3::ZERO,
            max_m: DVec3::new(0.08, 0.08, 0.2),
            open_top: true,
            motion: WallMotion::Fixed,
            wear_coefficient_per_pa: 0.0,
        }],
        feed: vec![FeedSpec {
            shape: ShapeKind::Icosahedron,
            count,
            size_m: 0.02,
            stretch_max: 1.3,
            region_min_m: DVec3::new(0.002, 0.002, 0.002),
            region_max_m: DVec3::new(0.078, 0.078, 0.2),
            velocity_m_s: DVec3::new(0.0, 0.0, -0.5),
        }],
    }
}

/// A cube of half side 2⁻⁷ m whose centre of mass is the dyadic point `c`: the body-frame
/// core is exact, so every such cube has bit-identical shape data.
fn dyadic_cube(c: DVec3, turn: f64) -> BodyInit {
    let h = 0.0078125;
    let mut b = box_body(DVec3::splat(h), DVec3::ZERO, 2700.0, 5e-4);
    let q = DQuat::from_rotation_z(turn);
    b.core_vertices_m = b.core_vertices_m.iter().map(|v| q * *v + c).collect();
    b.center_of_mass_m = c;
    b.principal_axes = DQuat::IDENTITY;
    b
}

/// Identical cores are stored once: eight identical cubes take less than a sixth of the
/// extra shape bytes of eight distinct ones, and a restore rebuilds every core, core
/// radius and body array bit for bit.
#[test]
fn identical_cores_are_stored_once_and_rebuilt_exactly() {
    let place = |k: usize| DVec3::new(0.0625 * k as f64, 0.0, 0.0);
    let same: Vec<_> = (0..8).map(|k| dyadic_cube(place(k), 0.0)).collect();
    let distinct: Vec<_> = (0..8)
        .map(|k| dyadic_cube(place(k), 0.01 * (k + 1) as f64))
        .collect();
    let w_same = World::new(free_config(1e-6), vec![], same).unwrap();
    let w_distinct = World::new(free_config(1e-6), vec![], distinct).unwrap();
    let n_same = w_same.checkpoint_bytes().unwrap().len();
    let n_distinct = w_distinct.checkpoint_bytes().unwrap().len();
    // A cube record: 8 vertices (24 floats, 9 bytes each in MessagePack) and 12 triangles.
    let record = 24 * 9;
    assert!(
        n_distinct - n_same > 6 * record,
        "same {n_same} B, distinct {n_distinct} B"
    );

    let s = pour(12);
    let mut a = build_world(&s).unwrap();
    run(&mut a, 200);
    let bytes = a.checkpoint_bytes().unwrap();
    let mut b = build_world(&s).unwrap();
    b.restore_checkpoint(&bytes).unwrap();
    assert_eq!(a.bodies(), b.bodies());
    assert_eq!(a.state(), b.state());
    assert_eq!(b.checkpoint_bytes().unwrap(), bytes);
}

/// The header names the format and the run: version, scenario hash, step and time.
#[test]
fn header_fields_and_scenario_identity() {
    let s = pour(6);
    let mut w = build_world(&s).unwrap();
    run(&mut w, 100);
    let bytes = w.checkpoint_bytes().unwrap();
    let h = CheckpointHeader::read(&bytes).unwrap();
    assert_eq!(&bytes[..8], b"KROSSACP");
    assert_eq!(h.version, 1);
    assert_eq!(h.scenario_hash, s.content_hash());
    assert_eq!(h.step, 100);
    assert_eq!(h.time_s, w.time_s());
    assert_eq!(h.payload_len as usize, bytes.len() - CHECKPOINT_HEADER_LEN);
    assert_eq!(h.payload_checksum, fnv1a64(&bytes[CHECKPOINT_HEADER_LEN..]));

    // threads and duration do not change the identity; anything else does.
    let mut t = s.clone();
    t.threads = 2;
    t.duration_s = 5.0;
    assert_eq!(t.content_hash(), s.content_hash());
    let mut other = s.clone();
    other.seed += 1;
    assert_ne!(other.content_hash(), s.content_hash());
    let mut longer = build_world(&t).unwrap();
    longer.restore_checkpoint(&bytes).unwrap();
    let mut wrong = build_world(&other).unwrap();
    match wrong.restore_checkpoint(&bytes) {
        Err(DemError::CheckpointScenario { found, expected }) => {
            assert_eq!((found, expected), (s.content_hash(), other.content_hash()))
        }
        r => panic!("expected a scenario mismatch, got {r:?}"),
    }
    // A newer format version and a JSON checkpoint of an earlier krossa.
    let mut newer = bytes.clone();
    newer[8..12].copy_from_slice(&2u32.to_le_bytes());
    let e = wrong.restore_checkpoint(&newer).unwrap_err();
    assert!(matches!(
        e,
        DemError::CheckpointVersion {
            found: 2,
            supported: 1
        }
    ));
    assert!(e.to_string().contains("newer"), "{e}");
    let e = wrong.restore_checkpoint(br#"{"time_s":0.0}"#).unwrap_err();
    assert!(e.to_string().contains("JSON checkpoint"), "{e}");
}

/// The TOML's comments, key order and number spelling do not change the identity.
#[test]
fn scenario_hash_ignores_formatting() {
    let a = r#"
duration_s = 0.1
dilation_radius_m = 1e-3
[[feed]]
shape = "box"
count = 2
size_m = 0.02
region_min_m = [0.0, 0.0, 0.0]
region_max_m = [0.1, 0.1, 0.1]
"#;
    let b = r#"# the same scenario
dilation_radius_m = 0.001   # 1 mm
duration_s = 0.3
threads = 2
[[feed]]
count = 2
shape = "box"
region_max_m = [0.1, 0.1, 0.1]
region_min_m = [0, 0, 0]
size_m = 2e-2
"#;
    let b_text = b;
    let (a, b) = (
        Scenario::from_toml(a).unwrap(),
        Scenario::from_toml(b).unwrap(),
    );
    assert_eq!(a.content_hash(), b.content_hash());
    // Nor does the backend: a CPU scenario serialises without the key (its hash is the one
    // it had before the key existed), and `backend = "gpu"` hashes the same.
    assert!(!serde_json::to_string(&a).unwrap().contains("backend"));
    let gpu = Scenario::from_toml(&format!("backend = \"gpu\"\n{b_text}")).unwrap();
    assert_eq!(gpu.backend, krossa_dem::BackendKind::Gpu);
    assert_eq!(gpu.content_hash(), a.content_hash());
    let err = Scenario::from_toml(&format!("backend = \"tpu\"\n{b_text}")).unwrap_err();
    assert!(err.to_string().contains("line 1"), "{err}");
}

/// 2,400 seeded mutations of a checkpoint (truncations, byte flips anywhere, byte flips
/// in the payload with the checksum made to match, so the decoder itself sees them):
/// none panics; every truncated or flipped file is refused with an error that names the
/// byte offset, the version or the scenario.
#[test]
fn mutated_checkpoints_are_refused_without_panic() {
    let s = pour(6);
    let mut w = build_world(&s).unwrap();
    run(&mut w, 300);
    let good = w.checkpoint_bytes().unwrap();
    let mut target = build_world(&s).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let named = |e: &DemError| {
        let m = e.to_string();
        m.contains("byte ") || m.contains("version") || m.contains("scenario")
    };
    let mut decoded_ok = 0;
    for k in 0..2400 {
        let mut bytes = good.clone();
        match k % 3 {
            0 => {
                let len = rng.random_range(0..good.len());
                bytes.truncate(len);
                let e = target.restore_checkpoint(&bytes).unwrap_err();
                assert!(named(&e), "truncation to {len}: {e}");
            }
            1 => {
                let flips = rng.random_range(1..4);
                for _ in 0..flips {
                    let at = rng.random_range(0..bytes.len());
                    bytes[at] ^= rng.random_range(1..=255u8);
                }
                if bytes == good {
                    continue;
                }
                let e = target.restore_checkpoint(&bytes).unwrap_err();
                assert!(named(&e), "flip: {e}");
            }
            _ => {
                let at = rng.random_range(CHECKPOINT_HEADER_LEN..bytes.len());
                bytes[at] ^= rng.random_range(1..=255u8);
                let sum = fnv1a64(&bytes[CHECKPOINT_HEADER_LEN..]);
                bytes[44..52].copy_from_slice(&sum.to_le_bytes());
                // Any outcome but a panic: a flipped float is still a valid state.
                if target.restore_checkpoint(&bytes).is_ok() {
                    decoded_ok += 1;
                    target.restore_checkpoint(&good).unwrap();
                }
            }
        }
    }
    // Most payload flips hit floats, which decode; the rest are structure errors.
    assert!(decoded_ok > 0 && decoded_ok < 800, "{decoded_ok}");
    target.restore_checkpoint(&good).unwrap();
    assert_eq!(target.state(), w.state());
}

#[derive(Debug, Default, PartialEq)]
struct Recorder {
    samples: Vec<(u64, Vec<WallLoad>)>,
    frames: Vec<(u64, u64, Vec<Vec<DVec3>>)>,
    checkpoints: Vec<(u64, Vec<u8>)>,
    stop_after_events: Option<usize>,
    events: usize,
    progress: Vec<(u64, u64)>,
}

impl RunSink for Recorder {
    type Error = DemError;
    fn sample(&mut self, world: &World, loads: &[WallLoad]) -> Result<(), DemError> {
        self.events += 1;
        self.samples.push((world.state().step, loads.to_vec()));
        Ok(())
    }
    fn frame(&mut self, world: &World, index: u64, f: &[Vec<DVec3>]) -> Result<(), DemError> {
        self.events += 1;
        self.frames.push((world.state().step, index, f.to_vec()));
        Ok(())
    }
    fn checkpoint(&mut self, world: &World, bytes: &[u8]) -> Result<(), DemError> {
        self.checkpoints.push((world.state().step, bytes.to_vec()));
        Ok(())
    }
    fn progress(&mut self, done: u64, total: u64) {
        self.progress.push((done, total));
    }
    fn stop_requested(&mut self) -> bool {
        self.stop_after_events.is_some_and(|n| self.events >= n)
    }
}

/// The driver's schedule: samples every 1/f_s, frames from 0, checkpoints at their
/// interval and at the end; a run stopped after some events (checkpoint at the stop),
/// restored from that checkpoint into a fresh world and continued, produces exactly the
/// uninterrupted run's remaining samples, frames and final checkpoints.
#[test]
fn driver_stop_and_resume_continues_the_schedule() {
    let s = pour(8);
    // dt = 1e-5 s: samples every 20 steps, frames every 50, checkpoints every 70, end 200.
    let schedule = Schedule::new(1e-5, 2e-4, Some(5e-4), Some(7e-4), 2e-3).unwrap();
    assert_eq!(
        (
            schedule.sample_every_steps,
            schedule.frame_every_steps,
            schedule.checkpoint_every_steps,
            schedule.end_step
        ),
        (20, Some(50), Some(70), 200)
    );
    let driver = RunDriver::new(schedule);
    let mut cpu = CpuBackend::new(1).unwrap();
    let mut whole = Recorder::default();
    let mut w = build_world(&s).unwrap();
    let r = driver.run(&mut cpu, &mut w, &mut whole).unwrap();
    assert_eq!(
        (r.outcome, r.first_step, r.last_step),
        (RunOutcome::Finished, 0, 200)
    );
    let steps = |v: &[(u64, Vec<WallLoad>)]| v.iter().map(|x| x.0).collect::<Vec<_>>();
    assert_eq!(
        steps(&whole.samples),
        (1..=10).map(|k| 20 * k).collect::<Vec<_>>()
    );
    let frames: Vec<(u64, u64)> = whole.frames.iter().map(|f| (f.0, f.1)).collect();
    assert_eq!(frames, vec![(0, 0), (50, 1), (100, 2), (150, 3), (200, 4)]);
    let cps: Vec<u64> = whole.checkpoints.iter().map(|c| c.0).collect();
    assert_eq!(cps, vec![70, 140, 200]);
    assert_eq!(whole.progress.first(), Some(&(0, 200)));
    assert_eq!(whole.progress.last(), Some(&(200, 200)));

    // Stop after 7 samples and frames (frame 0; samples at 20, 40; frame 50; samples at
    // 60, 80, 100 ...): the stop falls between checkpoint steps.
    let mut part = Recorder {
        stop_after_events: Some(7),
        ..Default::default()
    };
    let mut w1 = build_world(&s).unwrap();
    let r1 = driver.run(&mut cpu, &mut w1, &mut part).unwrap();
    assert_eq!(r1.outcome, RunOutcome::Stopped);
    let (stop_step, stop_bytes) = part.checkpoints.last().cloned().unwrap();
    assert_eq!(stop_step, r1.last_step);
    assert!(stop_step > 0 && stop_step < 200);
    let mut rest = Recorder::default();
    let mut w2 = build_world(&s).unwrap();
    w2.restore_checkpoint(&stop_bytes).unwrap();
    let r2 = driver.run(&mut cpu, &mut w2, &mut rest).unwrap();
    assert_eq!((r2.first_step, r2.last_step), (stop_step, 200));
    let mut samples = part.samples.clone();
    samples.extend(rest.samples.clone());
    assert_eq!(samples, whole.samples);
    let mut frames = part.frames.clone();
    frames.extend(rest.frames.clone());
    assert_eq!(frames, whole.frames);
    let after: Vec<_> = whole
        .checkpoints
        .iter()
        .filter(|c| c.0 > stop_step)
        .cloned()
        .collect();
    assert_eq!(rest.checkpoints, after);
    assert_eq!(w2.state(), w.state());
}

/// Bad schedules are errors naming the setting.
#[test]
fn bad_schedule_is_an_error() {
    let e = Schedule::new(1e-5, 0.0, None, None, 1.0).unwrap_err();
    assert!(e.to_string().contains("sample interval"), "{e}");
    let e = Schedule::new(1e-5, 1e-3, Some(-1.0), None, 1.0).unwrap_err();
    assert!(e.to_string().contains("vtk_interval_s"), "{e}");
    let mut s = pour(1);
    s.output.sample_rate_hz = f64::NAN;
    let e = Schedule::of_scenario(&s).unwrap_err();
    assert!(e.to_string().contains("sample_rate_hz"), "{e}");
}
