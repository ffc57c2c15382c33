//! Engine checks: free rigid-body rotation, a settled bed's weight, determinism across
//! thread counts, checkpoint/restart, and bad input.

mod common;

use common::*;
use glam::{DQuat, DVec3};
use krossa_dem::{
    Backend, CpuBackend, DemError, FeedSpec, Scenario, ShapeKind, WallMotion, WallSpec, World,
    build_world,
};

/// A free asymmetric box (semi-axes 3:2:1 cm) spun about an axis near the unstable middle
/// axis, no gravity, 10⁵ steps of dt = 1e-4 s (|ω| dt ≈ 1e-3): the world angular
/// momentum drifts by < 1e-6 relative (the splitting conserves it exactly; what is left
/// is round-off), and the kinetic energy stays within 1e-5 relative (bounded O(dt²)
/// error of a symplectic scheme, no secular drift).
#[test]
fn free_tumbling_body_conserves_momentum_and_energy() {
    let mut body = box_body(DVec3::new(0.03, 0.02, 0.01), DVec3::ZERO, 2700.0, 5e-4);
    body.angular_velocity_rad_s = DVec3::new(0.3, 8.0, 0.4);
    let mut cfg = free_config(1e-4);
    // A lone body has no contact stiffness to respect; the contact-based guard would ask
    // for a much smaller step than free rotation needs.
    cfg.allow_unstable_time_step = true;
    let mut w = World::new(cfg, vec![], vec![body]).unwrap();
    let l0 = w.angular_momentum(0);
    let e0 = w.kinetic_energy();
    let mut cpu = CpuBackend::new(1).unwrap();
    let mut worst_e: f64 = 0.0;
    for _ in 0..100_000 {
        cpu.advance(&mut w, 1).unwrap();
        worst_e = worst_e.max(((w.kinetic_energy() - e0) / e0).abs());
    }
    let drift = (w.angular_momentum(0) - l0).length() / l0.length();
    eprintln!("L drift {drift:e}, worst energy error {worst_e:e}");
    assert!(drift < 1e-6, "angular momentum drift {drift}");
    assert!(worst_e < 1e-5, "energy error {worst_e}");
    // The body did tumble (near the middle axis the motion is far from a steady spin).
    let w_end = w.angular_velocity(0);
    assert!((w_end - DVec3::new(0.3, 8.0, 0.4)).length() > 1.0);
}

fn pour_scenario(count: usize, shape: ShapeKind) -> Scenario {
    Scenario {
        duration_s: 0.1,
        threads: 1,
        backend: Default::default(),
        seed: 3,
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
            shape,
            count,
            size_m: 0.02,
            stretch_max: 1.3,
            region_min_m: DVec3::new(0.002, 0.002, 0.002),
            region_max_m: DVec3::new(0.078, 0.078, 0.2),
            velocity_m_s: DVec3::ZERO,
        }],
    }
}

/// 27 octahedra poured into a box (E = 30 MPa and restitution 0.2 so that the bed
/// settles within the test's time budget; the laws scale), settled for 0.5 s at
/// dt = dt_c/2: the box carries the bed's weight, |F_z + W| < 1% W, averaged over the
/// last 0.05 s, with the bed quasi-static (kinetic energy < 1e-3 of m g h, h = rock size;
/// what remains is cm/s-scale jitter of single rocks: feature contacts switching on
/// and off inject a little energy, a known limit of closest-feature contact).
#[test]
fn settled_bed_weighs_on_its_box() {
    let mut s = pour_scenario(27, ShapeKind::Octahedron);
    s.dem.body_material.young_modulus_pa = 3e7;
    s.dem.wall_material.young_modulus_pa = 3e7;
    s.dem.body_contact.restitution = 0.2;
    s.dem.wall_contact.restitution = 0.2;
    s.dem.allow_unstable_time_step = true;
    let dt_c = build_world(&s).unwrap().stable_time_step().unwrap();
    s.dem.allow_unstable_time_step = false;
    s.dem.time_step_s = 0.5 * dt_c;
    let mut w = build_world(&s).unwrap();
    let mut cpu = CpuBackend::new(1).unwrap();
    let dt = w.config().time_step_s;
    // The last rocks come to rest between 0.35 and 0.45 s (how late depends on round-off
    // in the collisions); by 0.45 s the kinetic energy is ~1e-6 m g h.
    cpu.advance(&mut w, (0.45 / dt) as u64).unwrap();
    w.take_wall_samples();
    cpu.advance(&mut w, (0.05 / dt) as u64).unwrap();
    let load = w.take_wall_samples().unwrap()[0];
    let weight: f64 = w.bodies().mass_kg.iter().sum::<f64>() * 9.81;
    let m_g_h = weight * 0.02;
    eprintln!(
        "dt {dt:e}, F = {:?}, W = {weight}, KE = {:e}",
        load.force_n,
        w.kinetic_energy()
    );
    assert_eq!(w.state().events.left_domain, 0);
    assert_eq!(w.state().events.core_penetrations, 0);
    assert!(
        w.kinetic_energy() < 1e-3 * m_g_h,
        "bed not at rest: KE {}",
        w.kinetic_energy()
    );
    assert!(
        ((load.force_n.z + weight) / weight).abs() < 0.01,
        "F_z {} vs W {weight}",
        load.force_n.z
    );
    assert!(load.force_n.x.abs() < 0.01 * weight && load.force_n.y.abs() < 0.01 * weight);
}

