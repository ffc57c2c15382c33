//! The GPU backend against the CPU reference, on an adapter (lavapipe in CI).
//!
//! Without an adapter these tests skip with a message, unless `KROSSA_REQUIRE_GPU=1`
//! (set by `.ci/run`), where they fail saying an adapter must exist. The precision
//! measurement behind the f64 choice runs on the CPU alone.

#![cfg(feature = "gpu")]

use glam::DVec3;
use krossa_dem::scenes::bonded_pair;
use krossa_dem::{Backend, CpuBackend, DemConfig, GpuBackend, World};
use krossa_fracture::{BondMaterial, SpringLaw};

const R_D: f64 = 0.5e-3;
const RHO: f64 = 2700.0;

/// The GPU backend, or `None` (with a message) where no adapter exists and
/// `KROSSA_REQUIRE_GPU` is not set.
fn gpu() -> Option<GpuBackend> {
    GpuBackend::for_test()
}

fn law(beta_s: f64) -> SpringLaw {
    let mut m = BondMaterial::paper_table1();
    m.damping_beta_s = beta_s;
    m.spring_law(R_D).unwrap()
}

/// Adds the two-tetrahedron bonded rock (`scenes::bonded_pair`) at `origin` with the
/// law of bond damping `beta_s`, moving at `v` and spinning at `omega`.
fn add_pair(w: &mut World, origin: [f64; 3], beta_s: f64, v: DVec3, omega: DVec3) {
    w.add_bonded_rock(&bonded_pair(origin), R_D, RHO, &law(beta_s), v, omega)
        .unwrap();
}

fn config(dt: f64, gravity: DVec3) -> DemConfig {
    DemConfig {
        time_step_s: dt,
        gravity_m_s2: gravity,
        ..Default::default()
    }
}

/// Three two-tet rocks 0.2 m apart (no candidate pairs), under gravity: rock 0 pulled
/// apart along its face normal at ±3 m/s (past onset into softening, short of the
/// break: the kinetic energy of the relative motion, 43 mJ, is between the onset energy
/// σ̄²/2K_n · A_F = 24 mJ and G_Ic·A_F = 69 mJ), rock 1 thrown and spun (v = (1, 0, 0.5) m/s, ω = (0, 10, 50) rad/s), rock 2
/// twisted (its elements spun at ±40 rad/s about the face normal: shear).
/// The first two rocks of [`bonded_rocks`]: one whose elements fly apart along the
/// diagonal, one thrown and spinning.
fn add_first_two_rocks(w: &mut World) {
    let n = DVec3::ONE.normalize();
    add_pair(w, [0.0; 3], 1e-6, DVec3::ZERO, DVec3::ZERO);
    w.set_velocity(0, -3.0 * n, DVec3::ZERO);
    w.set_velocity(1, 3.0 * n, DVec3::ZERO);
    add_pair(
        w,
        [0.2, 0.0, 0.0],
        1e-6,
        DVec3::new(1.0, 0.0, 0.5),
        DVec3::new(0.0, 10.0, 50.0),
    );
}

fn bonded_rocks() -> World {
    let mut w = World::new(config(2e-8, DVec3::new(0.0, 0.0, -9.81)), vec![], vec![]).unwrap();
    add_first_two_rocks(&mut w);
    add_pair(&mut w, [0.0, 0.2, 0.0], 1e-6, DVec3::ZERO, DVec3::ZERO);
    let n = DVec3::ONE.normalize();
    w.set_velocity(4, DVec3::ZERO, 40.0 * n);
    w.set_velocity(5, DVec3::ZERO, -40.0 * n);
    assert!(
        w.state().pairs.pairs.is_empty(),
        "rocks apart: no candidates"
    );
    w
}

/// The largest differences between two worlds' bodies: position (m), velocity (m/s),
/// body angular momentum (relative to the largest), orientation, force (relative to the
/// largest force).
fn body_differences(a: &World, b: &World) -> [f64; 5] {
    let (ba, bb) = (a.bodies(), b.bodies());
    let mut d = [0.0f64; 5];
    let f_max = ba
        .force
        .iter()
        .map(|f| f.length())
        .fold(0.0, f64::max)
        .max(1e-300);
    let l_max = ba
        .angular_momentum_body
        .iter()
        .map(|l| l.length())
        .fold(0.0, f64::max)
        .max(1e-300);
    for i in 0..ba.len() {
        d[0] = d[0].max((ba.position[i] - bb.position[i]).length());
        d[1] = d[1].max((ba.velocity[i] - bb.velocity[i]).length());
        d[2] =
            d[2].max((ba.angular_momentum_body[i] - bb.angular_momentum_body[i]).length() / l_max);
        d[3] = d[3].max((ba.rotation[i] - bb.rotation[i]).length());
        d[4] = d[4].max((ba.force[i] - bb.force[i]).length() / f_max);
    }
    d
}

/// [`body_differences`] within the parity tolerances: positions 1e-12 m, velocities
/// 1e-9 m/s, angular momentum 1e-9 and forces 1e-7 of the largest; returns them.
fn assert_bodies_match(cpu: &World, gpu: &World) -> [f64; 5] {
    let d = body_differences(cpu, gpu);
    assert!(
        d[0] < 1e-12 && d[1] < 1e-9 && d[2] < 1e-9 && d[4] < 1e-7,
        "{d:?}"
    );
    d
}

/// Parity of the device step (integration + bond law + gather) with the CPU on three
/// bonded rocks (softening, spinning, twisted), 3000 steps in advances of 1000, 250,
/// 1750 (so uploads, repeated advances without upload and the read-back are all
/// exercised). Tolerances: positions 1e-12 m (0.2 m scene: 5e-12 relative), velocities
/// 1e-9 m/s (of 1.8 m/s), angular momentum 1e-9 and forces 1e-7 of the largest, spring
/// damage 1e-9, bond energy 1e-8 relative; onset and break totals, broken faces, step and
/// time exactly. Both backends do the same f64 arithmetic; only FMA contraction on the
/// device and its sin/cos halving differ, so differences are round-off grown through a
/// stiff (10⁻⁸ s period-scale) spring: measured on lavapipe ≈ 1e-16 m, 1e-13 m/s.
#[test]
fn bonded_rocks_match_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let mut on_cpu = bonded_rocks();
    let mut on_gpu = on_cpu.clone();
    let mut cpu = CpuBackend::new(1).unwrap();
    for steps in [1000, 250, 1750] {
        cpu.advance(&mut on_cpu, steps).unwrap();
        gpu.advance(&mut on_gpu, steps).unwrap();
        let (sc, sg) = (on_cpu.state(), on_gpu.state());
        assert_eq!((sc.step, sc.time_s), (sg.step, sg.time_s));
        let d = body_differences(&on_cpu, &on_gpu);
        eprintln!(
            "step {}: |dx| {:.2e} m, |dv| {:.2e} m/s, |dL|/L {:.2e}, |dq| {:.2e}, |dF|/F {:.2e}",
            sc.step, d[0], d[1], d[2], d[3], d[4]
        );
        assert!(
            d[0] < 1e-12 && d[1] < 1e-9 && d[2] < 1e-9 && d[3] < 1e-12 && d[4] < 1e-7,
            "{d:?}"
        );
        let (bc, bg) = (sc.bonds.as_ref().unwrap(), sg.bonds.as_ref().unwrap());
        assert_eq!(bc.totals(), bg.totals());
        for (f, (x, y)) in bc
            .spring_states()
            .iter()
            .zip(bg.spring_states())
            .enumerate()
        {
            for (s, t) in x.iter().zip(y) {
                assert_eq!((s.phase, s.onset), (t.phase, t.onset), "face {f}");
                assert!(
                    (s.damage - t.damage).abs() < 1e-9,
                    "face {f}: {s:?} vs {t:?}"
                );
            }
        }
        let e = (sc.bond_energy_j - sg.bond_energy_j).abs();
        assert!(
            e <= 1e-8 * sc.bond_energy_j.abs().max(1e-12),
            "{} vs {}",
            sc.bond_energy_j,
            sg.bond_energy_j
        );
        assert_eq!(sc.broken_faces, sg.broken_faces);
        assert_eq!(sc.rebuild_pending, sg.rebuild_pending);
    }
    let totals = on_cpu.bonds().unwrap().totals();
    assert!(totals.onsets >= 3, "rock 0 softens: {totals:?}");
    assert_eq!(totals.broken_faces, 0, "and does not break");
}

