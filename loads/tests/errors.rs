//! Bad input gives an error that names the sample, the key or the parameter.

use krossa_loads::{
    LoadSeries, LoadsError, MorletParams, Scaling, ShaftModel, WelchParams, cwt_morlet,
    shaft_stress, welch,
};

fn times(n: usize) -> Vec<f64> {
    (0..n).map(|i| i as f64 * 0.002).collect()
}

#[test]
fn non_monotonic_time_names_the_sample() {
    let mut t = times(6);
    t[4] = t[3];
    let err = LoadSeries::new(t, vec![[0.0; 3]; 6], vec![[0.0; 3]; 6]).unwrap_err();
    assert!(
        matches!(err, LoadsError::NonMonotonicTime { index: 4, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("sample 4"));
}

#[test]
fn irregular_time_names_the_sample() {
    let mut t = times(8);
    for v in &mut t[5..] {
        *v += 1e-5; // interval 5 is 0.00201 s: 0.5 % off
    }
    let series = LoadSeries::new(t, vec![[0.0; 3]; 8], vec![[0.0; 3]; 8]).unwrap();
    let err = series.sample_interval_s().unwrap_err();
    assert!(
        matches!(err, LoadsError::IrregularTime { index: 5, .. }),
        "{err:?}"
    );
    // Jitter of 1e-9 relative (a CSV's rounding) is accepted.
    let mut t = times(8);
    t[3] += 1e-12;
    let ok = LoadSeries::new(t, vec![[0.0; 3]; 8], vec![[0.0; 3]; 8]).unwrap();
    assert!((ok.sample_interval_s().unwrap() - 0.002).abs() < 1e-12);
    assert!((ok.duration_s() - 0.014).abs() < 1e-12);
    assert_eq!(ok.len(), 8);
}

#[test]
fn nan_names_the_column_and_sample() {
    let mut f = vec![[1.0; 3]; 5];
    f[2][1] = f64::NAN;
    let err = LoadSeries::new(times(5), f, vec![[0.0; 3]; 5]).unwrap_err();
    assert!(
        matches!(
            err,
            LoadsError::NonFinite {
                column: "force_n[1]",
                index: 2,
                ..
            }
        ),
        "{err:?}"
    );
    let mut m = vec![[1.0; 3]; 5];
    m[3][2] = f64::INFINITY;
    let err = LoadSeries::new(times(5), vec![[0.0; 3]; 5], m).unwrap_err();
    assert!(matches!(
        err,
        LoadsError::NonFinite {
            column: "moment_nm[2]",
            index: 3,
            ..
        }
    ));
    let mut t = times(5);
    t[0] = f64::NAN;
    let err = LoadSeries::new(t, vec![[0.0; 3]; 5], vec![[0.0; 3]; 5]).unwrap_err();
    assert!(matches!(
        err,
        LoadsError::NonFinite {
            column: "time_s",
            index: 0,
            ..
        }
    ));
    let mut x = vec![0.0; 300];
    x[123] = f64::NAN;
    let err = welch(&x, 500.0, &WelchParams::default()).unwrap_err();
    assert!(matches!(
        err,
        LoadsError::NonFinite {
            column: "signal",
            index: 123,
            ..
        }
    ));
}

#[test]
fn length_mismatch_and_too_few_samples() {
    let err = LoadSeries::new(times(5), vec![[0.0; 3]; 4], vec![[0.0; 3]; 5]).unwrap_err();
    assert!(matches!(
        err,
        LoadsError::LengthMismatch {
            column: "force_n",
            expected: 5,
            found: 4
        }
    ));
    let err = LoadSeries::new(times(1), vec![[0.0; 3]; 1], vec![[0.0; 3]; 1]).unwrap_err();
    assert!(matches!(err, LoadsError::TooFewSamples { found: 1, .. }));
    // A hand-built, inconsistent series is caught by shaft_stress.
    let bad = LoadSeries {
        time_s: times(3),
        force_n: vec![[0.0; 3]; 3],
        moment_nm: vec![[0.0; 3]; 2],
    };
    let err = shaft_stress(&ShaftModel::default_hydrocone(), &bad).unwrap_err();
    assert!(matches!(
        err,
        LoadsError::LengthMismatch {
            column: "moment_nm",
            ..
        }
    ));
}

#[test]
fn bad_shaft_keys_are_named() {
    let good = ShaftModel::default_hydrocone();
    let cases: Vec<(ShaftModel, &str)> = vec![
        (
            ShaftModel {
                outer_diameter_m: 0.0,
                ..good.clone()
            },
            "outer_diameter_m",
        ),
        (
            ShaftModel {
                inner_diameter_m: 0.3,
                ..good.clone()
            },
            "inner_diameter_m",
        ),
        (
            ShaftModel {
                inner_diameter_m: -0.1,
                ..good.clone()
            },
            "inner_diameter_m",
        ),
        (
            ShaftModel {
                top_support_z_m: 0.0,
                ..good.clone()
            },
            "top_support_z_m",
        ),
        (
            ShaftModel {
                section_z_m: 2.5,
                ..good.clone()
            },
            "section_z_m",
        ),
        (
            ShaftModel {
                section_z_m: 0.0,
                ..good.clone()
            },
            "section_z_m",
        ),
        (
            ShaftModel {
                points: 3,
                ..good.clone()
            },
            "points",
        ),
        (
            ShaftModel {
                pivot_z_m: f64::NAN,
                ..good.clone()
            },
            "pivot_z_m",
        ),
    ];
    for (shaft, key) in cases {
        let err = shaft.validate().unwrap_err();
        match &err {
            LoadsError::InvalidShaft { key: k, .. } => assert_eq!(*k, key, "{err}"),
            other => panic!("expected InvalidShaft for {key}, got {other:?}"),
        }
        assert!(err.to_string().contains(key));
        let series = LoadSeries::new(times(4), vec![[0.0; 3]; 4], vec![[0.0; 3]; 4]).unwrap();
        assert!(shaft_stress(&shaft, &series).is_err());
    }
    // Unknown keys are refused when reading a shaft file.
    let err = toml::from_str::<ShaftModel>(
        "pivot_z_m = 2.1\ntop_support_z_m = 2.1\nbottom_support_z_m = 0.0\n\
         section_z_m = 0.55\nouter_diameter_m = 0.3\nouter_diameter_mm = 300\n",
    )
    .unwrap_err();
    assert!(err.to_string().contains("outer_diameter_mm"), "{err}");
}

#[test]
fn bad_spectral_parameters_are_named() {
    let x: Vec<f64> = (0..1000).map(|i| (i as f64 * 0.1).sin()).collect();
    let name_of = |e: LoadsError| match e {
        LoadsError::InvalidParameter { name, .. } => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    };
    let p = |nperseg, noverlap| WelchParams {
        nperseg,
        noverlap,
        scaling: Scaling::Density,
    };
    assert_eq!(
        name_of(welch(&x, 500.0, &p(256, Some(256))).unwrap_err()),
        "noverlap"
    );
    // After clipping nperseg 2048 to the 1000 samples, noverlap 1000 is too large.
    assert_eq!(
        name_of(welch(&x, 500.0, &p(2048, Some(1000))).unwrap_err()),
        "noverlap"
    );
    assert_eq!(
        name_of(welch(&x, 500.0, &p(1, None)).unwrap_err()),
        "nperseg"
    );
    assert_eq!(name_of(welch(&x, 0.0, &p(256, None)).unwrap_err()), "fs_hz");
    assert!(matches!(
        welch(&[1.0], 500.0, &p(256, None)).unwrap_err(),
        LoadsError::TooFewSamples { .. }
    ));
    let m = MorletParams::default();
    assert_eq!(
        name_of(cwt_morlet(&x, 0.002, &[251.0], &m).unwrap_err()),
        "frequencies_hz"
    );
    assert_eq!(
        name_of(cwt_morlet(&x, 0.002, &[], &m).unwrap_err()),
        "frequencies_hz"
    );
    assert_eq!(
        name_of(cwt_morlet(&x, -1.0, &[5.0], &m).unwrap_err()),
        "dt_s"
    );
    let bad = MorletParams {
        bandwidth: 0.0,
        center: 1.0,
    };
    assert_eq!(
        name_of(cwt_morlet(&x, 0.002, &[5.0], &bad).unwrap_err()),
        "bandwidth"
    );
}
