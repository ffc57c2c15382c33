//! The crusher end to end at library level: settings from the motion, the trigger's
//! momentum, the feeder's rate and sector, determinism and resume, the paper scenarios,
//! bad input, and the same run on the GPU backend.

use glam::DVec3;
use krossa_crusher::{AngularDistribution, Crusher, CrusherScenario, MANTLE};
use krossa_dem::{
    Backend, CpuBackend, DemError, GpuBackend, RunDriver, RunSink, Schedule, WallLoad, World,
};
use std::f64::consts::TAU;
use std::path::Path;

const DEMO: &str = include_str!("../scenarios/demo-half-feed.toml");

fn crusher(text: &str) -> Crusher {
    let s = CrusherScenario::from_toml(text).unwrap();
    Crusher::new(s.resolve(Path::new(".")).unwrap()).unwrap()
}

/// CSS and OSS measured on the mantle mesh as the wall motion poses it, at four
/// instants of the cycle: the smallest and largest per-azimuth gap between the posed
/// lower rim and the concave are the configured CSS (48 mm) and CSS + throw (76 mm)
/// within 0.5 mm (the rim is a ring of 72 vertices, so the extreme azimuth is sampled to
/// 5°: cos 2.5° of the 14 mm half-throw is 0.013 mm). The close side turns with the
/// precession.
#[test]
fn css_and_oss_follow_the_motion() {
    let c = crusher(DEMO);
    let walls = c.walls().unwrap();
    let mantle = &walls[MANTLE];
    let concave = &c.resolved().liners.concave;
    let f_hz = 290.0 / 60.0;
    let mut close_azimuths = Vec::new();
    for quarter in 0..4 {
        let t = quarter as f64 / (4.0 * f_hz);
        let p = mantle.placement(t);
        let (mut css, mut oss, mut at) = (f64::INFINITY, 0.0f64, 0.0);
        let z_rim = mantle
            .mesh
            .vertices()
            .iter()
            .map(|v| v.z)
            .fold(f64::INFINITY, f64::min);
        for v in mantle.mesh.vertices() {
            if (v.z - z_rim).abs() > 1e-9 {
                continue;
            }
            let x = p.translation + p.rotation * *v;
            let d = concave.distance([x.x.hypot(x.y), x.z]);
            if d < css {
                css = d;
                at = x.y.atan2(x.x);
            }
            oss = oss.max(d);
        }
        assert!((css - 0.048).abs() < 5e-4, "t = {t}: CSS {css}");
        assert!((oss - css - 0.028).abs() < 5e-4, "t = {t}: OSS {oss}");
        close_azimuths.push(at);
    }
    for w in close_azimuths.windows(2) {
        let turn = (w[1] - w[0]).rem_euclid(TAU);
        assert!((turn - TAU / 4.0).abs() < 0.1, "{close_azimuths:?}");
    }
}

/// The breakable trigger in the engine: a spinning rigid rock replaced by its bonded
/// elements keeps its linear and angular momentum (about the centre of mass) to 1e-9.
#[test]
fn trigger_conserves_momentum() {
    let s = CrusherScenario::from_toml(DEMO).unwrap();
    let rock = s.feed.rock(5, 3, 40, 2e-3, 2700.0).unwrap();
    let verts: Vec<DVec3> = rock
        .hull
        .vertices
        .iter()
        .map(|v| DVec3::from_array(*v))
        .collect();
    let mut init =
        krossa_dem::BodyInit::convex_polyhedron(verts, &rock.hull.faces, 2e-3, 2700.0).unwrap();
    init.velocity_m_s = DVec3::new(0.3, -1.2, -2.0);
    init.angular_velocity_rad_s = DVec3::new(4.0, -7.0, 11.0);
    let cfg = krossa_dem::DemConfig {
        gravity_m_s2: DVec3::ZERO,
        allow_unstable_time_step: true,
        ..s.dem.clone()
    };
    let mut w = World::new(cfg, Vec::new(), vec![init]).unwrap();
    let momentum = |w: &World| {
        let b = w.bodies();
        let (mut m, mut p, mut mx) = (0.0, DVec3::ZERO, DVec3::ZERO);
        for i in (0..b.len()).filter(|&i| b.active[i]) {
            m += b.mass_kg[i];
            p += b.mass_kg[i] * b.velocity[i];
            mx += b.mass_kg[i] * b.position[i];
        }
        let c = mx / m;
        let mut l = DVec3::ZERO;
        for i in (0..b.len()).filter(|&i| b.active[i]) {
            l += (b.position[i] - c).cross(b.mass_kg[i] * b.velocity[i]) + w.angular_momentum(i);
        }
        (p, l)
    };
    let (p0, l0) = momentum(&w);
    let mesh = w.to_body_frame(0, &rock.mesh);
    let law = s.bond.spring_law(2e-3).unwrap();
    w.break_rock(0, &mesh, 2e-3, 2700.0, &law).unwrap();
    let (p1, l1) = momentum(&w);
    assert!((p1 - p0).length() < 1e-9 * p0.length(), "{p0} -> {p1}");
    assert!((l1 - l0).length() < 1e-9 * l0.length(), "{l0} -> {l1}");
}