/// A bond that breaks: the GPU takes the steps up to and including the break exactly as
/// the CPU does (same step, same broken face, the rebuild pending), then the rebuild
/// that follows (the two halves are a candidate pair now, kept while they are within the
/// skin) and 2000 more steps of the halves flying apart, matching the CPU.
#[test]
fn a_break_is_stepped_and_the_halves_become_a_pair() {
    let Some(mut gpu) = gpu() else { return };
    let mut w = World::new(config(2e-8, DVec3::ZERO), vec![], vec![]).unwrap();
    add_pair(&mut w, [0.0; 3], 0.0, DVec3::ZERO, DVec3::ZERO);
    let n = DVec3::ONE.normalize();
    w.set_velocity(0, -15.0 * n, DVec3::ZERO);
    w.set_velocity(1, 15.0 * n, DVec3::ZERO);
    let start = w.clone();
    let mut cpu = CpuBackend::new(1).unwrap();
    while w.bonds().unwrap().is_bonded(0, 1) {
        cpu.advance(&mut w, 1).unwrap();
        assert!(w.state().step < 100_000, "bond never broke");
    }
    let k = w.state().step;
    let mut g = start.clone();
    gpu.advance(&mut g, k).unwrap();
    assert_eq!(g.state().broken_faces, vec![0]);
    assert!(g.state().rebuild_pending);
    assert_eq!(g.bonds().unwrap().totals(), w.bonds().unwrap().totals());
    let d = body_differences(&w, &g);
    assert!(d[0] < 1e-12 && d[1] < 1e-9, "{d:?}");
    cpu.advance(&mut w, 1).unwrap();
    gpu.advance(&mut g, 1).unwrap();
    assert_eq!(w.state().pairs.pairs, vec![[0, 1]], "the halves are a pair");
    assert_pairs_match(&w, &g);
    cpu.advance(&mut w, 2000).unwrap();
    gpu.advance(&mut g, 2000).unwrap();
    assert_eq!(w.state().events, g.state().events);
    assert_pairs_match(&w, &g);
    // (No spin here: the angular momenta are round-off, so only positions, velocities
    // and forces are compared.)
    let d = body_differences(&w, &g);
    assert!(d[0] < 1e-12 && d[1] < 1e-9 && d[4] < 1e-7, "{d:?}");
}

/// The contact histories of two worlds: the same pairs, the same feature keys per pair
/// (so the same contacts), tangential springs within 1e-6 of the largest (or 1e-15 m);
/// returns the largest spring difference (m).
fn assert_pairs_match(cpu: &World, gpu: &World) -> f64 {
    assert_histories_match(&cpu.state().pairs, &gpu.state().pairs)
}

/// [`assert_pairs_match`] for one pair list (body pairs or wall pairs).
fn assert_histories_match(
    pc: &krossa_contact::PairHistory<[u32; 2]>,
    pg: &krossa_contact::PairHistory<[u32; 2]>,
) -> f64 {
    assert_eq!(pc.pairs, pg.pairs, "pair lists");
    let xi_max = pc
        .entries
        .iter()
        .map(|e| e.tangential.length())
        .fold(0.0, f64::max);
    let mut worst = 0.0f64;
    for p in 0..pc.pairs.len() {
        let (hc, hg) = (pc.history(p), pg.history(p));
        let keys = |h: &[krossa_contact::HistoryEntry]| h.iter().map(|e| e.key).collect::<Vec<_>>();
        assert_eq!(keys(hc), keys(hg), "pair {:?}", pc.pairs[p]);
        for (a, b) in hc.iter().zip(hg) {
            worst = worst.max((a.tangential - b.tangential).length());
        }
    }
    assert!(
        worst <= (1e-6 * xi_max).max(1e-15),
        "springs differ by {worst:e} (largest {xi_max:e})"
    );
    worst
}

/// Steps `start` on both backends in advances of `every` steps, `samples` times; at each
/// sample the bodies within `tol` = [position (m), velocity (m/s)], the contact counts
/// equal, the pair lists and histories as in [`assert_pairs_match`], and the walls as in
/// [`assert_walls_match`] (a wall sample taken on both). Returns the largest contact
/// count, the samples with contacts, the largest tangential spring, the largest
/// differences (position, velocity, spring, wall sample relative) and the end states.
fn contact_parity(
    gpu: &mut GpuBackend,
    start: &World,
    samples: usize,
    every: u64,
    tol: [f64; 2],
) -> ([usize; 2], f64, [f64; 4], World, World) {
    let mut cpu = CpuBackend::new(1).unwrap();
    let (mut on_cpu, mut on_gpu) = (start.clone(), start.clone());
    let (mut most, mut worst) = ([0usize; 2], [0.0f64; 4]);
    let mut xi_max = 0.0f64;
    for _ in 0..samples {
        cpu.advance(&mut on_cpu, every).unwrap();
        gpu.advance(&mut on_gpu, every).unwrap();
        let (sc, sg) = (on_cpu.state(), on_gpu.state());
        assert_eq!(
            (sc.step, sc.events),
            (sg.step, sg.events),
            "step {}",
            sc.step
        );
        assert_eq!(
            on_cpu.contact_counts(),
            on_gpu.contact_counts(),
            "step {}",
            sc.step
        );
        let xi = assert_pairs_match(&on_cpu, &on_gpu);
        let d = body_differences(&on_cpu, &on_gpu);
        assert!(d[0] <= tol[0] && d[1] <= tol[1], "step {}: {d:?}", sc.step);
        let n = on_cpu.contact_counts().0;
        most = [most[0].max(n), most[1] + usize::from(n > 0)];
        for e in &sc.pairs.entries {
            xi_max = xi_max.max(e.tangential.length());
        }
        let (walls, _) = assert_walls_match(&mut on_cpu, &mut on_gpu, 1e-6);
        worst = [
            worst[0].max(d[0]),
            worst[1].max(d[1]),
            worst[2].max(xi),
            worst[3].max(walls),
        ];
    }
    (most, xi_max, worst, on_cpu, on_gpu)
}

/// Body-body contacts on the device against the CPU: `scenes::colliding_bodies` (four
/// icosahedral rocks striking four tetrahedra obliquely, spun, in free space), 12,000
/// steps sampled every 500: contacts form, slide and separate across several rebuilds.
/// At every sample the step, events (rebuilds, core penetrations), contact counts, pair
/// lists and feature keys are equal; positions within 1e-10 m and velocities within
/// 1e-7 m/s (of 2.5 m/s), tangential springs within 1e-6 of the largest. Both backends do
/// the same f64 arithmetic in the same order (narrow phase, law, pair-order gather); FMA
/// contraction on the device and its sin/cos halving round apart at 1e-16, which Hertz
/// impacts (stiff, nonlinear) grow: measured on lavapipe below (printed). The same scene
/// with pair (0, 1) excluded: the excluded pair never becomes a candidate on either.
#[test]
fn colliding_bodies_match_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let start = krossa_dem::scenes::colliding_bodies().unwrap();
    let r0 = start.state().events.rebuilds;
    let (most, xi_max, worst, on_cpu, _) =
        contact_parity(&mut gpu, &start, 120, 100, [1e-10, 1e-7]);
    let rebuilds = on_cpu.state().events.rebuilds - r0;
    eprintln!(
        "colliding bodies: at most {} contacts, {} samples touching, largest spring \
         {xi_max:.2e} m, {rebuilds} rebuilds, |dx| {:.2e} m, |dv| {:.2e} m/s, |dxi| {:.2e} m",
        most[0], most[1], worst[0], worst[1], worst[2]
    );
    assert!(most[1] >= 4, "contacts form: {most:?}");
    assert!(xi_max > 0.0, "and slide");
    assert_eq!(on_cpu.contact_counts().0, 0, "and separate");
    assert!(rebuilds >= 3, "several rebuilds: {rebuilds}");
    // The device's rebuilds are timed apart from the rest of its advances.
    let times = gpu.phase_times();
    assert!(
        times.broad_phase_s > 0.0 && times.integrate_s > 0.0,
        "{times:?}"
    );
    let moved = on_cpu.bodies().velocity[0] - start.bodies().velocity[0];
    assert!(moved.length() > 0.1, "the rock was struck: {moved}");
    let mut excluded = start.clone();
    excluded.exclude_pair(0, 1);
    let (_, _, worst, on_cpu, _) = contact_parity(&mut gpu, &excluded, 4, 1000, [1e-10, 1e-7]);
    eprintln!("with (0, 1) excluded: {worst:?}");
    assert!(!on_cpu.state().pairs.pairs.contains(&[0, 1]));
}

