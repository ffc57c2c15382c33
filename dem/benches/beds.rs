//! Element-steps per second of the CPU backend on a dense bed of ≥ 20,000 loose
//! tetrahedral elements and a bed of ≥ 500 rigid icosahedral hulls, 1 and 2 threads.
//! Criterion's throughput line ("thrpt") is in element-steps/s (elements × steps / s).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use krossa_dem::{Backend, CpuBackend, World, scenes};

fn bench_world(c: &mut Criterion, name: &str, make: &dyn Fn() -> World, settle_s: f64) {
    let mut group = c.benchmark_group(name);
    group.sample_size(10);
    group.measurement_time(std::time::Duration::from_secs(8));
    group.warm_up_time(std::time::Duration::from_secs(1));
    for threads in [1usize, 2] {
        let mut world = make();
        let mut cpu = CpuBackend::new(threads).expect("thread pool");
        scenes::settle(&mut world, &mut cpu, settle_s).expect("settling steps");
        let n = world.bodies().len() as u64;
        group.throughput(Throughput::Elements(n));
        group.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| cpu.advance(&mut world, 1).expect("step"))
        });
        let (cb, cw) = world.contact_counts();
        eprintln!("{name}: {n} bodies, {cb} body-body and {cw} body-wall feature contacts");
    }
    group.finish();
}

fn beds(c: &mut Criterion) {
    bench_world(
        c,
        "tetrahedra_bed_20250",
        &|| scenes::tetrahedra_bed(15, 0.01).expect("bed"),
        1e-6,
    );
    bench_world(
        c,
        "icosahedra_bed_512",
        &|| scenes::hull_bed(8, 0.03, 1).expect("bed"),
        0.1,
    );
}

criterion_group!(benches, beds);
criterion_main!(benches);
