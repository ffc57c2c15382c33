//! Brazilian disc runs on a small disc (fast enough for the test suite), and bad input.

mod common;

use krossa_validation::{
    BrazilianConfig, CalibrationScaling, ValidationError, calibrate_normal_strength, run_brazilian,
};

/// A 72-element disc (rings 2, layers 1) with a weak bond (σ̄ = 1 MPa, C = 5 MPa) so the
/// peak comes early, platens at 1 m/s: the force rises from near zero (no impact), peaks
/// and falls below 30% of the peak with the disc split (the run stops there, before
/// `max_approach_m`); bonds have broken and the disc is in at least two pieces; σ_t = 2F/(πDt) exactly as reported; the run is
/// quasi-static at the peak (kinetic / elastic energy < 0.1).
#[test]
fn small_disc_splits_past_its_peak() {
    let cfg = common::tiny_weak_disc();
    let r = run_brazilian(&cfg, |_, _| {}).unwrap();
    assert_eq!(r.elements, 72);
    let (last_d, last_f) = *r.curve.last().unwrap();
    assert!(
        last_f < 0.3 * r.peak_force_n && last_d < cfg.max_approach_m,
        "{:?}",
        r.curve.last()
    );
    assert!(r.peak_displacement_m > 0.0 && r.peak_displacement_m < last_d);
    assert!(
        r.broken_bonds > 0 && r.fragments >= 2,
        "{} broken, {} fragments",
        r.broken_bonds,
        r.fragments
    );
    let sigma = 2.0 * r.peak_force_n / (std::f64::consts::PI * 0.05 * 0.025);
    assert!((r.tensile_strength_pa - sigma).abs() < 1e-9 * sigma);
    assert!(
        r.kinetic_to_elastic_at_peak < 0.1,
        "{}",
        r.kinetic_to_elastic_at_peak
    );
    // The platens start in contact at rest: no impact spike, the curve starts near zero
    // and rises before the peak.
    assert!(r.curve[0].1 < 0.05 * r.peak_force_n, "{:?}", &r.curve[..3]);
    // Stopped by the rule, so past the global peak: the disc is split in two.
    assert!(r.split, "{:?}", r.largest_fragment_mass_fractions);
    assert!(r.largest_fragment_mass_fractions[1] >= 0.3);
    let peak_at = r
        .load_reading_n
        .iter()
        .position(|&f| f == r.peak_force_n)
        .unwrap();
    assert!(r.load_reading_n[peak_at / 2] < r.peak_force_n);
    assert!(r.peak_sample_force_n >= r.peak_force_n);
    // Two speeds (the default): the first pass failed, and the failure pass started from
    // a state at most `slow_from_fraction` of its peak, before the reported peak, with
    // the approach continuous (never decreasing along the curve).
    let (first, from, at) = (
        r.first_pass_peak_force_n.unwrap(),
        r.slowed_from_approach_m.unwrap(),
        r.slowed_from_force_n.unwrap(),
    );
    assert!(at <= cfg.slow_from_fraction * first, "{at} vs {first}");
    assert!(from < r.peak_displacement_m);
    assert!(r.discarded_steps > 0 && r.discarded_steps < r.steps);
    assert!(r.curve.windows(2).all(|w| w[1].0 >= w[0].0));
    let k = r.curve.partition_point(|c| c.0 <= from);
    assert!(k > 0 && (r.load_reading_n[k - 1] - at).abs() <= 1e-9 * at.max(1.0));
    // One speed: no second pass.
    let one = BrazilianConfig {
        failure_speed_fraction: 1.0,
        ..cfg.clone()
    };
    let r1 = run_brazilian(&one, |_, _| {}).unwrap();
    assert!(r1.first_pass_peak_force_n.is_none() && r1.discarded_steps == 0);
    assert!(r1.split);
}