/// Face-to-face contacts on the device: the six tetrahedra of a 1 cm cube's Kuhn
/// triangulation (`scenes::tetrahedra_bed`'s tiling, dilated by r (1 + 1e-4), so every
/// shared face already touches), driven towards the cube's centre at 0.5 m/s and spun, in
/// free space: many contacts per pair (vertex-face and edge-edge; 39 at once on the CPU),
/// compressed, sliding, then thrown apart within 50 steps; 150 steps sampled every 5, the
/// tolerances of `colliding_bodies_match_the_cpu` (measured: positions bit-identical,
/// velocities 6e-17 m/s, springs 6e-22 m).
#[test]
fn a_cube_of_tetrahedra_matches_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let side = 0.01;
    let centre = DVec3::splat(0.5 * side);
    let bodies: Vec<krossa_dem::BodyInit> = krossa_dem::scenes::kuhn_tetrahedra(DVec3::ZERO, side)
        .into_iter()
        .enumerate()
        .map(|(k, c)| {
            let mut body = krossa_dem::BodyInit::tetrahedron(c, R_D, RHO).unwrap();
            body.dilation_radius_m = R_D * (1.0 + 1e-4);
            body.velocity_m_s = (centre - body.center_of_mass_m).normalize() * 0.5;
            body.angular_velocity_rad_s = DVec3::new(10.0 * k as f64, -20.0, 5.0);
            body
        })
        .collect();
    let mut cfg = config(1e-7, DVec3::ZERO);
    cfg.allow_unstable_time_step = true;
    let probe = World::new(cfg.clone(), vec![], bodies.clone()).unwrap();
    cfg.time_step_s = probe.stable_time_step().unwrap();
    cfg.allow_unstable_time_step = false;
    let start = World::new(cfg, vec![], bodies).unwrap();
    let (most, xi_max, worst, on_cpu, _) = contact_parity(&mut gpu, &start, 30, 5, [1e-10, 1e-7]);
    let per_pair = on_cpu
        .state()
        .pairs
        .ranges
        .iter()
        .map(|r| r[1])
        .max()
        .unwrap_or(0);
    eprintln!(
        "cube of tetrahedra: contacts {most:?} (at most {per_pair} in one pair at the end), \
         largest spring {xi_max:.2e} m, {worst:?}"
    );
    assert!(most[0] >= 12, "face-to-face contacts: {most:?}");
    assert!(xi_max > 0.0, "sliding");
}

/// A bonded rock struck by a free body: the two-tet rock of `bonded_pair` (Table 1 bond
/// law) hit on element 1 by a 1 cm icosahedral rock at 8 m/s (obliquely): bond and
/// contact forces in the same steps, 6000 steps sampled every 1000, the tolerances of
/// `colliding_bodies_match_the_cpu`, the bond totals equal.
#[test]
fn a_bonded_rock_struck_by_a_free_body_matches_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let mut w = World::new(config(2e-8, DVec3::ZERO), vec![], vec![]).unwrap();
    add_pair(&mut w, [0.0; 3], 1e-6, DVec3::ZERO, DVec3::ZERO);
    // Element 1's far vertex is (0.02, 0.02, 0.02): the rock comes from beyond it.
    let mut rock = krossa_dem::rock_body(
        krossa_dem::ShapeKind::Icosahedron,
        0.01,
        DVec3::ONE,
        glam::DQuat::from_rotation_z(0.3),
        DVec3::ZERO,
        R_D,
        RHO,
    )
    .unwrap();
    // From x = 4 cm along -x towards element 1 until the cores are 2 r + 0.1 mm apart
    // (the narrow phase's exact core distance, three secant moves).
    let identity = krossa_contact::Pose {
        position: DVec3::ZERO,
        rotation: glam::DQuat::IDENTITY,
    };
    let b = w.bodies();
    let element = &b.shapes[b.shape[1] as usize];
    let element_pose = krossa_contact::Pose {
        position: b.position[1],
        rotation: b.rotation[1],
    };
    let mut shift = DVec3::new(0.04, 0.014, 0.013);
    for _ in 0..4 {
        let core = krossa_contact::ConvexShape::new(
            rock.core_vertices_m.iter().map(|v| *v + shift).collect(),
            &rock.faces,
        )
        .unwrap();
        let d = krossa_contact::core_distance(&core, &identity, element, &element_pose);
        shift.x -= d - (2.0 * R_D + 1e-4);
    }
    for v in &mut rock.core_vertices_m {
        *v += shift;
    }
    rock.center_of_mass_m += shift;
    rock.velocity_m_s = DVec3::new(-8.0, 0.0, 1.0);
    w.add_bodies(vec![rock]).unwrap();
    let (most, xi_max, worst, on_cpu, on_gpu) =
        contact_parity(&mut gpu, &w, 6, 1000, [1e-10, 1e-7]);
    eprintln!("bonded rock struck: contacts {most:?}, largest spring {xi_max:.2e} m, {worst:?}");
    assert!(most[0] >= 1, "the rock strikes");
    assert_eq!(
        on_cpu.bonds().unwrap().totals(),
        on_gpu.bonds().unwrap().totals()
    );
    assert!(
        on_cpu.bodies().velocity[1].length() > 0.1,
        "element 1 was struck"
    );
}

/// CPU-only, the measurement behind the f64 choice (see the `gpu` module docs): a body
/// drifting at 0.05 m/s with the Brazilian disc's scale (|x| ≈ 0.025 m from a local
/// origin at the disc centre) and a bond-limited step of 2e-8 s moves 1e-9 m per step,
/// below half an f32 ulp there (0.93e-9 m): f32 positions do not move at all, so over
/// 10⁴ steps the error is the whole displacement (5e-6 m), a fifth of the Table 1 onset
/// opening σ̄/K_n = 2.3e-5 m. In f64 the same drift is exact to 1e-16 relative.
#[test]
fn f32_positions_lose_slow_drifts() {
    let (x0, v, dt, steps) = (0.025f64, 0.05f64, 2e-8f64, 10_000);
    let mut x32 = x0 as f32;
    let mut x64 = x0;
    for _ in 0..steps {
        x32 += (v * dt) as f32;
        x64 += v * dt;
    }
    let exact = v * dt * steps as f64;
    let err32 = ((f64::from(x32) - x0) - exact).abs();
    let err64 = ((x64 - x0) - exact).abs();
    let onset = law(0.0).normal_strength_pa / law(0.0).k_n_pa_m;
    eprintln!(
        "drift {exact:e} m: f32 error {err32:e} m ({:.1} % of the onset opening {onset:e} m), \
         f64 error {err64:e} m",
        100.0 * err32 / onset
    );
    assert!(err32 > 0.1 * onset, "f32 keeps up: {err32:e}");
    assert!(err64 < 1e-9 * onset);
}

/// A device of the adapter `GpuBackend` would pick (the same policy: skip without an
/// adapter unless `KROSSA_REQUIRE_GPU=1`), for kernels tested on their own.
fn raw_device() -> Option<(wgpu::Device, wgpu::Queue)> {
    gpu()?;
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
        .into_iter()
        .find(|a| a.features().contains(wgpu::Features::SHADER_F64))?;
    pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("kernel test"),
        required_features: wgpu::Features::SHADER_F64,
        ..Default::default()
    }))
    .ok()
}

/// Runs `entry` of `src` over `n` invocations (workgroups of 64) with storage bindings
/// 0.. = `inputs` (read-only) and the last one `out_bytes` long (read-write), and returns
/// the output's bytes.
fn run_kernel(
    (device, queue): &(wgpu::Device, wgpu::Queue),
    src: &str,
    inputs: &[&[u8]],
    out_bytes: u64,
    n: u32,
) -> Vec<u8> {
    use wgpu::util::DeviceExt;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("kernel test"),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("kernel test"),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let mut buffers: Vec<wgpu::Buffer> = inputs
        .iter()
        .map(|bytes| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: None,
                contents: bytes,
                usage: wgpu::BufferUsages::STORAGE,
            })
        })
        .collect();
    buffers.push(device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: out_bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    }));
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: out_bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let entries: Vec<wgpu::BindGroupEntry> = buffers
        .iter()
        .enumerate()
        .map(|(k, b)| wgpu::BindGroupEntry {
            binding: k as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &entries,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(n.div_ceil(64), 1, 1);
    }
    encoder.copy_buffer_to_buffer(buffers.last().unwrap(), 0, &staging, 0, out_bytes);
    queue.submit([encoder.finish()]);
    staging.map_async(wgpu::MapMode::Read, .., |r| r.unwrap());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let bytes = staging.get_mapped_range(..).unwrap().to_vec();
    staging.unmap();
    bytes
}

