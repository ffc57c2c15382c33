//! The whole signal-to-life chain for one 12 s × 500 Hz record with 36 points,
//! plots (PNG + SVG) and files included: synthetic loads → shaft stress →
//! Welch PSD → CWT scalogram → rainflow at the stress magnitude and at every
//! circumference point → EN 1993-1-9 damage → files and plots.
//!
//! Target (issue 2): under 2 s. Run: `cargo bench -p krossa-cli --bench chain`.

use criterion::{Criterion, criterion_group, criterion_main};
use krossa_cli::commands::chain::run_case;
use krossa_cli::example::{FeedCase, SyntheticSpec, synthetic, to_csv};
use krossa_cli::pipeline::{FatigueOptions, SpectralOptions};
use std::time::Instant;

fn chain(c: &mut Criterion) {
    let spec = SyntheticSpec::new(FeedCase::OneSided, 1);
    let dir = std::env::temp_dir().join(format!("krossa-bench-chain-{}", std::process::id()));
    let shaft = krossa_loads::ShaftModel::default_hydrocone();
    let spectral = SpectralOptions::default();
    let category = krossa_fatigue::DetailCategory::direct(160).expect("category 160 exists");
    let fatigue = FatigueOptions {
        curve: krossa_fatigue::Ec3Curve::new(category),
        residue: krossa_fatigue::Residue::Half,
        operating_seconds: krossa_fatigue::SECONDS_PER_YEAR,
        bin_width_pa: None,
    };
    let run = || {
        let record = synthetic(&spec);
        let csv = to_csv(&spec, &record);
        run_case(
            "bench",
            &record,
            Some(&csv),
            &shaft,
            &spectral,
            &fatigue,
            &dir,
        )
        .expect("chain runs")
    };
    let mut times = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        run();
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    println!(
        "whole chain, 12 s x 500 Hz, 36 points, plots included: median {:.3} s, best {:.3} s (target < 2 s)",
        times[2], times[0]
    );
    let mut group = c.benchmark_group("chain");
    group.sample_size(10);
    group.bench_function("one_sided_12s_500hz_36pts_with_plots", |b| b.iter(run));
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, chain);
criterion_main!(benches);
