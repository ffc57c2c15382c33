//! EN 1993-1-9 curves, Miner damage, equivalent range, life and the interaction check.

use krossa_fatigue::{
    Cycle, DIRECT_CATEGORIES_MPA, DetailCategory, Ec3Curve, FatigueError, N_C, N_D, N_L,
    SECONDS_PER_YEAR, SHEAR_CATEGORIES_MPA, StressKind, assess, interaction_check,
};

const MPA: f64 = 1.0e6;

fn direct(category: u32) -> Ec3Curve {
    Ec3Curve::new(DetailCategory::direct(category).unwrap())
}

fn shear(category: u32) -> Ec3Curve {
    Ec3Curve::new(DetailCategory::shear(category).unwrap())
}

fn block(range_pa: f64, count: f64) -> Cycle {
    Cycle {
        range: range_pa,
        mean: 0.0,
        count,
        start: 0,
        end: 1,
    }
}

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs()
}

/// Δσ_C, Δσ_D, Δσ_L in MPa to one decimal, as tabulated with EN 1993-1-9 Figure 7.1.
const DIRECT_TABLE: [(u32, f64, f64); 14] = [
    (160, 117.9, 64.8),
    (140, 103.2, 56.7),
    (125, 92.1, 50.6),
    (112, 82.5, 45.3),
    (100, 73.7, 40.5),
    (90, 66.3, 36.4),
    (80, 58.9, 32.4),
    (71, 52.3, 28.7),
    (63, 46.4, 25.5),
    (56, 41.3, 22.7),
    (50, 36.8, 20.2),
    (45, 33.2, 18.2),
    (40, 29.5, 16.2),
    (36, 26.5, 14.6),
];

/// Δτ_C, Δτ_L in MPa to one decimal (Figure 7.2).
const SHEAR_TABLE: [(u32, f64); 2] = [(100, 45.7), (80, 36.6)];

/// Half a unit of the table's last digit, plus float slack.
const TABLE_TOL_MPA: f64 = 0.05 + 1e-9;

#[test]
fn direct_constants_match_the_table() {
    assert_eq!(
        DIRECT_TABLE.map(|row| row.0),
        DIRECT_CATEGORIES_MPA,
        "every category is tabulated"
    );
    for (c, d, l) in DIRECT_TABLE {
        let curve = direct(c);
        assert_eq!(curve.delta_c_pa(), f64::from(c) * MPA);
        assert!(
            (curve.delta_d_pa() / MPA - d).abs() <= TABLE_TOL_MPA,
            "{c}: Δσ_D"
        );
        assert!(
            (curve.delta_l_pa() / MPA - l).abs() <= TABLE_TOL_MPA,
            "{c}: Δσ_L"
        );
    }
}

#[test]
fn shear_constants_match_the_table() {
    assert_eq!(SHEAR_TABLE.map(|row| row.0), SHEAR_CATEGORIES_MPA);
    for (c, l) in SHEAR_TABLE {
        let curve = shear(c);
        assert_eq!(curve.delta_c_pa(), f64::from(c) * MPA);
        assert!(
            (curve.delta_l_pa() / MPA - l).abs() <= TABLE_TOL_MPA,
            "{c}: Δτ_L"
        );
        // No separate constant-amplitude limit for shear.
        assert_eq!(curve.delta_d_pa(), curve.delta_l_pa());
    }
}

#[test]
fn endurance_at_the_knees_for_every_category_and_partial_factors() {
    // N(Δσ_C) = 2e6, N(Δσ_D) = 5e6, N(Δσ_L) = 1e8 on the design curve, with ranges divided by
    // γ_Ff. Tolerance 1e-12 relative: the knees are computed through cube and fifth roots.
    let factors = [(1.0, 1.0, 1.0), (1.0, 1.35, 1.0), (1.2, 1.15, 0.87)];
    for &(gff, gmf, ks) in &factors {
        for c in DIRECT_CATEGORIES_MPA {
            let curve = direct(c)
                .with_gamma_ff(gff)
                .and_then(|k| k.with_gamma_mf(gmf))
                .and_then(|k| k.with_size_factor(ks))
                .unwrap();
            assert!(rel_close(
                curve.delta_c_pa(),
                ks * f64::from(c) * MPA / gmf,
                1e-15
            ));
            // Δσ_L/γ_Ff·γ_Ff may round an ulp below the cut-off, so the cut-off is probed a
            // hair (1e-14) above; the endurance is continuous there.
            for (range, n) in [
                (curve.delta_c_pa(), N_C),
                (curve.delta_d_pa(), N_D),
                (curve.delta_l_pa() * (1.0 + 1e-14), N_L),
            ] {
                let got = curve.cycles_to_failure(range / gff);
                assert!(
                    rel_close(got, n, 1e-12),
                    "{c}: N({range}) = {got}, want {n}"
                );
            }
            // Just below the cut-off: no damage.
            assert_eq!(
                curve.cycles_to_failure(curve.delta_l_pa() / gff * (1.0 - 1e-9)),
                f64::INFINITY
            );
        }
        for c in SHEAR_CATEGORIES_MPA {
            let curve = shear(c)
                .with_gamma_ff(gff)
                .and_then(|k| k.with_gamma_mf(gmf))
                .unwrap();
            assert!(rel_close(
                curve.cycles_to_failure(curve.delta_c_pa() / gff),
                N_C,
                1e-12
            ));
            let at_cut_off = curve.delta_l_pa() * (1.0 + 1e-14) / gff;
            assert!(rel_close(curve.cycles_to_failure(at_cut_off), N_L, 1e-12));
        }
    }
}