/// The same pour on 1 and on 2 threads gives bit-identical states (fixed chunks,
/// reduction in pair order).
#[test]
fn one_and_two_threads_are_bit_identical() {
    let mut s = pour_scenario(40, ShapeKind::Tetrahedron);
    s.feed[0].velocity_m_s = DVec3::new(0.0, 0.0, -0.5);
    let mut a = build_world(&s).unwrap();
    let mut b = build_world(&s).unwrap();
    CpuBackend::new(1).unwrap().advance(&mut a, 3000).unwrap();
    CpuBackend::new(2).unwrap().advance(&mut b, 3000).unwrap();
    let (cb, cw) = a.contact_counts();
    assert!(cb + cw > 0, "the test must exercise contacts");
    assert_eq!(a.checkpoint_bytes().unwrap(), b.checkpoint_bytes().unwrap());
}

/// The backend's scratch never changes a result: a world stepped by one backend in one
/// call, by a backend that steps another world (and a clone of this one) in between, and
/// by a fresh backend half way, with bodies added between calls, ends bit-identical.
#[test]
fn backend_scratch_never_changes_a_result() {
    let mut s = pour_scenario(40, ShapeKind::Tetrahedron);
    s.feed[0].velocity_m_s = DVec3::new(0.0, 0.0, -0.5);
    let extra = || {
        vec![box_body(
            DVec3::splat(0.004),
            DVec3::new(0.04, 0.04, 0.19),
            2700.0,
            5e-4,
        )]
    };
    let mut reference = build_world(&s).unwrap();
    let mut cpu = CpuBackend::new(2).unwrap();
    cpu.advance(&mut reference, 4000).unwrap();
    reference.add_bodies(extra()).unwrap();
    cpu.advance(&mut reference, 4000).unwrap();

    let mut other = build_world(&pour_scenario(20, ShapeKind::Icosahedron)).unwrap();
    let mut w = build_world(&s).unwrap();
    let mut shared = CpuBackend::new(2).unwrap();
    for _ in 0..5 {
        shared.advance(&mut w, 800).unwrap();
        shared.advance(&mut other, 7).unwrap();
    }
    w.add_bodies(extra()).unwrap();
    let mut twin = w.clone();
    shared.advance(&mut twin, 11).unwrap();
    shared.advance(&mut w, 1500).unwrap();
    CpuBackend::new(1).unwrap().advance(&mut w, 2500).unwrap();
    let (cb, cw) = reference.contact_counts();
    assert!(cb > 0 && cw > 0, "the test must exercise contacts");
    assert_eq!(
        reference.checkpoint_bytes().unwrap(),
        w.checkpoint_bytes().unwrap()
    );
}

