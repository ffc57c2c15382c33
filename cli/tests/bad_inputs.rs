//! One representative bad file per input kind through the real commands (`krossa mesh
//! --input`, `krossa shaft --loads/--shaft`, `krossa fatigue --stress`, `krossa run`,
//! `krossa brazilian --config`): the exit code is non-zero, the message names the file
//! and the line, byte offset or key, and the `--out` directory is not created (or, when
//! it existed, is left exactly as it was).

use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("krossa-bad-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Every file under `dir` (hidden ones too) with its content, sorted.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                out.push((p.clone(), Vec::new()));
                todo.push(p);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                out.push((p, bytes));
            }
        }
    }
    out.sort();
    out
}

/// Runs `krossa ARGS --out OUT` twice, once with OUT absent and once with OUT holding a
/// file: both fail, name `file` and every one of `places`, and leave OUT as it was.
fn refused(args: &[&str], file: &Path, places: &[&str]) -> String {
    let base = file.parent().unwrap();
    let mut message = String::new();
    for existing in [false, true] {
        let out = base.join(format!("out-{existing}"));
        let _ = std::fs::remove_dir_all(&out);
        if existing {
            std::fs::create_dir_all(out.join("sub")).unwrap();
            std::fs::write(out.join("keep.txt"), "earlier results\n").unwrap();
            std::fs::write(out.join("sub/summary.json"), "{}\n").unwrap();
        }
        let before = existing.then(|| snapshot(&out));
        let o = Command::new(env!("CARGO_BIN_EXE_krossa"))
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("the krossa binary runs");
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(!o.status.success(), "{args:?} succeeded: {stderr}");
        assert_eq!(o.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains(&file.display().to_string()),
            "the file is not named: {stderr}"
        );
        for place in places {
            assert!(stderr.contains(place), "{place:?} is not named: {stderr}");
        }
        match before {
            None => assert!(!out.exists(), "{} was created: {stderr}", out.display()),
            Some(before) => assert_eq!(snapshot(&out), before, "{} changed", out.display()),
        }
        message = stderr;
    }
    message
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn bad_rock_files_through_mesh() {
    let d = scratch("mesh");
    let stl = d.join("rock.stl");
    std::fs::write(
        &stl,
        "solid r\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 nan\n",
    )
    .unwrap();
    refused(&["mesh", "--input", s(&stl)], &stl, &["line 5", "finite"]);
    let bin = d.join("binary.stl");
    let mut b = vec![b' '; 80];
    b.extend_from_slice(&2u32.to_le_bytes());
    b.extend_from_slice(&[0; 70]);
    std::fs::write(&bin, &b).unwrap();
    refused(&["mesh", "--input", s(&bin)], &bin, &["byte offset 134"]);
    let ply = d.join("rock.ply");
    std::fs::write(
        &ply,
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 7\n",
    )
    .unwrap();
    refused(
        &["mesh", "--input", s(&ply)],
        &ply,
        &["line 14", "vertex indices"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

const LOADS: &str = "# mantle loads\n# time_s in s, forces in N, moments in N m\n\ntime_s,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm\n0.00,1,2,3,4,5,6\n0.01,1,2,3,4,5,6\n# a comment between rows\n0.02,1,2,3,4,5,6\n0.05,1,2,3,4,5,6\n";

#[test]
fn bad_load_record_and_shaft_through_shaft() {
    let d = scratch("shaft");
    let loads = d.join("loads.csv");
    // Line 9 (after three comment lines and a blank one) breaks the uniform sampling.
    std::fs::write(&loads, LOADS).unwrap();
    let e = refused(
        &["shaft", "--loads", s(&loads)],
        &loads,
        &[&format!("{}:9:", loads.display()), "irregular"],
    );
    assert!(e.contains("time_s"), "{e}");
    let good = d.join("good.csv");
    std::fs::write(&good, LOADS.replace("0.05,", "0.03,")).unwrap();
    let shaft = d.join("shaft.toml");
    std::fs::write(
        &shaft,
        "pivot_z_m = 2.1\ntop_support_z_m = 2.1\nbottom_support_z_m = 0.0\nsection_z_m = 0.55\nouter_diameter_m = 0.3\ninner_diameter_m = 0.4\n",
    )
    .unwrap();
    refused(
        &["shaft", "--loads", s(&good), "--shaft", s(&shaft)],
        &shaft,
        &["inner_diameter_m"],
    );
    std::fs::write(&shaft, "pivot_z_m = 2.1\nouter_diameter = 0.3\n").unwrap();
    refused(
        &["shaft", "--loads", s(&good), "--shaft", s(&shaft)],
        &shaft,
        &["line 2", "outer_diameter"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_stress_record_through_fatigue() {
    let d = scratch("fatigue");
    let stress = d.join("stress.csv");
    std::fs::write(
        &stress,
        "# stress\ntime_s,max_normal_pa\n0,1e6\n0.01,2e6\n\n0.02,inf\n",
    )
    .unwrap();
    refused(
        &[
            "fatigue",
            "--stress",
            s(&stress),
            "--column",
            "max_normal_pa",
        ],
        &stress,
        &[&format!("{}:6:", stress.display()), "finite"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_scenarios_through_run() {
    let d = scratch("run");
    let scenario = d.join("scenario.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../dem/scenarios/rocks_in_box.toml"
    ))
    .unwrap();
    let huge = text.replace("count = 96", "count = 4294967295");
    assert_ne!(huge, text);
    std::fs::write(&scenario, &huge).unwrap();
    refused(
        &["run", s(&scenario)],
        &scenario,
        &["feed[0].count", "at most"],
    );
    let typo = text.replace("time_step_s = 1.0e-6", "time_step_s = \"1 us\"");
    assert_ne!(typo, text);
    std::fs::write(&scenario, &typo).unwrap();
    let line = 1 + text
        .lines()
        .position(|l| l.starts_with("time_step_s"))
        .unwrap();
    refused(
        &["run", s(&scenario)],
        &scenario,
        &[&format!("line {line}")],
    );
    std::fs::write(
        &scenario,
        b"duration_s = 1.0\n# caf\xe9\ndilation_radius_m = 1e-3\n",
    )
    .unwrap();
    refused(
        &["run", s(&scenario)],
        &scenario,
        &["line 2", "byte offset 22", "UTF-8"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_brazilian_configs() {
    let d = scratch("brazilian");
    let cfg = d.join("disc.toml");
    std::fs::write(&cfg, "rings = 4\nlayers = 0\n").unwrap();
    refused(&["brazilian", "--config", s(&cfg)], &cfg, &["layers = 0"]);
    std::fs::write(&cfg, "rings = 4\n[bond]\nnormal_strength = 5e6\n").unwrap();
    refused(
        &["brazilian", "--config", s(&cfg)],
        &cfg,
        &["line 3", "normal_strength"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}