fn push_f64(out: &mut Vec<u8>, xs: &[f64]) {
    for x in xs {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

fn f64_at(bytes: &[u8], k: usize) -> f64 {
    f64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().unwrap())
}

/// The contact law's WGSL twin (`krossa_contact::law_wgsl_f64`, the GPU backend's
/// precision) against `ContactLaw::force_scaled` on a grid of 1920 contacts: overlaps from
/// none to 1e-4 m, three radii, approaching, separating and sliding velocities, history
/// springs from none to far past the Coulomb cap. Force and new spring agree to 1e-12 of
/// their size (both are the same f64 arithmetic; sqrt and division are correctly rounded
/// on both; FMA contraction on the device is the only difference).
#[test]
fn contact_law_matches_on_the_device() {
    use krossa_contact::{
        ContactKinematics, ContactLaw, ContactParams, Material, damping_coefficient,
    };
    let Some(dev) = raw_device() else { return };
    let law = ContactLaw::new(
        Material::default(),
        Material::default(),
        ContactParams::default(),
    )
    .unwrap();
    let mut cases = Vec::new();
    let normals = [
        DVec3::Z,
        DVec3::new(1.0, 2.0, -2.0) / 3.0,
        DVec3::new(-0.6, 0.0, 0.8),
        DVec3::new(0.36, -0.48, 0.8),
    ];
    for &overlap in &[0.0, 1e-9, 1e-7, 3e-6, 1e-4] {
        for &r_star in &[2.5e-4, 5e-4, 1e-2] {
            for (kn, &n) in normals.iter().enumerate() {
                let t = n.any_orthonormal_vector();
                for &(vn, vt) in &[(0.0, 0.0), (-2.0, 0.1), (0.5, -0.3), (-0.01, 5.0)] {
                    for &xi_t in &[0.0, 1e-9, 1e-6, 1e-3] {
                        for &tilt in &[0.0, 0.3] {
                            let v = n * vn + t * vt + n.cross(t) * (0.2 * vt);
                            // A spring off the current plane (a rotated contact) when tilted.
                            let xi = (t + n * tilt) * xi_t;
                            let m_eff = 1e-3 * (1.0 + kn as f64);
                            let k = law.normal_stiffness(overlap, r_star);
                            let per_k = damping_coefficient(law.damping_ratio, m_eff, 1.0, 1.7 * k);
                            cases.push((
                                ContactKinematics {
                                    overlap_m: overlap,
                                    r_star_m: r_star,
                                    normal: n,
                                    relative_velocity: v,
                                },
                                per_k,
                                xi,
                            ));
                        }
                    }
                }
            }
        }
    }
    let dt = 1e-7;
    let sqrt_kappa = law.tangential_ratio.sqrt();
    let mut law_bytes = Vec::new();
    push_f64(&mut law_bytes, &law.to_wgsl_f64());
    let mut case_bytes = Vec::new();
    for (c, per_k, xi) in &cases {
        push_f64(
            &mut case_bytes,
            &[c.normal.x, c.normal.y, c.normal.z, c.overlap_m],
        );
        let v = c.relative_velocity;
        push_f64(&mut case_bytes, &[v.x, v.y, v.z, c.r_star_m]);
        push_f64(&mut case_bytes, &[xi.x, xi.y, xi.z, dt]);
        push_f64(&mut case_bytes, &[*per_k, sqrt_kappa, 0.0, 0.0]);
    }
    let src = krossa_contact::law_wgsl_f64()
        + r"
struct Case { n: vec4<f64>, rv: vec4<f64>, xi: vec4<f64>, k: vec4<f64> }
struct Out { force: vec4<f64>, xi: vec4<f64> }
@group(0) @binding(0) var<storage, read> law: ContactLaw;
@group(0) @binding(1) var<storage, read> cases: array<Case>;
@group(0) @binding(2) var<storage, read_write> out: array<Out>;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&cases)) { return; }
    let c = cases[i];
    let kin = ContactKinematics(c.n.w, c.rv.w, c.n.xyz, c.rv.xyz);
    let r = contact_force_scaled(law, kin, c.k.x, c.k.y, c.xi.xyz, c.xi.w);
    out[i] = Out(vec4<f64>(r.force, 0.0), vec4<f64>(r.xi, 0.0));
}
";
    let n = cases.len();
    let out = run_kernel(
        &dev,
        &src,
        &[&law_bytes, &case_bytes],
        (n * 64) as u64,
        n as u32,
    );
    let (mut worst_f, mut worst_xi, mut capped) = (0.0f64, 0.0f64, 0);
    for (k, (c, per_k, xi)) in cases.iter().enumerate() {
        let (f, xi_new) = law.force_scaled(c, *per_k, sqrt_kappa, *xi, dt);
        let g = DVec3::new(
            f64_at(&out, 8 * k),
            f64_at(&out, 8 * k + 1),
            f64_at(&out, 8 * k + 2),
        );
        let gx = DVec3::new(
            f64_at(&out, 8 * k + 4),
            f64_at(&out, 8 * k + 5),
            f64_at(&out, 8 * k + 6),
        );
        let ef = (g - f).length() / f.length().max(1e-300);
        let ex = (gx - xi_new).length() / xi_new.length().max(1e-300);
        let (ef, ex) = (
            if f == DVec3::ZERO {
                (g - f).length()
            } else {
                ef
            },
            if xi_new == DVec3::ZERO {
                (gx - xi_new).length()
            } else {
                ex
            },
        );
        assert!(
            ef <= 1e-12 && ex <= 1e-12,
            "case {k}: {c:?} xi {xi}: F {f} vs {g}, xi {xi_new} vs {gx}"
        );
        worst_f = worst_f.max(ef);
        worst_xi = worst_xi.max(ex);
        let f_n = f.dot(c.normal);
        capped += usize::from(
            f_n > 0.0 && (f - c.normal * f_n).length() >= 0.999_999 * law.friction * f_n,
        );
    }
    eprintln!(
        "{n} contacts ({capped} at the Coulomb cap): worst relative F {worst_f:.2e}, xi {worst_xi:.2e}"
    );
    assert!(capped > 50, "the grid reaches the cap: {capped}");
}

/// 27 two-tet rocks on a 3³ lattice 5 cm apart, spun and drifting at up to 12.6 m/s
/// (`(1.5, −1, 0.5)·(1 + i + j + k)` m/s), plus `approach` m/s towards the centre, no
/// gravity: rebuilds without candidates, and with an approach, later with candidates.
fn converging_rocks(approach: f64) -> World {
    let mut w = World::new(config(2e-8, DVec3::ZERO), vec![], vec![]).unwrap();
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                let o = [i, j, k].map(|c| c as f64 * 0.05);
                let to_centre = DVec3::splat(0.05) - DVec3::from(o);
                let v = to_centre.normalize_or_zero() * approach
                    + DVec3::new(1.5, -1.0, 0.5) * (1 + i + j + k) as f64;
                add_pair(
                    &mut w,
                    o,
                    1e-6,
                    v,
                    DVec3::new(5.0 * i as f64, 20.0, -10.0 * k as f64),
                );
            }
        }
    }
    assert!(w.state().pairs.pairs.is_empty());
    w
}

/// Rebuilds the device does itself: 27 rocks flying apart at up to 12.6 m/s, 4000 steps;
/// every rebuild finds no candidates (the rocks stay centimetres apart), so it is a new Verlet
/// reference, at the same steps as on the CPU (the same number of rebuilds, the same
/// references: positions within 1e-12 m) and the states agree as in
/// `bonded_rocks_match_the_cpu`.
#[test]
fn rebuilds_without_candidates_match_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let mut on_cpu = converging_rocks(0.0);
    let mut on_gpu = on_cpu.clone();
    let r0 = on_cpu.state().events.rebuilds;
    let mut cpu = CpuBackend::new(1).unwrap();
    for _ in 0..4 {
        cpu.advance(&mut on_cpu, 1000).unwrap();
        gpu.advance(&mut on_gpu, 1000).unwrap();
    }
    let (sc, sg) = (on_cpu.state(), on_gpu.state());
    eprintln!(
        "rebuilds: cpu {}, gpu {}",
        sc.events.rebuilds - r0,
        sg.events.rebuilds - r0
    );
    assert!(sc.events.rebuilds - r0 >= 3, "the test rebuilds");
    assert_eq!(sc.events.rebuilds, sg.events.rebuilds);
    assert_eq!(sc.rebuild_pending, sg.rebuild_pending);
    for (a, b) in sc.verlet_reference.iter().zip(&sg.verlet_reference) {
        assert!((*a - *b).length() < 1e-12, "{a} vs {b}");
    }
    assert_bodies_match(&on_cpu, &on_gpu);
}

/// The device state is never state: a fresh GPU backend, one that stepped this world
/// before, and one that stepped another world in between give bit-identical worlds; and a
/// checkpoint written after a GPU advance, restored and continued on the GPU, equals the
/// uninterrupted GPU run (the backend re-uploads whenever the world's revision is not
/// the one it left).
#[test]
fn gpu_scratch_and_checkpoints_never_change_a_result() {
    let Some(mut g1) = gpu() else { return };
    let Some(mut g2) = gpu() else { return };
    let mut a1 = bonded_rocks();
    let mut a2 = a1.clone();
    let mut other = converging_rocks(0.0);
    g1.advance(&mut a1, 400).unwrap();
    g2.advance(&mut a2, 200).unwrap();
    g2.advance(&mut other, 300).unwrap();
    g2.advance(&mut a2, 200).unwrap();
    assert!(
        a1.state() == a2.state(),
        "another world in between changed the result"
    );
    let bytes = a1.checkpoint_bytes().unwrap();
    g1.advance(&mut a1, 300).unwrap();
    let mut restored = a2.clone();
    restored.restore_checkpoint(&bytes).unwrap();
    g2.advance(&mut restored, 300).unwrap();
    assert!(
        a1.state() == restored.state(),
        "restore and continue differs"
    );
}

