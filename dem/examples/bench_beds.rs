//! Prints element-steps/s of the benchmark beds for 1 and 2 threads, with the time per
//! phase (the same figures as `krossa bench`).
//! `cargo run --release -p krossa-dem --example bench_beds [cubes] [hull_n] [steps]`

use krossa_dem::{CpuBackend, scenes};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let arg = |k: usize, d: usize| {
        std::env::args()
            .nth(k)
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let (cubes, hulls, steps) = (arg(1, 15), arg(2, 8), arg(3, 20) as u64);
    for threads in [1, 2] {
        let mut cpu = CpuBackend::new(threads)?;
        let mut bed = scenes::tetrahedra_bed(cubes, 0.01)?;
        let t = scenes::measure(&mut bed, &mut cpu, steps)?;
        println!(
            "tetrahedra bed, {threads} thread(s): {t:?}, candidate pairs {}",
            bed.state().pairs.pairs.len()
        );
        let mut bed = scenes::hull_bed(hulls, 0.03, 1)?;
        scenes::settle(&mut bed, &mut cpu, 0.1)?;
        let t = scenes::measure(&mut bed, &mut cpu, steps)?;
        println!(
            "hull bed, {threads} thread(s): {t:?}, dt {:e} s",
            bed.config().time_step_s
        );
    }
    Ok(())
}
