//! The Archard wear record of walls: wear work Σ F_n |v_slip| dt against the impulse
//! balance and the friction dissipation, wear depth = (k_w/H) W / A, peak pressure, zero
//! wear at rest, determinism (1 and 2 threads, checkpoint/restart), bad coefficients.

mod common;

use common::{box_body, soft_config};
use glam::DVec3;
use krossa_dem::{
    Backend, CpuBackend, DemConfig, FeedSpec, Scenario, ShapeKind, WallMotion, WallSpec, World,
    build_world,
};

const R: f64 = 5e-4;
const RHO: f64 = 2700.0;
const G: f64 = 9.81;
const K_W: f64 = 1e-13;

/// A 40×40×20 mm block resting (2 µm above contact) on a 2×2 m plate at (x, y), in the
/// plate's triangle 0 (y < x) for the default position; dt = dt_c / 2.
fn block_on_plate(motion: WallMotion, mu: f64, at: DVec3, v0: DVec3) -> World {
    let mut cfg = DemConfig {
        characteristic_speed_m_s: 0.5,
        ..Default::default()
    };
    cfg.wall_contact.friction = mu;
    let half = DVec3::new(0.02, 0.02, 0.01);
    let mut block = box_body(half, at + DVec3::new(0.0, 0.0, half.z + R + 2e-6), RHO, R);
    block.velocity_m_s = v0;
    let plate = WallSpec::Plane {
        name: "plate".into(),
        center_m: DVec3::ZERO,
        normal: DVec3::Z,
        half_size_m: 1.0,
        wear_coefficient_per_pa: K_W,
        motion,
    }
    .build()
    .unwrap();
    cfg.time_step_s = 1.0;
    let dt_c = match World::new(cfg.clone(), vec![plate.clone()], vec![block.clone()]).err() {
        Some(krossa_dem::DemError::TimeStepTooLarge { stable_s, .. }) => stable_s,
        other => panic!("{other:?}"),
    };
    cfg.time_step_s = 0.5 * dt_c;
    World::new(cfg, vec![plate], vec![block]).unwrap()
}

/// A frictionless block resting on a plate that translates under it at v = 0.2 m/s for
/// 0.05 s: the slip is the plate speed, so the wear work is v ∫F_n dt.
/// (1) Exactly, by velocity Verlet's impulse balance, Σ_{n=1..N} F_n dt =
///     m g T + m Δv_z + (F_N − F_0) dt/2 (F the contact force on the block): agreement to
///     1e-9 relative (round-off of ~10⁴ sums).
/// (2) Against m g v T within 1e-3: the differences are the block's residual bounce
///     m Δv_z (it starts 2 µm above contact) and the end term F_N dt/2 (dt/2T ≈ 2.5e-5).
/// Depth = k_w/H · W / A per triangle (1e-12), the block stays on triangle 0, and the
/// peak pressure of triangle 0 × its area is the largest interval-mean normal force
/// (the wall's load per interval, 1e-9).
#[test]
fn wear_work_on_a_translating_plate_is_m_g_v_t() {
    let v = 0.2;
    let mut w = block_on_plate(
        WallMotion::Translation {
            velocity_m_s: DVec3::new(v, 0.0, 0.0),
        },
        0.0,
        DVec3::new(0.4, -0.4, 0.0),
        DVec3::ZERO,
    );
    let dt = w.config().time_step_s;
    let m = w.bodies().mass_kg[0];
    let f0 = w.bodies().force[0].z;
    let vz0 = w.bodies().velocity[0].z;
    let mut cpu = CpuBackend::new(1).unwrap();
    let per_sample = (1e-3 / dt).round() as u64;
    let samples = 50;
    let mut max_mean_normal: f64 = 0.0;
    let mut last = 0.0;
    for _ in 0..samples {
        cpu.advance(&mut w, per_sample).unwrap();
        let load = w.take_wall_samples().unwrap()[0];
        max_mean_normal = max_mean_normal.max(-load.force_n.z);
        last = -load.force_n.z;
    }
    let steps = per_sample * samples;
    let t = steps as f64 * dt;
    let wear = w.wall_wear()[0].clone();
    let work: f64 = wear.work_j.iter().sum();
    let fz = w.bodies().force[0].z;
    let dvz = w.bodies().velocity[0].z - vz0;
    let impulse = m * G * t + m * dvz + 0.5 * (fz - f0) * dt;
    eprintln!(
        "work {work:e} J, v·impulse {:e}, m g v T {:e}, Δv_z {dvz:e}",
        v * impulse,
        m * G * v * t
    );
    assert!(
        ((work - v * impulse) / work).abs() < 1e-9,
        "{work} vs {}",
        v * impulse
    );
    assert!(((work - m * G * v * t) / work).abs() < 1e-3);
    assert_eq!(wear.work_j[1], 0.0, "the block never touches triangle 1");
    // Depth from the coefficient.
    let mesh = w.walls()[0].mesh.clone();
    let depth = w.wear_depth_m(0);
    for (k, d) in depth.iter().enumerate() {
        let expected = K_W * wear.work_j[k] / mesh.triangle_area(k);
        assert!((d - expected).abs() <= 1e-12 * expected.abs());
    }
    // Peak pressure: the largest interval mean of the block's normal force over triangle
    // 0's area; the settled block's last interval carries its weight (1%).
    let a0 = mesh.triangle_area(0);
    let peak = wear.peak_pressure_pa[0] * a0;
    assert!(((peak - max_mean_normal) / max_mean_normal).abs() < 1e-9);
    assert_eq!(wear.peak_pressure_pa[1], 0.0);
    assert!(
        ((last - m * G) / (m * G)).abs() < 0.01,
        "{last} vs {}",
        m * G
    );
    // The wall frames carry the fields.
    let forces = w.take_triangle_forces();
    let vtu = String::from_utf8(krossa_dem::wall_vtu(
        &w,
        0,
        &forces[0],
        krossa_dem::VtuEncoding::Ascii,
    ))
    .unwrap();
    for name in ["wear_depth", "wear_work", "peak_pressure", "pressure"] {
        assert!(vtu.contains(&format!("Name=\"{name}\"")), "{name}");
    }
}