/// Records what a run produces, for comparisons.
#[derive(Default)]
struct Recorder {
    crusher: Option<Crusher>,
    rows: Vec<String>,
    checkpoints: Vec<(f64, Vec<u8>)>,
}

impl RunSink for Recorder {
    type Error = DemError;
    fn sample(&mut self, world: &World, loads: &[WallLoad]) -> Result<(), DemError> {
        let c = self.crusher.as_mut().unwrap();
        let s = c.sample(world, loads);
        self.rows
            .push(format!("{:?} {}", loads[MANTLE], s.csv_row()));
        Ok(())
    }
    fn interact(&mut self, world: &mut World) -> Result<(), DemError> {
        self.crusher
            .as_mut()
            .unwrap()
            .interact(world)
            .map_err(|e| DemError::InvalidConfig(e.to_string()))
    }
    fn frame(&mut self, _: &World, _: u64, _: &[Vec<DVec3>]) -> Result<(), DemError> {
        Ok(())
    }
    fn checkpoint(&mut self, world: &World, bytes: &[u8]) -> Result<(), DemError> {
        let c = self.crusher.as_ref().unwrap();
        let all = c
            .checkpoint_bytes(bytes)
            .map_err(|e| DemError::InvalidConfig(e.to_string()))?;
        self.checkpoints.push((world.time_s(), all));
        Ok(())
    }
}

/// A short, fast feed scenario: the demo with a 30 kg/s feed into a 60° sector at 90°,
/// `duration` s (rigid rocks only: none reaches the chamber yet), a checkpoint every
/// 0.06 s. Edited as a parsed scenario, so no edit can silently miss.
fn feed_scenario(duration: f64) -> String {
    let mut s = CrusherScenario::from_toml(DEMO).unwrap();
    s.duration_s = duration;
    s.feed.mass_rate_kg_s = 30.0;
    s.feed.distribution = AngularDistribution::Sector {
        center_deg: 90.0,
        width_deg: 60.0,
    };
    s.output.checkpoint_interval_s = Some(0.06);
    toml::to_string(&s).unwrap()
}

fn run(text: &str, threads: usize, resume: Option<&[u8]>) -> (Recorder, World) {
    run_on(text, &mut CpuBackend::new(threads).unwrap(), resume)
}

/// [`run`] on `backend`.
fn run_on(text: &str, backend: &mut dyn Backend, resume: Option<&[u8]>) -> (Recorder, World) {
    let s = CrusherScenario::from_toml(text).unwrap();
    let mut c = Crusher::new(s.resolve(Path::new(".")).unwrap()).unwrap();
    let mut world = c.build_world().unwrap();
    if let Some(bytes) = resume {
        c.restore_checkpoint(&mut world, bytes).unwrap();
    }
    let sch = Schedule::new(
        s.dem.time_step_s,
        1.0 / s.output.sample_rate_hz,
        None,
        s.output.checkpoint_interval_s,
        s.duration_s,
    )
    .unwrap();
    let mut rec = Recorder {
        crusher: Some(c),
        ..Default::default()
    };
    RunDriver::new(sch)
        .run(backend, &mut world, &mut rec)
        .unwrap();
    (rec, world)
}