/// Bad input names its key: a disc too thin for its elements (`thickness_m`), a negative
/// bond strength (`normal_strength_pa`), D_break out of (0, 1], a zero platen speed, a
/// local damping outside [0, 1); an unknown backend.
#[test]
fn bad_input_names_the_key() {
    let thin = BrazilianConfig {
        thickness_m: 0.002,
        ..Default::default()
    };
    let err = thin.validate().unwrap_err();
    assert!(
        matches!(
            err,
            ValidationError::InvalidParameter {
                key: "thickness_m",
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("too thin"), "{err}");
    let mut weak = BrazilianConfig::default();
    weak.bond.normal_strength_pa = -6e6;
    assert!(
        weak.validate()
            .unwrap_err()
            .to_string()
            .contains("normal_strength_pa")
    );
    let mut brittle = BrazilianConfig::default();
    brittle.bond.d_break = 1.2;
    assert!(
        brittle
            .validate()
            .unwrap_err()
            .to_string()
            .contains("d_break")
    );
    for (key, bad) in [
        ("failure_speed_fraction", (0.0, 0.85)),
        ("failure_speed_fraction", (1.5, 0.85)),
        ("slow_from_fraction", (0.25, 1.0)),
        ("slow_from_fraction", (0.25, f64::NAN)),
    ] {
        let c = BrazilianConfig {
            failure_speed_fraction: bad.0,
            slow_from_fraction: bad.1,
            ..Default::default()
        };
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains(key), "{key}: {err}");
    }
    let still = BrazilianConfig {
        platen_speed_m_s: 0.0,
        ..Default::default()
    };
    assert!(
        still
            .validate()
            .unwrap_err()
            .to_string()
            .contains("platen_speed_m_s")
    );
    for alpha in [-0.1, 1.0, f64::NAN] {
        let damped = BrazilianConfig {
            local_damping: alpha,
            ..Default::default()
        };
        let err = damped.validate().unwrap_err().to_string();
        assert!(err.contains("local_damping"), "{err}");
    }
    // An unknown backend is a parse error naming the value.
    let err = toml::from_str::<BrazilianConfig>("backend = \"tpu\"\nrings = 2")
        .unwrap_err()
        .to_string();
    assert!(err.contains("tpu"), "{err}");
    let parsed: BrazilianConfig =
        toml::from_str("diameter_m = 0.04\n[bond]\nnormal_strength_pa = 5e6").unwrap();
    assert_eq!(
        (parsed.diameter_m, parsed.bond.normal_strength_pa),
        (0.04, 5e6)
    );
    assert!(toml::from_str::<BrazilianConfig>("diameter = 0.04").is_err());
}

/// The energy guard: at 12 × the stable step (past 2/ω of the mode that sets it; allowed
/// because the step is given) the tiny weak disc of `small_disc_splits_past_its_peak`
/// gains energy the platens never supplied, and the run stops with `EnergyCreated` (naming the
/// step) instead of reporting a strength.
#[test]
fn an_unstable_step_is_caught_by_the_energy_guard() {
    let mut cfg = BrazilianConfig {
        sample_every_steps: 1,
        ..common::tiny_weak_disc()
    };
    let stable = krossa_validation::brazilian_stable_time_step_s(&cfg).unwrap();
    // Measured: the estimate is conservative here (6 × runs and splits, 4437 N against
    // 4438 N at the default step); 12 × is caught at 1 µm of approach.
    cfg.time_step_s = Some(12.0 * stable);
    match run_brazilian(&cfg, |_, _| {}) {
        Err(ValidationError::EnergyCreated {
            kinetic_j,
            work_j,
            time_step_s,
            ..
        }) => {
            assert!(kinetic_j > 0.0 && work_j >= 0.0);
            assert_eq!(time_step_s, 12.0 * stable);
        }
        Err(e) => panic!("expected EnergyCreated, got {e}"),
        Ok(r) => panic!("expected EnergyCreated, got a peak of {} N", r.peak_force_n),
    }
    // At the default step the same disc runs to its split.
    cfg.time_step_s = None;
    assert!(run_brazilian(&cfg, |_, _| {}).unwrap().split);
}

/// The calibration reaches a target above the σ̄-alone plateau (6.53 MPa on this disc):
/// on the coarse 576-element disc, `Similar` scaling (C × s, G_Ic and G_IIc × s², the
/// platen speed and load window × s) brings
/// σ_t to 10 MPa within 2 % in at most 4 runs, from Table 1's σ̄ = 6 MPa (σ_t 5.74 MPa
/// there). Measured (dev profile, 2026-12-16): passes in 55 s on the loaded machine.
#[test]
fn similar_scaling_calibrates_past_the_plateau() {
    let cfg = BrazilianConfig {
        rings: 4,
        layers: 2,
        ..Default::default()
    };
    let steps = calibrate_normal_strength(
        &cfg,
        10e6,
        0.02,
        4,
        None,
        CalibrationScaling::Similar,
        |_, _, _| {},
    )
    .unwrap();
    let last = steps.last().unwrap();
    assert!(last.relative_error.abs() <= 0.02, "{steps:?}");
    assert!(steps.len() <= 4, "{steps:?}");
    let c = CalibrationScaling::Similar.apply(&cfg, last.parameter);
    let s = last.parameter / 6e6;
    assert!((c.bond.g_ic_j_m2 - 200.0 * s * s).abs() < 1e-9 * c.bond.g_ic_j_m2);
    assert!((c.bond.cohesion_pa - cfg.bond.cohesion_pa * s).abs() < 1e-6);
    // The test is scaled with the material: the platen speed and the load window by s.
    assert!((c.platen_speed_m_s - cfg.platen_speed_m_s * s).abs() < 1e-12 * s);
    assert!((c.load_window_m - cfg.load_window_m * s).abs() < 1e-18);
}

/// σ_t is non-decreasing in σ̄ over 2–30 MPa (σ̄ alone, Table 1 otherwise) on the coarse
/// 576-element disc, at the default two speeds: within 1e-9 relative (the runs are
/// deterministic, so any fall is a real one). At σ̄ ≥ 12 MPa, above √(2 G_Ic K) =
/// 10.2 MPa, every onset is the energy cap's (no tension onsets), so σ_t saturates; below,
/// tension onsets are present; every disc splits. Measured (release, 2026-12-16, with
/// closed cracks and the disc turned to bear on a facet): 4.11, 4.92, 6.46, 6.53, 6.53
/// and 6.53 MPa (the sweep example prints the same table).
#[test]
fn strength_is_monotone_in_the_bond_strength() {
    let mut last = 0.0;
    for sigma_mpa in [2.0, 4.0, 8.0, 12.0, 20.0, 30.0] {
        let mut cfg = BrazilianConfig {
            rings: 4,
            layers: 2,
            platen_speed_m_s: 1.0,
            ..Default::default()
        };
        cfg.bond.normal_strength_pa = sigma_mpa * 1e6;
        let r = run_brazilian(&cfg, |_, _| {}).unwrap();
        assert!(
            r.tensile_strength_pa >= last * (1.0 - 1e-9),
            "σ̄ = {sigma_mpa} MPa: σ_t {} < {last}",
            r.tensile_strength_pa
        );
        if sigma_mpa >= 12.0 {
            assert_eq!(r.tension_onsets, 0, "σ̄ = {sigma_mpa} MPa: capped regime");
            assert!(r.energy_cap_onsets > 0);
        } else {
            assert!(r.tension_onsets > 0, "σ̄ = {sigma_mpa} MPa");
        }
        assert!(
            r.split,
            "σ̄ = {sigma_mpa} MPa: {:?}",
            r.largest_fragment_mass_fractions
        );
        last = r.tensile_strength_pa;
    }
}

/// The calibrated configuration the CLI writes (`calibrated.toml`) reads back equal:
/// a similar-scaled configuration survives TOML, the unset time step included.
#[test]
fn calibrated_configuration_round_trips_through_toml() {
    let cfg = CalibrationScaling::Similar.apply(&BrazilianConfig::default(), 9.3e6);
    let text = toml::to_string_pretty(&cfg).unwrap();
    let back: BrazilianConfig = toml::from_str(&text).unwrap();
    assert_eq!(back, cfg);
    back.validate().unwrap();
}