/// A block launched at v₀ = 0.1 m/s on a fixed plate (μ = 0.3) slides to rest: while it
/// slides the friction is μ F_n, so m dv = −μ F_n dt and the wear work is
/// ∫F_n v dt = m v₀² / (2μ) whatever F_n did (the landing bounce included); within 1e-3
/// (the elastic stage of the tangential spring before it reaches the Coulomb cap and
/// after the block stops, the block's slight pitch; 1.2e-5 observed).
#[test]
fn wear_work_of_a_sliding_block_is_its_energy_over_mu() {
    let (mu, v0) = (0.3, 0.1);
    let mut w = block_on_plate(
        WallMotion::Fixed,
        mu,
        DVec3::new(0.4, -0.4, 0.0),
        DVec3::new(-v0, 0.0, 0.0),
    );
    let dt = w.config().time_step_s;
    let stop = v0 / (mu * G);
    CpuBackend::new(1)
        .unwrap()
        .advance(&mut w, (1.5 * stop / dt) as u64)
        .unwrap();
    let m = w.bodies().mass_kg[0];
    assert!(w.bodies().velocity[0].length() < 1e-3, "still sliding");
    let work: f64 = w.wall_wear()[0].work_j.iter().sum();
    let expected = m * v0 * v0 / (2.0 * mu);
    eprintln!("work {work:e} J, m v0²/2μ {expected:e}");
    assert!(((work - expected) / expected).abs() < 1e-3);
}

/// A block set down at rest on a fixed plate has no slip: the wear work stays below
/// 1e-12 of m g · (1 mm/s) · T (round-off in the contact normals only).
#[test]
fn block_at_rest_does_not_wear() {
    let mut w = block_on_plate(
        WallMotion::Fixed,
        0.3,
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::ZERO,
    );
    let dt = w.config().time_step_s;
    let steps = (0.02 / dt) as u64;
    CpuBackend::new(1).unwrap().advance(&mut w, steps).unwrap();
    w.take_wall_samples();
    let m = w.bodies().mass_kg[0];
    let wear = &w.wall_wear()[0];
    let work: f64 = wear.work_j.iter().sum();
    let scale = m * G * 1e-3 * steps as f64 * dt;
    assert!(work.abs() <= 1e-12 * scale, "work {work:e} J");
    // The block does press on the plate (it straddles both triangles).
    let area = w.walls()[0].mesh.triangle_area(0);
    let p: f64 = wear.peak_pressure_pa.iter().sum::<f64>() * area;
    assert!(p > 0.9 * m * G, "peak normal force {p}");
}

/// Rocks tumbling in a rotating drum (k_w/H = 1e-12 /Pa).
fn drum_scenario() -> Scenario {
    Scenario {
        duration_s: 0.1,
        threads: 1,
        backend: Default::default(),
        seed: 5,
        density_kg_m3: 2700.0,
        dilation_radius_m: 1e-3,
        dem: soft_config(-0.3, 0.3),
        output: Default::default(),
        walls: vec![WallSpec::Drum {
            name: "drum".into(),
            center_m: DVec3::ZERO,
            axis: DVec3::Y,
            radius_m: 0.15,
            length_m: 0.1,
            segments: 32,
            wear_coefficient_per_pa: 1e-12,
            motion: WallMotion::Rotation {
                axis_point_m: DVec3::ZERO,
                axis: DVec3::Y,
                rate_rad_s: 4.0,
            },
        }],
        feed: vec![FeedSpec {
            shape: ShapeKind::Tetrahedron,
            count: 20,
            size_m: 0.02,
            stretch_max: 1.3,
            region_min_m: DVec3::new(-0.06, -0.03, -0.12),
            region_max_m: DVec3::new(0.06, 0.03, -0.04),
            velocity_m_s: DVec3::new(0.0, 0.0, -1.0),
        }],
    }
}

