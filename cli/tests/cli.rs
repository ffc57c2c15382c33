//! End-to-end tests of the `krossa` binary: the chain's file contracts and
//! its errors on bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn krossa(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_krossa"))
        .args(args)
        .output()
        .expect("the krossa binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("krossa-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn header(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let line = text.lines().find(|l| !l.starts_with('#')).unwrap();
    line.split(',').map(str::to_string).collect()
}

#[test]
fn example_shaft_fatigue_spectrum_contracts() {
    let dir = scratch("contracts");
    let loads = dir.join("loads.csv");
    let o = krossa(&[
        "example",
        "loads",
        "--case",
        "one-sided",
        "--out",
        s(&loads),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read_to_string(&loads)
            .unwrap()
            .starts_with("# SYNTHETIC")
    );

    let shaft_dir = dir.join("shaft");
    let o = krossa(&["shaft", "--loads", s(&loads), "--out", s(&shaft_dir)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let h = header(&shaft_dir.join("stress.csv"));
    assert_eq!(h[0], "time_s");
    assert_eq!(h.iter().filter(|c| c.starts_with("normal_")).count(), 36);
    assert!(h.contains(&"max_normal_pa".to_string()) && h.contains(&"von_mises_pa".to_string()));
    assert_eq!(header(&shaft_dir.join("psd.csv"))[0], "frequency_hz");
    for f in ["stress_time", "psd", "scalogram"] {
        assert!(shaft_dir.join(format!("{f}.png")).exists(), "{f}.png");
        assert!(shaft_dir.join(format!("{f}.svg")).exists(), "{f}.svg");
    }
    assert!(shaft_dir.join("scalogram.csv").exists());

    let fat = dir.join("fatigue");
    let stress = shaft_dir.join("stress.csv");
    let o = krossa(&[
        "fatigue",
        "--stress",
        s(&stress),
        "--column",
        "max_normal_pa",
        "--detail",
        "160",
        "--gamma-mf",
        "1.35",
        "--out",
        s(&fat),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        header(&fat.join("cycles.csv")),
        ["range", "mean", "count", "start", "end"]
    );
    let sum = json(&fat.join("summary.json"));
    for key in [
        "damage_record",
        "damage_operating",
        "life_years",
        "equivalent_range_2e6_pa",
        "record_seconds",
    ] {
        assert!(sum.get(key).is_some(), "summary.json lacks {key}");
    }
    assert!((sum["record_seconds"].as_f64().unwrap() - 12.0).abs() < 1e-9);
    let d = sum["damage_record"].as_f64().unwrap();
    let dop = sum["damage_operating"].as_f64().unwrap();
    assert!((dop / d - 8766.0 * 3600.0 / 12.0).abs() < 1e-6 * dop / d);

    let all = dir.join("all");
    let o = krossa(&[
        "fatigue",
        "--stress",
        s(&stress),
        "--all-points",
        "--detail",
        "160",
        "--out",
        s(&all),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sum = json(&all.join("summary.json"));
    assert_eq!(sum["points"].as_array().unwrap().len(), 36);
    assert!(sum["column"].as_str().unwrap().starts_with("normal_"));

    let spec = dir.join("spec");
    let o = krossa(&[
        "spectrum",
        "--signal",
        s(&stress),
        "--column",
        "max_normal_pa",
        "--out",
        s(&spec),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        header(&spec.join("psd.csv")),
        ["frequency_hz", "max_normal_pa"]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn chain_shows_the_eccentric_frequency_for_one_sided_feed_only() {
    let dir = scratch("chain");
    let o = krossa(&["chain", "--out", s(&dir)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = json(&dir.join("report.json"));
    let cases = report.as_array().unwrap();
    assert_eq!(cases.len(), 2);
    let prominence = |k: usize| {
        cases[k]["shaft"]["psd_peak_prominence"]
            .as_f64()
            .unwrap_or(0.0)
    };
    // One-sided feed: the stress magnitude pulses at 4.83 Hz and the PSD peak
    // stands far above the broadband level; even feed: no such pulse.
    assert!(
        prominence(0) > 100.0,
        "one-sided prominence {}",
        prominence(0)
    );
    assert!(
        prominence(0) > 10.0 * prominence(1),
        "{} vs {}",
        prominence(0),
        prominence(1)
    );
    let f = cases[0]["shaft"]["psd_peak_near_eccentric_hz"]
        .as_f64()
        .unwrap();
    assert!((f - 4.83).abs() < 500.0 / 2048.0, "{f}");
    for case in ["one-sided", "even"] {
        for f in [
            "loads.csv",
            "stress.csv",
            "psd.csv",
            "cycles.csv",
            "histogram.csv",
            "summary.json",
            "sn_curve.png",
            "scalogram.png",
        ] {
            assert!(dir.join(case).join(f).exists(), "{case}/{f}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A bench bed past 4,096,000 elements is refused before anything is built, naming the
/// flag (a mistyped size would otherwise take all memory).
#[test]
fn bench_refuses_an_absurd_bed() {
    for (args, flag) in [
        (vec!["bench", "--bonded", "1000"], "--bonded 1000"),
        (vec!["bench", "--rocks", "100000"], "--rocks 100000"),
        (vec!["bench", "--cubes", "99999999"], "--cubes 99999999"),
    ] {
        let o = krossa(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(flag), "{args:?}: {err}");
    }
}

/// Each bad input fails with a message naming the file and place, and leaves
/// the output directory exactly as it was.
#[test]
fn bad_inputs_fail_clearly_and_write_nothing() {
    let dir = scratch("bad");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "previous result").unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let good_header = "time_s,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm\n";
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            vec![
                "shaft".into(),
                "--loads".into(),
                s(&write("empty.csv", "")).into(),
            ],
            vec!["empty.csv", "empty"],
        ),
        (
            vec![
                "shaft".into(),
                "--loads".into(),
                s(&write("nocol.csv", "time_s,fx_n\n0,1\n0.002,2\n")).into(),
            ],
            vec!["nocol.csv", "no column 'fy_n'"],
        ),
        (
            vec![
                "shaft".into(),
                "--loads".into(),
                s(&write(
                    "back.csv",
                    &format!("{good_header}0,1,1,1,1,1,1\n0.002,1,1,1,1,1,1\n0.001,1,1,1,1,1,1\n"),
                ))
                .into(),
            ],
            vec!["back.csv:4", "increase"],
        ),
        (
            vec![
                "shaft".into(),
                "--loads".into(),
                s(&write(
                    "irr.csv",
                    &format!("{good_header}0,1,1,1,1,1,1\n0.002,1,1,1,1,1,1\n0.005,1,1,1,1,1,1\n"),
                ))
                .into(),
            ],
            vec!["irr.csv:4", "irregular"],
        ),
        (
            vec![
                "shaft".into(),
                "--loads".into(),
                s(&write(
                    "nan.csv",
                    &format!("{good_header}0,1,1,1,1,1,1\n0.002,1,NaN,1,1,1,1\n"),
                ))
                .into(),
            ],
            vec!["nan.csv:3", "fy_n", "finite"],
        ),
        (
            vec![
                "fatigue".into(),
                "--stress".into(),
                s(&write("st.csv", "time_s,s\n0,1\n0.002,2\n0.004,1\n")).into(),
                "--column".into(),
                "s".into(),
                "--detail".into(),
                "150".into(),
            ],
            vec!["--detail", "150"],
        ),
        (
            vec![
                "fatigue".into(),
                "--stress".into(),
                s(&dir.join("st.csv")).into(),
                "--column".into(),
                "sigma".into(),
            ],
            vec!["st.csv", "no column 'sigma'"],
        ),
        (
            vec![
                "fatigue".into(),
                "--stress".into(),
                s(&dir.join("st.csv")).into(),
                "--column".into(),
                "s".into(),
                "--gamma-mf".into(),
                "-1".into(),
            ],
            vec!["--gamma-mf"],
        ),
        (
            vec![
                "shaft".into(),
                "--loads".into(),
                s(&dir.join("nan.csv")).into(),
                "--shaft".into(),
                s(&write("shaft.toml", "outer_diameter_m = -0.3\n")).into(),
            ],
            vec!["shaft.toml"],
        ),
    ];
    for (mut args, needles) in cases {
        args.push("--out".into());
        args.push(s(&out).into());
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = krossa(&argv);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{argv:?} succeeded");
        for n in needles {
            assert!(err.contains(n), "{argv:?}: '{err}' lacks '{n}'");
        }
        assert!(!err.contains("panicked"), "{argv:?}: {err}");
        let left: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            left,
            vec![std::ffi::OsString::from("keep.txt")],
            "{argv:?} touched the output"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
