//! Meshes generated rocks and prints the element-count and radius-ratio distributions.
use krossa_geometry::{MeshOptions, RockShape, generate_rock, mesh_convex};

fn main() {
    let n: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let mut counts = Vec::new();
    let mut minrr = Vec::new();
    let mut sizes = Vec::new();
    let t = std::time::Instant::now();
    for seed in 0..n {
        let rock = generate_rock(&RockShape::default(), seed).unwrap();
        let (_, q) = mesh_convex(
            &rock,
            &MeshOptions {
                seed,
                ..Default::default()
            },
        )
        .unwrap();
        counts.push(q.elements);
        minrr.push(q.min_radius_ratio);
        sizes.push(q.mean_relative_element_size);
    }
    let el = t.elapsed();
    let bad: Vec<(u64, f64)> = minrr
        .iter()
        .enumerate()
        .filter(|(_, r)| **r < 0.1)
        .map(|(i, r)| (i as u64, *r))
        .collect();
    println!(
        "rocks below radius ratio 0.1: {} {:?}",
        bad.len(),
        &bad[..bad.len().min(20)]
    );
    counts.sort();
    minrr.sort_by(f64::total_cmp);
    sizes.sort_by(f64::total_cmp);
    let pct = |v: &[f64], p: f64| v[((v.len() - 1) as f64 * p) as usize];
    println!("{n} rocks in {el:?} ({:?}/rock)", el / n as u32);
    println!(
        "elements: min {} median {} max {} mean {:.1}",
        counts[0],
        counts[counts.len() / 2],
        counts[counts.len() - 1],
        counts.iter().sum::<usize>() as f64 / n as f64
    );
    println!(
        "min radius ratio: min {:.3} p5 {:.3} median {:.3} max {:.3}",
        minrr[0],
        pct(&minrr, 0.05),
        pct(&minrr, 0.5),
        minrr[minrr.len() - 1]
    );
    println!(
        "mean rel size: min {:.3} median {:.3} max {:.3}",
        sizes[0],
        pct(&sizes, 0.5),
        sizes[sizes.len() - 1]
    );
}
