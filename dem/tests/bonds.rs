//! Bonded rocks in the engine: a bonded rock flies as one rigid body with no contacts
//! between its elements, a broken bond releases G_Ic·A_F and hands the pair over to
//! contact, bonds limit the stable step, and checkpoints carry the bond state.

mod common;
#[path = "../../fracture/tests/common/mod.rs"]
mod kuhn;

use glam::DVec3;
use krossa_dem::{Backend, CpuBackend, DemConfig, World};
use krossa_fracture::{BondMaterial, SpringLaw};
use krossa_geometry::TetMesh;

const R_D: f64 = 0.5e-3;
const RHO: f64 = 2700.0;

fn law(beta_s: f64) -> SpringLaw {
    let mut m = BondMaterial::paper_table1();
    m.damping_beta_s = beta_s;
    m.spring_law(R_D).unwrap()
}

fn config(dt: f64) -> DemConfig {
    DemConfig {
        time_step_s: dt,
        gravity_m_s2: DVec3::ZERO,
        ..Default::default()
    }
}

fn cpu() -> CpuBackend {
    CpuBackend::new(1).unwrap()
}

fn total_momentum(w: &World) -> (DVec3, DVec3) {
    let b = w.bodies();
    let mut p = DVec3::ZERO;
    let mut l = DVec3::ZERO;
    for i in 0..b.len() {
        let pi = b.velocity[i] * b.mass_kg[i];
        p += pi;
        l += b.position[i].cross(pi) + w.angular_momentum(i);
    }
    (p, l)
}

/// A 2×2×2-cell Kuhn cube (48 elements, 1 cm cells) thrown with v = 1 m/s and ω = 50
/// rad/s, 2000 steps at the bond-limited stable step: no spring reaches onset, no contact
/// pair between its bonded elements exists, the element distances stay within 1e-6
/// relative (rigid), and total momentum (1e-12) and angular momentum (1e-9: the bond
/// damping of the tiny centrifugal vibration is the only non-central part) are conserved.
#[test]
fn bonded_rock_flies_rigidly() {
    let mesh = kuhn::kuhn_box([2, 2, 2], 0.01, [0.0; 3]);
    let mut w = World::new(config(8e-8), vec![], vec![]).unwrap();
    let range = w
        .add_bonded_rock(
            &mesh,
            R_D,
            RHO,
            &law(1e-5),
            DVec3::X,
            DVec3::new(0.0, 10.0, 50.0),
        )
        .unwrap();
    assert_eq!(range, 0..48);
    let dt_c = w.stable_time_step().unwrap();
    assert!(w.time_step_warning().is_none(), "dt_c = {dt_c:e}");
    let bonds = w.bonds().unwrap();
    assert!(
        w.state()
            .pairs
            .pairs
            .iter()
            .all(|p| !bonds.is_bonded(p[0], p[1]))
    );
    let d0 = (w.bodies().position[47] - w.bodies().position[0]).length();
    let (p0, l0) = total_momentum(&w);
    let mut cpu = cpu();
    for _ in 0..2000 {
        cpu.advance(&mut w, 1).unwrap();
    }
    let (p1, l1) = total_momentum(&w);
    let totals = w.bonds().unwrap().totals();
    assert_eq!(
        (totals.onsets, totals.damage_breaks, totals.broken_faces),
        (0, 0, 0)
    );
    assert_eq!(w.contact_counts().0, 0);
    let d1 = (w.bodies().position[47] - w.bodies().position[0]).length();
    assert!((d1 - d0).abs() < 1e-6 * d0, "{d0} → {d1}");
    assert!((p1 - p0).length() < 1e-12 * p0.length());
    assert!((l1 - l0).length() < 1e-9 * l0.length(), "{l0} → {l1}");
}

fn two_tets() -> TetMesh {
    TetMesh {
        nodes: vec![
            [0.0, 0.0, 0.0],
            [0.02, 0.0, 0.0],
            [0.0, 0.02, 0.0],
            [0.0, 0.0, 0.02],
            [0.02, 0.02, 0.02],
        ],
        tets: vec![[0, 1, 2, 3], [4, 1, 3, 2]],
    }
}

/// Two tetrahedra bonded on their equilateral face, pulled apart along the face normal
/// (through both centroids: pure mode I by symmetry) at ±15 m/s, no damping: the kinetic
/// energy lost is G_Ic·A_F to 1% (the bond law is rate independent; the residue is the
/// energy left at D_break and the O(dt) time discretisation). After the break the pair
/// is no longer bonded, and pushed back together it bounces off by contact.
#[test]
fn broken_bond_releases_g_ic_and_hands_over_to_contact() {
    let mut w = World::new(config(2e-8), vec![], vec![]).unwrap();
    w.add_bonded_rock(&two_tets(), R_D, RHO, &law(0.0), DVec3::ZERO, DVec3::ZERO)
        .unwrap();
    let n = DVec3::ONE.normalize();
    w.set_velocity(0, -15.0 * n, DVec3::ZERO);
    w.set_velocity(1, 15.0 * n, DVec3::ZERO);
    let e0 = w.kinetic_energy();
    let mut cpu = cpu();
    let mut steps = 0;
    while w.bonds().unwrap().is_bonded(0, 1) {
        cpu.advance(&mut w, 1).unwrap();
        steps += 1;
        assert!(steps < 100_000, "bond never broke");
    }
    assert_eq!(w.take_broken_faces(), vec![0]);
    assert!(w.take_broken_faces().is_empty());
    let area = 3f64.sqrt() / 2.0 * 0.02f64.powi(2);
    let released = e0 - w.kinetic_energy();
    let rel = (released - area * 200.0).abs() / (area * 200.0);
    assert!(
        rel < 0.01,
        "released {released} J, G_Ic A_F = {} J",
        area * 200.0
    );
    // Back together at 0.5 m/s each: contact turns the approach into separation.
    w.set_velocity(0, 0.5 * n, DVec3::ZERO);
    w.set_velocity(1, -0.5 * n, DVec3::ZERO);
    let mut touched = false;
    for _ in 0..200_000 {
        cpu.advance(&mut w, 1).unwrap();
        touched |= w.contact_counts().0 > 0;
        let v_rel = (w.bodies().velocity[1] - w.bodies().velocity[0]).dot(n);
        if touched && v_rel > 0.0 {
            return;
        }
    }
    panic!("the broken pair did not bounce off by contact (touched: {touched})");
}