/// Dispatches past 65,535 workgroups go in rows (`set_dispatch_row`; a pair list of a
/// million-body world needs them), and every kernel takes the flat index: a backend that
/// cuts every dispatch into rows of 3 workgroups (so rows, a partial last row and
/// invocations past the count in every kernel) gives bit-identical worlds to the usual
/// one: a bed of 384 tetrahedra in its box (3,023 contacts after 100 steps, its walls, a
/// rebuild) over 300 steps, and a rock bed of 6 rocks (597 bonded elements, 30 steps).
#[test]
fn dispatches_in_rows_change_no_result() {
    let Some(mut usual) = gpu() else { return };
    let Some(mut rows) = gpu() else { return };
    rows.set_dispatch_row(3);
    let bed = krossa_dem::scenes::tetrahedra_bed(4, 0.01).unwrap();
    let rocks = krossa_dem::scenes::rock_bed(6, 100).unwrap();
    assert!(
        rocks.bodies().len() >= 3 * 3 * 64,
        "{}",
        rocks.bodies().len()
    );
    for (name, start, steps) in [("tetrahedra bed", bed, 300), ("rock bed", rocks, 30)] {
        let (mut a, mut b) = (start.clone(), start);
        let mut contacts = Vec::new();
        for _ in 0..3 {
            usual.advance(&mut a, steps / 3).unwrap();
            rows.advance(&mut b, steps / 3).unwrap();
            assert!(a.state() == b.state(), "{name}: rows changed the result");
            contacts.push(a.contact_counts().0);
        }
        eprintln!(
            "{name}: {} bodies, {} pairs, {} rebuilds, contacts {contacts:?} at the three \
             comparisons: rows of 3 workgroups bit-identical",
            a.bodies().len(),
            a.state().pairs.pairs.len(),
            a.state().events.rebuilds,
        );
        if name == "tetrahedra bed" {
            // The tiles' 0.1 µm overlaps push the bed apart: contacts at first, then few.
            assert!(contacts[0] > 1000, "{contacts:?}");
        }
    }
}

/// A body leaving the domain: the three bonded rocks in a domain whose upper x bound is
/// 20 µm beyond rock 1's leading element (thrown at 1 m/s in x): the element is
/// deactivated at the same step as on the CPU, counted, the rebuild that follows finds no
/// candidates, and the run goes on matching the CPU (tolerances of
/// `bonded_rocks_match_the_cpu`).
#[test]
fn leaving_the_domain_matches_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let probe = bonded_rocks();
    let x_max = probe
        .bodies()
        .position
        .iter()
        .map(|p| p.x)
        .fold(f64::MIN, f64::max);
    let mut cfg = probe.config().clone();
    cfg.domain_max_m.x = x_max + 2e-5;
    // The same rocks in the smaller domain (built as `bonded_rocks` builds them).
    let mut on_cpu = World::new(cfg, vec![], vec![]).unwrap();
    add_first_two_rocks(&mut on_cpu);
    let mut on_gpu = on_cpu.clone();
    let mut cpu = CpuBackend::new(1).unwrap();
    cpu.advance(&mut on_cpu, 3000).unwrap();
    gpu.advance(&mut on_gpu, 3000).unwrap();
    let (sc, sg) = (on_cpu.state(), on_gpu.state());
    assert!(sc.events.left_domain >= 1, "the test leaves the domain");
    assert_eq!(sc.events, sg.events);
    assert_eq!(on_cpu.bodies().active, on_gpu.bodies().active);
    assert_bodies_match(&on_cpu, &on_gpu);
}

/// Cundall's local damping (`DemConfig::local_damping`, α = 0.3) on the device: the three
/// bonded rocks of `bonded_rocks_match_the_cpu` in a damped world, 2000 steps, the same
/// tolerances.
#[test]
fn local_damping_matches_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let probe = bonded_rocks();
    let mut cfg = probe.config().clone();
    cfg.local_damping = 0.3;
    let mut on_cpu = World::new(cfg, vec![], vec![]).unwrap();
    let n = DVec3::ONE.normalize();
    add_pair(&mut on_cpu, [0.0; 3], 1e-6, DVec3::ZERO, DVec3::ZERO);
    on_cpu.set_velocity(0, -3.0 * n, DVec3::ZERO);
    on_cpu.set_velocity(1, 3.0 * n, DVec3::new(0.0, 0.0, 30.0));
    let mut on_gpu = on_cpu.clone();
    let mut cpu = CpuBackend::new(1).unwrap();
    cpu.advance(&mut on_cpu, 2000).unwrap();
    gpu.advance(&mut on_gpu, 2000).unwrap();
    let d = assert_bodies_match(&on_cpu, &on_gpu);
    eprintln!("local damping: {d:?}");
    let (sc, sg) = (on_cpu.state(), on_gpu.state());
    assert_eq!(
        sc.bonds.as_ref().unwrap().totals(),
        sg.bonds.as_ref().unwrap().totals()
    );
}

/// The largest difference of two vector series relative to the largest value of the
/// first (0 when both are zero).
fn relative_difference(a: &[DVec3], b: &[DVec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    let big = a.iter().map(|v| v.length()).fold(0.0, f64::max);
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).length())
        .fold(0.0, f64::max);
    if d == 0.0 { 0.0 } else { d / big.max(1e-300) }
}

/// The wall state of two worlds after the same steps: the same wall pairs, candidate
/// triangles and feature keys, wall springs as in [`assert_pairs_match`]; then one wall
/// sample taken on both (`take_wall_samples`, which also closes the peak-pressure
/// interval, and `take_triangle_forces`): per wall the mean force and moment, per
/// triangle the mean force, the wear work, normal-force sums and peak pressures, each
/// within `rel` of the largest of its kind. Returns the largest relative difference and
/// the CPU's sample.
fn assert_walls_match(
    cpu: &mut World,
    gpu: &mut World,
    rel: f64,
) -> (f64, Vec<krossa_dem::WallLoad>) {
    let (sc, sg) = (cpu.state(), gpu.state());
    assert_histories_match(&sc.wall_pairs, &sg.wall_pairs);
    assert_eq!(sc.wall_pair_triangle_ranges, sg.wall_pair_triangle_ranges);
    assert_eq!(sc.wall_pair_triangles, sg.wall_pair_triangles);
    assert_eq!(
        sc.wall_reference, sg.wall_reference,
        "walls at the last rebuild"
    );
    assert_eq!(
        (sc.wall_sample_steps, sc.triangle_steps),
        (sg.wall_sample_steps, sg.triangle_steps)
    );
    let scalars = |w: &World| -> Vec<DVec3> {
        w.wall_wear()
            .iter()
            .flat_map(|r| {
                r.work_j
                    .iter()
                    .zip(&r.normal_force_sum_n)
                    .map(|(a, b)| DVec3::new(*a, *b, 0.0))
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    let mut worst = relative_difference(&scalars(cpu), &scalars(gpu));
    let (lc, lg) = (cpu.take_wall_samples(), gpu.take_wall_samples());
    let (lc, lg) = (lc.unwrap_or_default(), lg.unwrap_or_default());
    let forces = |l: &[krossa_dem::WallLoad]| l.iter().map(|x| x.force_n).collect::<Vec<_>>();
    let moments = |l: &[krossa_dem::WallLoad]| l.iter().map(|x| x.moment_nm).collect::<Vec<_>>();
    worst = worst
        .max(relative_difference(&forces(&lc), &forces(&lg)))
        .max(relative_difference(&moments(&lc), &moments(&lg)));
    let peaks = |w: &World| -> Vec<DVec3> {
        w.wall_wear()
            .iter()
            .flat_map(|r| r.peak_pressure_pa.iter().map(|p| DVec3::new(*p, 0.0, 0.0)))
            .collect()
    };
    worst = worst.max(relative_difference(&peaks(cpu), &peaks(gpu)));
    let (tc, tg) = (cpu.take_triangle_forces(), gpu.take_triangle_forces());
    worst = worst.max(relative_difference(&tc.concat(), &tg.concat()));
    assert!(worst <= rel, "wall samples differ by {worst:e} (relative)");
    (worst, lc)
}

/// A bed dropped into a box: `scenes::hull_bed(2, 1 cm)` (eight stretched icosahedral
/// rocks on a lattice in a closed box, under gravity) thrown at the floor at 2 m/s,
/// sideways and spun, 8000 steps (dt = dt_c = 6.3e-7 s, 5 ms) sampled every 400: the
/// rocks strike the floor and the side walls, slide, rebound (e = 0.5) and strike again,
/// across 41 rebuilds. (Settling takes ~0.1 s, 160,000 steps: too long for this file's
/// budget; the impacts and sliding contacts are what the device must get right.)
/// Compared at every sample: step, events (rebuilds, core penetrations), contact counts
/// (body and wall), body and wall pair lists with their feature keys and candidate
/// triangles, the wall reference; positions within 1e-10 m, velocities within 1e-7 m/s;
/// springs within 1e-6 of the largest; the wall sample (mean force and moment of the box
/// over the interval, triangle forces, wear work, peak pressures) within 1e-6 relative.
/// Both backends do the same f64 arithmetic in the same order; FMA contraction on the
/// device rounds apart at 1e-16, which each stiff impact (Hertz at 76 GPa, contact times
/// of ~200 steps) multiplies: measured on lavapipe, positions 2.9e-14 m, velocities
/// 8e-11 m/s, springs 4e-19 m, wall samples 4e-10 relative. Over this interval the
/// impacts do not make the comparison chaotic: no statistical comparison is needed.
#[test]
fn a_bed_dropped_into_a_box_matches_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let mut start = krossa_dem::scenes::hull_bed(2, 0.01, 7).unwrap();
    // Thrown at the floor (the lattice is up to 0.5 mm above it), sideways and spun.
    for i in 0..start.bodies().len() {
        let k = i as f64;
        start.set_velocity(
            i,
            DVec3::new(0.3 * (k - 3.5), 0.2, -2.0),
            DVec3::new(20.0, -10.0 * k, 5.0),
        );
    }
    let r0 = start.state().events.rebuilds;
    let (most, xi_max, worst, on_cpu, _) = contact_parity(&mut gpu, &start, 20, 400, [1e-10, 1e-7]);
    let rebuilds = on_cpu.state().events.rebuilds - r0;
    let walls_touching = on_cpu.contact_counts().1;
    eprintln!(
        "bed in a box: at most {} body contacts, {walls_touching} wall contacts at the end, \
         largest spring {xi_max:.2e} m, {rebuilds} rebuilds, |dx| {:.2e} m, |dv| {:.2e} m/s, \
         |dxi| {:.2e} m, wall samples {:.2e} relative",
        most[0], worst[0], worst[1], worst[2], worst[3]
    );
    assert!(rebuilds >= 2, "rebuilds: {rebuilds}");
    let work: f64 = on_cpu.wall_wear()[0].work_j.iter().sum();
    assert!(work > 0.0, "the rocks slide on the box: wear work {work}");
}

/// A world of `walls` and 1 cm icosahedral rocks (stretched and turned, seeded) at
/// `centres` with velocities `v`, under gravity, dt = dt_c.
fn rocks_among_walls(walls: Vec<krossa_dem::Wall>, centres: &[DVec3], v: DVec3) -> World {
    rocks_among_walls_by(walls, centres, v, |k| 1.1 + 0.05 * k as f64)
}

/// [`rocks_among_walls`] with rock k stretched by `stretch_y(k)` along its y.
fn rocks_among_walls_by(
    walls: Vec<krossa_dem::Wall>,
    centres: &[DVec3],
    v: DVec3,
    stretch_y: impl Fn(usize) -> f64,
) -> World {
    let bodies: Vec<krossa_dem::BodyInit> = centres
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let q = glam::DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), k as f64);
            let stretch = DVec3::new(1.0, stretch_y(k), 1.2);
            let mut rock = krossa_dem::rock_body(
                krossa_dem::ShapeKind::Icosahedron,
                0.01,
                stretch,
                q,
                *c,
                R_D,
                RHO,
            )
            .unwrap();
            rock.velocity_m_s = v;
            rock
        })
        .collect();
    let mut cfg = config(1e-7, DVec3::new(0.0, 0.0, -9.81));
    cfg.allow_unstable_time_step = true;
    let probe = World::new(cfg.clone(), walls.clone(), bodies.clone()).unwrap();
    cfg.time_step_s = probe.stable_time_step().unwrap();
    cfg.allow_unstable_time_step = false;
    World::new(cfg, walls, bodies).unwrap()
}