/// The feeder delivers ṁ t within one rock, inside its sector, and the mass balance
/// holds; a run is identical on 1 and 2 threads, and resuming from its mid-run
/// checkpoint reproduces the rest of it.
#[test]
fn feeder_rate_sector_determinism_and_resume() {
    let text = feed_scenario(0.12);
    let (a, wa) = run(&text, 1, None);
    let ca = a.crusher.as_ref().unwrap();
    let st = &ca.state;
    let rock = ca.info().rock_mass_kg;
    let due = 30.0 * wa.time_s();
    assert!(
        (st.fed_mass_kg - due).abs() <= rock,
        "fed {} due {due}",
        st.fed_mass_kg
    );
    assert!(st.next_rock >= 1);
    for r in &st.rigid {
        let phi = r.center_m[1].atan2(r.center_m[0]).to_degrees();
        assert!(
            (60.0 - 1e-6..=120.0 + 1e-6).contains(&phi),
            "rock at {phi}°"
        );
    }
    let holdup = Crusher::holdup_kg(&wa);
    assert!(
        (holdup + st.discharged_mass_kg - st.fed_mass_kg).abs() < 1e-9 * st.fed_mass_kg.max(1.0)
    );
    let (b, _) = run(&text, 2, None);
    assert_eq!(a.rows, b.rows, "1 vs 2 threads");
    assert_eq!(
        a.checkpoints.last().unwrap().1,
        b.checkpoints.last().unwrap().1
    );
    // Resume from the checkpoint at 0.06 s.
    let (t_mid, mid) = a.checkpoints.first().unwrap().clone();
    assert!((t_mid - 0.06).abs() < 1e-6, "{t_mid}");
    let (r, _) = run(&text, 2, Some(&mid));
    let tail = &a.rows[a.rows.len() - r.rows.len()..];
    assert_eq!(tail, &r.rows[..], "resumed run differs");
    assert_eq!(
        a.checkpoints.last().unwrap().1,
        r.checkpoints.last().unwrap().1
    );
}

