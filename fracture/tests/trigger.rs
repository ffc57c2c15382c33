//! The breakable trigger conserves momentum; the rigid rock's mass properties come from
//! its elements.

mod common;

use common::{jitter, kuhn_box};
use glam::{DQuat, DVec3};
use krossa_fracture::{BodyState, BreakTrigger, BreakableRock};

/// Unit-density-scaled cube of side 0.1 m: M = ρ a³, I = M a²/6 on the diagonal (1e-12).
#[test]
fn rigid_rock_mass_properties_match_the_cube() {
    let mesh = kuhn_box([2, 2, 2], 0.05, [0.3, 0.1, -0.2]);
    let rock = BreakableRock::from_mesh(&mesh, 2700.0).unwrap();
    let m = 2700.0 * 1e-3;
    assert!((rock.mass_kg - m).abs() < 1e-12 * m);
    assert!((rock.centre_of_mass_mesh_m - DVec3::new(0.35, 0.15, -0.15)).length() < 1e-14);
    let i = m * 0.01 / 6.0;
    let cols = rock.inertia_kg_m2.to_cols_array_2d();
    for (r, col) in cols.iter().enumerate() {
        for (c, &v) in col.iter().enumerate() {
            let want = if r == c { i } else { 0.0 };
            assert!((v - want).abs() < 1e-12 * i, "({r},{c}) {v} vs {want}");
        }
    }
    assert!(BreakableRock::from_mesh(&mesh, -1.0).is_err());
}

/// A jittered 3×3×3-cell rock (162 irregular elements) at an arbitrary pose, velocity and
/// spin: after the split, total linear momentum and angular momentum about the world
/// origin (orbital + element spin I_e ω) equal the rigid body's to 1e-13 relative
/// (round-off), and each element has v_e = v + ω × (x_e − x), ω_e = ω.
#[test]
fn split_conserves_momentum() {
    let h = 0.03;
    let mut mesh = kuhn_box([3, 3, 3], h, [0.0; 3]);
    jitter(&mut mesh, h, 0.12, 3);
    let rock = BreakableRock::from_mesh(&mesh, 2650.0).unwrap();
    for (k, (x, q, v, w)) in [
        (
            DVec3::new(1.0, -2.0, 3.0),
            DQuat::from_euler(glam::EulerRot::XYZ, 0.3, 1.2, -2.0),
            DVec3::new(4.0, 0.5, -2.0),
            DVec3::new(30.0, -12.0, 7.0),
        ),
        (
            DVec3::new(-0.4, 0.0, 12.0),
            DQuat::from_rotation_y(2.5),
            DVec3::new(0.0, 0.0, -9.0),
            DVec3::new(0.0, 0.0, 150.0),
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let rigid = BodyState {
            position_m: x,
            orientation: q,
            velocity_m_s: v,
            angular_velocity_rad_s: w,
        };
        let parts = rock.break_into_elements(&rigid);
        let (p0, l0) = rock.rigid_momentum(&rigid);
        let (p1, l1) = rock.elements_momentum(&parts);
        assert!(
            (p1 - p0).length() <= 1e-13 * p0.length(),
            "case {k}: {p0} vs {p1}"
        );
        let l_scale = l0.length().max(p0.length() * x.length());
        assert!(
            (l1 - l0).length() <= 1e-13 * l_scale,
            "case {k}: {l0} vs {l1}"
        );
        for e in &parts {
            let expect = v + w.cross(e.position_m - x);
            assert!((e.velocity_m_s - expect).length() < 1e-12 * expect.length().max(1.0));
            assert_eq!(e.angular_velocity_rad_s, w);
        }
        let cm: DVec3 = parts
            .iter()
            .zip(&rock.elements)
            .map(|(s, e)| s.position_m * e.mass_kg)
            .sum::<DVec3>()
            / rock.mass_kg;
        assert!((cm - x).length() < 1e-13 * x.length().max(1.0));
    }
}

/// Trigger conditions, and the TOML form with `kind`.
#[test]
fn trigger_conditions() {
    let t = BreakTrigger::AtTime { time_s: 0.5 };
    assert!(!t.fires(0.49, DVec3::ZERO) && t.fires(0.5, DVec3::ZERO));
    let b = BreakTrigger::EnterBox {
        min_m: [-1.0, -1.0, 0.0],
        max_m: [1.0, 1.0, 2.0],
    };
    assert!(b.fires(0.0, DVec3::new(0.5, 0.0, 1.0)) && !b.fires(0.0, DVec3::new(0.5, 0.0, 2.5)));
    let z = BreakTrigger::Below { z_m: 1.2 };
    assert!(z.fires(0.0, DVec3::new(9.0, 9.0, 1.0)) && !z.fires(0.0, DVec3::new(0.0, 0.0, 1.3)));
    let parsed: BreakTrigger = toml::from_str("kind = \"below\"\nz_m = 1.2").unwrap();
    assert_eq!(parsed, z);
    assert!(toml::from_str::<BreakTrigger>("kind = \"below\"\nheight_m = 1.2").is_err());
}