/// Checkpoint → restore into a fresh world → continue equals the uninterrupted run, bit
/// for bit (positions, contact histories, pair lists, sample sums).
#[test]
fn checkpoint_restore_continue_is_identical() {
    let mut s = pour_scenario(40, ShapeKind::Icosahedron);
    s.feed[0].velocity_m_s = DVec3::new(0.0, 0.0, -0.5);
    let mut cpu = CpuBackend::new(2).unwrap();
    let mut whole = build_world(&s).unwrap();
    cpu.advance(&mut whole, 3000).unwrap();
    let mut first = build_world(&s).unwrap();
    cpu.advance(&mut first, 1500).unwrap();
    let bytes = first.checkpoint_bytes().unwrap();
    drop(first);
    let mut resumed = build_world(&s).unwrap();
    resumed.restore_checkpoint(&bytes).unwrap();
    cpu.advance(&mut resumed, 1500).unwrap();
    assert!(whole.contact_counts().0 > 0);
    assert_eq!(
        whole.checkpoint_bytes().unwrap(),
        resumed.checkpoint_bytes().unwrap()
    );
    assert_eq!(whole.bodies().position, resumed.bodies().position);
}

/// Bodies overlapping beyond the tolerance at start are refused with both ids.
#[test]
fn initial_overlap_is_an_error() {
    let a = box_body(DVec3::splat(0.01), DVec3::ZERO, 2700.0, 5e-4);
    let b = box_body(
        DVec3::splat(0.01),
        DVec3::new(0.0205, 0.0, 0.0),
        2700.0,
        5e-4,
    );
    match World::new(free_config(1e-8), vec![], vec![a, b]) {
        Err(DemError::InitialOverlap {
            a: 0,
            b: Some(1),
            overlap_m,
            ..
        }) => {
            assert!((overlap_m - 5e-4).abs() < 1e-9)
        }
        other => panic!("expected an overlap error, got {other:?}"),
    }
}

/// A time step above 2 dt_c is refused; between dt_c and 2 dt_c it runs with a warning;
/// `allow_unstable_time_step` overrides the refusal.
#[test]
fn time_step_guard() {
    let a = box_body(DVec3::splat(0.01), DVec3::ZERO, 2700.0, 5e-4);
    let dt_c = match World::new(free_config(1.0), vec![], vec![a.clone()]) {
        Err(DemError::TimeStepTooLarge { stable_s, .. }) => stable_s,
        other => panic!("{other:?}"),
    };
    let w = World::new(free_config(1.5 * dt_c), vec![], vec![a.clone()]).unwrap();
    assert_eq!(w.time_step_warning(), Some((1.5 * dt_c, dt_c)));
    let w = World::new(free_config(0.5 * dt_c), vec![], vec![a.clone()]).unwrap();
    assert_eq!(w.time_step_warning(), None);
    let mut cfg = free_config(3.0 * dt_c);
    assert!(World::new(cfg.clone(), vec![], vec![a.clone()]).is_err());
    cfg.allow_unstable_time_step = true;
    assert!(World::new(cfg, vec![], vec![a]).is_ok());
}

/// A body that leaves the domain is deactivated and counted, the others go on.
#[test]
fn leaving_the_domain_is_counted() {
    let mut a = box_body(DVec3::splat(0.01), DVec3::ZERO, 2700.0, 5e-4);
    a.velocity_m_s = DVec3::new(10.0, 0.0, 0.0);
    let b = box_body(DVec3::splat(0.01), DVec3::new(0.0, 0.1, 0.0), 2700.0, 5e-4);
    let mut cfg = free_config(1e-5);
    cfg.allow_unstable_time_step = true;
    cfg.domain_min_m = DVec3::splat(-0.5);
    cfg.domain_max_m = DVec3::splat(0.5);
    let mut w = World::new(cfg, vec![], vec![a, b]).unwrap();
    run(&mut w, 10_000);
    assert_eq!(w.state().events.left_domain, 1);
    assert!(!w.bodies().active[0] && w.bodies().active[1]);
}

/// NaN in the state stops the run with an error naming the body, never a silent NaN run.
#[test]
fn nan_state_is_an_error() {
    let a = box_body(DVec3::splat(0.01), DVec3::ZERO, 2700.0, 5e-4);
    let mut w = World::new(free_config(1e-7), vec![], vec![a]).unwrap();
    w.set_velocity(0, DVec3::new(f64::NAN, 0.0, 0.0), DVec3::ZERO);
    let mut cpu = CpuBackend::new(1).unwrap();
    match cpu.advance(&mut w, 1) {
        Err(DemError::NonFinite { body: 0, step: 1 }) => {}
        other => panic!("expected NonFinite, got {other:?}"),
    }
    // Rotation about an axis keeps a drum's material points on their circles.
    let spec = WallSpec::Drum {
        name: "drum".into(),
        center_m: DVec3::ZERO,
        axis: DVec3::Y,
        radius_m: 0.2,
        length_m: 0.1,
        segments: 24,
        motion: WallMotion::Rotation {
            axis_point_m: DVec3::ZERO,
            axis: DVec3::Y,
            rate_rad_s: 2.0,
        },
        wear_coefficient_per_pa: 0.0,
    };
    let wall = spec.build().unwrap();
    let pl = wall.placement(0.3);
    let p0 = wall.mesh.vertices()[0];
    let p = pl.translation + pl.rotation * p0;
    assert!((p.length() - p0.length()).abs() < 1e-12);
    assert!((pl.rotation.angle_between(DQuat::IDENTITY) - 0.6).abs() < 1e-12);
}