/// A rotating drum (`WallSpec::Drum`, r = 3 cm, 2 cm long, 24 facets, turning at
/// 30 rad/s about x) with three rocks thrown onto its mantle at 1 m/s: 10,000 steps
/// (dt = dt_c = 4.9e-7 s) in 40 samples. Its 96 triangles are enough for the device's
/// rest-frame triangle grid (the plates' and boxes' triangles are all tested): the grid
/// turns with the drum. The wall-sample series (mean force and moment about the drum's axis point
/// per interval, the drive power M · ω derived from it), the triangle forces, wear work
/// and peak pressures against the CPU's, within 1e-6 relative at every sample; bodies,
/// pairs, keys and candidate triangles as in `contact_parity`. The rocks strike the
/// moving mantle (3 of the 40 intervals carry a load), are thrown along it and rebound:
/// the drive moment about x is not zero. Measured on lavapipe: positions bit-identical,
/// velocities 2e-16 m/s, samples 2e-16 relative.
#[test]
fn a_rotating_drum_matches_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let segments = 24;
    let rate = 30.0;
    let drum = turning_drum(segments, rate);
    let centres = [
        DVec3::new(-0.004, -0.012, -0.02),
        DVec3::new(0.004, 0.0, -0.021),
        DVec3::new(0.0, 0.012, -0.02),
    ];
    let start = rocks_among_walls(vec![drum], &centres, DVec3::new(0.0, 0.0, -1.0));
    let mut cpu = CpuBackend::new(1).unwrap();
    let (mut on_cpu, mut on_gpu) = (start.clone(), start.clone());
    let (mut worst, mut worst_samples, mut power_max) = ([0.0f64; 2], 0.0f64, 0.0f64);
    let mut touching = 0;
    for _ in 0..40 {
        cpu.advance(&mut on_cpu, 250).unwrap();
        gpu.advance(&mut on_gpu, 250).unwrap();
        assert_eq!(on_cpu.state().events, on_gpu.state().events);
        assert_eq!(on_cpu.contact_counts(), on_gpu.contact_counts());
        assert_pairs_match(&on_cpu, &on_gpu);
        let d = body_differences(&on_cpu, &on_gpu);
        assert!(d[0] < 1e-10 && d[1] < 1e-7, "{d:?}");
        let (w, samples) = assert_walls_match(&mut on_cpu, &mut on_gpu, 1e-6);
        let power = samples[0].moment_nm.x * rate;
        power_max = power_max.max(power.abs());
        worst = [worst[0].max(d[0]), worst[1].max(d[1])];
        worst_samples = worst_samples.max(w);
        touching += usize::from(samples[0].force_n.length() > 0.0);
    }
    eprintln!(
        "rotating drum, {segments} facets ({} triangles): |dx| {:.2e} m, |dv| {:.2e} m/s, \
         wall samples {worst_samples:.2e} relative, largest drive power {power_max:.2e} W, \
         {} rebuilds, {touching} of 40 samples loaded",
        on_cpu.walls()[0].mesh.triangles().len(),
        worst[0],
        worst[1],
        on_cpu.state().events.rebuilds
    );
    // `GRID_MIN_TRIANGLES` (64) or more: the device searches this wall's grid.
    assert!(on_cpu.walls()[0].mesh.triangles().len() >= 64);
    assert!(power_max > 0.0, "the drum drags the rocks");
    assert!(
        touching >= 3,
        "the rocks load the mantle: {touching} samples"
    );
}

/// A drum (r = 3 cm, 2 cm long, axis x through the origin) of `segments` facets turning at
/// `rate` rad/s about its axis.
fn turning_drum(segments: u32, rate: f64) -> krossa_dem::Wall {
    krossa_dem::WallSpec::Drum {
        name: "drum".into(),
        center_m: DVec3::ZERO,
        axis: DVec3::X,
        radius_m: 0.03,
        length_m: 0.02,
        segments,
        wear_coefficient_per_pa: 1e-13,
        motion: krossa_dem::WallMotion::Rotation {
            axis_point_m: DVec3::ZERO,
            axis: DVec3::X,
            rate_rad_s: rate,
        },
    }
    .build()
    .unwrap()
}

/// The device's triangle grid lies in the wall's rest frame, and a body's centre is taken
/// into it at each rebuild: a drum of 96 facets (384 triangles, cells of about its 2 cm
/// length) turning at 600 rad/s, so that over 5,000 steps its mantle travels 1.5 rad,
/// 4.4 cm at the wall, more than two cells, with three rocks thrown onto it. The bodies,
/// pairs and every rebuild's candidate triangles as the CPU's at each of 20 samples
/// (`assert_pairs_match`), and the wall samples within 1e-6 relative. Searching the
/// grid with world-frame centres passes the 30 rad/s drum but not this one.
#[test]
fn a_fast_turning_drum_keeps_its_grid() {
    let Some(mut gpu) = gpu() else { return };
    let rate = 600.0;
    let drum = turning_drum(96, rate);
    let centres = [
        DVec3::new(-0.004, -0.01, -0.021),
        DVec3::new(0.004, 0.0, -0.022),
        DVec3::new(0.0, 0.01, -0.021),
    ];
    let start = rocks_among_walls(vec![drum], &centres, DVec3::new(0.0, 0.0, -2.0));
    let mut cpu = CpuBackend::new(1).unwrap();
    let (mut on_cpu, mut on_gpu) = (start.clone(), start);
    let (mut touching, mut worst) = (0, 0.0f64);
    for _ in 0..20 {
        cpu.advance(&mut on_cpu, 250).unwrap();
        gpu.advance(&mut on_gpu, 250).unwrap();
        assert_eq!(on_cpu.state().events, on_gpu.state().events);
        assert_pairs_match(&on_cpu, &on_gpu);
        let d = body_differences(&on_cpu, &on_gpu);
        assert!(d[0] < 1e-10 && d[1] < 1e-7, "{d:?}");
        let (w, samples) = assert_walls_match(&mut on_cpu, &mut on_gpu, 1e-6);
        worst = worst.max(w);
        touching += usize::from(samples[0].force_n.length() > 0.0);
    }
    let turned = rate * on_cpu.state().time_s;
    eprintln!(
        "fast drum: turned {turned:.2} rad, {} rebuilds, {touching} of 20 samples loaded, \
         wall samples {worst:.2e} relative",
        on_cpu.state().events.rebuilds
    );
    assert!(turned > 1.4, "{turned}");
    assert!(
        touching >= 2,
        "the rocks load the mantle: {touching} samples"
    );
}

