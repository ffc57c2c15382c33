//! Statics and stress of the shaft model, against hand-derived formulas.

use krossa_loads::{
    LoadSeries, ShaftModel, reactions, section_forces, section_resultant, shaft_stress,
};
use std::f64::consts::PI;

/// Loose enough for the rounding of sums of products of ~1e6 N values.
const REL: f64 = 1e-12;

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= REL * scale.abs().max(1.0)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A shaft whose pivot lies between the supports, so that a radial force at
/// the pivot loads both supports (a simply supported beam).
fn beam() -> ShaftModel {
    ShaftModel {
        pivot_z_m: 1.2,
        top_support_z_m: 2.0,
        bottom_support_z_m: 0.0,
        section_z_m: 0.5,
        outer_diameter_m: 0.3,
        inner_diameter_m: 0.0,
        points: 36,
    }
}

fn static_series(force_n: [f64; 3], moment_nm: [f64; 3], n: usize) -> LoadSeries {
    LoadSeries::new(
        (0..n).map(|i| i as f64 * 0.002).collect(),
        vec![force_n; n],
        vec![moment_nm; n],
    )
    .expect("valid series")
}

#[test]
fn radial_force_reactions_balance_and_give_the_beam_bending_moment() {
    let shaft = beam();
    let p = 1.0e6;
    let force = [p, 0.0, 0.0];
    let r = reactions(&shaft, force, [0.0; 3]);

    // ΣF = 0.
    for (axis, f) in force.iter().enumerate() {
        let sum = f + r.top_n[axis] + r.bottom_n[axis];
        assert!(sum.abs() <= REL * p, "ΣF[{axis}] = {sum}");
    }
    // ΣM = 0 about the origin.
    let z = |h: f64| [0.0, 0.0, h];
    let m_load = cross(z(shaft.pivot_z_m), force);
    let m_top = cross(z(shaft.top_support_z_m), r.top_n);
    let m_bottom = cross(z(shaft.bottom_support_z_m), r.bottom_n);
    for axis in 0..3 {
        let torque = if axis == 2 { r.bottom_torque_nm } else { 0.0 };
        let sum = m_load[axis] + m_top[axis] + m_bottom[axis] + torque;
        assert!(sum.abs() <= REL * p, "ΣM[{axis}] = {sum}");
    }

    // Simply supported beam, span L, load P at a from the top: bottom
    // reaction P·a/L, bending at x above the bottom support P·a·x/L.
    let span = shaft.top_support_z_m - shaft.bottom_support_z_m;
    let a = shaft.top_support_z_m - shaft.pivot_z_m;
    let x = shaft.section_z_m - shaft.bottom_support_z_m;
    assert!(close(-r.bottom_n[0], p * a / span, p));
    let s = section_resultant(&shaft, force, [0.0; 3]);
    assert!(close(s.bending_magnitude_nm(), p * a * x / span, p));
    // A force along +x stretches the +x fibres: σ(θ = 0) > 0.
    let stress = shaft_stress(&shaft, &static_series(force, [0.0; 3], 4)).unwrap();
    let w = shaft.section_modulus_m3();
    assert!(close(stress.normal_pa[0][0], p * a * x / span / w, 1e8));
    assert_eq!(s.axial_n, 0.0);
    assert_eq!(s.torsion_nm, 0.0);
}

