//! Physics checks of the contact laws inside the engine: restitution, friction on an
//! incline, a settled bed's weight on its box.

mod common;

use common::*;
use glam::{DQuat, DVec3};
use krossa_contact::WallMesh;
use krossa_dem::{Backend, BodyInit, CpuBackend, DemConfig, Wall, WallMotion, World};

const R: f64 = 5e-4;
const RHO: f64 = 2700.0;

/// Two 10 mm tetrahedra approach at 1 m/s; returns the measured restitution
/// (separation speed / approach speed along z) and the largest feature-contact count seen.
fn collide(a: [DVec3; 4], b: [DVec3; 4]) -> (f64, usize) {
    let mut ba = BodyInit::tetrahedron(a, R, RHO).unwrap();
    let mut bb = BodyInit::tetrahedron(b, R, RHO).unwrap();
    ba.velocity_m_s = DVec3::new(0.0, 0.0, 0.5);
    bb.velocity_m_s = DVec3::new(0.0, 0.0, -0.5);
    let mut cfg = free_config(1.0);
    cfg.characteristic_speed_m_s = 1.0;
    // dt = stable estimate / 10: ~300 steps per contact, so the Verlet error is far below 2%.
    let probe = World::new(cfg.clone(), vec![], vec![ba.clone(), bb.clone()]).err();
    let dt_c = match probe {
        Some(krossa_dem::DemError::TimeStepTooLarge { stable_s, .. }) => stable_s,
        other => panic!("expected the guard to refuse dt = 1 s, got {other:?}"),
    };
    cfg.time_step_s = dt_c / 10.0;
    let mut w = World::new(cfg, vec![], vec![ba, bb]).unwrap();
    let approach = w.bodies().velocity[0].z - w.bodies().velocity[1].z;
    let (mut touched, mut max_contacts) = (false, 0);
    let mut cpu = CpuBackend::new(1).unwrap();
    for _ in 0..200_000 {
        cpu.advance(&mut w, 1).unwrap();
        let n = w.contact_counts().0;
        max_contacts = max_contacts.max(n);
        touched |= n > 0;
        if touched && n == 0 {
            break;
        }
    }
    assert!(touched, "the bodies never touched");
    let sep = w.bodies().velocity[1].z - w.bodies().velocity[0].z;
    (sep / approach, max_contacts)
}

/// Head-on (apex onto the centre of the other's face, along the line of centres):
/// restitution within ±2% of the set 0.5 — one vertex-face contact.
#[test]
fn restitution_head_on_vertex_face() {
    let edge = 0.01;
    let h = edge * (2.0f64 / 3.0).sqrt();
    let a = regular_tet(edge, DVec3::ZERO, DQuat::IDENTITY);
    let gap = 1e-4;
    let zb = 0.75 * h + 0.25 * h + gap + 2.0 * R; // b's base face above a's apex (cores ~ shrunk: gap grows a bit)
    let b = regular_tet(edge, DVec3::new(0.0, 0.0, zb), DQuat::IDENTITY);
    let (e, n) = collide(a, b);
    eprintln!("restitution {e}, {n} contacts");
    assert_eq!(n, 1, "one vertex-face contact");
    assert!((e - 0.5).abs() < 0.01, "restitution {e}");
}

/// Face-on (a's top face under b's bottom face, turned 60°: six crossing edges):
/// restitution within ±2% of 0.5 — damping is shared over the pair's contacts.
#[test]
fn restitution_face_on() {
    let edge = 0.01;
    let h = edge * (2.0f64 / 3.0).sqrt();
    let flip = DQuat::from_rotation_x(std::f64::consts::PI)
        * DQuat::from_rotation_z(std::f64::consts::FRAC_PI_3);
    let a = regular_tet(edge, DVec3::ZERO, flip);
    let gap = 1e-4;
    let b = regular_tet(edge, DVec3::new(0.0, 0.0, 0.5 * h + gap), DQuat::IDENTITY);
    let (e, n) = collide(a, b);
    eprintln!("restitution {e}, {n} contacts");
    assert!(
        n >= 6,
        "face-on contact has several feature contacts, got {n}"
    );
    assert!((e - 0.5).abs() < 0.01, "restitution {e}");
}

fn floor(half: f64) -> Wall {
    let v = vec![
        DVec3::new(-half, -half, 0.0),
        DVec3::new(half, -half, 0.0),
        DVec3::new(half, half, 0.0),
        DVec3::new(-half, half, 0.0),
    ];
    Wall {
        name: "floor".into(),
        mesh: WallMesh::new(v, vec![[0, 1, 2], [0, 2, 3]]).unwrap(),
        dilation_radius_m: 0.0,
        motion: WallMotion::Fixed,
        reference_point_m: DVec3::ZERO,
        wear_coefficient_per_pa: 0.0,
    }
}

/// A 40×40×10 mm block on a plane inclined by θ (gravity tilted instead): returns the
/// block's x position and velocity at the end of a 0.06 s settling phase and after
/// 0.06 s more.
fn incline(theta: f64, mu: f64) -> ((f64, f64), (f64, f64)) {
    let g = 9.81;
    let mut cfg = DemConfig {
        gravity_m_s2: DVec3::new(g * theta.sin(), 0.0, -g * theta.cos()),
        characteristic_speed_m_s: 0.5,
        ..Default::default()
    };
    cfg.wall_contact.friction = mu;
    let half = DVec3::new(0.02, 0.02, 0.005);
    let block = box_body(half, DVec3::new(0.0, 0.0, half.z + R + 2e-6), RHO, R);
    cfg.time_step_s = 1.0;
    let dt_c = match World::new(cfg.clone(), vec![floor(1.0)], vec![block.clone()]).err() {
        Some(krossa_dem::DemError::TimeStepTooLarge { stable_s, .. }) => stable_s,
        other => panic!("{other:?}"),
    };
    cfg.time_step_s = 0.5 * dt_c;
    let mut w = World::new(cfg, vec![floor(1.0)], vec![block]).unwrap();
    let steps = (0.06 / w.config().time_step_s) as u64;
    run(&mut w, steps);
    let first = (w.bodies().position[0].x, w.bodies().velocity[0].x);
    run(&mut w, steps);
    let second = (w.bodies().position[0].x, w.bodies().velocity[0].x);
    ((first.0, first.1), (second.0, second.1))
}

