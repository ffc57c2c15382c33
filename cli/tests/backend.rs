//! `krossa run` and `krossa brazilian` say what they step on (the CPU's threads; the GPU's
//! adapter, with a warning where that adapter is the CPU itself, as lavapipe is), and the
//! two backends write the same wall loads.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

/// `common::POURED_ICOSAHEDRA` for 0.02 s (2,000 steps), with no frames or checkpoints.
fn scenario_text() -> String {
    let mut s = common::POURED_ICOSAHEDRA.to_owned();
    for (from, to) in [
        ("duration_s = 0.12", "duration_s = 0.02"),
        ("vtk_interval_s = 0.01\n", ""),
        ("checkpoint_interval_s = 0.01\n", ""),
    ] {
        assert!(s.contains(from), "the shared scenario has no {from:?}");
        s = s.replace(from, to);
    }
    s
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("krossa-backend-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs the scenario on `backend` into `dir/out`; its stderr.
fn run(dir: &Path, backend: &str) -> String {
    let scenario = dir.join("scenario.toml");
    std::fs::write(&scenario, scenario_text()).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_krossa"))
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(dir.join("out"))
        .args(["--backend", backend])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(
        o.status.success(),
        "krossa run --backend {backend} failed: {stderr}"
    );
    stderr
}

/// The numbers of a wall-loads CSV, row by row (the header checked equal by the caller).
fn table(path: &Path) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_owned();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn a_run_names_its_backend_and_both_write_the_same_loads() {
    let cpu = scratch("cpu");
    let stderr = run(&cpu, "cpu");
    assert!(stderr.contains("backend: cpu, 1 thread\n"), "{stderr}");
    assert!(!stderr.contains("CPU adapter"), "{stderr}");

    #[cfg(feature = "gpu")]
    if let Some(g) = krossa_dem::GpuBackend::for_test() {
        let gpu = scratch("gpu");
        let stderr = run(&gpu, "gpu");
        let named = format!("backend: gpu on {} (", g.adapter().name);
        assert!(stderr.contains(&named), "{stderr}");
        // lavapipe in CI: the warning that --backend cpu is faster there.
        assert_eq!(
            stderr.contains("a CPU adapter (no GPU found)"),
            g.adapter().is_cpu(),
            "{stderr}"
        );
        // The same loads: 21 samples of the box's force and moment, within 1e-9 of each
        // column's largest (the GPU parity tests measure 4e-10 relative with walls).
        let (h_cpu, a) = table(&cpu.join("out/wall_loads.csv"));
        let (h_gpu, b) = table(&gpu.join("out/wall_loads.csv"));
        assert_eq!(h_cpu, h_gpu);
        assert_eq!(a.len(), b.len());
        assert!(a.len() >= 20, "{} samples", a.len());
        for c in 0..a[0].len() {
            let scale = a.iter().map(|r| r[c].abs()).fold(0.0, f64::max);
            for (ra, rb) in a.iter().zip(&b) {
                let d = (ra[c] - rb[c]).abs();
                assert!(
                    d <= 1e-9 * scale || (ra[c].is_nan() && rb[c].is_nan()),
                    "column {c} ({h_cpu}): {} against {}",
                    ra[c],
                    rb[c]
                );
            }
        }
        let _ = std::fs::remove_dir_all(&gpu);
    }
    let _ = std::fs::remove_dir_all(&cpu);
}

/// The Brazilian test names its backend too (the CPU here: the same announcement as
/// `krossa run`'s, which the test above checks on the GPU): the 72-element weak disc.
#[test]
fn the_brazilian_test_names_its_backend() {
    let dir = scratch("brazilian");
    let mut cfg = krossa_validation::BrazilianConfig {
        rings: 2,
        layers: 1,
        platen_speed_m_s: 1.0,
        max_approach_m: 5e-3,
        threads: 1,
        ..Default::default()
    };
    cfg.bond.normal_strength_pa = 1.0e6;
    cfg.bond.cohesion_pa = 5.0e6;
    let config = dir.join("disc.toml");
    std::fs::write(&config, toml::to_string(&cfg).unwrap()).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_krossa"))
        .arg("brazilian")
        .arg("--config")
        .arg(&config)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "krossa brazilian failed: {stderr}");
    assert!(stderr.contains("backend: cpu, 1 thread\n"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
