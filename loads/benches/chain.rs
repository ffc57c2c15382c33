//! The loads chain on the paper's record size: 12 s at 500 Hz (6000
//! samples), stress at 36 points, Welch PSD and a 128-frequency scalogram of
//! the stress magnitude.
//!
//! Run: `cargo bench -p krossa-loads --bench chain`. Prints the time of the
//! whole chain (the target is < 2 s including plotting, which lives
//! in the CLI).

use criterion::{Criterion, criterion_group, criterion_main};
use krossa_loads::{
    LoadSeries, MorletParams, ShaftModel, WelchParams, cwt_morlet, log_frequencies, shaft_stress,
    welch,
};
use std::f64::consts::TAU;
use std::hint::black_box;
use std::time::Instant;

#[path = "../tests/common/mod.rs"]
mod common;

const FS_HZ: f64 = 500.0;
const SECONDS: f64 = 12.0;
const ECCENTRIC_HZ: f64 = 290.0 / 60.0;

/// A synthetic one-sided mantle load (not DEM output): a radial crushing
/// force rotating with the eccentric, large only while the crushing zone
/// passes the fed side, plus broadband noise.
fn synthetic_record(shaft: &ShaftModel) -> LoadSeries {
    let n = (SECONDS * FS_HZ) as usize;
    let mut uniform = common::uniform_source(0x5EED);
    let head_z_m = 1.1;
    let lever_m = head_z_m - shaft.pivot_z_m;
    let (mut time_s, mut force_n, mut moment_nm) = (vec![], vec![], vec![]);
    for i in 0..n {
        let t = i as f64 / FS_HZ;
        let phase = TAU * ECCENTRIC_HZ * t;
        let fed = phase.cos().max(0.0).powi(2);
        let noise = 0.15 * (uniform() - 0.5);
        let radial = 1.0e6 * (fed + noise).max(0.0);
        let f = [radial * phase.cos(), radial * phase.sin(), -0.6 * radial];
        // M = r × F with r = (0, 0, lever) from the pivot to the head.
        let m = [-lever_m * f[1], lever_m * f[0], 2.0e3 * noise];
        time_s.push(t);
        force_n.push(f);
        moment_nm.push(m);
    }
    LoadSeries::new(time_s, force_n, moment_nm).expect("synthetic record is valid")
}

fn chain(shaft: &ShaftModel, loads: &LoadSeries, freqs: &[f64]) -> f64 {
    let stress = shaft_stress(shaft, loads).expect("stress");
    let dt = loads.sample_interval_s().expect("uniform");
    let psd = welch(&stress.max_normal_pa, 1.0 / dt, &WelchParams::default()).expect("psd");
    let scalogram =
        cwt_morlet(&stress.max_normal_pa, dt, freqs, &MorletParams::default()).expect("cwt");
    psd.value[1] + scalogram.magnitude[0][0]
}

fn bench(c: &mut Criterion) {
    let shaft = ShaftModel::default_hydrocone();
    let loads = synthetic_record(&shaft);
    let freqs = log_frequencies(0.5, 50.0, 128);
    let stress = shaft_stress(&shaft, &loads).expect("stress");
    let signal = stress.max_normal_pa.clone();

    c.bench_function("shaft_stress 6000 samples x 36 points", |b| {
        b.iter(|| shaft_stress(black_box(&shaft), black_box(&loads)))
    });
    c.bench_function("welch nperseg 2048, 6000 samples", |b| {
        b.iter(|| welch(black_box(&signal), FS_HZ, &WelchParams::default()))
    });
    c.bench_function("cwt_morlet 128 frequencies, 6000 samples", |b| {
        b.iter(|| {
            cwt_morlet(
                black_box(&signal),
                1.0 / FS_HZ,
                &freqs,
                &MorletParams::default(),
            )
        })
    });
    c.bench_function(
        "chain: stress + welch + cwt (12 s x 500 Hz, 36 points)",
        |b| b.iter(|| chain(black_box(&shaft), black_box(&loads), &freqs)),
    );

    // The figure the issue asks for: median of 21 runs of the whole chain.
    let mut runs: Vec<f64> = (0..21)
        .map(|_| {
            let start = Instant::now();
            black_box(chain(&shaft, &loads, &freqs));
            start.elapsed().as_secs_f64()
        })
        .collect();
    runs.sort_by(f64::total_cmp);
    println!(
        "loads chain (shaft_stress 36 points + welch 2048 + cwt 128 frequencies) on a \
         12 s x 500 Hz record: median {:.1} ms over 21 runs (target: < 2 s with plotting)",
        runs[10] * 1e3
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