/// tan θ = 0.8 μ_s: the block sticks — over 0.06 s after settling it moves less than
/// 1 µm (the elastic tangential spring deflection is ~0.1 µm).
#[test]
fn incline_sticks_below_friction_angle() {
    let mu: f64 = 0.3;
    let theta = (0.8 * mu).atan();
    let ((x1, _), (x2, v2)) = incline(theta, mu);
    eprintln!("creep {} m", x2 - x1);
    assert!((x2 - x1).abs() < 1e-6, "crept {} m", x2 - x1);
    assert!(v2.abs() < 1e-4, "v {v2}");
}

/// tan θ = 1.5 μ_s: the block slides with a = g (sin θ − μ cos θ), within 1%.
#[test]
fn incline_slides_above_friction_angle() {
    let mu: f64 = 0.3;
    let theta = (1.5 * mu).atan();
    let ((_, v1), (_, v2)) = incline(theta, mu);
    let a = (v2 - v1) / 0.06;
    eprintln!("a = {a}");
    let expected = 9.81 * (theta.sin() - mu * theta.cos());
    assert!(
        ((a - expected) / expected).abs() < 0.01,
        "a = {a}, expected {expected}"
    );
}

/// Cundall's local damping α on an elastic impact (e = 1): while the bodies approach,
/// each one's contact force opposes its velocity and acts as (1 + α) F; while they
/// separate it acts as (1 − α) F. The same potential is stored at (1 + α) and returned at
/// (1 − α), so the separation speed is √((1 − α)/(1 + α)) of the approach speed whatever
/// the contact law (Hertz here). α = 0.5: 0.5774, within ±1 % (as the restitution tests:
/// ~300 steps per contact, the sign flips within a step of the turning point).
#[test]
fn local_damping_scales_an_elastic_rebound() {
    let edge = 0.01;
    let h = edge * (2.0f64 / 3.0).sqrt();
    let a = regular_tet(edge, DVec3::ZERO, DQuat::IDENTITY);
    let zb = h + 1e-4 + 2.0 * R;
    let b = regular_tet(edge, DVec3::new(0.0, 0.0, zb), DQuat::IDENTITY);
    let mut ba = BodyInit::tetrahedron(a, R, RHO).unwrap();
    let mut bb = BodyInit::tetrahedron(b, R, RHO).unwrap();
    ba.velocity_m_s = DVec3::new(0.0, 0.0, 0.5);
    bb.velocity_m_s = DVec3::new(0.0, 0.0, -0.5);
    let mut cfg = free_config(1e-7);
    cfg.characteristic_speed_m_s = 1.0;
    cfg.body_contact.restitution = 1.0;
    cfg.local_damping = 0.5;
    let dt_c = World::new(cfg.clone(), vec![], vec![ba.clone(), bb.clone()])
        .unwrap()
        .stable_time_step()
        .unwrap();
    cfg.time_step_s = dt_c / 10.0;
    let mut w = World::new(cfg, vec![], vec![ba, bb]).unwrap();
    let mut cpu = CpuBackend::new(1).unwrap();
    let mut touched = false;
    for _ in 0..200_000 {
        cpu.advance(&mut w, 1).unwrap();
        let n = w.contact_counts().0;
        touched |= n > 0;
        if touched && n == 0 {
            break;
        }
    }
    assert!(touched, "the bodies never touched");
    let e = (w.bodies().velocity[1].z - w.bodies().velocity[0].z) / 1.0;
    let expected = (0.5f64 / 1.5).sqrt();
    eprintln!("separation / approach {e}, expected {expected}");
    assert!((e - expected).abs() < 0.01 * expected, "{e} vs {expected}");
}

/// Local damping in free fall: the net force m g is along the velocity, so it acts as
/// (1 − α) m g. The first half kick uses the undamped force of the set-up (the body is at
/// rest, sign 0), so v(t) = −(1 − α) g t − α g dt/2 exactly (velocity Verlet is exact
/// for a constant force): within 1e-12 relative. α outside [0, 1) is refused.
#[test]
fn local_damping_in_free_fall_is_exact() {
    let alpha = 0.7;
    let mut cfg = DemConfig {
        time_step_s: 1e-6,
        local_damping: alpha,
        ..Default::default()
    };
    let body = box_body(DVec3::splat(0.005), DVec3::ZERO, RHO, R);
    let mut w = World::new(cfg.clone(), vec![], vec![body.clone()]).unwrap();
    let steps = 1000;
    run(&mut w, steps);
    let (dt, g) = (1e-6, 9.81);
    let t = steps as f64 * dt;
    let expected = -(1.0 - alpha) * g * t - alpha * g * 0.5 * dt;
    let vz = w.bodies().velocity[0].z;
    assert!(
        (vz - expected).abs() < 1e-12 * expected.abs(),
        "{vz} vs {expected}"
    );
    for bad in [-0.1, 1.0, f64::NAN] {
        cfg.local_damping = bad;
        let err = World::new(cfg.clone(), vec![], vec![body.clone()]).unwrap_err();
        assert!(err.to_string().contains("local_damping"), "{err}");
    }
}
