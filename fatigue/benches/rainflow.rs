//! Rainflow throughput on a 10⁷-sample random walk + sine (issue 2 target: ≥ 10⁸ samples/s on
//! one core). Criterion reports `thrpt` in elements (= samples) per second; after the criterion
//! runs, best-of-10 wall-clock and on-CPU (thread schedstat) figures are printed as `samples/s`
//! for each variant; on a shared machine the on-CPU figure is the one-core throughput.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, Throughput};
use krossa_fatigue::{Residue, rainflow, rainflow_into, reversals};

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

/// Nanoseconds this thread has spent on a CPU (first field of `/proc/thread-self/schedstat`),
/// if the kernel exposes it. On a shared machine this, unlike wall time, excludes the time the
/// thread waited for a core.
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Best wall-clock and best on-CPU seconds over `runs` calls of `f`, and `f`'s last result.
fn best_of(runs: usize, mut f: impl FnMut() -> usize) -> (f64, Option<f64>, usize) {
    let (mut wall, mut cpu) = (f64::INFINITY, None::<f64>);
    let mut out = 0;
    for _ in 0..runs {
        let cpu_start = thread_cpu_ns();
        let t = Instant::now();
        out = f();
        wall = wall.min(t.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (cpu_start, thread_cpu_ns()) {
            let seconds = (b - a) as f64 * 1e-9;
            cpu = Some(cpu.map_or(seconds, |c| c.min(seconds)));
        }
    }
    (wall, cpu, out)
}

/// A named benchmark body returning the number of cycles.
type Variant<'a> = (&'static str, Box<dyn FnMut() -> usize + 'a>);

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
        let mut reused = Vec::new();
        group.bench_function("half_into_reused_vec", |b| {
            b.iter(|| {
                reused.clear();
                rainflow_into(black_box(&s), Residue::Half, &mut reused).map(|()| reused.len())
            })
        });
        group.bench_function("reversals", |b| b.iter(|| reversals(black_box(&s)).len()));
        group.finish();
    }
    criterion.final_summary();

    let mut reused = Vec::new();
    let variants: [Variant<'_>; 3] = [
        (
            "half",
            Box::new(|| rainflow(black_box(&s), Residue::Half).map_or(0, |c| c.len())),
        ),
        (
            "repeat",
            Box::new(|| rainflow(black_box(&s), Residue::Repeat).map_or(0, |c| c.len())),
        ),
        (
            "half, into a reused Vec",
            Box::new(|| {
                reused.clear();
                rainflow_into(black_box(&s), Residue::Half, &mut reused)
                    .map_or(0, |()| reused.len())
            }),
        ),
    ];
    for (name, mut f) in variants {
        let (wall, cpu, cycles) = best_of(10, &mut f);
        let cpu_figure = cpu.map_or_else(
            || "on-CPU time unavailable".to_string(),
            |c| {
                format!(
                    "best on-CPU {:.2} ms -> {:.3e} samples/s",
                    c * 1e3,
                    SAMPLES as f64 / c
                )
            },
        );
        println!(
            "rainflow {name}: {SAMPLES} samples, {cycles} cycles; best wall {:.2} ms -> {:.3e} \
             samples/s; {cpu_figure}",
            wall * 1e3,
            SAMPLES as f64 / wall
        );
    }
}