/// The shipped example scenarios parse and build (walls, feeds without overlap, a time
/// step within the guard).
#[test]
fn example_scenarios_build() {
    for name in [
        "rocks_in_box.toml",
        "rotating_drum.toml",
        "generated_rocks_in_box.toml",
    ] {
        let path = format!("{}/scenarios/{name}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        let s = Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
        let w = build_world(&s).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert!(w.bodies().len() >= 40, "{path}");
        assert_eq!(w.time_step_warning(), None, "{path}");
    }
}

/// A bad scenario names what is wrong (unknown key, with its line).
#[test]
fn bad_scenario_is_explained() {
    let err =
        Scenario::from_toml("duration_s = 1.0\ndilation_radius_m = 1e-3\nbogus = 3\n").unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("bogus") && msg.contains("line 3"), "{msg}");
}

/// Excluded pairs (bonded elements) have no contact; including them again restores it.
#[test]
fn excluded_pairs_do_not_touch() {
    let a = box_body(DVec3::splat(0.01), DVec3::ZERO, 2700.0, 5e-4);
    // Faces 0.9 mm apart: dilated shells overlap by 0.1 mm (< tolerance 0.125 mm).
    let b = box_body(
        DVec3::splat(0.01),
        DVec3::new(0.0209, 0.0, 0.0),
        2700.0,
        5e-4,
    );
    let mut w = World::new(free_config(1e-8), vec![], vec![a, b]).unwrap();
    assert!(w.contact_counts().0 > 0);
    w.exclude_pair(1, 0);
    run(&mut w, 1);
    assert_eq!(w.contact_counts().0, 0);
    assert_eq!(w.bodies().force[0], DVec3::ZERO);
    w.include_pair(0, 1);
    run(&mut w, 1);
    assert!(w.contact_counts().0 > 0);
    assert!(w.bodies().force[0].x < 0.0, "a is pushed away from b");
}

/// A feed of generated crushed-aggregate rocks: every rock is a distinct hull from the
/// geometry generator (its own seed), fits its lattice cell (circumscribed diameter =
/// size), the same scenario seed rebuilds the same rocks, and a short pour runs with no
/// interpenetration.
#[test]
fn generated_rock_feed_is_reproducible_and_runs() {
    let mut s = pour_scenario(20, ShapeKind::Generated);
    s.dem.allow_unstable_time_step = true;
    let dt_c = build_world(&s).unwrap().stable_time_step().unwrap();
    s.dem.allow_unstable_time_step = false;
    s.dem.time_step_s = 0.5 * dt_c;
    let a = build_world(&s).unwrap();
    let b = build_world(&s).unwrap();
    assert_eq!(a.bodies().mass_kg, b.bodies().mass_kg);
    let masses = &a.bodies().mass_kg;
    assert_eq!(masses.len(), 20);
    assert!(masses.iter().all(|m| *m > 0.0));
    let distinct = masses.windows(2).filter(|w| w[0] != w[1]).count();
    assert!(distinct >= 15, "rocks should differ: {masses:?}");
    let size = s.feed[0].size_m;
    // A rock of circumscribed diameter `size` has less volume than its sphere.
    let sphere = std::f64::consts::PI / 6.0 * size.powi(3) * s.density_kg_m3;
    assert!(masses.iter().all(|m| *m < sphere), "{masses:?} vs {sphere}");
    let mut w = a;
    let mut cpu = CpuBackend::new(1).unwrap();
    let steps = (0.02 / w.config().time_step_s) as u64;
    cpu.advance(&mut w, steps).unwrap();
    assert_eq!(w.state().events.core_penetrations, 0);
    assert_eq!(w.state().events.left_domain, 0);
}
