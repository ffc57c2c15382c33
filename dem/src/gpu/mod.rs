//! The GPU backend (wgpu 30): the velocity-Verlet step on the device, for the part of the
//! step it implements so far, and a clear refusal for the rest.
//!
//! [`GpuBackend`] owns a wgpu device and, per world revision, the device buffers of the
//! world's state: the bodies (pose, velocities, mass and inertia, last forces, ω, the
//! Verlet reference), the face bonds (geometry, springs, per-face outputs, the per-body
//! incidence in face order) and a control block. It uploads when the world's revision is
//! not the one it stamped after its last [`Backend::advance`], records all the steps of an
//! advance as compute dispatches (four kernels per step, `step.wgsl`), and reads back once,
//! at the end of the advance (bodies, springs, face outputs, control block).
//!
//! **What runs on the device.** Each step: the half kick, drift and the
//! Dullweber–Leimkuhler–McLachlan free rotation (`integrate.rs` line for line), ω, the NaN
//! and domain guard and the Verlet check, exact as the CPU's (`kick_drift`); the bond law
//! on every face bond (`bond_faces`, the f64 twin of `krossa_fracture::node_spring_response`
//! from [`krossa_fracture::law_wgsl_f64`], so the law has one home); the per-body gather
//! of the bond forces in face order, Cundall's local damping where the world has it,
//! the second half kick and ω (`gather_kick`). The
//! elastic energy, the onset/break totals and the broken faces are tallied on the device
//! and folded into the world's [`krossa_fracture::BondSet`] at the read-back.
//!
//! **Rebuilds.** A step whose Verlet check (or a face broken the step before) calls for a
//! rebuild latches; the other bodies finish their drift, the rest of the step and any
//! later step of the batch do nothing. The host, which reads the 32-byte control block
//! after every batch of 256 steps, then runs the device broad phase (`grid_clear`,
//! `grid_insert`, `grid_count`: cell lists by hash of the CPU's cells, 2 r_max + skin,
//! walked over the 27 neighbour cells, a body counted only in its own cell), which counts
//! the CPU's sphere pairs less the bonded ones. A body that left the domain is deactivated
//! on the device (as `check_bodies` does, counted in [`crate::Events::left_domain`]) and
//! calls for the same rebuild. None: the rebuild is only a new Verlet
//! reference (`rebuild_finish`), counted in [`crate::Events::rebuilds`], and the step
//! goes on, as on the CPU. Any: the step needs the narrow phase, and is refused. The
//! counts are integer atomics, so the result does not depend on the order of the lists.
//!
//! **What it refuses** ([`DemError::Unsupported`], the world left as it was at the call):
//! walls; a world with body-body candidate pairs or excluded pairs; a rebuild that finds
//! candidates (contacts: the device narrow phase, contact law kernels and histories are not
//! written yet; the contact law's WGSL twin is, `krossa_contact::law_wgsl_f64`); a Verlet check within 1e-12 of half the skin (where the two acos may
//! round apart); a world whose arrays exceed the adapter's binding size (lavapipe: 128 MiB,
//! 419,430 bodies). So it steps worlds of bonded rocks and free bodies that never come
//! within the skin of one another, exactly as the CPU would, or says why it cannot.
//!
//! **Precision: f64 on the device** (the adapter must have [`wgpu::Features::SHADER_F64`];
//! lavapipe has it, and so do data-centre GPUs, the H100 at half its f32 rate). The
//! measurement (`f32_positions_lose_slow_drifts` in `dem/tests/gpu.rs`, CPU only): at the
//! Brazilian disc's scale (|x| ≈ 0.025 m from a local origin at the disc centre) and a
//! bond-limited step of 2e-8 s, a body drifting at 0.05 m/s moves 1e-9 m per step, about
//! half an f32 ulp there (1.86e-9 m), so each f32 drift rounds to 0 or 1 ulp: after 10⁴
//! steps the f32 position is off by 8.6e-6 m, 37 % of the Table 1 law's onset opening
//! σ̄/K_n = 2.3e-5 m (f64: 5e-15 m). Positions relative to a local origin do not save f32:
//! the drift per step is what is lost, and bond openings are differences of positions.
//! In f64 the device matches the CPU to round-off (measured on lavapipe over 3000 steps of
//! three bonded rocks: positions bit-identical, velocities 2e-15 m/s, forces 2e-16 of the
//! largest; `bonded_rocks_match_the_cpu`): FMA contraction on the device and the halving
//! sin/cos for |x| ≥ 1e-3 are the only differences. SPIR-V's extended instructions have no
//! 64-bit sin, cos or pow: the rotation's sin/cos use the CPU's Taylor series (halving
//! larger arguments into its range), and the B-K power is evaluated in f32 (see
//! [`krossa_fracture::law_wgsl_f64`]).
//!
//! **Invariant:** no float atomics: every force is summed per body in face order, the
//! CPU's sequential order, so a body's force does not depend on the schedule.
//!
//! **Invariant:** the world is written only by a successful advance, at its end; a refused
//! or failed advance leaves it as it was at the call.
//!
//! **Invariant:** nothing kept on the device is state: it is re-uploaded whenever the
//! world's revision is not the one this backend stamped.

