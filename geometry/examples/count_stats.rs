//! Meshes generated 100 mm rocks to element counts and prints, per count, the achieved
//! counts, the meshes the search made, the worst radius ratio and inradius, and the time.
//!
//! `cargo run --release -p krossa-geometry --example count_stats -- ROCKS N1 N2 ...`
use krossa_geometry::{MeshOptions, RockShape, dilate, generate_rock, mesh_convex_to_count};

fn main() {
    let mut args = std::env::args().skip(1);
    let rocks: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(20);
    let mut counts: Vec<usize> = args.filter_map(|s| s.parse().ok()).collect();
    if counts.is_empty() {
        counts = vec![40, 123, 300];
    }
    for n in counts {
        let t = std::time::Instant::now();
        let (mut worst_miss, mut tries, mut min_rr, mut min_in) = (0.0f64, 0, f64::MAX, f64::MAX);
        let mut failures = 0;
        for seed in 0..rocks {
            let rock = generate_rock(&RockShape::default(), seed).unwrap();
            let options = MeshOptions {
                seed,
                min_inradius_m: 0.0005,
                ..Default::default()
            };
            match mesh_convex_to_count(&rock, n, &options) {
                Ok(c) => {
                    worst_miss = worst_miss.max(c.relative_count_error().abs());
                    tries += c.tries;
                    min_rr = min_rr.min(c.quality.min_radius_ratio);
                    let r = dilate(&c.mesh, 0.0)
                        .unwrap()
                        .iter()
                        .map(|k| k.inradius_m)
                        .fold(f64::MAX, f64::min);
                    min_in = min_in.min(r);
                }
                Err(e) => {
                    failures += 1;
                    println!("seed {seed} N {n}: {e}");
                }
            }
        }
        println!(
            "N {n}: {rocks} rocks, {failures} failed, worst |count error| {:.3}, mean meshes {:.1}, min radius ratio {min_rr:.3}, min inradius {:.2} mm, {:?}/rock",
            worst_miss,
            tries as f64 / rocks as f64,
            min_in * 1e3,
            t.elapsed() / rocks as u32
        );
    }
}