#[test]
fn section_resultant_agrees_with_the_equilibrium_of_the_part_above_the_cut() {
    // From below: the supports under the cut. From above: F at the pivot,
    // M, the top reaction. Both must give the same resultant at the section.
    let shaft = ShaftModel::default_hydrocone();
    let loads = [
        ([3.1e5, -7.2e5, -1.4e6], [2.2e5, 4.0e5, -3.3e4]),
        ([-1.0e4, 2.0e5, 3.0e5], [-9.0e5, 1.0e3, 7.7e4]),
    ];
    for (force, moment) in loads {
        let r = reactions(&shaft, force, moment);
        let s = section_resultant(&shaft, force, moment);
        let e_z = |h: f64| [0.0, 0.0, h];
        let zs = shaft.section_z_m;
        let lever_f = cross(e_z(shaft.pivot_z_m - zs), force);
        let lever_t = cross(e_z(shaft.top_support_z_m - zs), r.top_n);
        let from_above_m: Vec<f64> = (0..3)
            .map(|i| moment[i] + lever_f[i] + lever_t[i])
            .collect();
        let from_above_f: Vec<f64> = (0..3).map(|i| force[i] + r.top_n[i]).collect();
        let scale = 2e6;
        assert!(close(s.shear_n[0], from_above_f[0], scale));
        assert!(close(s.shear_n[1], from_above_f[1], scale));
        assert!(close(s.axial_n, from_above_f[2], scale));
        assert!(close(s.bending_nm[0], from_above_m[0], scale));
        assert!(close(s.bending_nm[1], from_above_m[1], scale));
        assert!(close(s.torsion_nm, from_above_m[2], scale));
    }
}

#[test]
fn pure_torque_gives_the_solid_shaft_formula() {
    let shaft = ShaftModel::default_hydrocone();
    let torque = 4.5e4;
    let stress = shaft_stress(&shaft, &static_series([0.0; 3], [0.0, 0.0, torque], 3)).unwrap();
    let d = shaft.outer_diameter_m;
    let tau = 16.0 * torque / (PI * d.powi(3));
    for &t in &stress.shear_pa {
        assert!((t - tau).abs() <= 1e-12 * tau, "τ = {t}, expected {tau}");
    }
    for (&vm, &t) in stress.von_mises_pa.iter().zip(&stress.shear_pa) {
        assert!((vm - 3f64.sqrt() * t).abs() <= 1e-12 * vm);
    }
    assert!(stress.normal_pa.iter().flatten().all(|&s| s == 0.0));
    assert!(stress.max_normal_pa.iter().all(|&s| s == 0.0));
}

#[test]
fn hollow_section_moduli_match_quadrature_and_the_thin_wall_limit() {
    let shaft = ShaftModel {
        outer_diameter_m: 0.32,
        inner_diameter_m: 0.12,
        ..ShaftModel::default_hydrocone()
    };
    let (ro, ri) = (0.16, 0.06);
    // Mid-point quadrature of ∫ y² dA and ∫ dA over the annulus on a
    // 2000 × 2000 grid: the boundary cells make an error of O(h/R) ≈ 1e-3
    // at most, and far less on average (errors of both signs cancel).
    let cells = 2000;
    let h = 2.0 * ro / cells as f64;
    let (mut area, mut inertia) = (0.0, 0.0);
    for i in 0..cells {
        let x = -ro + (i as f64 + 0.5) * h;
        for j in 0..cells {
            let y = -ro + (j as f64 + 0.5) * h;
            let r2 = x * x + y * y;
            if r2 <= ro * ro && r2 >= ri * ri {
                area += h * h;
                inertia += y * y * h * h;
            }
        }
    }
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert!(
        rel(area, shaft.area_m2()) < 1e-3,
        "A: {area} vs {}",
        shaft.area_m2()
    );
    assert!(rel(inertia, shaft.second_moment_m4()) < 1e-3);
    assert!(rel(inertia / ro, shaft.section_modulus_m3()) < 1e-3);
    // Polar: J = ∫ r² dA = 2I, so W_p = J/R = 2W.
    assert!(rel(2.0 * inertia / ro, shaft.polar_section_modulus_m3()) < 1e-3);

    // Thin-walled tube: W → π r_m² t, with t the wall thickness.
    let thin = ShaftModel {
        outer_diameter_m: 0.300,
        inner_diameter_m: 0.298,
        ..ShaftModel::default_hydrocone()
    };
    let (r_m, t) = (0.1495, 0.001);
    assert!(rel(thin.section_modulus_m3(), PI * r_m * r_m * t) < 1e-2);
    assert!(rel(thin.area_m2(), 2.0 * PI * r_m * t) < 1e-12);
    // A hollow shaft is weaker than a solid one of the same outer diameter.
    assert!(
        shaft.section_modulus_m3()
            < ShaftModel {
                inner_diameter_m: 0.0,
                ..shaft.clone()
            }
            .section_modulus_m3()
    );
}