/// A Brazilian-like test on the device: a bonded voxel disc (`scenes::voxel_disc`,
/// r = 14 mm, 4 mm cubes one layer thick, 6 Kuhn tetrahedra each; Table 1 bond law,
/// r_d = 0.5 mm) between two square platens that start in contact and close along y at
/// up to `speed` (`WallMotion::RampedTranslation`, ramp 20 µs), no gravity. `steps`
/// steps sampled every `every`; returns per sample the mean platen load (the two
/// platens' y forces, averaged) on both backends, and both worlds.
fn squeezed_disc(gpu: &mut GpuBackend, steps: u64, every: u64) -> (Vec<[f64; 2]>, World, World) {
    let mesh = krossa_dem::scenes::voxel_disc(0.014, 0.004);
    let cores = krossa_geometry::dilate(&mesh, R_D).unwrap();
    let core_y = cores.iter().flat_map(|c| c.core.iter().map(|p| p[1]));
    let y_max = core_y.clone().fold(f64::NEG_INFINITY, f64::max) + R_D;
    let y_min = core_y.fold(f64::INFINITY, f64::min) - R_D;
    let speed = 4.0;
    let platen = |name: &str, y: f64| {
        krossa_dem::WallSpec::Plane {
            name: name.into(),
            center_m: DVec3::new(0.0, y, 0.002),
            normal: DVec3::new(0.0, -y.signum(), 0.0),
            half_size_m: 0.03,
            wear_coefficient_per_pa: 0.0,
            motion: krossa_dem::WallMotion::RampedTranslation {
                velocity_m_s: DVec3::new(0.0, -y.signum() * speed, 0.0),
                ramp_s: 2e-5,
            },
        }
        .build()
        .unwrap()
    };
    let walls = vec![platen("upper", y_max), platen("lower", y_min)];
    let l = law(1e-7);
    let build = |dt: f64, unstable: bool| {
        let mut cfg = config(dt, DVec3::ZERO);
        cfg.allow_unstable_time_step = unstable;
        let mut w = World::new(cfg, walls.clone(), vec![]).unwrap();
        w.add_bonded_rock(&mesh, R_D, RHO, &l, DVec3::ZERO, DVec3::ZERO)
            .unwrap();
        w
    };
    let dt = build(1e-6, true).stable_time_step().unwrap();
    let start = build(dt, false);
    let mut cpu = CpuBackend::new(1).unwrap();
    let (mut on_cpu, mut on_gpu) = (start.clone(), start);
    let load = |w: &mut World| {
        let s = w.take_wall_samples().unwrap();
        0.5 * (s[0].force_n.y - s[1].force_n.y)
    };
    let mut series = Vec::new();
    let mut seconds = [0.0; 2];
    for _ in 0..steps / every {
        let t = std::time::Instant::now();
        cpu.advance(&mut on_cpu, every).unwrap();
        seconds[0] += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        gpu.advance(&mut on_gpu, every).unwrap();
        seconds[1] += t.elapsed().as_secs_f64();
        series.push([load(&mut on_cpu), load(&mut on_gpu)]);
    }
    eprintln!(
        "squeezed disc: {} elements, {} faces, dt {dt:.2e} s; CPU {:.1} s, GPU {:.1} s",
        on_cpu.bodies().len(),
        on_cpu.bonds().map_or(0, |b| b.faces().len()),
        seconds[0],
        seconds[1]
    );
    (series, on_cpu, on_gpu)
}

/// The platen load series and the first broken bonds of `squeezed_disc` (192 elements,
/// 296 faces; 4000 steps of dt_c = 1.2e-7 s, sampled every 250) on the device against
/// the CPU: every sample up to the peak within 1e-6 of the peak, the peak within 1 % (the
/// issue's tolerance), the first 100 broken faces the same faces in the same order. Past
/// the peak the disc breaks up: a break is a threshold event, so round-off could move a
/// break by a step and the fragments' histories part; after the peak only the count of
/// broken faces is compared (within 10 %). Measured on lavapipe: the samples up to the
/// peak (2646.5 N) within 6.1e-11 of it, 142 faces broken on both, all in the same order.
#[test]
fn a_squeezed_bonded_disc_matches_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let (series, on_cpu, on_gpu) = squeezed_disc(&mut gpu, 4000, 250);
    let peak_at = (0..series.len())
        .max_by(|&a, &b| series[a][0].total_cmp(&series[b][0]))
        .unwrap();
    let peak = series[peak_at][0];
    let before_peak = series[..=peak_at]
        .iter()
        .map(|s| (s[0] - s[1]).abs())
        .fold(0.0, f64::max)
        / peak;
    let peak_gpu = series.iter().map(|s| s[1]).fold(f64::MIN, f64::max);
    let (bc, bg) = (&on_cpu.state().broken_faces, &on_gpu.state().broken_faces);
    let first = bc.len().min(bg.len()).min(100);
    eprintln!(
        "squeezed disc: {} elements, peak {peak:.1} N at sample {peak_at} (GPU {peak_gpu:.1} \
         N), samples up to the peak within {before_peak:.2e} of it, broken faces {} (GPU {}), \
         the first {first} the same: {}, all the same: {}",
        on_cpu.bodies().len(),
        bc.len(),
        bg.len(),
        bc[..first] == bg[..first],
        bc == bg
    );
    assert!(
        peak > 0.0 && peak_at + 1 < series.len(),
        "the disc fails: {series:?}"
    );
    assert!(before_peak < 1e-6, "{before_peak:e}");
    assert!(
        (peak_gpu - peak).abs() <= 0.01 * peak,
        "{peak} vs {peak_gpu}"
    );
    assert!(first == 100, "bonds break: {} / {}", bc.len(), bg.len());
    assert_eq!(bc[..first], bg[..first]);
    let (nc, ng) = (bc.len() as f64, bg.len() as f64);
    assert!((nc - ng).abs() <= 0.1 * nc, "{nc} vs {ng}");
}

/// The other wall motions: a plate precessing like a mantle (`WallMotion::Precession`,
/// pivot 10 cm above, tilt 0.05 rad, Ω = 30 rad/s, spin 1 rad/s) under two rocks thrown
/// at it, and a plate above them closing at 2 m/s (`WallMotion::Translation`), 6000
/// steps sampled every 300: the rocks are caught between the plates (5 wall contacts at
/// the end). The comparisons of `contact_parity` (bodies, pairs, keys, triangles, the
/// wall samples of both plates within 1e-6 relative); measured on lavapipe: positions
/// 1e-18 m, velocities 1.4e-13 m/s, wall samples 4.5e-14 relative.
#[test]
fn precessing_and_translating_plates_match_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let plate = |name: &str, z: f64, motion| {
        krossa_dem::WallSpec::Plane {
            name: name.into(),
            center_m: DVec3::new(0.0, 0.0, z),
            normal: DVec3::Z,
            half_size_m: 0.05,
            wear_coefficient_per_pa: 1e-13,
            motion,
        }
        .build()
        .unwrap()
    };
    let walls = vec![
        plate(
            "mantle",
            0.0,
            krossa_dem::WallMotion::Precession {
                pivot_m: DVec3::new(0.0, 0.0, 0.1),
                tilt_rad: 0.05,
                precession_rad_s: 30.0,
                spin_rad_s: 1.0,
            },
        ),
        plate(
            "lid",
            0.0155,
            krossa_dem::WallMotion::Translation {
                velocity_m_s: DVec3::new(0.0, 0.0, -2.0),
            },
        ),
    ];
    let centres = [
        DVec3::new(-0.01, 0.0, 0.007),
        DVec3::new(0.01, 0.005, 0.007),
    ];
    let start = rocks_among_walls(walls, &centres, DVec3::new(0.2, 0.0, -1.0));
    let (most, xi_max, worst, on_cpu, _) = contact_parity(&mut gpu, &start, 20, 300, [1e-10, 1e-7]);
    eprintln!(
        "precessing and translating plates: wall contacts at the end {}, largest spring \
         {xi_max:.2e} m, body contacts {most:?}, {worst:?}",
        on_cpu.contact_counts().1
    );
    assert_every_wall_worn(&on_cpu);
}