#[test]
fn slopes_of_each_branch() {
    // Doubling the range divides N by 2^m on each branch.
    let curve = direct(90);
    let on_m3 = 200.0 * MPA;
    assert!(rel_close(
        curve.cycles_to_failure(on_m3) / curve.cycles_to_failure(2.0 * on_m3),
        8.0,
        1e-12
    ));
    let on_m5 = 0.5 * (curve.delta_d_pa() + curve.delta_l_pa());
    assert!(rel_close(
        curve.cycles_to_failure(on_m5) / curve.cycles_to_failure(1.1 * on_m5),
        1.1f64.powi(5),
        1e-12
    ));
    let tau = shear(80);
    assert!(rel_close(
        tau.cycles_to_failure(100.0 * MPA) / tau.cycles_to_failure(200.0 * MPA),
        32.0,
        1e-12
    ));
    assert_eq!(curve.cycles_to_failure(0.0), f64::INFINITY);
    assert!(curve.cycles_to_failure(f64::NAN).is_nan());
}

#[test]
fn miner_damage_of_constant_amplitude_block_is_n_over_n() {
    let curve = direct(71).with_gamma_mf(1.35).unwrap();
    for range in [300.0 * MPA, 0.9 * curve.delta_d_pa(), curve.delta_l_pa()] {
        let n = 12345.0;
        let d = curve.damage(&[block(range, n)]);
        assert!(rel_close(d, n / curve.cycles_to_failure(range), 1e-15));
    }
    // Half cycles weigh half; cycles below the cut-off weigh nothing.
    let r = 150.0 * MPA;
    let full = curve.damage(&[block(r, 1.0)]);
    let halves = curve.damage(&[block(r, 0.5), block(r, 0.5), block(1.0 * MPA, 1e9)]);
    assert!(rel_close(halves, full, 1e-15));
}

#[test]
fn equivalent_range_of_constant_amplitude_block_is_its_range() {
    // 2e6 cycles at a range on the m = 3 branch → Δσ_E,2 is that range (1e-12 relative), for
    // any partial factors.
    for (gff, gmf) in [(1.0, 1.0), (1.25, 1.35)] {
        let curve = direct(160)
            .with_gamma_ff(gff)
            .unwrap()
            .with_gamma_mf(gmf)
            .unwrap();
        for range in [curve.delta_d_pa() / gff, 250.0 * MPA] {
            let e = curve.equivalent_range_pa(&[block(range, N_C)], N_C);
            assert!(rel_close(e, range, 1e-12), "{e} vs {range}");
            // At another reference number: n_ref cycles at the range.
            let e = curve.equivalent_range_pa(&[block(range, 1e5)], 1e5);
            assert!(rel_close(e, range, 1e-12));
        }
    }
    let tau = shear(100);
    let e = tau.equivalent_range_pa(&[block(70.0 * MPA, N_C)], N_C);
    assert!(rel_close(e, 70.0 * MPA, 1e-12));
    assert_eq!(direct(160).equivalent_range_pa(&[], N_C), 0.0);
}

#[test]
fn equivalent_range_of_a_spectrum_uses_both_slopes() {
    // Δσ_E,2 = [(Σ n_i Δσ_i³ + Σ n_j Δσ_j⁵ / Δσ_D²) / 2e6]^(1/3), ranges below Δσ_L ignored.
    let curve = direct(80);
    let d = curve.delta_d_pa();
    let (r1, n1) = (120.0 * MPA, 3.0e5);
    let (r2, n2) = (0.8 * d, 4.0e6);
    let (r3, n3) = (0.9 * curve.delta_l_pa(), 1.0e9);
    let expected = ((n1 * r1.powi(3) + n2 * r2.powi(5) / d.powi(2)) / N_C).cbrt();
    let got = curve.equivalent_range_pa(&[block(r1, n1), block(r2, n2), block(r3, n3)], N_C);
    assert!(rel_close(got, expected, 1e-12), "{got} vs {expected}");
}

