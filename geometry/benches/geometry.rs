//! Benches of the targets: hull of 10⁶ scan points (< 2 s), meshing one 100 mm
//! rock at l_e = 0.22 (< 5 ms), meshing 10,000 rocks on all cores (< 1 min).
//!
//! `cargo bench -p krossa-geometry --bench geometry`

use std::time::Instant;

use criterion::Criterion;
use krossa_geometry::{MeshOptions, RockShape, convex_hull, generate_rock, mesh_convex, mesh_many};
use std::hint::black_box;

/// 10⁶ points of a noisy ellipsoid surface (a laser scan of a 100 mm rock, 0.5 mm noise).
fn scan_points(n: usize) -> Vec<[f64; 3]> {
    let mut s = 12345u64;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let z = 2.0 * next() - 1.0;
            let phi = std::f64::consts::TAU * next();
            let r = (1.0 - z * z).sqrt();
            let noise = 1.0 + 0.01 * (next() - 0.5);
            [
                0.065 * r * phi.cos() * noise,
                0.05 * r * phi.sin() * noise,
                0.04 * z * noise,
            ]
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    let pts = scan_points(1_000_000);
    let mut g = c.benchmark_group("hull");
    g.sample_size(10);
    g.bench_function("convex_hull_1e6_scan_points", |b| {
        b.iter(|| convex_hull(black_box(&pts), "bench").unwrap())
    });
    g.finish();
    let rock = generate_rock(&RockShape::default(), 1).unwrap();
    c.bench_function("mesh_one_100mm_rock_le_0.22", |b| {
        b.iter(|| mesh_convex(black_box(&rock), &MeshOptions::default()).unwrap())
    });
    c.bench_function("generate_one_rock", |b| {
        b.iter(|| generate_rock(&RockShape::default(), black_box(7)).unwrap())
    });
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    benches(&mut c);
    // 10,000 rocks: timed once (a criterion sample of it would take minutes).
    let shape = RockShape::default();
    let t = Instant::now();
    let rocks: Vec<_> = {
        use rayon::prelude::*;
        (0..10_000u64)
            .into_par_iter()
            .map(|s| generate_rock(&shape, s).unwrap())
            .collect()
    };
    let generated = t.elapsed();
    let t = Instant::now();
    let meshes = mesh_many(&rocks, &MeshOptions::default());
    let meshed = t.elapsed();
    let elements: usize = meshes.iter().map(|m| m.as_ref().unwrap().1.elements).sum();
    let mut ratios: Vec<f64> = meshes
        .iter()
        .map(|m| m.as_ref().unwrap().1.min_radius_ratio)
        .collect();
    ratios.sort_by(f64::total_cmp);
    let worst = ratios[0];
    let below = ratios.iter().filter(|&&r| r < 0.1).count();
    let counts: Vec<usize> = meshes
        .iter()
        .map(|m| m.as_ref().unwrap().1.elements)
        .collect();
    println!(
        "10,000 rocks on {} threads: generation {:.2} s, meshing {:.2} s ({elements} elements, {:.1} per rock, min {} max {}); per-rock min radius ratio: worst {worst:.3}, 1st percentile {:.3}, median {:.3}; {below} rocks below 0.1",
        rayon::current_num_threads(),
        generated.as_secs_f64(),
        meshed.as_secs_f64(),
        elements as f64 / 1e4,
        counts.iter().min().unwrap(),
        counts.iter().max().unwrap(),
        ratios[100],
        ratios[5000],
    );
    c.final_summary();
}
