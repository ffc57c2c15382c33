//! Analytic checks of the node-spring law: energy to separation in pure and mixed mode,
//! the energy cap that replaces snap-back, secant unloading, irreversibility.

use glam::DVec3;
use krossa_fracture::{
    BondMaterial, OnsetMode, SpringEvent, SpringLaw, SpringPhase, SpringState, node_spring_response,
};
use proptest::prelude::*;

const R_D: f64 = 0.5e-3;

fn law_of(edit: impl FnOnce(&mut BondMaterial)) -> SpringLaw {
    let mut m = BondMaterial::paper_table1();
    m.damping_beta_s = 0.0;
    edit(&mut m);
    m.spring_law(R_D).unwrap()
}

/// Outcome of a quasi-static, displacement-controlled proportional path.
struct Pull {
    work_j_m2: f64,
    state: SpringState,
    capped: u32,
    onsets: u32,
    onset_traction: Option<(f64, f64)>,
}

/// Pulls one spring along `u = s (cos φ n + sin φ t)`, s from 0 to `s_max` in `steps`
/// equal increments, with zero velocity (quasi-static), integrating `t · du` by the
/// trapezoid rule.
fn pull(law: &SpringLaw, phi: f64, s_max: f64, steps: usize) -> Pull {
    let mut state = SpringState::default();
    let (c, s) = (phi.cos(), phi.sin());
    let mut prev = (0.0, DVec3::ZERO);
    let mut out = Pull {
        work_j_m2: 0.0,
        state,
        capped: 0,
        onsets: 0,
        onset_traction: None,
    };
    let du_n = c * s_max / steps as f64;
    let du_s = DVec3::X * (s * s_max / steps as f64);
    for k in 1..=steps {
        let a = s_max * k as f64 / steps as f64;
        let (u_n, u_s) = (a * c, DVec3::X * (a * s));
        let r = node_spring_response(law, &mut state, u_n, u_s, 0.0, DVec3::ZERO);
        if r.onset != OnsetMode::None {
            out.onsets += 1;
            out.capped += u32::from(r.onset == OnsetMode::EnergyCap);
            out.onset_traction = Some((law.k_n_pa_m * u_n.max(0.0), law.k_s_pa_m * u_s.length()));
        }
        out.work_j_m2 += 0.5 * ((prev.0 + r.t_n_pa) * du_n + (prev.1 + r.t_s_pa).dot(du_s));
        prev = (r.t_n_pa, r.t_s_pa);
    }
    out.state = state;
    out
}

/// Pure mode I with the paper's Table 1 (δ_0 = σ̄/K_n = 23.1 µm, δ_f = 2G_Ic/σ̄ = 66.7 µm):
/// work = G_Ic to 1% with D_break = 0.99 (the energy left in the spring at D = 0.99 is
/// ~0.06% of G_c) and to 0.1% with D_break = 1 (trapezoid error at the two kinks only).
/// Onset at δ_0 = σ̄/K_n within one increment.
#[test]
fn pure_mode_one_releases_g_ic() {
    for (d_break, tol) in [(0.99, 0.01), (1.0, 1e-3)] {
        let law = law_of(|m| m.d_break = d_break);
        let p = pull(&law, 0.0, 1.5 * 66.7e-6, 20_000);
        assert_eq!(p.state.phase, SpringPhase::Broken);
        assert_eq!((p.onsets, p.capped), (1, 0));
        let rel = (p.work_j_m2 - law.g_ic_j_m2).abs() / law.g_ic_j_m2;
        assert!(
            rel < tol,
            "D_break {d_break}: W = {} J/m², rel {rel:e}",
            p.work_j_m2
        );
        let d0 = law.normal_strength_pa / law.k_n_pa_m;
        assert!((p.state.delta_0_m - d0).abs() <= 1.5 * 66.7e-6 / 20_000.0);
        assert!((p.state.delta_f_m - 2.0 * 200.0 / p.state.traction_0_pa).abs() < 1e-18);
    }
}