#[test]
fn assessment_extrapolates_and_gives_life() {
    let curve = direct(160);
    // 12 s record: 58 cycles at 150 MPa (m = 3 branch).
    let cycles = [block(150.0 * MPA, 58.0)];
    let record = 12.0;
    let a = assess(&cycles, &curve, record, SECONDS_PER_YEAR).unwrap();
    let d_record = 58.0 / (N_C * (160.0f64 / 150.0).powi(3));
    assert!(rel_close(a.damage_record, d_record, 1e-12));
    assert!(rel_close(
        a.damage_operating,
        d_record * SECONDS_PER_YEAR / record,
        1e-12
    ));
    assert!(rel_close(
        a.life_years,
        record / d_record / SECONDS_PER_YEAR,
        1e-12
    ));
    // One year's damage is 1/life in years.
    assert!(rel_close(a.damage_operating, 1.0 / a.life_years, 1e-12));
    // (Δσ_E,2/Δσ_C)³ = damage of the operating spectrum.
    assert!(rel_close(
        (a.equivalent_range_2e6_pa / curve.delta_c_pa()).powi(3),
        a.damage_operating,
        1e-12
    ));
    assert_eq!((a.max_range_pa, a.cycle_count), (150.0 * MPA, 58.0));
    assert_eq!(
        (a.record_seconds, a.operating_seconds),
        (record, SECONDS_PER_YEAR)
    );
    assert_eq!(SECONDS_PER_YEAR, 31_557_600.0);
}

#[test]
fn no_damage_means_infinite_life_serialised_as_null() {
    let curve = direct(160);
    let a = assess(&[block(10.0 * MPA, 1e6)], &curve, 12.0, 3600.0).unwrap();
    assert_eq!((a.damage_record, a.damage_operating), (0.0, 0.0));
    assert_eq!(a.life_years, f64::INFINITY);
    assert_eq!(a.equivalent_range_2e6_pa, 0.0);
    let json = serde_json::to_value(a).unwrap();
    assert!(json["life_years"].is_null());
    assert_eq!(json["damage_record"], 0.0);
}

#[test]
fn assessment_rejects_bad_durations() {
    let curve = direct(160);
    for (record, operating) in [
        (0.0, 1.0),
        (-1.0, 1.0),
        (f64::NAN, 1.0),
        (1.0, -1.0),
        (1.0, f64::INFINITY),
    ] {
        assert!(
            matches!(
                assess(&[], &curve, record, operating),
                Err(FatigueError::InvalidDuration { .. })
            ),
            "{record}, {operating}"
        );
    }
}

#[test]
fn interaction_check_is_the_sum_of_damages() {
    let sigma = direct(71).with_gamma_mf(1.35).unwrap();
    let tau = shear(80).with_gamma_mf(1.35).unwrap();
    // Spectra with known damage: the terms of (8.3) equal the Miner sums.
    let d_sigma = sigma.damage(&[block(90.0 * MPA, 4.0e5)]);
    let d_tau = tau.damage(&[block(60.0 * MPA, 3.0e5)]);
    let e_sigma = sigma.equivalent_range_pa(&[block(90.0 * MPA, 4.0e5)], N_C);
    let e_tau = tau.equivalent_range_pa(&[block(60.0 * MPA, 3.0e5)], N_C);
    let check = interaction_check(&sigma, e_sigma, &tau, e_tau).unwrap();
    assert!(rel_close(check.direct_term, d_sigma, 1e-12));
    assert!(rel_close(check.shear_term, d_tau, 1e-12));
    assert!(rel_close(check.utilisation, d_sigma + d_tau, 1e-12));
    assert_eq!(check.passes, d_sigma + d_tau <= 1.0);
    // Hand values: Δσ_E,2 = 40 MPa on Δσ_C/γ_Mf = 71/1.35, Δτ_E,2 = 30 MPa on 80/1.35.
    let check = interaction_check(&sigma, 40.0 * MPA, &tau, 30.0 * MPA).unwrap();
    let rs = 40.0 / (71.0 / 1.35);
    let rt = 30.0 / (80.0 / 1.35);
    assert!(rel_close(check.direct_ratio, rs, 1e-12));
    assert!(rel_close(check.shear_ratio, rt, 1e-12));
    assert!(rel_close(check.utilisation, rs.powi(3) + rt.powi(5), 1e-12));
    assert!(check.passes);
    // Each ratio below 1 but the sum above: fails.
    let check = interaction_check(&sigma, 48.0 * MPA, &tau, 55.0 * MPA).unwrap();
    assert!(check.direct_ratio < 1.0 && check.shear_ratio < 1.0);
    assert!(!check.passes);
}

