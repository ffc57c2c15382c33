//! Seeded mutation tests of the `krossa` readers: 2,000 mutated files each of the load
//! CSV (`krossa shaft --loads`), the stress CSV (`krossa fatigue --stress`) and the
//! shaft TOML (`krossa shaft --shaft`). No input may panic; every error names the file
//! and a line of it (`FILE:LINE:`, 1-based, comment and blank lines counted) or, for the
//! TOML, a line or the key. A record that parses goes on to the stage the command runs
//! next (shaft stress and spectra, rainflow and damage), which must not panic either;
//! and the command itself, given a refused file, fails without creating its `--out`
//! directory.

#[path = "../../geometry/tests/mutation/mod.rs"]
mod mutation;

use std::path::{Path, PathBuf};

use krossa_cli::commands::fatigue::{CurveArgs, FatigueArgs, ResidueArg};
use krossa_cli::commands::shaft::{ScalingArg, ShaftArgs, SpectralArgs};
use krossa_cli::pipeline::{self, FatigueOptions, SpectralOptions};
use krossa_cli::table::Table;
use mutation::{Style, physical_lines, run_cases, toml_keys, toml_located};

const CASES: u64 = 2000;

fn dir(kind: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("krossa-cli-mutation-{}-{kind}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A load record: comment lines, a blank line, the header, 48 samples at 100 Hz.
fn loads_csv() -> String {
    let mut s = String::from(
        "# mantle load record (test)\n# force on the mantle, moment about the pivot\n\ntime_s,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm\n",
    );
    for i in 0..48 {
        let t = i as f64 * 0.01;
        let phase = std::f64::consts::TAU * 4.8 * t;
        s += &format!(
            "{t},{},{},{},{},{},{}\n",
            1e5 * phase.cos(),
            1e5 * phase.sin(),
            -2e5,
            -1e5 * phase.sin(),
            1e5 * phase.cos(),
            10.0 * i as f64
        );
    }
    s
}

/// A stress record with a comment line and three circumference points.
fn stress_csv() -> String {
    let mut s = String::from(
        "# stress at the section\ntime_s,normal_000.0deg_pa,normal_120.0deg_pa,normal_240.0deg_pa,max_normal_pa,von_mises_pa,shear_pa\n",
    );
    for i in 0..48 {
        let t = i as f64 * 0.01;
        let a = std::f64::consts::TAU * 4.8 * t;
        let p = |k: f64| 5e7 * (a + k).cos();
        s += &format!(
            "{t},{},{},{},{},{},{}\n",
            p(0.0),
            p(2.1),
            p(4.2),
            5e7 + 1e6 * (3.0 * a).sin(),
            5.1e7,
            1e6
        );
    }
    s
}

const SHAFT: &str = "# main shaft (m)
pivot_z_m = 2.1
top_support_z_m = 2.1
bottom_support_z_m = 0.0
section_z_m = 0.55
outer_diameter_m = 0.30
inner_diameter_m = 0.05
points = 12
";

/// `Ok(false)` when `msg` names `path` as `PATH:LINE:` with LINE inside the file.
fn csv_located(msg: &str, path: &Path, input: &[u8]) -> Result<bool, String> {
    let prefix = format!("{}:", path.display());
    let Some(at) = msg.find(&prefix) else {
        return Err(format!("the file is not named: {msg}"));
    };
    let digits: String = msg[at + prefix.len()..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    let last = physical_lines(input) + 1;
    match digits.parse::<usize>() {
        Ok(n) if (1..=last).contains(&n) => Ok(false),
        Ok(n) => Err(format!(
            "line {n} is outside the file's {} lines: {msg}",
            last - 1
        )),
        Err(_) => Err(format!("no line after the file name: {msg}")),
    }
}

fn spectral_args() -> SpectralArgs {
    SpectralArgs {
        nperseg: 16,
        noverlap: None,
        scaling: ScalingArg::Density,
        eccentric_hz: 4.8,
    }
}

fn spectral_options() -> SpectralOptions {
    let mut o = SpectralOptions::default();
    o.welch.nperseg = 16;
    o.scalogram_hz = (1.0, 40.0, 8);
    o
}

fn curve_args() -> CurveArgs {
    CurveArgs {
        detail: "90".into(),
        gamma_mf: 1.35,
        gamma_ff: 1.0,
        size_factor: 1.0,
        residue: ResidueArg::Half,
        operating_hours: 8766.0,
        bin_width_pa: None,
    }
}

fn fatigue_options() -> FatigueOptions {
    curve_args().options().unwrap()
}

/// Runs a command that must fail on a refused input; its `--out` must not appear.
fn fails_without_output(out: &Path, result: anyhow::Result<()>, parse_error: &str) {
    let e = result.expect_err("the command accepted a file its reader refuses");
    assert_eq!(
        format!("{e:#}"),
        parse_error,
        "the command reports another error"
    );
    assert!(
        !out.exists(),
        "{} was created by a failed run",
        out.display()
    );
}

#[test]
fn load_csv_mutations() {
    let d = dir("loads");
    let path = d.join("loads.csv");
    let out = d.join("out");
    let shaft = loads::ShaftModel::default_hydrocone();
    let opts = spectral_options();
    let mut refused_runs = 0;
    let tally = run_cases(
        "load CSV",
        loads_csv().as_bytes(),
        Style::Text,
        CASES,
        |input| {
            std::fs::write(&path, input).unwrap();
            let record = match pipeline::read_loads(&path) {
                Ok(r) => r,
                Err(e) => {
                    let msg = format!("{e:#}");
                    let located = csv_located(&msg, &path, input)?;
                    if refused_runs < 200 {
                        refused_runs += 1;
                        let args = ShaftArgs {
                            loads: path.clone(),
                            shaft: None,
                            out: out.clone(),
                            spectral: spectral_args(),
                        };
                        fails_without_output(&out, krossa_cli::commands::shaft::run(&args), &msg);
                    }
                    return Ok(located);
                }
            };
            // What `krossa shaft` does next; its refusals (e.g. an overflowing stress) are
            // errors, not panics.
            Ok(pipeline::shaft_stage(&record, &shaft, &opts).is_ok())
        },
    );
    assert!(tally.accepted > 0, "{tally:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn stress_csv_mutations() {
    let d = dir("stress");
    let path = d.join("stress.csv");
    let out = d.join("out");
    let opts = fatigue_options();
    let mut refused_runs = 0;
    let tally = run_cases(
        "stress CSV",
        stress_csv().as_bytes(),
        Style::Text,
        CASES,
        |input| {
            std::fs::write(&path, input).unwrap();
            let read = Table::read(&path).and_then(|t| {
                t.uniform_time("time_s")?;
                t.column("max_normal_pa")?;
                Ok(t)
            });
            let table = match read {
                Ok(t) => t,
                Err(e) => {
                    let msg = format!("{e:#}");
                    let located = csv_located(&msg, &path, input)?;
                    if refused_runs < 200 {
                        refused_runs += 1;
                        let args = FatigueArgs {
                            stress: path.clone(),
                            column: Some("max_normal_pa".into()),
                            all_points: false,
                            time_column: "time_s".into(),
                            curve: curve_args(),
                            out: out.clone(),
                        };
                        fails_without_output(&out, krossa_cli::commands::fatigue::run(&args), &msg);
                    }
                    return Ok(located);
                }
            };
            let (_, dt) = table.uniform_time("time_s").unwrap();
            let signals: Vec<(String, &[f64])> = table
                .headers
                .iter()
                .zip(&table.columns)
                .filter(|(h, _)| pipeline::is_point_column(h) || *h == "max_normal_pa")
                .map(|(h, c)| (h.clone(), c.as_slice()))
                .collect();
            Ok(pipeline::fatigue_stage(&signals, table.rows() as f64 * dt, &opts).is_ok())
        },
    );
    assert!(tally.accepted > 0, "{tally:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn shaft_toml_mutations() {
    let d = dir("shaft");
    let path = d.join("shaft.toml");
    let keys = toml_keys(SHAFT);
    let record = {
        let p = d.join("loads.csv");
        std::fs::write(&p, loads_csv()).unwrap();
        pipeline::read_loads(&p).unwrap()
    };
    let tally = run_cases(
        "shaft TOML",
        SHAFT.as_bytes(),
        Style::Toml,
        CASES,
        |input| {
            std::fs::write(&path, input).unwrap();
            let shaft = match pipeline::read_shaft(&path) {
                Ok(s) => s,
                Err(e) => {
                    let msg = format!("{e:#}");
                    if !msg.contains(&path.display().to_string()) {
                        return Err(format!("the file is not named: {msg}"));
                    }
                    return toml_located(&msg, input, &keys);
                }
            };
            Ok(loads::shaft_stress(&shaft, &record).is_ok())
        },
    );
    assert!(tally.accepted > 0, "{tally:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

use krossa_loads as loads;