mod layout;

use std::borrow::Cow;

use glam::DVec3;
use krossa_fracture::BondTotals;
use wgpu::util::DeviceExt;

use crate::integrate::angular_velocity;
use crate::{Backend, DemError, PhaseTimes, World};

/// The kernels of `step.wgsl`: one step's four in dispatch order, then the rebuild's
/// broad phase (clear, insert, count) and its finish.
const KERNELS: [&str; 8] = [
    "kick_drift",
    "bond_faces",
    "gather_kick",
    "finish_step",
    "grid_clear",
    "grid_insert",
    "grid_count",
    "rebuild_finish",
];
/// Invocations per workgroup of the per-body and per-face kernels.
const WORKGROUP: u32 = 64;
/// Steps recorded per command buffer (a submission each).
const STEPS_PER_SUBMIT: u64 = 256;

/// The step shader: the f64 bond law, then the step kernels.
pub fn step_shader_source() -> String {
    let mut s = krossa_fracture::law_wgsl_f64();
    s.push('\n');
    s.push_str(include_str!("step.wgsl"));
    s
}

/// What the chosen adapter is (for reports).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GpuAdapterInfo {
    /// The adapter's name (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
    pub name: String,
    /// The wgpu backend ("vulkan", ...).
    pub backend: String,
    /// The device type ("Cpu", "DiscreteGpu", ...).
    pub device_type: String,
}

/// The GPU backend (wgpu): see the module docs for what it steps on the device and what
/// it refuses. Its [`Backend::phase_times`] count the whole advance (upload, kernels,
/// control polls, read-back) as `integrate_s`; per-kernel times: [`Self::kernel_times`].
pub struct GpuBackend {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: GpuAdapterInfo,
    layout: wgpu::BindGroupLayout,
    pipelines: Vec<wgpu::ComputePipeline>,
    res: Option<Resources>,
    synced: Option<u64>,
    times: PhaseTimes,
}

/// The device buffers of one world revision.
struct Resources {
    n_bodies: usize,
    n_faces: usize,
    bodies: wgpu::Buffer,
    springs: wgpu::Buffer,
    face_out: wgpu::Buffer,
    control: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// The bond totals at the upload (the device counts events since).
    totals_at_upload: BondTotals,
}