/// Pure mode II where the law is consistent (no snap-back), K_s/K_n = 1 and 0.5: work =
/// G_IIc to 1%.
///
/// - C = 12 MPa (δ_0 = 46 µm for K_s = K_n, 92 µm for K_s = K_n/2; δ_f = 144 µm) with the
///   default D_break = 0.99;
/// - C = 5 MPa (δ_0 = 19.2 µm, δ_f = 346 µm) with D_break = 1. With D_break = 0.99 this
///   ductile case would keep a traction of ≈ (1 − D_break) δ_f/δ_0 ≈ 18% of T_0 at the
///   break and lose ≈ 2% of G_c: the energy left at D_break is a property of the law,
///   documented in `law.rs`.
#[test]
fn pure_mode_two_releases_g_iic() {
    for ratio in [1.0, 0.5] {
        for (cohesion, d_break) in [(12.0e6, 0.99), (5.0e6, 1.0)] {
            let law = law_of(|m| {
                m.cohesion_pa = cohesion;
                m.shear_stiffness_ratio = ratio;
                m.d_break = d_break;
            });
            let d_f = 2.0 * 865.0 / cohesion;
            let p = pull(&law, std::f64::consts::FRAC_PI_2, 1.3 * d_f, 20_000);
            assert_eq!((p.onsets, p.capped), (1, 0));
            assert_eq!(p.state.phase, SpringPhase::Broken);
            let rel = (p.work_j_m2 - law.g_iic_j_m2).abs() / law.g_iic_j_m2;
            assert!(
                rel < 0.01,
                "ratio {ratio} C {cohesion}: W = {} J/m², rel {rel:e}",
                p.work_j_m2
            );
        }
    }
}

/// Mixed mode: proportional paths at φ = 20°, 45°, 70° from the normal, for K_s/K_n = 1
/// and 0.5 and η = 2 and 1.3. The work equals the B-K toughness at the path's mixity
/// `m = K_s sin²φ / (K_n cos²φ + K_s sin²φ)` to 1%, and differs from both pure values
/// (so the test distinguishes the modes). With K_s = K_n, T_0 equals the PHYSICS.md form
/// `sqrt(⟨t_n⟩² + |t_s|²)` to 1e-12.
#[test]
fn mixed_mode_follows_benzeggagh_kenane() {
    for ratio in [1.0, 0.5] {
        for eta in [2.0, 1.3] {
            let law = law_of(|m| {
                m.cohesion_pa = 8.0e6;
                m.shear_stiffness_ratio = ratio;
                m.bk_eta = eta;
            });
            for deg in [20.0f64, 45.0, 70.0] {
                let phi = deg.to_radians();
                let (c2, s2) = (phi.cos().powi(2), phi.sin().powi(2));
                let mix = law.k_s_pa_m * s2 / (law.k_n_pa_m * c2 + law.k_s_pa_m * s2);
                let g_c = 200.0 + (865.0 - 200.0) * mix.powf(eta);
                let p = pull(&law, phi, 2.5 * 2.0 * 865.0 / 4.0e6, 40_000);
                assert_eq!((p.onsets, p.capped), (1, 0), "φ = {deg}°");
                assert_eq!(p.state.phase, SpringPhase::Broken);
                let rel = (p.work_j_m2 - g_c).abs() / g_c;
                assert!(
                    rel < 0.01,
                    "ratio {ratio} η {eta} φ {deg}°: W = {} J/m², B-K {g_c}, rel {rel:e}",
                    p.work_j_m2
                );
                assert!((p.state.g_c_j_m2 - g_c).abs() < 1e-9 * g_c);
                assert!(g_c > 200.0 * 1.01 && g_c < 865.0 * 0.99);
                if ratio == 1.0 {
                    let (tn, ts) = p.onset_traction.unwrap();
                    let spec = (tn * tn + ts * ts).sqrt();
                    assert!((p.state.traction_0_pa - spec).abs() < 1e-12 * spec);
                }
            }
        }
    }
}