#[test]
fn interaction_check_rejects_wrong_kinds_and_bad_ranges() {
    let sigma = direct(71);
    let tau = shear(80);
    assert_eq!(
        interaction_check(&tau, 1.0, &tau, 1.0),
        Err(FatigueError::WrongStressKind {
            expected: StressKind::Direct,
            found: StressKind::Shear
        })
    );
    assert!(matches!(
        interaction_check(&sigma, 1.0, &sigma, 1.0),
        Err(FatigueError::WrongStressKind { .. })
    ));
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            interaction_check(&sigma, bad, &tau, 1.0),
            Err(FatigueError::InvalidArgument { .. })
        ));
        assert!(matches!(
            interaction_check(&sigma, 1.0, &tau, bad),
            Err(FatigueError::InvalidArgument { .. })
        ));
    }
}

#[test]
fn categories_parse_and_reject() {
    assert_eq!(
        DetailCategory::parse("160").unwrap(),
        DetailCategory::direct(160).unwrap()
    );
    for text in ["100t", "tau100", "τ100", "Shear 100", "100 shear", "100T"] {
        assert_eq!(
            DetailCategory::parse(text).unwrap(),
            DetailCategory::shear(100).unwrap(),
            "{text}"
        );
    }
    for text in ["sigma36", "σ36", "36d", "36direct", " 36 "] {
        assert_eq!(
            DetailCategory::parse(text).unwrap(),
            DetailCategory::direct(36).unwrap(),
            "{text}"
        );
    }
    // Display round-trips.
    for c in DIRECT_CATEGORIES_MPA
        .map(|c| DetailCategory::direct(c).unwrap())
        .into_iter()
        .chain(SHEAR_CATEGORIES_MPA.map(|c| DetailCategory::shear(c).unwrap()))
    {
        assert_eq!(c.to_string().parse::<DetailCategory>().unwrap(), c);
    }
    let err = DetailCategory::direct(150).unwrap_err();
    assert!(matches!(
        err,
        FatigueError::UnknownCategory {
            kind: StressKind::Direct,
            ..
        }
    ));
    let message = err.to_string();
    assert!(message.contains("150") && message.contains("160, 140") && message.contains("36"));
    assert!(
        DetailCategory::shear(160)
            .unwrap_err()
            .to_string()
            .contains("100, 80")
    );
    for text in ["", "abc", "160x", "t", "-160", "1e2", "99999999999"] {
        assert!(
            matches!(
                DetailCategory::parse(text),
                Err(FatigueError::UnknownCategory { .. })
            ),
            "{text}"
        );
    }
}

#[test]
fn bad_partial_and_size_factors_are_rejected() {
    let curve = direct(160);
    for bad in [0.0, 0.99, -1.35, f64::NAN, f64::INFINITY] {
        match curve.with_gamma_ff(bad) {
            Err(FatigueError::InvalidPartialFactor {
                name: "gamma_ff",
                value,
            }) => {
                assert!(value.to_bits() == bad.to_bits());
            }
            other => panic!("{bad}: {other:?}"),
        }
        assert!(matches!(
            curve.with_gamma_mf(bad),
            Err(FatigueError::InvalidPartialFactor {
                name: "gamma_mf",
                ..
            })
        ));
    }
    for bad in [0.0, -0.5, 1.01, f64::NAN] {
        assert!(matches!(
            curve.with_size_factor(bad),
            Err(FatigueError::InvalidSizeFactor { .. })
        ));
    }
    assert_eq!(curve.with_gamma_mf(1.35).unwrap().gamma_mf(), 1.35);
}

#[test]
fn curve_points_lie_on_the_curve() {
    for curve in [
        direct(160)
            .with_gamma_mf(1.15)
            .unwrap()
            .with_gamma_ff(1.1)
            .unwrap(),
        shear(100),
    ] {
        let points = curve.curve_points(1e4, 1e9, 50);
        assert!(points.len() >= 50);
        assert_eq!(points[0].0, 1e4);
        assert_eq!(points[points.len() - 1].0, 1e9);
        assert!(
            points
                .windows(2)
                .all(|w| w[0].0 < w[1].0 && w[0].1 >= w[1].1)
        );
        assert!(points.iter().any(|p| p.0 == N_L));
        for &(n, range) in &points {
            if n <= N_L {
                assert!(rel_close(curve.cycles_to_failure(range), n, 1e-9), "{n}");
            } else {
                assert!(rel_close(
                    range,
                    curve.delta_l_pa() / curve.gamma_ff(),
                    1e-15
                ));
            }
        }
    }
    assert!(direct(160).curve_points(0.0, 1e8, 10).is_empty());
    assert!(direct(160).curve_points(1e8, 1e6, 10).is_empty());
    assert!(direct(160).curve_points(1e6, 1e8, 0).is_empty());
}
