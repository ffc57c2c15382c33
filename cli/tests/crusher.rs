//! `krossa crusher`: `info` prints the set-up, `run` writes its run directory (the mantle
//! record in `loads`' format, read back unchanged by `krossa shaft`), a run stopped at
//! half time and resumed ends with the same records and checkpoint as the straight run,
//! and bad input is an error naming the key with nothing written.

use std::path::PathBuf;
use std::process::Command;

const DEMO: &str = include_str!("../../crusher/scenarios/demo-half-feed.toml");

fn krossa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_krossa"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("krossa-crusher-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The demo shortened to `duration` s of a 30 kg/s feed (rigid rocks falling: cheap),
/// with a checkpoint and a frame every 0.04 s. Edited as a parsed scenario, so no edit
/// can silently miss.
fn short(duration: f64) -> String {
    let mut s = krossa_crusher::CrusherScenario::from_toml(DEMO).unwrap();
    s.duration_s = duration;
    s.feed.mass_rate_kg_s = 30.0;
    s.output.checkpoint_interval_s = Some(0.04);
    s.output.vtk_interval_s = Some(0.04);
    toml::to_string(&s).unwrap()
}

fn run_ok(args: &[&str]) -> String {
    let out = krossa().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "krossa {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A run whose step is past twice the stable estimate, allowed by
/// `dem.allow_unstable_time_step`, gets a free-rock trial at its step (`crusher info`:
/// `free_rock_trial`, 20,000 steps). The paper scenario's 5e-7 s (47 × its estimate)
/// breaks the unloaded rock: the run warns on stderr naming the key and the counts. The
/// demo's 2e-6 s (3.7 × its estimate) leaves it intact: no warning. `summary.json`
/// keeps the trial.
#[test]
fn a_step_past_the_stable_one_is_warned_of() {
    let dir = scratch("warn");
    let paper = include_str!("../../crusher/scenarios/paper-half-feed.toml");
    for (name, text, warned) in [("paper", paper, true), ("demo", DEMO, false)] {
        let mut s = krossa_crusher::CrusherScenario::from_toml(text).unwrap();
        s.duration_s = 3.0 / s.output.sample_rate_hz;
        s.output.checkpoint_interval_s = None;
        s.output.vtk_interval_s = None;
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, toml::to_string(&s).unwrap()).unwrap();
        let out = dir.join(name);
        let o = krossa()
            .args(["crusher", "run", path.to_str().unwrap(), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{name}: {err}");
        let warning = err.lines().find(|l| l.starts_with("warning:"));
        assert_eq!(warning.is_some(), warned, "{name}: {err}");
        if let Some(w) = warning {
            assert!(
                w.contains("dem.time_step_s") && w.contains("bond onsets"),
                "{w}"
            );
        }
        let info = krossa()
            .args(["crusher", "info", path.to_str().unwrap()])
            .output()
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
        let trial = &v["free_rock_trial"];
        assert_eq!(trial["steps"], 20_000, "{name}: {trial}");
        assert_eq!(
            trial["onsets"].as_u64().unwrap() > 0,
            warned,
            "{name}: {trial}"
        );
        // The run's record keeps it.
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(&summary["free_rock_trial"], trial, "{name}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn info_run_resume_and_shaft() {
    let dir = scratch("run");
    let full = dir.join("full.toml");
    let half = dir.join("half.toml");
    std::fs::write(&full, short(0.08)).unwrap();
    std::fs::write(&half, short(0.04)).unwrap();
    let info = run_ok(&["crusher", "info", full.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_str(&info).unwrap();
    for key in [
        "css_m",
        "oss_m",
        "throw_m",
        "speed_rpm",
        "time_step_s",
        "duration_s",
        "feed_rate_kg_s",
        "sample_rate_hz",
        "rock_mass_kg",
        "elements_per_rock",
        "rocks_expected",
        "bond",
    ] {
        assert!(v.get(key).is_some(), "info lacks {key}: {info}");
    }
    assert!((v["css_m"].as_f64().unwrap() - 0.048).abs() < 5e-4);

    let a = dir.join("a");
    run_ok(&[
        "crusher",
        "run",
        full.to_str().unwrap(),
        "--out",
        a.to_str().unwrap(),
    ]);
    for f in [
        "mantle_loads.csv",
        "chamber.csv",
        "wall_loads.csv",
        "summary.json",
        "product_psd.csv",
        "product.csv",
        "wear_profile.csv",
        "chamber.png",
        "chamber.svg",
        "checkpoint.msgpack",
        "bodies.pvd",
        "mantle.pvd",
    ] {
        assert!(a.join(f).is_file(), "{f} missing");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    for key in [
        "fed_mass_kg",
        "discharged_mass_kg",
        "holdup_mass_kg",
        "rocks_fed",
        "bodies_lost",
        "mean_power_w",
        "specific_energy_kwh_t",
        "css_m",
        "oss_m",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}");
    }
    assert!(s["mass_balance_error"].as_f64().unwrap().abs() < 1e-9);
    // The record is loads' format: krossa shaft reads it unchanged.
    let shaft = dir.join("shaft");
    run_ok(&[
        "shaft",
        "--loads",
        a.join("mantle_loads.csv").to_str().unwrap(),
        "--nperseg",
        "8",
        "--out",
        shaft.to_str().unwrap(),
    ]);
    assert!(shaft.join("stress.csv").is_file());

    // Half, then resumed to the full time: same records and final checkpoint.
    let b = dir.join("b");
    run_ok(&[
        "crusher",
        "run",
        half.to_str().unwrap(),
        "--out",
        b.to_str().unwrap(),
    ]);
    let cp = b.join("checkpoint.msgpack");
    run_ok(&[
        "crusher",
        "run",
        full.to_str().unwrap(),
        "--out",
        b.to_str().unwrap(),
        "--resume",
        cp.to_str().unwrap(),
    ]);
    for f in [
        "mantle_loads.csv",
        "chamber.csv",
        "wall_loads.csv",
        "checkpoint.msgpack",
        "bodies.pvd",
    ] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs after resume"
        );
    }
    // Resuming with another scenario is refused.
    let other = dir.join("other.toml");
    let mut seed2 = krossa_crusher::CrusherScenario::from_toml(&short(0.08)).unwrap();
    seed2.seed = 2;
    std::fs::write(&other, toml::to_string(&seed2).unwrap()).unwrap();
    let out = krossa()
        .args([
            "crusher",
            "run",
            other.to_str().unwrap(),
            "--out",
            b.to_str().unwrap(),
            "--resume",
            cp.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_names_the_key_and_writes_nothing() {
    let dir = scratch("bad");
    for (from, to, key) in [
        ("css_m = 0.048", "css_m = 0.0", "machine.css_m"),
        (
            "center_deg = 90.0",
            "center_deg = -10.0",
            "feed.distribution.center_deg",
        ),
        (
            "mass_rate_kg_s = 4.0",
            "mass_rate_kg_s = 900.0",
            "feed.mass_rate_kg_s",
        ),
        ("[machine]", "[machine]\nspeed = 3", "speed"),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, DEMO.replace(from, to)).unwrap();
        let out_dir = dir.join("out");
        let out = krossa()
            .args([
                "crusher",
                "run",
                path.to_str().unwrap(),
                "--out",
                out_dir.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{key}: accepted");
        assert!(err.contains(key), "{key}: {err}");
        assert!(
            err.contains("bad.toml"),
            "{key}: the file is not named: {err}"
        );
        assert!(!out_dir.exists(), "{key}: wrote {}", out_dir.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