/// The chamber-sized bench bed on the device (`scenes::rock_bed`: 140 bonded rocks of about
/// 123 elements, 17,325 elements, 39,690 candidate pairs across the rocks, walls):
/// 200 steps in two advances against the CPU: positions within 1e-12 m, velocities
/// 1e-9 m/s, angular momentum 1e-9 of the largest, the same candidate pairs and bond
/// totals, forces within 1e-6 of the largest (not `assert_bodies_match`'s 1e-7: the
/// rocks fall free, so the largest force is the bonds' vibration, 2.4e-3 N; 1.5e-7 of it,
/// 3.5e-10 N, is a spring opening of 3.5e-17 m at K_n A_i of order 1e7 N/m, below the
/// round-off of a position at this bed's 1 m scale, 1.1e-16 m, where the device's FMA
/// contraction rounds apart). What the bench times on a GPU is the CPU's step. Measured on
/// lavapipe: positions bit-identical, velocities 1.2e-13 m/s, forces 1.5e-7 and 3.4e-8
/// of the largest.
#[test]
fn the_rock_bed_matches_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let start = krossa_dem::scenes::rock_bed(krossa_dem::scenes::PAPER_CHAMBER_ROCKS, 123).unwrap();
    let mut cpu = CpuBackend::new(0).unwrap();
    let (mut on_cpu, mut on_gpu) = (start.clone(), start);
    for _ in 0..2 {
        cpu.advance(&mut on_cpu, 100).unwrap();
        gpu.advance(&mut on_gpu, 100).unwrap();
        let d = body_differences(&on_cpu, &on_gpu);
        let f_max = on_cpu
            .bodies()
            .force
            .iter()
            .map(|f| f.length())
            .fold(0.0, f64::max);
        let (witnessed, n_pairs) = gpu.witnessed_pairs();
        eprintln!(
            "rock bed: {} elements, {} candidate pairs ({witnessed} of {n_pairs} with a \
             separating witness on the device), largest force {f_max:.3e} N, {d:?}",
            on_cpu.bodies().len(),
            on_cpu.state().pairs.pairs.len()
        );
        // No pair touches: the separating witnesses skip most pairs' narrow phase (the
        // rest have no face plane with the other core beyond reach).
        assert_eq!(n_pairs, on_cpu.state().pairs.pairs.len());
        assert!(4 * witnessed > 3 * n_pairs, "{witnessed} of {n_pairs}");
        assert!(
            d[0] < 1e-12 && d[1] < 1e-9 && d[2] < 1e-9 && d[4] < 1e-6,
            "{d:?}"
        );
        assert_pairs_match(&on_cpu, &on_gpu);
        assert_eq!(
            on_cpu.bonds().unwrap().totals(),
            on_gpu.bonds().unwrap().totals()
        );
    }
}

/// Every wall of `world` has wear work: every wall was touched, sliding.
fn assert_every_wall_worn(world: &World) {
    let work: Vec<f64> = world
        .wall_wear()
        .iter()
        .map(|w| w.work_j.iter().sum())
        .collect();
    assert!(
        work.iter().all(|&w| w > 0.0),
        "every wall touched: {work:?}"
    );
}

/// More wall pairs than `wall.wgsl` cuts its list into chunks (256), from two walls in
/// turn: 320 rocks (1 cm icosahedra, a 20 × 16 grid, 3 and 1.5 cm apart) thrown at two
/// abutting plates from out of reach (no wall pairs at the start: the device's wall-pair
/// buffers and the scratch with the triangle references grow from 64 to 320 at a
/// rebuild), consecutive rocks over alternate plates, so that each chunk of the per-wall
/// load sums holds a pair of each wall. 4,800 steps in 12 samples; the comparisons of
/// `contact_parity` (the wall samples of both plates: load, triangle forces, wear work
/// and peak pressures within 1e-6 relative). The device sums each wall's load over
/// chunks, the CPU over the list: they agree to round-off (measured on lavapipe: wall
/// samples 5e-16 relative, velocities 3e-15 m/s). Its triangle sums run in the CPU's
/// order.
#[test]
fn many_wall_pairs_on_two_plates_match_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let plate = |name: &str, x: f64| {
        krossa_dem::WallSpec::Plane {
            name: name.into(),
            center_m: DVec3::new(x, 0.0, 0.0),
            normal: DVec3::Z,
            half_size_m: 0.15,
            wear_coefficient_per_pa: 1e-13,
            motion: krossa_dem::WallMotion::Fixed,
        }
        .build()
        .unwrap()
    };
    let walls = vec![plate("left", -0.15), plate("right", 0.15)];
    // Rock k over the left plate for even k, the right for odd k.
    let centres: Vec<DVec3> = (0..320)
        .map(|k| {
            let (col, row) = (k % 2 * 10 + k / 2 % 10, k / 20);
            DVec3::new(
                -0.285 + 0.03 * col as f64,
                -0.1125 + 0.015 * row as f64,
                0.0068,
            )
        })
        .collect();
    let v = DVec3::new(0.1, 0.05, -1.0);
    let start = rocks_among_walls_by(walls, &centres, v, |k| 1.1 + 0.05 * (k % 4) as f64);
    assert!(start.state().wall_pairs.pairs.is_empty());
    let (_, _, worst, on_cpu, _) = contact_parity(&mut gpu, &start, 12, 400, [1e-10, 1e-7]);
    let st = on_cpu.state();
    let pairs = st.wall_pairs.pairs.len();
    let on_each = [0, 1].map(|w| st.wall_pairs.pairs.iter().filter(|p| p[1] == w).count());
    eprintln!(
        "two plates: {pairs} wall pairs ({on_each:?} per plate), wall contacts at the end {}, \
         {worst:?}",
        on_cpu.contact_counts().1
    );
    // More than one pair per chunk, both walls in most chunks.
    assert!(
        pairs > 256 && on_each.iter().all(|&n| n > 128),
        "{on_each:?}"
    );
    assert_every_wall_worn(&on_cpu);
}

/// The wall's own features: rocks thrown onto the boundary edges and corners of small
/// square plates (5 mm half side; a plate's boundary edges and corners are contact
/// features, its flat diagonal is not), one fixed, one tilted and rotating about z, so
/// that wall vertices meet the rocks' cores and wall edges their edges, beside the rocks'
/// vertices on the faces: the comparisons of `contact_parity`, and contacts of every
/// kind (body vertex, wall vertex, edge-edge) seen on both. Measured on lavapipe:
/// positions bit-identical, velocities 3e-16 m/s, wall samples 4e-16 relative.
#[test]
fn wall_edges_and_corners_match_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let plate = |x: f64, normal: DVec3, motion| {
        krossa_dem::WallSpec::Plane {
            name: "plate".into(),
            center_m: DVec3::new(x, 0.0, 0.0),
            normal,
            half_size_m: 0.005,
            wear_coefficient_per_pa: 0.0,
            motion,
        }
        .build()
        .unwrap()
    };
    let walls = vec![
        plate(0.0, DVec3::Z, krossa_dem::WallMotion::Fixed),
        plate(
            0.03,
            DVec3::new(0.3, 0.2, 1.0),
            krossa_dem::WallMotion::Rotation {
                axis_point_m: DVec3::new(0.03, 0.0, 0.0),
                axis: DVec3::Z,
                rate_rad_s: 20.0,
            },
        ),
    ];
    let centres = [
        DVec3::new(0.006, 0.004, 0.0052),
        DVec3::new(-0.007, -0.006, 0.0056),
        DVec3::new(0.036, 0.005, 0.004),
    ];
    let start = rocks_among_walls(walls, &centres, DVec3::new(-0.1, 0.0, -2.0));
    let mut cpu = CpuBackend::new(1).unwrap();
    let (mut on_cpu, mut on_gpu) = (start.clone(), start.clone());
    let mut kinds = [0usize; 3];
    let mut worst = [0.0f64; 3];
    for _ in 0..60 {
        cpu.advance(&mut on_cpu, 50).unwrap();
        gpu.advance(&mut on_gpu, 50).unwrap();
        assert_eq!(on_cpu.state().events, on_gpu.state().events);
        assert_eq!(on_cpu.contact_counts(), on_gpu.contact_counts());
        for e in &on_cpu.state().wall_pairs.entries {
            kinds[(e.key >> 62) as usize] += 1;
        }
        let d = body_differences(&on_cpu, &on_gpu);
        assert!(d[0] < 1e-10 && d[1] < 1e-7, "{d:?}");
        let (w, _) = assert_walls_match(&mut on_cpu, &mut on_gpu, 1e-6);
        worst = [worst[0].max(d[0]), worst[1].max(d[1]), worst[2].max(w)];
    }
    eprintln!(
        "wall edges and corners: contacts by kind (body vertex, wall vertex, edge-edge) \
         {kinds:?} over the samples, |dx| {:.2e} m, |dv| {:.2e} m/s, wall samples {:.2e}",
        worst[0], worst[1], worst[2]
    );
    assert!(
        kinds.iter().all(|&k| k > 0),
        "every kind of wall contact: {kinds:?}"
    );
}