impl GpuBackend {
    /// A backend on the first adapter with 64-bit shader floats, preferring a discrete,
    /// then an integrated GPU, then any (lavapipe on a machine without a GPU). Honours
    /// `WGPU_BACKEND` and the other wgpu environment variables.
    ///
    /// # Errors
    /// [`DemError::GpuUnavailable`] when no adapter exists, none has
    /// [`wgpu::Features::SHADER_F64`], or the device cannot be created;
    /// [`DemError::Gpu`] when the step shader does not build on it.
    pub fn new() -> Result<Self, DemError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, DemError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapters = instance.enumerate_adapters(wgpu::Backends::all()).await;
        if adapters.is_empty() {
            return Err(DemError::GpuUnavailable(
                "no GPU adapter (on a machine without a GPU install lavapipe: \
                 apt-get install mesa-vulkan-drivers)"
                    .into(),
            ));
        }
        let rank = |t: wgpu::DeviceType| match t {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Cpu => 3,
            wgpu::DeviceType::Other => 4,
        };
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        let Some(adapter) = adapters
            .into_iter()
            .filter(|a| a.features().contains(wgpu::Features::SHADER_F64))
            .min_by_key(|a| rank(a.get_info().device_type))
        else {
            return Err(DemError::GpuUnavailable(format!(
                "no adapter has 64-bit shader floats (SHADER_F64), which the GPU backend \
                 needs; adapters: {}",
                names.join(", ")
            )));
        };
        let ai = adapter.get_info();
        let info = GpuAdapterInfo {
            name: ai.name.clone(),
            backend: format!("{:?}", ai.backend).to_lowercase(),
            device_type: format!("{:?}", ai.device_type),
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("krossa"),
                required_features: wgpu::Features::SHADER_F64,
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await
            .map_err(|e| DemError::GpuUnavailable(format!("{}: {e}", info.name)))?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("krossa step"),
            source: wgpu::ShaderSource::Wgsl(Cow::Owned(step_shader_source())),
        });
        let storage = |binding: u32, read_only: bool| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("krossa step"),
            entries: &[
                storage(0, true),
                storage(1, false),
                storage(2, true),
                storage(3, false),
                storage(4, false),
                storage(5, true),
                storage(6, false),
                storage(7, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("krossa step"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipelines = KERNELS
            .iter()
            .map(|entry| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
            })
            .collect();
        if let Some(e) = scope.pop().await {
            return Err(DemError::Gpu(format!(
                "{}: the step shader does not build: {e}",
                info.name
            )));
        }
        Ok(Self {
            device,
            queue,
            info,
            layout,
            pipelines,
            res: None,
            synced: None,
            times: PhaseTimes::default(),
        })
    }

    /// The adapter this backend runs on.
    pub fn adapter(&self) -> &GpuAdapterInfo {
        &self.info
    }

    /// Per-kernel device times (s per dispatch) on `world`'s current state: each kernel
    /// of the step dispatched `dispatches` times back to back on its own and timed by the
    /// host around a wait for the device (no timestamp queries: the adapter need not have
    /// them). The kernels run on a scratch copy of the state that is thrown away (the
    /// next advance uploads afresh), so the world is not changed. For benchmarks.
    ///
    /// # Errors
    /// [`DemError::Unsupported`] for a world the backend cannot step; [`DemError::Gpu`]
    /// when the device fails.
    pub fn kernel_times(
        &mut self,
        world: &World,
        dispatches: u32,
    ) -> Result<Vec<(&'static str, f64)>, DemError> {
        self.synced = None;
        self.sync(world)?;
        self.synced = None;
        let res = self
            .res
            .as_ref()
            .ok_or_else(|| DemError::Gpu("no device state after the upload (internal)".into()))?;
        let groups = |n: usize| (n as u32).div_ceil(WORKGROUP).max(1);
        let sizes = [
            groups(res.n_bodies),
            groups(res.n_faces),
            groups(res.n_bodies),
            1,
        ];
        let wait = |device: &wgpu::Device| {
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map(|_| ())
                .map_err(|e| DemError::Gpu(format!("{e}")))
        };
        // The control block as an advance starts it (nothing latched).
        let mut control = [0u32; layout::CONTROL_WORDS];
        control[1] = layout::NONE;
        control[4] = layout::NONE;
        let bytes: Vec<u8> = control.iter().flat_map(|w| w.to_le_bytes()).collect();
        let mut out = Vec::with_capacity(KERNELS.len());
        for ((name, pipeline), n) in KERNELS.iter().zip(&self.pipelines).zip(sizes) {
            self.queue.write_buffer(&res.control, 0, &bytes);
            wait(&self.device)?;
            let t = std::time::Instant::now();
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(name) });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(name),
                    timestamp_writes: None,
                });
                pass.set_bind_group(0, &res.bind_group, &[]);
                pass.set_pipeline(pipeline);
                for _ in 0..dispatches.max(1) {
                    pass.dispatch_workgroups(n, 1, 1);
                }
            }
            self.queue.submit([encoder.finish()]);
            wait(&self.device)?;
            out.push((
                *name,
                t.elapsed().as_secs_f64() / f64::from(dispatches.max(1)),
            ));
        }
        self.res = None;
        Ok(out)
    }

    /// What the GPU backend cannot step yet in `world` (`None`: it can start; a step may
    /// still be refused later, see the module docs).
    pub fn unsupported(world: &World) -> Option<String> {
        let st = &world.state;
        if !world.walls.is_empty() {
            return Some(format!(
                "walls on the GPU backend: not yet (this world has {}; the body-wall \
                 narrow phase and the wall-triangle grid run on the CPU only)",
                world.walls.len()
            ));
        }
        if !st.pairs.pairs.is_empty() {
            return Some(format!(
                "body-body contacts on the GPU backend: not yet (this world has {} \
                 candidate pairs; the device broad and narrow phase are not written)",
                st.pairs.pairs.len()
            ));
        }
        if !st.excluded.is_empty() {
            return Some(format!(
                "excluded pairs on the GPU backend: not yet ({} in this world)",
                st.excluded.len()
            ));
        }
        if st.verlet_reference.len() != st.bodies.len()
            || st.verlet_reference_rotation.len() != st.bodies.len()
        {
            return Some("a world without a Verlet reference for every body".into());
        }
        if st.bodies.len() >= u32::MAX as usize / 4 {
            return Some(format!(
                "{} bodies: too many for u32 indices",
                st.bodies.len()
            ));
        }
        None
    }

    /// Uploads the world's state unless it is the one this backend left.
    fn sync(&mut self, world: &World) -> Result<(), DemError> {
        if self.synced == Some(world.revision()) && self.res.is_some() {
            return Ok(());
        }
        self.res = None;
        if let Some(why) = Self::unsupported(world) {
            return Err(DemError::Unsupported(why));
        }
        let st = &world.state;
        let b = &st.bodies;
        let omega: Vec<DVec3> = (0..b.len())
            .map(|i| {
                angular_velocity(
                    b.rotation[i],
                    b.angular_momentum_body[i],
                    b.inertia_kg_m2[i],
                )
            })
            .collect();
        let n_faces = st.bonds.as_ref().map_or(0, |s| s.faces().len());
        let [faces, springs, face_out, incidence] = match &st.bonds {
            Some(bonds) => layout::bonds(bonds, b.len()),
            None => [
                Vec::new(),
                Vec::new(),
                Vec::new(),
                vec![0; 4 * (b.len() + 1)],
            ],
        };
        // Every array is one binding: it must fit the adapter's binding and buffer limits
        // (lavapipe: 128 MiB, i.e. 419,430 bodies; data-centre GPUs: up to 4 GiB).
        let limits = self.device.limits();
        let cap = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        for (name, len, per) in [
            ("bodies", b.len() * layout::BODY_BYTES, layout::BODY_BYTES),
            ("face bonds", faces.len(), layout::FACE_BYTES),
            ("springs", springs.len(), 3 * layout::SPRING_BYTES),
            ("face outputs", face_out.len(), layout::FACE_OUT_BYTES),
        ] {
            if len as u64 > cap {
                return Err(DemError::Unsupported(format!(
                    "the {name} need {len} bytes in one binding; {} allows {cap} (at most \
                     {} of them on this adapter)",
                    self.info.name,
                    cap / per as u64
                )));
            }
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let rw = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        let ro = wgpu::BufferUsages::STORAGE;
        let buffer = |label: &str, bytes: &[u8], usage| {
            // No zero-sized bindings: an empty array gets one zeroed element's worth.
            let padded;
            let contents = if bytes.is_empty() {
                padded = vec![0u8; 512];
                &padded[..]
            } else {
                bytes
            };
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                })
        };
        let params = buffer("params", &layout::params(world, n_faces as u32), ro);
        let bodies = buffer("bodies", &layout::bodies(world, &omega), rw);
        let faces = buffer("faces", &faces, ro);
        let springs = buffer("springs", &springs, rw);
        let face_out = buffer("face_out", &face_out, rw);
        let incidence = buffer("incidence", &incidence, ro);
        let control = buffer("control", &[0u8; 4 * layout::CONTROL_WORDS], rw);
        let grid = buffer(
            "grid",
            &vec![0u8; 4 * (layout::grid_buckets(b.len()) + b.len())],
            rw,
        );
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("krossa step"),
            layout: &self.layout,
            entries: &[
                &params, &bodies, &faces, &springs, &face_out, &incidence, &control, &grid,
            ]
            .iter()
            .enumerate()
            .map(|(k, buf)| wgpu::BindGroupEntry {
                binding: k as u32,
                resource: buf.as_entire_binding(),
            })
            .collect::<Vec<_>>(),
        });
        for (kind, scope) in [("validation", validation), ("out of memory", scope)] {
            if let Some(e) = pollster::block_on(scope.pop()) {
                return Err(DemError::Gpu(format!(
                    "{}: uploading the world ({kind}): {e}",
                    self.info.name
                )));
            }
        }
        self.res = Some(Resources {
            n_bodies: b.len(),
            n_faces,
            bodies,
            springs,
            face_out,
            control,
            bind_group,
            totals_at_upload: st.bonds.as_ref().map(|s| s.totals()).unwrap_or_default(),
        });
        self.synced = Some(world.revision());
        Ok(())
    }

    /// Copies `src` into a mappable buffer and returns its bytes.
    fn download(&self, srcs: &[&wgpu::Buffer]) -> Result<Vec<Vec<u8>>, DemError> {
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("read back"),
            });
        let staging: Vec<wgpu::Buffer> = srcs
            .iter()
            .map(|src| {
                let dst = self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("staging"),
                    size: src.size(),
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                encoder.copy_buffer_to_buffer(src, 0, &dst, 0, src.size());
                dst
            })
            .collect();
        self.queue.submit([encoder.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        for (k, s) in staging.iter().enumerate() {
            let tx = tx.clone();
            s.map_async(wgpu::MapMode::Read, .., move |r| {
                let _ = tx.send((k, r));
            });
        }
        drop(tx);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| DemError::Gpu(format!("{}: {e}", self.info.name)))?;
        for (k, r) in rx.iter() {
            r.map_err(|e| DemError::Gpu(format!("read back {k}: {e}")))?;
        }
        let out = staging
            .iter()
            .map(|s| {
                let bytes = s
                    .get_mapped_range(..)
                    .map_err(|e| DemError::Gpu(format!("read back: {e}")))?
                    .to_vec();
                s.unmap();
                Ok(bytes)
            })
            .collect::<Result<Vec<_>, DemError>>()?;
        Ok(out)
    }

    /// Records one compute pass (the step's bind group set) and submits it.
    fn record(
        &self,
        res: &Resources,
        f: impl FnOnce(&mut wgpu::ComputePass<'_>, &[wgpu::ComputePipeline]),
    ) {
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("steps"),
            });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("steps"),
                timestamp_writes: None,
            });
            pass.set_bind_group(0, &res.bind_group, &[]);
            f(&mut pass, &self.pipelines);
        }
        self.queue.submit([encoder.finish()]);
    }

    /// Runs `steps` steps on the device and folds the result into `world`.
    fn run(&mut self, world: &mut World, steps: u64) -> Result<(), DemError> {
        let res = self.res.as_ref().ok_or_else(|| {
            DemError::Unsupported("GPU backend: no device state (internal)".into())
        })?;
        let mut control = [0u32; layout::CONTROL_WORDS];
        control[1] = layout::NONE;
        control[3] = u32::from(world.state.rebuild_pending);
        control[4] = layout::NONE;
        let bytes: Vec<u8> = control.iter().flat_map(|w| w.to_le_bytes()).collect();
        self.queue.write_buffer(&res.control, 0, &bytes);
        let groups = |n: usize| (n as u32).div_ceil(WORKGROUP).max(1);
        let (gb, gf) = (groups(res.n_bodies), groups(res.n_faces));
        let gg = groups(layout::grid_buckets(res.n_bodies));
        let step0 = world.state.step;
        let mut rebuilds = 0u64;
        // Steps in batches; after each, the control block alone is read: a latched step is
        // either a rebuild the device can do (no candidates: finish the step, go on) or a
        // refusal.
        loop {
            let done = u64::from(layout::Reader(&self.download(&[&res.control])?[0]).u32(0));
            let left = steps - done.min(steps);
            if left == 0 {
                break;
            }
            self.record(res, |pass, pipes| {
                for _ in 0..left.min(STEPS_PER_SUBMIT) {
                    for (p, n) in pipes[..4].iter().zip([gb, gf, gb, 1]) {
                        pass.set_pipeline(p);
                        pass.dispatch_workgroups(n, 1, 1);
                    }
                }
            });
            let c = self.download(&[&res.control])?;
            let r = layout::Reader(&c[0]);
            let (latch_step, why, bad) = (r.u32(4), r.u32(8), r.u32(16));
            if latch_step == layout::NONE {
                continue;
            }
            let at = step0 + u64::from(latch_step) + 1;
            if why & 4 != 0 {
                return Err(DemError::NonFinite {
                    body: bad as usize,
                    step: at,
                });
            }
            let mut reasons = Vec::new();
            if why & 1 != 0 {
                reasons.push("a core point moved more than half the skin");
            }
            if why & 8 != 0 {
                reasons.push("a face bond broke");
            }
            if why & 2 != 0 {
                reasons.push("a body left the domain");
            }
            if why & 16 == 0 {
                // The broad phase on the device: how many candidates would the rebuild
                // find?
                self.record(res, |pass, pipes| {
                    for (p, n) in pipes[4..7].iter().zip([gg, gb, gb]) {
                        pass.set_pipeline(p);
                        pass.dispatch_workgroups(n, 1, 1);
                    }
                });
                let c = self.download(&[&res.control])?;
                let candidates = layout::Reader(&c[0]).u32(28);
                if candidates == 0 {
                    // A new Verlet reference is the whole rebuild; then the rest of the step.
                    self.record(res, |pass, pipes| {
                        for (p, n) in pipes[7..8].iter().chain(&pipes[1..4]).zip([gb, gf, gb, 1]) {
                            pass.set_pipeline(p);
                            pass.dispatch_workgroups(n, 1, 1);
                        }
                    });
                    rebuilds += 1;
                    continue;
                }
                return Err(DemError::Unsupported(format!(
                    "step {at} needs a broad-phase rebuild ({}) that finds {candidates} \
                     candidate pairs: body-body contacts on the GPU backend: not yet; the \
                     world is left at step {step0}",
                    reasons.join("; ")
                )));
            }
            reasons.push("the Verlet check is within round-off of half the skin");
            return Err(DemError::Unsupported(format!(
                "step {at} needs the CPU ({}), which the GPU backend does not do yet; the \
                 world is left at step {step0}",
                reasons.join("; ")
            )));
        }
        let bufs = [&res.control, &res.bodies, &res.springs, &res.face_out];
        let down = self.download(&bufs)?;
        let r = layout::Reader(&down[0]);
        let (done, pending, left) = (r.u32(0), r.u32(12) != 0, r.u32(24));
        if u64::from(done) != steps {
            return Err(DemError::Unsupported(format!(
                "GPU backend: {done} of {steps} steps ran (internal)"
            )));
        }
        // Fold the result into the world (nothing above changed it).
        let n_faces = res.n_faces;
        let mut bond_update = None;
        if let Some(bonds) = world.state.bonds.as_ref() {
            let springs = layout::read_springs(&down[2], n_faces);
            let records = layout::read_face_out(&down[3], n_faces);
            let mut totals = res.totals_at_upload;
            let mut broke: Vec<(u32, u32)> = Vec::new();
            let mut energy = 0.0;
            for (f, rec) in records.iter().enumerate() {
                energy += rec.energy_j;
                let [t, s, c, d] = rec.counts.map(u64::from);
                totals.tension_onsets += t;
                totals.shear_onsets += s;
                totals.energy_cap_onsets += c;
                totals.onsets += t + s + c;
                totals.damage_breaks += d;
                if let Some(k) = rec.broke_in_step {
                    broke.push((k, f as u32));
                }
            }
            broke.sort_unstable();
            totals.broken_faces += broke.len() as u64;
            let broken: Vec<u32> = broke.iter().map(|&(_, f)| f).collect();
            // On the device these faces are now broken before the next advance (whose
            // step numbers start again at 0).
            for &f in &broken {
                let at = f as u64 * layout::FACE_OUT_BYTES as u64 + 144;
                self.queue
                    .write_buffer(&res.face_out, at, &layout::BROKE_BEFORE.to_le_bytes());
            }
            let mut next = bonds.clone();
            next.apply_evaluated_state(springs, &broken, totals)?;
            bond_update = Some((next, broken, energy));
        }
        layout::read_bodies(world, &down[1]);
        let dt = world.config.time_step_s;
        let st = &mut world.state;
        st.step += steps;
        st.time_s = dt * st.step as f64;
        st.wall_sample_steps += steps;
        st.triangle_steps += steps;
        if let Some((next, broken, energy)) = bond_update {
            st.bonds = Some(next);
            st.bond_energy_j = energy;
            st.broken_faces.extend_from_slice(&broken);
        }
        st.rebuild_pending = pending;
        st.events.rebuilds += rebuilds;
        st.events.left_domain += u64::from(left);
        Ok(())
    }
}

