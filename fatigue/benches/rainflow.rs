//! Rainflow throughput on a 10⁷-sample random walk + sine (issue 2 target: ≥ 10⁸ samples/s on
//! one core). Criterion reports `thrpt` in elements (= samples) per second; after the criterion
//! runs, a best-of-5 wall-clock figure is printed as `samples/s` for each variant.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, Throughput};
use krossa_fatigue::{Residue, rainflow, reversals};

const SAMPLES: usize = 10_000_000;

/// SplitMix64: a tiny deterministic generator, so the bench needs no RNG crate.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Random walk (uniform steps in [−1, 1) MPa) plus a 20 MPa sine of period 103.5 samples
/// (4.83 Hz at 500 Hz), in Pa.
fn signal() -> Vec<f64> {
    let mut rng = SplitMix64(0x5EED);
    let mut walk = 0.0;
    (0..SAMPLES)
        .map(|i| {
            walk += 2.0 * rng.next_unit() - 1.0;
            let phase = std::f64::consts::TAU * i as f64 / 103.5;
            1.0e6 * (walk + 20.0 * phase.sin())
        })
        .collect()
}

fn best_of(runs: usize, mut f: impl FnMut() -> usize) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut out = 0;
    for _ in 0..runs {
        let t = Instant::now();
        out = f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best, out)
}

fn main() {
    let s = signal();
    let mut criterion = Criterion::default().sample_size(10).configure_from_args();
    {
        let mut group = criterion.benchmark_group("rainflow_1e7");
        group.throughput(Throughput::Elements(SAMPLES as u64));
        group.bench_function("half", |b| {
            b.iter(|| rainflow(black_box(&s), Residue::Half).map(|c| c.len()))
        });
        group.bench_function("repeat", |b| {
            b.iter(|| rainflow(black_box(&s), Residue::Repeat).map(|c| c.len()))
        });
        group.bench_function("reversals", |b| b.iter(|| reversals(black_box(&s)).len()));
        group.finish();
    }
    criterion.final_summary();

    for (name, residue) in [("half", Residue::Half), ("repeat", Residue::Repeat)] {
        let (seconds, cycles) = best_of(5, || {
            rainflow(black_box(&s), residue).map_or(0, |c| c.len())
        });
        println!(
            "rainflow {name}: {SAMPLES} samples, {cycles} cycles, best {:.2} ms -> {:.3e} samples/s",
            seconds * 1e3,
            SAMPLES as f64 / seconds
        );
    }
}
