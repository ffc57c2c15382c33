//! Bond kernel throughput: `BondSet::accumulate` on a 10×10×10-cell Kuhn cube (6000
//! elements, 11 400 face bonds, 34 200 node springs) with small elastic perturbations, in
//! node springs per second (criterion's `thrpt` line, in elements = springs).

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{DQuat, DVec3};
use krossa_fracture::{BodyState, BodyStates, BondMaterial, BondSet, BondedRock, BreakableRock};

fn bench(c: &mut Criterion) {
    let mesh = common::kuhn_box([10, 10, 10], 0.01, [0.0; 3]);
    let rock = BreakableRock::from_mesh(&mesh, 2700.0).expect("valid mesh");
    let frames = rock.element_frames_mesh();
    let law = BondMaterial::paper_table1()
        .spring_law(0.5e-3)
        .expect("Table 1 is valid");
    let mut bonds = BondSet::build(
        law,
        &[BondedRock {
            mesh: &mesh,
            first_element: 0,
            frames: &frames,
        }],
    )
    .expect("valid rock");
    let states = rock.break_into_elements(&BodyState {
        position_m: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
        velocity_m_s: DVec3::ZERO,
        angular_velocity_rad_s: DVec3::ZERO,
    });
    let x: Vec<DVec3> = states
        .iter()
        .enumerate()
        .map(|(e, s)| s.position_m + DVec3::new((e as f64).sin(), (e as f64).cos(), 0.5) * 1e-6)
        .collect();
    let q: Vec<DQuat> = states.iter().map(|s| s.orientation).collect();
    let v: Vec<DVec3> = (0..x.len())
        .map(|e| DVec3::splat(1e-3 * (e as f64).sin()))
        .collect();
    let w = vec![DVec3::ZERO; x.len()];
    let mut f = vec![DVec3::ZERO; x.len()];
    let mut t = vec![DVec3::ZERO; x.len()];
    let springs = 3 * bonds.faces().len() as u64;
    println!(
        "bond kernel: {} elements, {} faces, {springs} node springs, {} rayon threads",
        x.len(),
        bonds.faces().len(),
        rayon::current_num_threads()
    );
    let mut group = c.benchmark_group("bond_kernel");
    group.throughput(Throughput::Elements(springs));
    group.bench_function("accumulate_node_springs", |b| {
        b.iter(|| {
            let report = bonds
                .accumulate(
                    &BodyStates {
                        positions_m: &x,
                        orientations: &q,
                        velocities_m_s: &v,
                        angular_velocities_rad_s: &w,
                    },
                    &mut f,
                    &mut t,
                )
                .expect("lengths match");
            assert_eq!(report.onsets, 0, "the benchmark stays elastic");
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