/// The stable step of a bonded pair is the bond limit 0.17 √(m/k), k = max(K_n, K_s)·A_F
/// (three springs of A_F/3 each), m the smaller of the element's mass and rotational
/// mass, to 1e-12.
#[test]
fn bonds_limit_the_stable_step() {
    let mut w = World::new(config(1e-8), vec![], vec![]).unwrap();
    w.add_bonded_rock(&two_tets(), R_D, RHO, &law(0.0), DVec3::ZERO, DVec3::ZERO)
        .unwrap();
    let b = w.bodies();
    let area = 3f64.sqrt() / 2.0 * 0.02f64.powi(2);
    let k = law(0.0).max_stiffness_pa_m() * area;
    let m = (0..2)
        .map(|i| {
            let rho = b.core_radius_m[i] + b.dilation_m[i];
            b.mass_kg[i].min(b.inertia_kg_m2[i].min_element() / (rho * rho))
        })
        .fold(f64::INFINITY, f64::min);
    let expect = 0.17 * (m / k).sqrt();
    let got = w.stable_time_step().unwrap();
    assert!(
        (got - expect).abs() < 1e-12 * expect,
        "{got:e} vs {expect:e}"
    );
    let mut other = World::new(config(1e-8), vec![], vec![]).unwrap();
    assert!(
        other
            .add_bonded_rock(&two_tets(), R_D, RHO, &law(1e-5), DVec3::ZERO, DVec3::ZERO)
            .is_ok()
    );
    assert!(
        other
            .add_bonded_rock(&two_tets(), R_D, RHO, &law(0.0), DVec3::X, DVec3::ZERO)
            .is_err(),
        "one bond law per world"
    );
}

/// Checkpoint mid-fracture (some springs softening), restore, continue: bit-identical
/// to the uninterrupted run, bonds included.
#[test]
fn checkpoint_carries_bonds() {
    let mesh = kuhn::kuhn_box([2, 1, 1], 0.01, [0.0; 3]);
    let mut w = World::new(config(2e-8), vec![], vec![]).unwrap();
    let range = w
        .add_bonded_rock(&mesh, R_D, RHO, &law(1e-5), DVec3::ZERO, DVec3::ZERO)
        .unwrap();
    for i in range {
        let x = w.bodies().position[i].x;
        w.set_velocity(
            i,
            DVec3::X * if x > 0.01 { 10.0 } else { -10.0 },
            DVec3::ZERO,
        );
    }
    let mut cpu = cpu();
    for _ in 0..150 {
        cpu.advance(&mut w, 1).unwrap();
    }
    assert!(w.bonds().unwrap().totals().onsets > 0);
    let bytes = w.checkpoint_bytes().unwrap();
    let mut restored = w.clone();
    for _ in 0..150 {
        cpu.advance(&mut w, 1).unwrap();
    }
    restored.restore_checkpoint(&bytes).unwrap();
    for _ in 0..150 {
        cpu.advance(&mut restored, 1).unwrap();
    }
    assert!(w.state() == restored.state());
    assert!(w.bonds().unwrap().totals().broken_faces > 0);
}

/// The breakable trigger in the engine: a rigid 3 × 2 × 1 cm box moving and spinning is
/// replaced by its 3×2×1-cell Kuhn element mesh (36 elements); total linear and angular momentum (about the
/// origin, element spins included) agree to 1e-12 relative — the rigid body's polyhedron
/// integrals and the sum of the tetrahedra are the same solid — and the rigid body is
/// inactive afterwards.
#[test]
fn break_rock_conserves_momentum() {
    let mesh = kuhn::kuhn_box([3, 2, 1], 0.01, [0.1, 0.2, 0.3]);
    let mut body = common::box_body(
        DVec3::new(0.015, 0.01, 0.005),
        DVec3::new(0.115, 0.21, 0.305),
        RHO,
        R_D,
    );
    body.velocity_m_s = DVec3::new(2.0, -1.0, 0.5);
    body.angular_velocity_rad_s = DVec3::new(30.0, 5.0, -12.0);
    let mut cfg = config(1e-7);
    cfg.allow_unstable_time_step = true;
    let mut w = World::new(cfg, vec![], vec![body]).unwrap();
    let mesh_body = w.to_body_frame(0, &mesh);
    let mut cpu = cpu();
    for _ in 0..50 {
        cpu.advance(&mut w, 1).unwrap();
    }
    let (p0, l0) = total_momentum(&w);
    let range = w.break_rock(0, &mesh_body, R_D, RHO, &law(1e-5)).unwrap();
    assert_eq!(range, 1..37);
    assert!(!w.bodies().active[0]);
    let (p1, l1) = total_momentum(&w);
    assert!((p1 - p0).length() < 1e-12 * p0.length(), "{p0} → {p1}");
    assert!((l1 - l0).length() < 1e-12 * l0.length(), "{l0} → {l1}");
    assert!(w.break_rock(0, &mesh_body, R_D, RHO, &law(1e-5)).is_err());
}