/// The crusher on the GPU backend, against the CPU: the demo fed at 30 kg/s and 6 m/s
/// (rigid rocks in the hopper and on the mantle head), run on the CPU to 0.46 s, then on
/// each backend from that checkpoint to 0.49 s (15,000 steps of 2e-6 s): the first rock
/// falls below the trigger in that interval and becomes 42 bonded elements (the world
/// changes between advances: the device uploads it afresh), which fall between mantle
/// and concave. Every 500 Hz sample the same bodies, elements, rigid rocks and broken
/// springs, the mantle force and moment and the chamber's power, hold-up and masses
/// within 1e-9 of their largest over the run (the mantle carries the rocks on its head:
/// up to 3.2 kN). Measured on lavapipe: largest difference 1.0e-12 of the column's
/// largest, in the mantle's moment about its axis (a sum of near-cancelling terms).
#[test]
fn the_crusher_runs_the_same_on_the_gpu() {
    let Some(mut gpu) = GpuBackend::for_test() else {
        return;
    };
    let mut s = CrusherScenario::from_toml(DEMO).unwrap();
    s.duration_s = 0.49;
    s.feed.mass_rate_kg_s = 30.0;
    s.feed.speed_m_s = 6.0;
    s.output.checkpoint_interval_s = Some(0.46);
    let text = toml::to_string(&s).unwrap();
    let (cpu, world_cpu) = run(&text, 2, None);
    let (t_mid, mid) = cpu.checkpoints.first().unwrap().clone();
    assert!((t_mid - 0.46).abs() < 1e-9, "{t_mid}");
    let (on_gpu, world_gpu) = run_on(&text, &mut gpu, Some(&mid));
    let tail = &cpu.rows[cpu.rows.len() - on_gpu.rows.len()..];
    assert_eq!(on_gpu.rows.len(), 15, "samples from 0.46 to 0.49 s");
    // Numbers of a row: the mantle load's six components, then the chamber sample's.
    let numbers = |row: &str| -> Vec<f64> {
        row.replace("DVec3", "")
            .split(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
            .filter_map(|w| w.parse::<f64>().ok())
            .collect()
    };
    let (a, b): (Vec<_>, Vec<_>) = (
        tail.iter().map(|r| numbers(r)).collect(),
        on_gpu.rows.iter().map(|r| numbers(r)).collect(),
    );
    let columns = a[0].len();
    let (mut worst, mut worst_at) = (0.0f64, 0);
    for k in 0..columns {
        let scale = a.iter().map(|r| r[k].abs()).fold(1e-300, f64::max);
        for (ra, rb) in a.iter().zip(&b) {
            assert_eq!(ra.len(), rb.len(), "{ra:?} vs {rb:?}");
            let d = (ra[k] - rb[k]).abs() / scale;
            if d > worst {
                (worst, worst_at) = (d, k);
            }
        }
    }
    let last = tail.last().unwrap();
    let peak_force = a
        .iter()
        .map(|r| r[..3].iter().map(|x| x * x).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    eprintln!("largest mantle force {peak_force:.1} N");
    assert!(peak_force > 100.0, "rocks on the mantle: {peak_force} N");
    eprintln!(
        "crusher on the GPU: {columns} columns, largest difference {worst:.2e} of the \
         column's largest (column {worst_at}); last sample {last}"
    );
    assert!(worst <= 1e-9, "{worst:e}");
    // The chamber sample's `elements` (`ChamberSample::HEADER`'s 8th, after the load's 6):
    // none at the first sample, a rock's worth at the last.
    let elements: Vec<f64> = b.iter().map(|r| r[13]).collect();
    assert!(
        elements[0] == 0.0 && elements[14] >= 40.0,
        "a rock becomes elements on the device: {elements:?}"
    );
    assert_eq!(world_cpu.bodies().len(), world_gpu.bodies().len());
}

/// The paper's scenarios (Tables 1-3) resolve to the paper's set-up and run 1,000
/// steps on the CPU.
#[test]
fn paper_scenarios_run_1000_steps() {
    for (name, text, rate) in [
        (
            "half",
            include_str!("../scenarios/paper-half-feed.toml"),
            16.0,
        ),
        (
            "full",
            include_str!("../scenarios/paper-full-feed.toml"),
            32.0,
        ),
    ] {
        let c = crusher(text);
        let i = c.info();
        assert!(
            (i.css_m - 0.048).abs() < 5e-4 && (i.throw_m - 0.028).abs() < 5e-4,
            "{name}"
        );
        assert_eq!(i.time_step_s, 5e-7);
        assert_eq!(i.feed_rate_kg_s, rate);
        assert!(
            (i.rocks_expected - rate * 12.0 / 2.743).abs() < 0.5,
            "{name}: {}",
            i.rocks_expected
        );
        assert!(
            (i.elements_per_rock_achieved - 123.0).abs() <= 12.3,
            "{name}"
        );
        let mut w = c.build_world().unwrap();
        let mut cpu = CpuBackend::new(2).unwrap();
        krossa_dem::Backend::advance(&mut cpu, &mut w, 1000).unwrap();
        assert_eq!(w.state().step, 1000);
    }
}

fn error_of(text: &str) -> String {
    let s = match CrusherScenario::from_toml(text) {
        Ok(s) => s,
        Err(e) => return e.to_string(),
    };
    match s.resolve(Path::new(".")) {
        Ok(r) => match Crusher::new(r) {
            Ok(_) => panic!("accepted"),
            Err(e) => e.to_string(),
        },
        Err(e) => e.to_string(),
    }
}

/// Bad input is an error naming the key.
#[test]
fn bad_input_names_the_key() {
    for (from, to, key) in [
        ("css_m = 0.048", "css_m = 0.0", "machine.css_m"),
        ("css_m = 0.048", "css_m = -0.01", "machine.css_m"),
        (
            "center_deg = 90.0",
            "center_deg = 400.0",
            "feed.distribution.center_deg",
        ),
        (
            "width_deg = 180.0",
            "width_deg = 0.0",
            "feed.distribution.width_deg",
        ),
        (
            "mass_rate_kg_s = 4.0",
            "mass_rate_kg_s = 5000.0",
            "feed.mass_rate_kg_s",
        ),
        ("speed_rpm = 290.0", "speed_rpm = nan", "machine.speed_rpm"),
        ("css_m = 0.048", "css_m = 0.048\ncss_mm = 48", "css_mm"),
        (
            "allow_unstable_time_step = true",
            "allow_unstable_time_step = false",
            "dem.time_step_s",
        ),
        (
            "coarse = { hopper_height_m = 0.15 }",
            "coarse = { feed_opening_m = 0.05 }",
            "chamber.coarse.feed_opening_m",
        ),
    ] {
        assert!(DEMO.contains(from), "{from}");
        let e = error_of(&DEMO.replace(from, to));
        assert!(e.contains(key), "{key}: {e}");
    }
    // A profile whose mantle crosses the concave: no gap.
    let dir = std::env::temp_dir().join(format!("krossa-crusher-profile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("p.csv"),
        "liner,r_m,z_m\nmantle,0.2,1.2\nmantle,0.8,0.6\nconcave,0.6,1.3\nconcave,0.7,0.5\n",
    )
    .unwrap();
    let text = DEMO.replace(
        "coarse = { hopper_height_m = 0.15 }",
        "profile_csv = \"p.csv\"",
    );
    let s = CrusherScenario::from_toml(&text).unwrap();
    let e = s.resolve(&dir).unwrap_err().to_string();
    assert!(e.contains("crosses") || e.contains("no gap"), "{e}");
    std::fs::write(dir.join("p.csv"), "liner,r_m,z_m\nmantle,0.2,oops\n").unwrap();
    let e = s.resolve(&dir).unwrap_err().to_string();
    assert!(
        e.contains("chamber.profile_csv") && e.contains("line 2"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// STL liners: the coarse chamber's liners revolved into STL surfaces (144 facets, finer
/// than the scenario's walls) give the same set-up as the built-in chamber — the height
/// offset within 0.5 mm, CSS and OSS within 0.5 mm of the configured 48 and 76 mm — and
/// the walls are the STL surfaces themselves. A box is not axisymmetric (its section's
/// radius varies by √2 round the axis): refused, naming the key and the file; a missing
/// file and a lone `mantle_stl` are refused naming their keys.
#[test]
fn stl_liners_give_the_same_set_up() {
    use krossa_crusher::{CoarseChamber, revolve};
    use krossa_geometry::{TriMesh, stl_bytes};
    let dir = std::env::temp_dir().join(format!("krossa-crusher-stl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mantle, concave) = CoarseChamber::default().profiles(0.062).unwrap();
    for (name, p) in [("mantle.stl", &mantle), ("concave.stl", &concave)] {
        let w = revolve(p, 0.0, 144).unwrap();
        let mesh = TriMesh {
            vertices: w.vertices().iter().map(|v| v.to_array()).collect(),
            triangles: w.triangles().to_vec(),
        };
        std::fs::write(dir.join(name), stl_bytes(&mesh)).unwrap();
    }
    let coarse_line = "coarse = { hopper_height_m = 0.15 }";
    assert!(DEMO.contains(coarse_line));
    let text = DEMO.replace(
        coarse_line,
        "coarse = { hopper_height_m = 0.15 }\nmantle_stl = \"mantle.stl\"\nconcave_stl = \"concave.stl\"",
    );
    let reference = CrusherScenario::from_toml(DEMO)
        .unwrap()
        .resolve(Path::new("."))
        .unwrap();
    let r = CrusherScenario::from_toml(&text)
        .unwrap()
        .resolve(&dir)
        .unwrap();
    assert!(
        (r.offset_z - reference.offset_z).abs() < 5e-4,
        "{} vs {}",
        r.offset_z,
        reference.offset_z
    );
    assert!((r.settings.css_m - 0.048).abs() < 5e-4, "{:?}", r.settings);
    assert!((r.settings.oss_m - 0.076).abs() < 5e-4, "{:?}", r.settings);
    let c = Crusher::new(r).unwrap();
    let walls = c.walls().unwrap();
    assert_eq!(
        walls[MANTLE].mesh.triangles().len(),
        revolve(&mantle, 0.0, 144).unwrap().triangles().len()
    );
    // A box is not a liner.
    let b = 0.5;
    let corners: Vec<[f64; 3]> = (0..8)
        .map(|k| {
            [
                if k & 1 == 0 { -b } else { b },
                if k & 2 == 0 { -b } else { b },
                if k & 4 == 0 { 0.6 } else { 1.2 },
            ]
        })
        .collect();
    let faces = [
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    let cube = TriMesh {
        vertices: corners,
        triangles: faces.to_vec(),
    };
    std::fs::write(dir.join("box.stl"), stl_bytes(&cube)).unwrap();
    let e = CrusherScenario::from_toml(&text.replace("\"mantle.stl\"", "\"box.stl\""))
        .unwrap()
        .resolve(&dir)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("chamber.mantle_stl") && e.contains("box.stl") && e.contains("axisymmetric"),
        "{e}"
    );
    let e = CrusherScenario::from_toml(&text.replace("\"mantle.stl\"", "\"none.stl\""))
        .unwrap()
        .resolve(&dir)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("chamber.mantle_stl") && e.contains("none.stl"),
        "{e}"
    );
    let e = CrusherScenario::from_toml(&text.replace("concave_stl = \"concave.stl\"", ""))
        .unwrap()
        .resolve(&dir)
        .unwrap_err()
        .to_string();
    assert!(e.contains("chamber.concave_stl"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
