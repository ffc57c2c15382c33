//! The GPU backend against the CPU reference, on an adapter (lavapipe in CI).
//!
//! Without an adapter these tests skip with a message, unless `KROSSA_REQUIRE_GPU=1`
//! (set by `.ci/run`), where they fail saying an adapter must exist. The precision
//! measurement behind the f64 choice runs on the CPU alone.

#![cfg(feature = "gpu")]

use glam::DVec3;
use krossa_dem::scenes::bonded_pair;
use krossa_dem::{Backend, BodyInit, CpuBackend, DemConfig, DemError, GpuBackend, World};
use krossa_fracture::{BondMaterial, SpringLaw};

const R_D: f64 = 0.5e-3;
const RHO: f64 = 2700.0;

/// The GPU backend, or `None` (with a message) where no adapter exists and
/// `KROSSA_REQUIRE_GPU` is not set.
fn gpu() -> Option<GpuBackend> {
    match GpuBackend::new() {
        Ok(g) => {
            eprintln!("GPU adapter: {:?}", g.adapter());
            Some(g)
        }
        Err(e @ DemError::GpuUnavailable(_)) => {
            if std::env::var("KROSSA_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!(
                    "KROSSA_REQUIRE_GPU=1: a GPU adapter with SHADER_F64 must exist \
                     (lavapipe: apt-get install mesa-vulkan-drivers): {e}"
                );
            }
            eprintln!("skipped: no GPU adapter ({e})");
            None
        }
        Err(e) => panic!("the GPU backend failed on an adapter that exists: {e}"),
    }
}