/// The paper's Table 1 in pure shear: Mohr-Coulomb onset would come at |t_s| = C = 30 MPa
/// (δ_0 = 115 µm, storing 1.73 kJ/m², twice G_IIc: the old snap-back). The energy cap
/// starts softening first, at T_0 = √(2 G_IIc K_s / ρ) = 21.2 MPa for ρ = 1 and 15.0 MPa
/// for ρ = 2 (to one increment); δ_f ≥ ρ δ_0; the work to separation is G_IIc to 1 %; the
/// onset is labelled `EnergyCap`; no tension and no shear afterwards, and closed, the
/// intact spring's compression.
#[test]
fn table_one_pure_shear_is_capped_and_releases_g_iic() {
    for rho in [1.0, 2.0] {
        let law = law_of(|m| m.min_softening_ratio = rho);
        let steps = 30_000;
        let s_max = 300e-6;
        let p = pull(&law, std::f64::consts::FRAC_PI_2, s_max, steps);
        assert_eq!((p.onsets, p.capped), (1, 1), "ρ {rho}");
        assert_eq!(p.state.onset, OnsetMode::EnergyCap);
        assert_eq!(p.state.phase, SpringPhase::Broken);
        let t_cap = (2.0 * 865.0 * law.k_s_pa_m / rho).sqrt();
        let du = s_max / steps as f64;
        assert!(
            (p.state.traction_0_pa - t_cap).abs() <= law.k_s_pa_m * du,
            "ρ {rho}: T_0 {} vs {t_cap}",
            p.state.traction_0_pa
        );
        assert!(p.state.delta_f_m >= rho * p.state.delta_0_m * (1.0 - 1e-12));
        let rel = (p.work_j_m2 - 865.0).abs() / 865.0;
        assert!(rel < 0.01, "ρ {rho}: W = {} J/m², rel {rel:e}", p.work_j_m2);
        let mut s = p.state;
        let r = node_spring_response(&law, &mut s, 0.0, DVec3::X * 1e-6, 0.0, DVec3::ZERO);
        assert_eq!(
            (r.t_n_pa, r.t_s_pa, r.event),
            (0.0, DVec3::ZERO, SpringEvent::None)
        );
        // Closed, the broken spring pushes as the intact one (no tension, no shear).
        let u_n = -20e-6;
        let r = node_spring_response(&law, &mut s, u_n, DVec3::X * 1e-4, 0.0, DVec3::ZERO);
        assert_eq!((r.t_n_pa, r.t_s_pa), (law.k_n_pa_m * u_n, DVec3::ZERO));
        assert_eq!(r.energy_j_m2, 0.5 * law.k_n_pa_m * u_n * u_n);
    }
}

/// Mode I above the cap: σ̄ = 12 and 30 MPa exceed √(2 G_Ic K_n) = 10.2 MPa, so both reach
/// onset at the cap (the same T_0 to one increment), labelled `EnergyCap`, and release
/// G_Ic to 1 %; σ̄ = 8 MPa, below the cap, is a tension onset at σ̄. So the onset traction
/// is non-decreasing in σ̄ and saturates at the cap.
#[test]
fn mode_one_above_the_cap_saturates_and_releases_g_ic() {
    let cap = (2.0 * 200.0 * 2.6e11f64).sqrt();
    let mut previous = 0.0;
    for (sigma, mode) in [
        (8.0e6, OnsetMode::Tension),
        (12.0e6, OnsetMode::EnergyCap),
        (30.0e6, OnsetMode::EnergyCap),
    ] {
        let law = law_of(|m| {
            m.normal_strength_pa = sigma;
            m.d_break = 1.0;
        });
        let (s_max, steps) = (120e-6, 40_000);
        let p = pull(&law, 0.0, s_max, steps);
        assert_eq!(p.state.onset, mode, "σ̄ {sigma}");
        assert_eq!(p.state.phase, SpringPhase::Broken);
        let t0 = p.state.traction_0_pa;
        let expected = sigma.min(cap);
        assert!(
            (t0 - expected).abs() <= law.k_n_pa_m * s_max / steps as f64,
            "σ̄ {sigma}: T_0 {t0} vs {expected}"
        );
        assert!(t0 >= previous - 1.0);
        previous = t0;
        let rel = (p.work_j_m2 - 200.0).abs() / 200.0;
        assert!(
            rel < 0.01,
            "σ̄ {sigma}: W = {} J/m², rel {rel:e}",
            p.work_j_m2
        );
    }
}