impl Backend for GpuBackend {
    fn name(&self) -> &str {
        "gpu"
    }

    fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), DemError> {
        if steps == 0 {
            return Ok(());
        }
        if steps >= u64::from(u32::MAX) {
            return Err(DemError::InvalidConfig(format!(
                "GPU backend: at most {} steps per advance, got {steps}",
                u32::MAX - 1
            )));
        }
        let t0 = std::time::Instant::now();
        self.sync(world)?;
        // Until the steps succeed, the device state is not trusted.
        self.synced = None;
        self.run(world, steps)?;
        self.synced = Some(world.mark_changed());
        self.times.integrate_s += t0.elapsed().as_secs_f64();
        self.times.steps += steps;
        Ok(())
    }

    fn phase_times(&self) -> PhaseTimes {
        self.times
    }

    fn reset_phase_times(&mut self) {
        self.times = PhaseTimes::default();
    }
}

#[cfg(test)]
#[path = "../../../contact/tests/wgsl_check/mod.rs"]
mod wgsl_check;

#[cfg(test)]
mod tests {
    use super::layout;
    use super::wgsl_check::validated;

    /// CPU-only: the step shader (the f64 bond law + the step kernels) parses and
    /// validates with naga, has the four entry points the backend dispatches, and every
    /// struct has the size `layout.rs` packs.
    #[test]
    fn shader_validates_and_matches_layouts() {
        let src = super::step_shader_source();
        let shader = validated(&src, naga::valid::Capabilities::FLOAT64, "step shader");
        assert_eq!(shader.struct_size("Params"), layout::PARAMS_BYTES);
        assert_eq!(shader.struct_size("Body"), layout::BODY_BYTES);
        assert_eq!(shader.struct_size("Face"), layout::FACE_BYTES);
        assert_eq!(shader.struct_size("SpringState"), layout::SPRING_BYTES);
        assert_eq!(shader.struct_size("FaceOut"), layout::FACE_OUT_BYTES);
        let entries: Vec<&str> = shader
            .module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        assert_eq!(entries, super::KERNELS);
    }
}