#[test]
fn max_normal_stress_is_axial_plus_bending_over_w_for_a_static_load() {
    let shaft = ShaftModel {
        inner_diameter_m: 0.1,
        ..ShaftModel::default_hydrocone()
    };
    let force = [4.0e5, -2.5e5, -1.2e6];
    let moment = [1.5e5, 3.0e5, 2.0e4];
    let stress = shaft_stress(&shaft, &static_series(force, moment, 5)).unwrap();

    // Hand statics (module docs): N = F_z, M_b from the bottom reaction.
    let (zt, zb, zp, zs) = (
        shaft.top_support_z_m,
        shaft.bottom_support_z_m,
        shaft.pivot_z_m,
        shaft.section_z_m,
    );
    let span = zt - zb;
    let rbx = -force[0] - ((zb - zp) * force[0] - moment[1]) / span;
    let rby = -force[1] - ((zb - zp) * force[1] + moment[0]) / span;
    let (mx, my) = ((zb - zs) * rby, -(zb - zs) * rbx);
    let expected = force[2] / shaft.area_m2() + mx.hypot(my) / shaft.section_modulus_m3();

    for (k, &theta) in stress.theta_rad.iter().enumerate() {
        let sigma = force[2] / shaft.area_m2()
            + (mx * theta.sin() - my * theta.cos()) / shaft.section_modulus_m3();
        for &s in &stress.normal_pa[k] {
            assert!((s - sigma).abs() <= 1e-9 * expected.abs(), "point {k}");
        }
    }
    let k_points = shaft.points as f64;
    let bending = mx.hypot(my) / shaft.section_modulus_m3();
    for (j, &m) in stress.max_normal_pa.iter().enumerate() {
        assert!((m - expected).abs() <= 1e-12 * expected.abs());
        let best_point = stress
            .normal_pa
            .iter()
            .map(|p| p[j])
            .fold(f64::NEG_INFINITY, f64::max);
        // Continuous max ≥ every point, and within the K-point sampling bound.
        assert!(m >= best_point);
        assert!(m - best_point <= bending * (1.0 - (PI / k_points).cos()) + 1e-6);
    }
    let tau = moment[2] / shaft.polar_section_modulus_m3();
    let axial = (force[2] / shaft.area_m2()).abs();
    for &vm in &stress.von_mises_pa {
        let expected_vm = ((axial + bending).powi(2) + 3.0 * tau * tau).sqrt();
        assert!((vm - expected_vm).abs() <= 1e-12 * expected_vm);
    }
    let forces = section_forces(&shaft, &static_series(force, moment, 5));
    assert_eq!(forces.axial_n.len(), 5);
    assert!((forces.axial_n[0] - force[2]).abs() <= 1e-6);
    assert!((forces.torsion_nm[0] - moment[2]).abs() <= 1e-9);
}

#[test]
fn default_hydrocone_is_valid_and_reads_back_from_toml() {
    let shaft = ShaftModel::default_hydrocone();
    shaft.validate().unwrap();
    assert_eq!(shaft.points, 36);
    // Shaft OD ≈ 0.3 m at the section, pivot above the head (above the section).
    assert!((shaft.outer_diameter_m - 0.3).abs() < 1e-12);
    assert!(shaft.pivot_z_m > shaft.section_z_m);
    let text = toml::to_string(&shaft).unwrap();
    let back: ShaftModel = toml::from_str(&text).unwrap();
    assert_eq!(back, shaft);
    // Optional keys take their defaults.
    let minimal: ShaftModel = toml::from_str(
        "pivot_z_m = 2.1\ntop_support_z_m = 2.1\nbottom_support_z_m = 0.0\n\
         section_z_m = 0.55\nouter_diameter_m = 0.3\n",
    )
    .unwrap();
    assert_eq!(minimal, shaft);
}