fn law(beta_s: f64) -> SpringLaw {
    let mut m = BondMaterial::paper_table1();
    m.damping_beta_s = beta_s;
    m.spring_law(R_D).unwrap()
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
fn bonded_rocks() -> World {
    let mut w = World::new(config(2e-8, DVec3::new(0.0, 0.0, -9.81)), vec![], vec![]).unwrap();
    let n = DVec3::ONE.normalize();
    let l = law(1e-6);
    w.add_bonded_rock(
        &bonded_pair([0.0; 3]),
        R_D,
        RHO,
        &l,
        DVec3::ZERO,
        DVec3::ZERO,
    )
    .unwrap();
    w.set_velocity(0, -3.0 * n, DVec3::ZERO);
    w.set_velocity(1, 3.0 * n, DVec3::ZERO);
    w.add_bonded_rock(
        &bonded_pair([0.2, 0.0, 0.0]),
        R_D,
        RHO,
        &l,
        DVec3::new(1.0, 0.0, 0.5),
        DVec3::new(0.0, 10.0, 50.0),
    )
    .unwrap();
    w.add_bonded_rock(
        &bonded_pair([0.0, 0.2, 0.0]),
        R_D,
        RHO,
        &l,
        DVec3::ZERO,
        DVec3::ZERO,
    )
    .unwrap();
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
/// the CPU does (same step, same broken face, the rebuild pending), and refuses the next
/// step, which needs a broad-phase rebuild, with `Unsupported`, leaving the world as it
/// was.
#[test]
fn a_break_is_stepped_then_the_rebuild_refused() {
    let Some(mut gpu) = gpu() else { return };
    let mut w = World::new(config(2e-8, DVec3::ZERO), vec![], vec![]).unwrap();
    w.add_bonded_rock(
        &bonded_pair([0.0; 3]),
        R_D,
        RHO,
        &law(0.0),
        DVec3::ZERO,
        DVec3::ZERO,
    )
    .unwrap();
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
    let before = g.state().clone();
    let err = gpu.advance(&mut g, 10).unwrap_err();
    assert!(
        matches!(&err, DemError::Unsupported(m) if m.contains(&format!("step {}", k + 1))
            && m.contains("face bond broke") && m.contains("finds 1 candidate pairs")),
        "{err}"
    );
    assert!(
        *g.state() == before,
        "a refused advance leaves the world as it was"
    );
}

/// What the GPU backend cannot step yet it refuses up front, naming it: body-body
/// candidate pairs (contacts).
#[test]
fn contacts_are_refused_not_skipped() {
    let Some(mut gpu) = gpu() else { return };
    // Two tetrahedra face to face across x = 0, 10 µm apart.
    let c = [
        DVec3::ZERO,
        DVec3::new(0.02, 0.0, 0.0),
        DVec3::new(0.0, 0.02, 0.0),
        DVec3::new(0.0, 0.0, 0.02),
    ];
    let mirrored = [c[0], c[3], c[2], -c[1]].map(|p| p - DVec3::new(1e-5, 0.0, 0.0));
    let bodies = vec![
        BodyInit::tetrahedron(c, R_D, RHO).unwrap(),
        BodyInit::tetrahedron(mirrored, R_D, RHO).unwrap(),
    ];
    let mut w = World::new(config(1e-7, DVec3::ZERO), vec![], bodies).unwrap();
    assert!(!w.state().pairs.pairs.is_empty());
    let before = w.state().clone();
    let err = gpu.advance(&mut w, 1).unwrap_err();
    assert!(
        matches!(&err, DemError::Unsupported(m) if m.contains("body-body contacts")),
        "{err}"
    );
    assert!(*w.state() == before);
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
    let l = law(1e-6);
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                let o = [i, j, k].map(|c| c as f64 * 0.05);
                let to_centre = DVec3::splat(0.05) - DVec3::from(o);
                let v = to_centre.normalize_or_zero() * approach
                    + DVec3::new(1.5, -1.0, 0.5) * (1 + i + j + k) as f64;
                w.add_bonded_rock(
                    &bonded_pair(o),
                    R_D,
                    RHO,
                    &l,
                    v,
                    DVec3::new(5.0 * i as f64, 20.0, -10.0 * k as f64),
                )
                .unwrap();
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

/// The device broad phase against the CPU's: 27 rocks converging at 20 m/s; the first
/// rebuild whose sphere pairs are not all bonded is refused by the GPU, naming the step
/// and the count; the CPU at that step (after the same rebuilds without candidates) has
/// exactly that many sphere pairs (`krossa_contact::sphere_pairs` less the bonded ones).
#[test]
fn device_broad_phase_counts_the_cpu_sphere_pairs() {
    let Some(mut gpu) = gpu() else { return };
    let start = converging_rocks(20.0);
    let mut g = start.clone();
    let err = gpu.advance(&mut g, 200_000).unwrap_err();
    let DemError::Unsupported(msg) = &err else {
        panic!("{err}")
    };
    let grab = |after: &str| -> u64 {
        let tail = &msg[msg.find(after).unwrap_or_else(|| panic!("{msg}")) + after.len()..];
        tail.split(|c: char| !c.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let (step, candidates) = (grab("step "), grab("finds "));
    assert!(
        *g.state() == *start.state(),
        "a refused advance leaves the world as it was"
    );
    let mut w = start.clone();
    let mut cpu = CpuBackend::new(1).unwrap();
    cpu.advance(&mut w, step).unwrap();
    let b = w.bodies();
    let radii: Vec<f64> = (0..b.len())
        .map(|i| b.core_radius_m[i] + b.dilation_m[i])
        .collect();
    let mut pairs = Vec::new();
    krossa_contact::sphere_pairs(&b.position, &radii, &b.active, w.skin_m(), &mut pairs);
    let bonds = w.bonds().unwrap();
    pairs.retain(|p| !bonds.is_bonded(p[0], p[1]));
    eprintln!(
        "refused at step {step}: {candidates} candidates, CPU sphere pairs {}",
        pairs.len()
    );
    assert!(candidates > 0);
    assert_eq!(candidates, pairs.len() as u64, "{msg}");
    // And the step before, the CPU had none: the GPU refused at the first such rebuild.
    let mut w = start.clone();
    cpu.advance(&mut w, step - 1).unwrap();
    assert!(w.state().pairs.pairs.is_empty());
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
    let l = law(1e-6);
    let n = DVec3::ONE.normalize();
    on_cpu
        .add_bonded_rock(
            &bonded_pair([0.0; 3]),
            R_D,
            RHO,
            &l,
            DVec3::ZERO,
            DVec3::ZERO,
        )
        .unwrap();
    on_cpu.set_velocity(0, -3.0 * n, DVec3::ZERO);
    on_cpu.set_velocity(1, 3.0 * n, DVec3::ZERO);
    on_cpu
        .add_bonded_rock(
            &bonded_pair([0.2, 0.0, 0.0]),
            R_D,
            RHO,
            &l,
            DVec3::new(1.0, 0.0, 0.5),
            DVec3::new(0.0, 10.0, 50.0),
        )
        .unwrap();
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
    let l = law(1e-6);
    let n = DVec3::ONE.normalize();
    on_cpu
        .add_bonded_rock(
            &bonded_pair([0.0; 3]),
            R_D,
            RHO,
            &l,
            DVec3::ZERO,
            DVec3::ZERO,
        )
        .unwrap();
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