/// Shear under a held compression p: the cap bounds the cohesive part only, so onset comes
/// at `|t_s| = √(2 G_IIc K_s/ρ) + μ_b p` (to one increment; still below Mohr-Coulomb's
/// C + μ_b p for Table 1, so labelled `EnergyCap`), rising with p by the friction reserve.
/// At p = 0 the work to separation is G_IIc (1 %); under compression the spring softens
/// over δ_f = ρ δ_0 and dissipates ρ T_0²/(2 K_s) (1 %), more than G_IIc: the excess is the
/// frictional work of that compression.
#[test]
fn compression_raises_the_capped_shear_onset_by_its_friction_reserve() {
    for rho in [1.0, 2.0] {
        let law = law_of(|m| {
            m.min_softening_ratio = rho;
            m.d_break = 1.0;
        });
        let t_cap = (2.0 * 865.0 * law.k_s_pa_m / rho).sqrt();
        let mut previous = 0.0;
        for p in [0.0, 10e6, 40e6, 100e6] {
            let u_n = -p / law.k_n_pa_m;
            let (s_max, steps) = (800e-6, 80_000);
            let du = s_max / steps as f64;
            let mut state = SpringState::default();
            let (mut work, mut prev, mut onsets) = (0.0, 0.0, 0);
            for k in 1..=steps {
                let u_s = DVec3::X * (du * k as f64);
                let r = node_spring_response(&law, &mut state, u_n, u_s, 0.0, DVec3::ZERO);
                onsets += u32::from(r.onset != OnsetMode::None);
                work += 0.5 * (prev + r.t_s_pa.x) * du;
                prev = r.t_s_pa.x;
                // The normal part stays the compression K_n u_n, through the break (a
                // closed broken spring pushes as the intact one: no force jump).
                assert!((r.t_n_pa + p).abs() <= 1e-9 * p.max(1.0));
            }
            assert_eq!(onsets, 1, "ρ {rho}, p {p}");
            assert_eq!(state.onset, OnsetMode::EnergyCap, "ρ {rho}, p {p}");
            assert_eq!(state.phase, SpringPhase::Broken);
            let t0 = state.traction_0_pa;
            let expected = t_cap + 0.3 * p;
            assert!(
                (t0 - expected).abs() <= law.k_s_pa_m * du,
                "ρ {rho}, p {p}: T_0 {t0} vs {expected}"
            );
            assert!(t0 > previous, "onset rises with the compression");
            previous = t0;
            let dissipated = if p == 0.0 {
                865.0
            } else {
                rho * t0 * t0 / (2.0 * law.k_s_pa_m)
            };
            assert!(dissipated >= 865.0 * (1.0 - 1e-9));
            let rel = (work - dissipated).abs() / dissipated;
            assert!(
                rel < 0.01,
                "ρ {rho}, p {p}: W {work} vs {dissipated}, rel {rel:e}"
            );
        }
    }
}

/// Mixed mode under the cap: at φ = 45° with Table 1's strengths raised so that the cap
/// governs (σ̄ = C = 60 MPa), the onset is `EnergyCap` with `W_0 = G_c(m)/ρ` (ρ = 1.5) and
/// the work to separation is the B-K toughness at the path's mixity to 1 %.
#[test]
fn mixed_mode_under_the_cap_follows_benzeggagh_kenane() {
    let law = law_of(|m| {
        m.normal_strength_pa = 60e6;
        m.cohesion_pa = 60e6;
        m.min_softening_ratio = 1.5;
    });
    let phi = 45f64.to_radians();
    let mix = 0.5;
    let g_c = 200.0 + (865.0 - 200.0) * mix * mix;
    let p = pull(&law, phi, 400e-6, 40_000);
    assert_eq!((p.onsets, p.capped), (1, 1));
    let w0 = 0.5 * p.state.traction_0_pa * p.state.delta_0_m;
    assert!(
        (w0 - g_c / 1.5).abs() < 2e-3 * g_c,
        "W_0 {w0}, G_c/ρ {}",
        g_c / 1.5
    );
    let rel = (p.work_j_m2 - g_c).abs() / g_c;
    assert!(
        rel < 0.01,
        "W = {} J/m², B-K {g_c}, rel {rel:e}",
        p.work_j_m2
    );
}

/// Unloading follows the secant (1 − D)K with D frozen, reloading retraces it up to
/// δ_max, a closing normal part has full K_n, and loading past δ_max raises D again.
#[test]
fn unloading_follows_the_secant() {
    let law = law_of(|_| {});
    let mut s = SpringState::default();
    let z = DVec3::ZERO;
    for k in 1..=400 {
        node_spring_response(&law, &mut s, 40e-6 * k as f64 / 400.0, z, 0.0, z);
    }
    assert_eq!(s.phase, SpringPhase::Softening);
    let d = s.damage;
    assert!(d > 0.3 && d < 0.9, "D = {d}");
    let secant = (1.0 - d) * law.k_n_pa_m;
    for k in (0..=400).rev().chain(0..=400) {
        let u = 40e-6 * k as f64 / 400.0;
        let r = node_spring_response(&law, &mut s, u, z, 0.0, z);
        assert!(
            (r.t_n_pa - secant * u).abs() <= 1e-9 * secant * 40e-6,
            "u = {u}"
        );
        assert_eq!(s.damage, d);
    }
    let r = node_spring_response(&law, &mut s, -10e-6, z, 0.0, z);
    assert!((r.t_n_pa - law.k_n_pa_m * -10e-6).abs() < 1e-6);
    // Shear on a damaged spring is softened by the same D.
    let r = node_spring_response(&law, &mut s, 0.0, DVec3::Y * 5e-6, 0.0, z);
    assert!((r.t_s_pa.y - (1.0 - d) * law.k_s_pa_m * 5e-6).abs() < 1e-6);
    assert_eq!(s.damage, d);
    node_spring_response(&law, &mut s, 50e-6, z, 0.0, z);
    assert!(s.damage > d);
}

