//! `krossa run` survives: killed with SIGKILL after a checkpoint past half way, then
//! resumed, and interrupted with SIGINT (Ctrl-C), then resumed, its run directory ends up
//! byte-identical to the uninterrupted run's (samples, frames, collections, summary,
//! final checkpoint), except the wall-clock fields of `summary.json`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::POURED_ICOSAHEDRA as SCENARIO;

const END_STEP: u64 = 12_000;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("krossa-resume-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn krossa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_krossa"))
}

fn run_to_end(scenario: &Path, out: &Path, resume: Option<&Path>) -> String {
    let mut cmd = krossa();
    cmd.arg("run").arg(scenario).arg("--out").arg(out);
    if let Some(r) = resume {
        cmd.arg("--resume").arg(r);
    }
    let o = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "krossa run failed: {stderr}");
    stderr
}

/// The step of the current checkpoint in `out`, if one is there and complete.
fn checkpoint_step(out: &Path) -> Option<u64> {
    let bytes = std::fs::read(out.join("checkpoint.msgpack")).ok()?;
    krossa_dem::CheckpointHeader::read(&bytes)
        .ok()
        .map(|h| h.step)
}

/// Starts a run and waits until its checkpoint is at `at_least` steps or more (the run
/// must still be going then).
fn start_until_checkpoint(scenario: &Path, out: &Path, at_least: u64) -> std::process::Child {
    let mut child = krossa()
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    loop {
        if checkpoint_step(out).is_some_and(|s| s >= at_least) {
            return child;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the run ended ({status}) before its checkpoint reached step {at_least}");
        }
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "no checkpoint at step {at_least} after 300 s"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Every file of a run directory; `summary.json` without its wall-clock fields.
fn contents(out: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    for entry in std::fs::read_dir(out).unwrap() {
        let entry = entry.unwrap();
        let name = entry.file_name().to_string_lossy().to_string();
        let mut bytes = std::fs::read(entry.path()).unwrap();
        if name == "summary.json" {
            let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            let m = v.as_object_mut().unwrap();
            assert!(m.remove("wall_seconds").is_some());
            assert!(m.remove("element_steps_per_s").is_some());
            bytes = serde_json::to_vec_pretty(&v).unwrap();
        }
        files.insert(name, bytes);
    }
    files
}

fn assert_same(reference: &BTreeMap<String, Vec<u8>>, got: &BTreeMap<String, Vec<u8>>) {
    let names = |m: &BTreeMap<String, Vec<u8>>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(names(reference), names(got), "the same files");
    for (name, bytes) in reference {
        assert!(
            &got[name] == bytes,
            "{name} differs from the uninterrupted run's"
        );
    }
}

#[test]
fn killed_and_interrupted_runs_resume_to_identical_outputs() {
    let dir = scratch("kill");
    let scenario = dir.join("pour.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();

    let whole = dir.join("whole");
    run_to_end(&scenario, &whole, None);
    let reference = contents(&whole);
    for name in [
        "wall_loads.csv",
        "bodies.pvd",
        "box.pvd",
        "bodies_00012.vtu",
        "box_00012.vtu",
        "checkpoint.msgpack",
        "checkpoint.prev.msgpack",
        "summary.json",
    ] {
        assert!(reference.contains_key(name), "{name} missing");
    }
    let csv = String::from_utf8(reference["wall_loads.csv"].clone()).unwrap();
    assert_eq!(csv.lines().count(), 1 + 120, "header and 120 samples");
    assert!(csv.starts_with("time_s,box_fx_n,box_fy_n,box_fz_n,box_mx_nm"));

    // SIGKILL after a checkpoint past half way: the directory holds complete files,
    // samples up to the kill included.
    let killed = dir.join("killed");
    let mut child = start_until_checkpoint(&scenario, &killed, END_STEP / 2);
    child.kill().unwrap();
    child.wait().unwrap();
    let at_kill = checkpoint_step(&killed).unwrap();
    assert!(at_kill < END_STEP, "killed before the end");
    let partial = std::fs::read_to_string(killed.join("wall_loads.csv")).unwrap();
    let rows: Vec<&str> = partial.lines().skip(1).collect();
    assert!(
        rows.len() as u64 >= at_kill / 100,
        "{} rows at the kill, checkpoint at step {at_kill}",
        rows.len()
    );
    assert!(
        !std::fs::read_to_string(killed.join("bodies.pvd"))
            .unwrap()
            .is_empty()
    );
    let stderr = run_to_end(&scenario, &killed, Some(&killed.join("checkpoint.msgpack")));
    assert!(stderr.contains("resuming from"), "{stderr}");
    assert_same(&reference, &contents(&killed));

    // Ctrl-C (SIGINT): a checkpoint at the next sample, exit code 130 and how to resume.
    let interrupted = dir.join("interrupted");
    let child = start_until_checkpoint(&scenario, &interrupted, 1000);
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    let resume_path = interrupted.join("checkpoint.msgpack");
    let hint = format!(
        "resume with: krossa run {} --out {} --resume {}",
        scenario.display(),
        interrupted.display(),
        resume_path.display()
    );
    assert!(stderr.contains("interrupted at t = "), "{stderr}");
    assert!(stderr.contains(&hint), "{stderr}");
    run_to_end(&scenario, &interrupted, Some(&resume_path));
    let mut got = contents(&interrupted);
    let mut expected = reference.clone();
    // The checkpoint before the last is the one the resumed run last wrote, which need
    // not be the uninterrupted run's when the interruption fell just before the end.
    got.remove("checkpoint.prev.msgpack");
    expected.remove("checkpoint.prev.msgpack");
    assert_same(&expected, &got);

    // Resuming with another scenario is an error naming the checkpoint file.
    let other = dir.join("other.toml");
    std::fs::write(&other, SCENARIO.replace("seed = 5", "seed = 6")).unwrap();
    let o = krossa()
        .arg("run")
        .arg(&other)
        .arg("--out")
        .arg(dir.join("other"))
        .arg("--resume")
        .arg(whole.join("checkpoint.msgpack"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("checkpoint.msgpack") && stderr.contains("another scenario"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