/// Advances in sample intervals of 100 steps (so peak pressures are updated).
fn advance_sampled(w: &mut World, cpu: &mut CpuBackend, steps: u64) {
    for _ in 0..steps / 100 {
        cpu.advance(w, 100).unwrap();
        w.take_wall_samples();
    }
}

/// The wear record is bit-identical for 1 and 2 threads, and checkpoint → restore →
/// continue equals the uninterrupted run (the record is part of the state).
#[test]
fn wear_record_is_deterministic_and_checkpointed() {
    let s = drum_scenario();
    let mut a = build_world(&s).unwrap();
    let mut b = build_world(&s).unwrap();
    advance_sampled(&mut a, &mut CpuBackend::new(1).unwrap(), 3000);
    let mut cpu2 = CpuBackend::new(2).unwrap();
    let mut first = build_world(&s).unwrap();
    advance_sampled(&mut first, &mut cpu2, 1500);
    let bytes = first.checkpoint_bytes().unwrap();
    drop(first);
    b.restore_checkpoint(&bytes).unwrap();
    advance_sampled(&mut b, &mut cpu2, 1500);
    let wear = &a.wall_wear()[0];
    let worn = wear.work_j.iter().filter(|&&x| x > 0.0).count();
    assert!(worn > 0, "the test must exercise wear");
    assert!(wear.peak_pressure_pa.iter().any(|&p| p > 0.0));
    assert_eq!(a.wall_wear(), b.wall_wear());
    assert_eq!(a.wear_depth_m(0), b.wear_depth_m(0));
    assert_eq!(a.checkpoint_bytes().unwrap(), b.checkpoint_bytes().unwrap());
}

/// A negative or NaN coefficient in a scenario file is refused, naming the key.
#[test]
fn bad_wear_coefficient_is_named() {
    for bad in ["-1e-12", "nan", "inf"] {
        let text = format!(
            "duration_s = 0.1\ndilation_radius_m = 1e-3\n\n[[walls]]\nkind = \"plane\"\n\
             name = \"liner\"\ncenter_m = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n\
             half_size_m = 1.0\nwear_coefficient_per_pa = {bad}\n"
        );
        let err = Scenario::from_toml(&text).unwrap_err().to_string();
        assert!(
            err.contains("wear_coefficient_per_pa") && err.contains("liner"),
            "{bad}: {err}"
        );
    }
    let ok = "duration_s = 0.1\ndilation_radius_m = 1e-3\n\n[[walls]]\nkind = \"plane\"\n\
              center_m = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nhalf_size_m = 1.0\n\
              wear_coefficient_per_pa = 1e-12\n";
    let s = Scenario::from_toml(ok).unwrap();
    assert_eq!(s.walls[0].wear_coefficient_per_pa(), 1e-12);
    // A wall built in code is checked by the world as well.
    let mut wall = s.walls[0].build().unwrap();
    wall.wear_coefficient_per_pa = -1.0;
    let err = World::new(DemConfig::default(), vec![wall], vec![])
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("wear_coefficient_per_pa"), "{err}");
}

/// Regression: every wall pair reads its own tangential springs. The CPU's reduction
/// gave each wall pair of a 128-pair chunk the history range of the chunk's start, so a
/// second sliding body read (and, with the same feature key, continued) the first one's
/// springs. Two blocks slide on the plate (μ = 0.5) in different directions, 0.8 m apart;
/// block 0 alone does exactly what it does beside block 1, and block 1's springs point
/// along its own slip.
#[test]
fn wall_springs_belong_to_their_own_pair() {
    let at = DVec3::new(0.4, -0.4, 0.0);
    let mut alone = block_on_plate(WallMotion::Fixed, 0.5, at, DVec3::new(0.3, 0.0, 0.0));
    let mut beside = alone.clone();
    let half = DVec3::new(0.02, 0.02, 0.01);
    let mut other = box_body(half, DVec3::new(-0.4, 0.4, half.z + R + 2e-6), RHO, R);
    other.velocity_m_s = DVec3::new(0.0, -0.3, 0.0);
    beside.add_bodies(vec![other]).unwrap();
    let mut cpu = CpuBackend::new(1).unwrap();
    cpu.advance(&mut alone, 3000).unwrap();
    cpu.advance(&mut beside, 3000).unwrap();
    assert_eq!(alone.bodies().position[0], beside.bodies().position[0]);
    assert_eq!(alone.bodies().velocity[0], beside.bodies().velocity[0]);
    let (a, b) = (&alone.state().wall_pairs, &beside.state().wall_pairs);
    assert_eq!(a.history(0), b.history(0));
    let springs = b.history(1);
    assert!(!springs.is_empty(), "block 1 rests on the plate");
    for e in springs {
        let xi = e.tangential;
        assert!(
            xi.y > 0.0 && xi.y.abs() > 1e3 * xi.x.abs(),
            "block 1 slides along -y: {xi}"
        );
    }
}