/// Onset: the Mohr-Coulomb line under compression, `|t_s| ≥ C + μ_b |t_n|`; damping
/// `β K v` while intact and none once softening.
#[test]
fn mohr_coulomb_onset_and_damping() {
    let mut law = law_of(|m| m.cohesion_pa = 5.0e6);
    let t_n = -2.6e6;
    let u_n = t_n / law.k_n_pa_m;
    let strength = 5.0e6 - 0.3 * t_n;
    let below = (strength * (1.0 - 1e-9)) / law.k_s_pa_m;
    let above = (strength * (1.0 + 1e-9)) / law.k_s_pa_m;
    let mut s = SpringState::default();
    let z = DVec3::ZERO;
    let r = node_spring_response(&law, &mut s, u_n, DVec3::Y * below, 0.0, z);
    assert_eq!((r.event, s.phase), (SpringEvent::None, SpringPhase::Intact));
    let r = node_spring_response(&law, &mut s, u_n, DVec3::Y * above, 0.0, z);
    assert_eq!(r.event, SpringEvent::Onset);
    // Compression does not count in δ_0: pure mode II mixity.
    assert!((s.g_c_j_m2 - 865.0).abs() < 1e-9);
    law.damping_beta_s = 1e-5;
    let mut fresh = SpringState::default();
    let v = DVec3::new(0.0, 0.2, 0.0);
    let r = node_spring_response(&law, &mut fresh, 1e-6, z, 0.1, v);
    let expect_n = law.k_n_pa_m * (1e-6 + 1e-5 * 0.1);
    assert!((r.t_n_pa - expect_n).abs() < 1e-9 * expect_n);
    assert!((r.t_s_pa.y - law.k_s_pa_m * 1e-5 * 0.2).abs() < 1e-3);
    let r = node_spring_response(&law, &mut s, u_n, DVec3::Y * above, 0.1, v);
    assert!(
        (r.t_n_pa - law.k_n_pa_m * u_n).abs() < 1e-3,
        "no damping while softening"
    );
}

fn phase_rank(p: SpringPhase) -> u8 {
    p as u8
}

proptest! {
    /// Any load/unload sequence: damage and phase never go back, a broken spring carries
    /// no tension and no shear (closed, K_n u_n), an opening normal part never pulls the wrong way (no negative softening),
    /// and shear traction is parallel to u_s and no larger than K_s|u_s|.
    #[test]
    fn damage_never_decreases(
        path in prop::collection::vec((-150e-6f64..150e-6, -150e-6f64..150e-6, -150e-6f64..150e-6), 1..80),
        cohesion in 3.0e6f64..40.0e6,
        sigma in 1.0e6f64..40.0e6,
        ratio in 0.3f64..1.5,
        rho in 1.0f64..4.0,
    ) {
        let law = law_of(|m| {
            m.cohesion_pa = cohesion;
            m.normal_strength_pa = sigma;
            m.shear_stiffness_ratio = ratio;
            m.min_softening_ratio = rho;
        });
        let mut s = SpringState::default();
        let mut last = s;
        for (un, sx, sy) in path {
            let us = DVec3::new(sx, sy, 0.0);
            let r = node_spring_response(&law, &mut s, un, us, 0.0, DVec3::ZERO);
            prop_assert!(s.damage >= last.damage);
            prop_assert!(phase_rank(s.phase) >= phase_rank(last.phase));
            prop_assert!((0.0..=1.0).contains(&s.damage));
            if s.phase == SpringPhase::Broken {
                // No tension, no shear; closed, the intact spring's compression.
                prop_assert_eq!((r.t_n_pa, r.t_s_pa), (law.k_n_pa_m * un.min(0.0), DVec3::ZERO));
            } else {
                if un >= 0.0 { prop_assert!(r.t_n_pa >= 0.0); }
                prop_assert!(r.t_s_pa.length() <= law.k_s_pa_m * us.length() * (1.0 + 1e-12));
                prop_assert!(r.t_s_pa.cross(us).length() <= 1e-9 * law.k_s_pa_m * us.length_squared() + 1e-30);
            }
            if s.phase != SpringPhase::Intact {
                // No snap-back: every spring softens over at least ρ δ_0.
                prop_assert!(s.delta_f_m >= rho * s.delta_0_m * (1.0 - 1e-12));
                prop_assert!(s.onset != OnsetMode::None);
            }
            last = s;
        }
    }
}
