//! The GPU backend (wgpu 30): the whole velocity-Verlet step on the device, in f64, the
//! CPU reference's results to round-off, and a clear refusal of what exceeds its fixed
//! sizes (see *What it refuses*).
//!
//! [`GpuBackend`] owns a wgpu device and, per world revision, the device buffers of the
//! world's state: the bodies (pose, velocities, mass and inertia, last forces, ω, the
//! Verlet reference), the face bonds (geometry, springs, per-face outputs, the per-body
//! incidence in face order), the cores (topology and body-frame geometry of each shape,
//! the posed cores), the candidate pair list with its contact histories, the walls (the
//! meshes' topology, a per-batch table of their poses, the wall-pair list with its
//! candidate triangles and histories, per-wall loads, sample sums, triangle forces and
//! wear), and a control block. It uploads when the world's revision is not the one it
//! stamped after its last [`Backend::advance`] (the wall sums and wear at every advance:
//! taking a sample resets them in the world), records all the steps of an advance as
//! compute dispatches (six kernels per step, four without walls; `step.wgsl`,
//! `contact.wgsl`, `wall.wgsl`),
//! and reads back once, at the end of the advance (bodies, springs, face outputs, pairs
//! and histories, wall pairs and sums, control block).
//!
//! **What runs on the device.** Each step: the half kick, drift and the
//! Dullweber–Leimkuhler–McLachlan free rotation (`integrate.rs` line for line), ω, the NaN
//! and domain guard and the Verlet check, exact as the CPU's, and every core posed in the
//! world frame right after the drift (`kick_drift`; `PosedChunk::pose`); per candidate
//! pair the narrow phase of dilated polyhedra (`contact_pairs`: `krossa_contact`'s
//! `contacts_in` ported — separating face planes (the one found is kept with the pair, over rebuilds,
//! as its witness: while every vertex of the other core stays beyond reach of that plane,
//! the next steps test it alone and skip the pair, with the same result; see
//! [`GpuBackend::witnessed_pairs`]), vertex-core contacts by the closest-feature search,
//! the vertex-vertex pair kept once, edge-edge contacts with the Gauss-map screen and
//! the normal-cone test, the CPU's feature keys and contact order) and the contact law
//! (`resolve_pair`: the pair's summed stiffness, the f64 twin of `krossa_contact`'s law
//! from [`krossa_contact::law_wgsl_f64`], each contact's tangential spring looked up by
//! feature key); the bond law on every face bond (`bond_faces`, the f64 twin of
//! `krossa_fracture::node_spring_response` from [`krossa_fracture::law_wgsl_f64`], so each
//! law has one home); per body the contact forces gathered in pair order, then the bond
//! forces added in face order, Cundall's local damping where the world has it, the second
//! half kick and ω (`gather_kick`).
//!
//! **Walls.** Every [`crate::WallMotion`] (fixed, translating, ramped, rotating,
//! precessing): the host poses every wall at every step of a batch with the CPU's own
//! code (`Wall::pose_at`, `Wall::placement`: bit-identical poses, normals, edge vectors
//! and reference-point motions) and uploads them as a table of at most 32 MiB per batch,
//! with each step's largest wall-vertex displacement since the last rebuild (the wall term
//! of the Verlet check: the host knows the rebuild steps, the batch ends at one). On the
//! device, per wall pair (body, wall) each step: `wall_contacts` (`krossa_contact`'s
//! `wall_contacts` ported: body vertices against the closest candidate triangle, convex
//! wall vertices against the core, body edges × convex wall edges with both normal cones;
//! the CPU's keys and order) and the wall law (`resolve_pair` with the wall's motion,
//! m* the body's mass), each contact's force, F_n and Archard power F_n |v_slip| kept; per
//! body the wall forces gathered after its body contacts and before its bonds (the CPU's
//! order); per wall its load (force, moment about its reference point) and sample sums in
//! two levels, so that no invocation walks the whole list: the wall-pair list cut into
//! 256 chunks, per (chunk, wall) the chunk's pairs summed in list order (`wall_partial`),
//! then per wall its chunk sums in chunk order (`wall_reduce`): deterministic, equal to
//! the CPU's list-order sum to round-off (5e-16 relative measured with 320 wall pairs);
//! per triangle (`wall_tri_sums`, one invocation each) the force, normal-force and wear
//! work sums over the wall pairs that can put a contact on it and their contacts, in list
//! and contact order: exactly the CPU's sums. Those triangle references (per triangle,
//! the wall pairs with it among their candidates or as the first triangle of a convex
//! edge of one: where `wall_contacts` puts a contact) are counted, prefix-summed, filled
//! and sorted after the upload and each rebuild (`tref_*`, in the pair-list scratch, up
//! to 4 per candidate triangle). At a rebuild, per body its candidate triangles wall by wall
//! (`triangle_pairs`' exact test — the CPU's grid only proposes), counted, prefix-summed,
//! filled, the wall pairs' histories carried over by (body, wall). A wall of fewer than 64
//! triangles has all its triangles tested; a larger one has a uniform grid in its rest
//! frame, built on the host at the upload (`layout::triangle_grid`: each triangle binned
//! into the cells of its rest-frame box). The walls move rigidly, so each body's centre is
//! taken into the rest frame by the step's placement (in the wall table), the cells of its
//! padded reach box are searched, each triangle tested in the first cell it shares with
//! that box only, and the list sorted into triangle order: the brute force's list, bit for
//! bit (`a_fast_turning_drum_keeps_its_grid`: a drum turned 1.5 rad, more than two cells).
//! Measured on lavapipe, 4,096 icosahedra falling in a turning drum of 8,000 triangles,
//! 400 steps with 10 rebuilds: 8.27 and 8.13 s with every triangle tested, 6.95 and 6.84 s
//! with the grid (about 0.13 s less per rebuild; a scratch program, alternately).
//! [`World::take_wall_samples`], the triangle forces, the wear work, depth and peak
//! pressures are then the CPU's. The elastic energy, the onset/break totals and the
//! broken faces are tallied on the device and folded into the world's
//! [`krossa_fracture::BondSet`] at the read-back; core penetrations are counted there too.
//!
//! **Rebuilds.** A step whose Verlet check (or a face broken the step before, or a body
//! leaving the domain: deactivated on the device, as `check_bodies` does) calls for a
//! rebuild latches; the other bodies finish their drift, the rest of the step and any
//! later step of the batch do nothing. The host, which reads the 80-byte control block
//! after every batch of steps (256; after a latch 4, doubling back to 256 while none
//! latches, so that frequent rebuilds do not pay for the no-op rest of a long batch),
//! then runs the device rebuild: cell lists by hash of the
//! CPU's cells (2 r_max + skin); per body its candidates (the CPU's sphere pairs, i < j,
//! less the excluded pairs — binary search in the world's sorted list — and the bonded
//! ones) counted, an exclusive prefix sum (one workgroup; integer sums, exact in any
//! order), the control block read for the total (the pair buffers grown if it does not
//! fit, keeping the list and histories), the candidates filled at their prefix and sorted
//! by j (so the list is `sphere_pairs`' order); each kept where the narrow phase with
//! both radii grown by half the skin finds a contact (the CPU's `rebuild`), compacted by a
//! second prefix sum; each kept pair's histories copied from the same pair in the list
//! before (binary search: both lists are sorted), as `PairHistory::rebuild`; the per-body
//! gather lists (the pairs whose second body it is, sorted, then its first-body range);
//! the new Verlet reference; then the rest of the step. Each is counted in
//! [`crate::Events::rebuilds`], at the CPU's steps.
//!
//! **What it refuses** ([`DemError::Unsupported`], the world left as it was at the call):
//! a core of more than 64 vertices; a body or wall pair with more than 16 feature
//! contacts (the history slots per pair; refused at the step it happens, naming the
//! pair); a
//! Verlet check within 1e-12 of half the skin (where the two acos may round apart); a
//! world whose arrays exceed the adapter's binding size (lavapipe: 128 MiB, 419,430 bodies,
//! 262,144 pairs of history). An adapter with fewer than 26 storage buffers per shader
//! stage is not used ([`DemError::GpuUnavailable`]). So it steps worlds of bonded rocks,
//! free elements and rigid rocks, with contacts and kinematic walls, exactly as the CPU
//! would, or says why it cannot. A list of more than 4,194,240 items (65,535 workgroups
//! of 64, the most every adapter allows in one dimension: a million-body world's pair
//! list has more) is dispatched in rows of 65,535 workgroups, every kernel taking the
//! flat index (`dispatch`; `dispatches_in_rows_change_no_result` cuts every dispatch into
//! rows of 3 and gets bit-identical worlds). Cost to know: the rebuild's prefix sums are one
//! workgroup of 256 (at 10⁶ bodies, 4,000 words per invocation), and a rebuild reads the
//! control block back twice (the candidate totals, then the pair count).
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
//! Contacts (`colliding_bodies_match_the_cpu`, `a_bonded_rock_struck_by_a_free_body_…`,
//! lavapipe): positions within 3e-15 m, velocities 3e-13 m/s, tangential springs 1e-20 m
//! of the CPU over 12,000 steps of oblique impacts, 65 rebuilds, the same pairs, feature
//! keys and contact counts at every sample.
//!
//! Walls (`a_bed_dropped_into_a_box_matches_the_cpu`, lavapipe): eight rocks thrown into a
//! box, 8000 steps, 41 rebuilds: positions within 3e-14 m, velocities 8e-11 m/s, the same
//! body and wall pairs, keys and candidate triangles, wall samples, triangle forces, wear
//! work and peak pressures within 4e-10 relative.
//!
//! **Invariant:** no float atomics: every force is summed per body in the CPU's order
//! (contacts in pair order, wall contacts in wall-pair order, then bonds in face order),
//! and every wall sum per wall in wall-pair and contact order, so no sum depends on the
//! schedule; the pair lists are sorted as the CPU's, whatever order the device found the
//! candidates in.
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

/// The kernels of `step.wgsl` and `contact.wgsl`, in source order (the order naga lists
/// them): dispatched by name through [`kernel`].
const KERNELS: [&str; 30] = [
    "kick_drift",
    "bond_faces",
    "grid_clear",
    "grid_insert",
    "rebuild_finish",
    "contact_pairs",
    "pair_count",
    "scan_counts",
    "pair_fill",
    "pair_near",
    "scan_keep",
    "pair_compact",
    "pairs_commit",
    "adj_clear",
    "adj_count",
    "scan_adj",
    "adj_fill",
    "adj_sort",
    "wall_contacts",
    "gather_sums",
    "wall_reduce",
    "wall_count",
    "wall_scan",
    "wall_fill",
    "wall_commit",
    "tref_clear",
    "tref_count",
    "tref_scan",
    "tref_fill",
    "tref_sort",
];
/// One step's kernels, in dispatch order.
const STEP: [&str; 6] = [
    "kick_drift",
    "contact_pairs",
    "wall_contacts",
    "bond_faces",
    "gather_sums",
    "wall_reduce",
];
/// The step's kernels that only walls need (not dispatched in a world without walls).
const WALL_STEP: [&str; 2] = ["wall_contacts", "wall_reduce"];
/// The chunks the wall-pair list is cut into for the loads (`wall.wgsl`'s `W_CHUNKS`,
/// prepended to it by [`step_shader_source`]).
const W_CHUNKS: usize = 256;
/// The kernels that build the triangle references of the wall pairs (`wall.wgsl`), after
/// the upload and each rebuild.
const TREF: [&str; 5] = [
    "tref_clear",
    "tref_count",
    "tref_scan",
    "tref_fill",
    "tref_sort",
];
/// Storage buffers of the step's bind group (bindings 0..).
const BINDINGS: usize = 26;
/// Bindings of the buffers whose size follows the pair capacity (11..17: the pair list,
/// the one before the last rebuild, the per-pair forces, the histories, the ones before
/// the last rebuild, the rebuild's and the gather's scratch).
const B_PAIRS: usize = 11;
const B_PAIRS_PREV: usize = 12;
const B_HIST: usize = 14;
const B_HIST_PREV: usize = 15;
const B_SCRATCH: usize = 16;
/// Bindings of the walls (`wall.wgsl`): the static topology, the per-batch table of
/// poses, then the buffers whose size follows the wall-pair capacity (the wall pairs,
/// the ones before the last rebuild, the candidate triangles, the histories, the ones
/// before the last rebuild, the per-pair outputs), and the per-wall accumulators.
const B_WTOPO: usize = 17;
const B_WTABLE: usize = 18;
const B_WPAIRS: usize = 19;
const B_WPAIRS_PREV: usize = 20;
const B_WTRIS: usize = 21;
const B_WHIST: usize = 22;
const B_WHIST_PREV: usize = 23;
const B_WACC: usize = 25;
/// Invocations per workgroup of the per-body and per-face kernels.
const WORKGROUP: u32 = 64;
/// Steps recorded per command buffer (a submission each).
const STEPS_PER_SUBMIT: u64 = 256;
/// The largest wall table of one batch (bytes): fewer steps per batch for large walls.
const TABLE_BYTES: usize = 32 << 20;

/// The index of kernel `name` in [`KERNELS`].
fn kernel(name: &str) -> usize {
    KERNELS
        .iter()
        .position(|k| *k == name)
        .unwrap_or_else(|| unreachable!("kernel {name} is in KERNELS"))
}

/// Workgroups of 64 for `n` invocations (at least one).
fn groups(n: usize) -> u32 {
    (n as u32).div_ceil(WORKGROUP).max(1)
}

/// Workgroups per dimension every adapter allows (WebGPU's minimum of
/// `max_compute_workgroups_per_dimension`).
const MAX_GROUPS_X: u32 = 65_535;

/// Dispatches `g` workgroups of the pass's kernel: in one row up to `row` (the backend's
/// [`MAX_GROUPS_X`]), in rows of that many beyond (a million-body world's pair list needs
/// more than 4,194,240 invocations). The kernels take the flat index (`step.wgsl`'s
/// `flat`) and ignore the invocations past their count, as they do in a row's last
/// workgroup.
fn dispatch(pass: &mut wgpu::ComputePass<'_>, g: u32, row: u32) {
    if g <= row {
        pass.dispatch_workgroups(g, 1, 1);
    } else {
        pass.dispatch_workgroups(row, g.div_ceil(row), 1);
    }
}

/// The step shader: the f64 bond law and contact law, then the step, contact and wall
/// kernels.
pub fn step_shader_source() -> String {
    let mut s = krossa_fracture::law_wgsl_f64();
    s.push('\n');
    s.push_str(&krossa_contact::law_wgsl_f64());
    s.push('\n');
    s.push_str(include_str!("step.wgsl"));
    s.push('\n');
    s.push_str(include_str!("contact.wgsl"));
    s.push('\n');
    s.push_str(&format!("const W_CHUNKS: u32 = {W_CHUNKS}u;\n"));
    s.push_str(include_str!("wall.wgsl"));
    s
}

/// An adapter as [`choose_adapter`] sees it.
#[derive(Clone, Debug)]
struct FoundAdapter {
    name: String,
    device_type: wgpu::DeviceType,
    /// Whether it has [`wgpu::Features::SHADER_F64`].
    f64: bool,
}

/// The index of the adapter the backend uses among `found`: of those whose name contains
/// `wanted` (any case; all where `None`) and have 64-bit shader floats, the first of the
/// best kind (discrete, integrated, virtual GPU, CPU, other). The error names what was
/// asked and every adapter found, with its kind and whether it has f64.
fn choose_adapter(found: &[FoundAdapter], wanted: Option<&str>) -> Result<usize, String> {
    let rank = |t: wgpu::DeviceType| match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    let list = || {
        found
            .iter()
            .map(|a| {
                let f64 = if a.f64 { "f64" } else { "no f64" };
                format!("{} ({:?}, {f64})", a.name, a.device_type)
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let wanted = wanted.map(str::trim).filter(|w| !w.is_empty());
    let named =
        |a: &FoundAdapter| wanted.is_none_or(|w| a.name.to_lowercase().contains(&w.to_lowercase()));
    if let Some(w) = wanted
        && !found.iter().any(named)
    {
        return Err(format!(
            "WGPU_ADAPTER_NAME={w:?} names no adapter; adapters: {}",
            list()
        ));
    }
    found
        .iter()
        .enumerate()
        .filter(|(_, a)| a.f64 && named(a))
        .min_by_key(|(_, a)| rank(a.device_type))
        .map(|(k, _)| k)
        .ok_or_else(|| {
            let among = wanted.map_or(String::new(), |w| format!(" named {w:?}"));
            format!(
                "no adapter{among} has 64-bit shader floats (SHADER_F64), which the GPU \
                 backend needs; adapters: {}",
                list()
            )
        })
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

impl GpuAdapterInfo {
    /// Whether the adapter runs on the CPU (lavapipe, llvmpipe, SwiftShader).
    pub fn is_cpu(&self) -> bool {
        self.device_type == "Cpu"
    }
}

/// The GPU backend (wgpu): see the module docs for what it steps on the device and what
/// it refuses. Its [`Backend::phase_times`] count the device rebuilds (host-timed: the
/// rebuild's kernels, its two control-block reads and the rest of that step) as
/// `broad_phase_s` and the rest of the advance (upload, kernels, control polls,
/// read-back) as `integrate_s`; per-kernel times: [`Self::kernel_times`].
pub struct GpuBackend {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: GpuAdapterInfo,
    layout: wgpu::BindGroupLayout,
    pipelines: Vec<wgpu::ComputePipeline>,
    res: Option<Resources>,
    synced: Option<u64>,
    times: PhaseTimes,
    /// At the last read-back: the pairs with a separating-plane witness, and all pairs.
    witnessed: (usize, usize),
    /// Workgroups per row of a dispatch ([`MAX_GROUPS_X`]; smaller in tests).
    row: u32,
}

/// The device buffers of one world revision.
struct Resources {
    n_bodies: usize,
    n_faces: usize,
    /// The buffers by binding (`step.wgsl`'s bindings 0..[`BINDINGS`]).
    buffers: Vec<wgpu::Buffer>,
    bind_group: wgpu::BindGroup,
    /// Pairs the pair-sized buffers hold.
    cap: usize,
    /// Pairs in the device's pair list (the host's copy of `control[C_NPAIRS]`).
    n_pairs: usize,
    /// The bond totals at the upload (the device counts events since).
    totals_at_upload: BondTotals,
    /// Walls of the world, and their triangles.
    n_walls: usize,
    n_tris: usize,
    /// Wall pairs and candidate triangles the wall-pair buffers hold.
    wall_cap: usize,
    tri_cap: usize,
    /// Wall pairs in the device's list (the host's copy of `control[C_NWPAIRS]`).
    n_wpairs: usize,
    /// The steps one wall table holds.
    table_steps: u64,
}

impl Resources {
    fn bodies(&self) -> &wgpu::Buffer {
        &self.buffers[1]
    }
    fn springs(&self) -> &wgpu::Buffer {
        &self.buffers[3]
    }
    fn face_out(&self) -> &wgpu::Buffer {
        &self.buffers[4]
    }
    fn control(&self) -> &wgpu::Buffer {
        &self.buffers[6]
    }
}

/// The control words of the walls (`wall.wgsl`).
const C_NWPAIRS: usize = 12;
const C_NWTRIS: usize = 13;
const C_TABLE_BASE: usize = 14;
const C_NEW_WPAIRS: usize = 15;
const C_NEW_WTRIS: usize = 16;
const C_OVERFLOW_WPAIR: usize = 17;

impl GpuBackend {
    /// A backend on the first adapter with 64-bit shader floats, preferring a discrete,
    /// then an integrated GPU, then any (lavapipe on a machine without a GPU); with
    /// `WGPU_ADAPTER_NAME` set, among the adapters whose name contains it (any case:
    /// `WGPU_ADAPTER_NAME=llvmpipe` picks lavapipe beside a GPU). `WGPU_BACKEND`
    /// (`vulkan`, `metal`, `dx12`, `gl`) limits the backends searched.
    ///
    /// # Errors
    /// [`DemError::GpuUnavailable`] when no adapter exists, none (of those
    /// `WGPU_ADAPTER_NAME` names) has [`wgpu::Features::SHADER_F64`], or the device
    /// cannot be created; the message lists the adapters found;
    /// [`DemError::Gpu`] when the step shader does not build on it.
    pub fn new() -> Result<Self, DemError> {
        pollster::block_on(Self::new_async())
    }

    /// The backend for a test (this workspace's GPU tests share it): `None`, with a
    /// message, where no adapter exists, unless `KROSSA_REQUIRE_GPU=1` (set by `.ci/run`).
    ///
    /// # Panics
    /// Where `KROSSA_REQUIRE_GPU=1` and no adapter exists, saying one must; where the
    /// backend fails on an adapter that exists.
    #[doc(hidden)]
    pub fn for_test() -> Option<Self> {
        match Self::new() {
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
        let found: Vec<FoundAdapter> = adapters
            .iter()
            .map(|a| FoundAdapter {
                name: a.get_info().name,
                device_type: a.get_info().device_type,
                f64: a.features().contains(wgpu::Features::SHADER_F64),
            })
            .collect();
        let wanted = std::env::var("WGPU_ADAPTER_NAME").ok();
        let pick = choose_adapter(&found, wanted.as_deref()).map_err(DemError::GpuUnavailable)?;
        let adapter = adapters.into_iter().nth(pick).ok_or_else(|| {
            DemError::GpuUnavailable("the chosen adapter vanished (internal)".into())
        })?;
        let ai = adapter.get_info();
        let info = GpuAdapterInfo {
            name: ai.name.clone(),
            backend: format!("{:?}", ai.backend).to_lowercase(),
            device_type: format!("{:?}", ai.device_type),
        };
        let have = adapter.limits().max_storage_buffers_per_shader_stage;
        if (have as usize) < BINDINGS {
            return Err(DemError::GpuUnavailable(format!(
                "{}: the GPU backend binds {BINDINGS} storage buffers per compute shader; \
                 the adapter allows {have}",
                info.name
            )));
        }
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
        // Read-only: params, faces, incidence, topo, geo, the pair list and histories
        // before the last rebuild, the walls' topology and table, the wall pairs and
        // histories before the last rebuild.
        let read_only = [
            0,
            2,
            5,
            8,
            9,
            B_PAIRS_PREV,
            B_HIST_PREV,
            B_WTOPO,
            B_WTABLE,
            B_WPAIRS_PREV,
            B_WHIST_PREV,
        ];
        let entries: Vec<wgpu::BindGroupLayoutEntry> = (0..BINDINGS)
            .map(|b| storage(b as u32, read_only.contains(&b)))
            .collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("krossa step"),
            entries: &entries,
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
            witnessed: (0, 0),
            row: MAX_GROUPS_X,
        })
    }

    /// The adapter this backend runs on.
    pub fn adapter(&self) -> &GpuAdapterInfo {
        &self.info
    }

    /// At the end of the last advance: how many pairs of the device's pair list carry a
    /// separating-plane witness (a face plane of one core with every vertex of the other
    /// beyond reach at the pair's last narrow phase: the next step tests that plane alone
    /// and skips the pair while it holds), and how many pairs the list has. A cache: it
    /// never changes a contact.
    pub fn witnessed_pairs(&self) -> (usize, usize) {
        self.witnessed
    }

    /// Dispatches in rows of `groups` workgroups (normally 65,535, the most every adapter
    /// allows per dimension, so that only a list of more than 4,194,240 items is cut into
    /// rows). For tests: a small row sends every kernel through the row path on a small
    /// world.
    #[doc(hidden)]
    pub fn set_dispatch_row(&mut self, groups: u32) {
        self.row = groups.clamp(1, MAX_GROUPS_X);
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
        let wait = |device: &wgpu::Device| {
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map(|_| ())
                .map_err(|e| DemError::Gpu(format!("{e}")))
        };
        // The control block as an advance starts it (nothing latched), the walls at the
        // world's time.
        let bytes = control_block(res, false);
        let mut table = layout::Bytes::default();
        let mut posed = vec![krossa_contact::PosedWall::default(); world.walls.len()];
        layout::wall_table_step(
            world,
            world.state.time_s,
            &world.state.wall_reference,
            &mut posed,
            &mut table,
        );
        self.queue.write_buffer(&res.buffers[B_WTABLE], 0, &table.0);
        let mut out = Vec::with_capacity(STEP.len());
        for name in step_kernels(res, 0) {
            let n = step_groups(res, name);
            self.queue.write_buffer(res.control(), 0, &bytes);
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
                pass.set_pipeline(&self.pipelines[kernel(name)]);
                for _ in 0..dispatches.max(1) {
                    dispatch(&mut pass, n, self.row);
                }
            }
            self.queue.submit([encoder.finish()]);
            wait(&self.device)?;
            out.push((
                name,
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
        if st.verlet_reference.len() != st.bodies.len()
            || st.verlet_reference_rotation.len() != st.bodies.len()
        {
            return Some("a world without a Verlet reference for every body".into());
        }
        if st.bodies.len() >= u32::MAX as usize / 8 {
            return Some(format!(
                "{} bodies: too many for u32 indices",
                st.bodies.len()
            ));
        }
        None
    }

    /// A storage buffer (copyable both ways) of `bytes`, or zeroed `len` bytes; never
    /// empty (an empty array gets 512 zero bytes: no zero-sized bindings).
    fn buffer(&self, label: &str, bytes: Option<&[u8]>, len: usize) -> wgpu::Buffer {
        let usage = wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST;
        match bytes {
            Some(b) if !b.is_empty() => {
                self.device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some(label),
                        contents: b,
                        usage,
                    })
            }
            _ => self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: len.max(512).next_multiple_of(4) as u64,
                usage,
                mapped_at_creation: false,
            }),
        }
    }

    /// Refuses an array larger than one binding of this adapter (lavapipe: 128 MiB;
    /// data-centre GPUs: up to 4 GiB).
    fn check_binding(&self, name: &str, len: usize, per: usize) -> Result<(), DemError> {
        let limits = self.device.limits();
        let cap = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        if len as u64 > cap {
            return Err(DemError::Unsupported(format!(
                "the {name} need {len} bytes in one binding; {} allows {cap} (at most {} of \
                 them on this adapter)",
                self.info.name,
                cap / per.max(1) as u64
            )));
        }
        Ok(())
    }

    /// The pair-sized buffers for `cap` pairs of `n` bodies (pairs and histories given, or
    /// zeroed), the scratch also sized for `walls`' (triangles, candidate-triangle
    /// capacity), checked against the binding limits.
    fn pair_buffers(
        &self,
        n: usize,
        cap: usize,
        walls: (usize, usize),
        contents: Option<(&[u8], &[u8])>,
    ) -> Result<[wgpu::Buffer; 6], DemError> {
        let hist_len = cap * layout::MAX_CONTACTS * layout::HIST_BYTES;
        let scratch_len = 4 * layout::scratch_words(n, cap, walls.0, walls.1);
        for (name, len, per) in [
            (
                "pair histories",
                hist_len,
                layout::MAX_CONTACTS * layout::HIST_BYTES,
            ),
            (
                "pair outputs",
                cap * layout::PAIR_OUT_BYTES,
                layout::PAIR_OUT_BYTES,
            ),
            ("pair-list scratch", scratch_len, 16),
        ] {
            self.check_binding(name, len, per)?;
        }
        let (pairs, hist) = contents.unzip();
        Ok([
            self.buffer("pairs", pairs, cap * layout::PAIR_BYTES),
            self.buffer("pairs before", None, cap * layout::PAIR_BYTES),
            self.buffer("pair out", None, cap * layout::PAIR_OUT_BYTES),
            self.buffer("histories", hist, hist_len),
            self.buffer("histories before", None, hist_len),
            self.buffer("scratch", None, scratch_len),
        ])
    }

    fn bind_group(&self, buffers: &[wgpu::Buffer]) -> wgpu::BindGroup {
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("krossa step"),
            layout: &self.layout,
            entries: &buffers
                .iter()
                .enumerate()
                .map(|(k, buf)| wgpu::BindGroupEntry {
                    binding: k as u32,
                    resource: buf.as_entire_binding(),
                })
                .collect::<Vec<_>>(),
        })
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
        let cores = layout::cores(world).map_err(DemError::Unsupported)?;
        let n_pairs = st.pairs.pairs.len();
        // Room for the current list twice over; a rebuild that finds more candidates grows
        // the buffers (`grow`), so a world without pairs (a bed of bonded rocks) holds no
        // histories: 512 bytes per body before, which refused 390,224 bonded elements on
        // lavapipe (128 MiB per binding) though they have no pair.
        let cap = (2 * n_pairs).max(64);
        let (pairs, hist) = layout::pair_list(&st.pairs, cap).map_err(DemError::Unsupported)?;
        for (name, len, per) in [
            ("bodies", b.len() * layout::BODY_BYTES, layout::BODY_BYTES),
            ("face bonds", faces.len(), layout::FACE_BYTES),
            ("springs", springs.len(), 3 * layout::SPRING_BYTES),
            ("face outputs", face_out.len(), layout::FACE_OUT_BYTES),
            ("posed cores", 32 * cores.posed_vec4s, 32),
            // Per body on average (each element has its own core).
            (
                "core geometries",
                cores.geo.len(),
                cores.geo.len() / b.len().max(1),
            ),
            (
                "core topologies",
                cores.topo.len(),
                cores.topo.len() / b.len().max(1),
            ),
        ] {
            self.check_binding(name, len, per)?;
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let walls = layout::walls(world);
        let n_wpairs = st.wall_pairs.pairs.len();
        let wall_cap = (2 * n_wpairs).max(64);
        let tri_cap = (2 * st.wall_pair_triangles.len()).max(64);
        let wall_lists =
            layout::wall_pair_list(world, wall_cap, tri_cap).map_err(DemError::Unsupported)?;
        let table_steps =
            (TABLE_BYTES / (32 * walls.stride)).clamp(1, STEPS_PER_SUBMIT as usize) as u64;
        let table_len = table_steps as usize * walls.stride * 32;
        self.check_binding("wall table", table_len, 32 * walls.stride)?;
        let params = layout::params(world, n_faces as u32, cores.excluded_at, walls.stride);
        let grid = vec![0u8; 4 * (layout::grid_buckets(b.len()) + b.len())];
        let control = [0u8; 4 * layout::CONTROL_WORDS];
        let mut buffers = vec![
            self.buffer("params", Some(&params), 0),
            self.buffer("bodies", Some(&layout::bodies(world, &omega)), 0),
            self.buffer("faces", Some(&faces), 0),
            self.buffer("springs", Some(&springs), 0),
            self.buffer("face_out", Some(&face_out), 0),
            self.buffer("incidence", Some(&incidence), 0),
            self.buffer("control", Some(&control), 0),
            self.buffer("grid", Some(&grid), 0),
            self.buffer("topo", Some(&cores.topo), 0),
            self.buffer("geo", Some(&cores.geo), 0),
            self.buffer("posed", None, 32 * cores.posed_vec4s),
        ];
        let n_tris: usize = world.walls.iter().map(|w| w.mesh.triangles().len()).sum();
        buffers.extend(self.pair_buffers(
            b.len(),
            cap,
            (n_tris, tri_cap),
            Some((&pairs, &hist)),
        )?);
        buffers.push(self.buffer("wall topo", Some(&walls.topo), 0));
        buffers.push(self.buffer("wall table", None, table_len));
        let [wp, wh, wt] = &wall_lists;
        buffers.extend(self.wall_buffers(wall_cap, tri_cap, Some([wp, wh, wt]))?);
        // The loads' chunk sums after the world's accumulators (`wall_partial`).
        let acc_len = 8 * (walls.acc_words + 6 * W_CHUNKS * world.walls.len());
        buffers.push(self.buffer("wall acc", None, acc_len));
        let bind_group = self.bind_group(&buffers);
        for (kind, scope) in [("validation", validation), ("out of memory", scope)] {
            if let Some(e) = pollster::block_on(scope.pop()) {
                return Err(DemError::Gpu(format!(
                    "{}: uploading the world ({kind}): {e}",
                    self.info.name
                )));
            }
        }
        let res = Resources {
            n_bodies: b.len(),
            n_faces,
            buffers,
            bind_group,
            cap,
            n_pairs,
            totals_at_upload: st.bonds.as_ref().map(|s| s.totals()).unwrap_or_default(),
            n_walls: world.walls.len(),
            n_tris,
            wall_cap,
            tri_cap,
            n_wpairs,
            table_steps,
        };
        // The gather lists of the uploaded pair list.
        self.queue
            .write_buffer(res.control(), 0, &control_block(&res, false));
        self.record(&res, |pass, pipes| {
            let n = res.n_bodies;
            for (name, g) in [
                ("adj_clear", groups(n + 1)),
                ("adj_count", groups(n_pairs)),
                ("scan_adj", 1),
                ("adj_fill", groups(n_pairs)),
                ("adj_sort", groups(n)),
            ] {
                pass.set_pipeline(&pipes[kernel(name)]);
                dispatch(pass, g, self.row);
            }
            record_trefs(pass, pipes, &res, self.row);
        });
        self.res = Some(res);
        self.synced = Some(world.revision());
        Ok(())
    }

    /// Grows the pair-sized buffers of `res` to hold `need` pairs, keeping the pair list
    /// and its histories (the rebuild's scratch is rebuilt by the caller).
    fn grow(&self, res: &mut Resources, need: usize) -> Result<(), DemError> {
        let cap = need.max(2 * res.cap);
        let fresh = self.pair_buffers(res.n_bodies, cap, (res.n_tris, res.tri_cap), None)?;
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("grow"),
            });
        for (binding, len) in [
            (B_PAIRS, res.cap * layout::PAIR_BYTES),
            (B_HIST, res.cap * layout::MAX_CONTACTS * layout::HIST_BYTES),
        ] {
            let dst = &fresh[binding - B_PAIRS];
            encoder.copy_buffer_to_buffer(&res.buffers[binding], 0, dst, 0, len as u64);
        }
        self.queue.submit([encoder.finish()]);
        for (k, buf) in fresh.into_iter().enumerate() {
            res.buffers[B_PAIRS + k] = buf;
        }
        res.bind_group = self.bind_group(&res.buffers);
        res.cap = cap;
        let cap_word = u32::try_from(cap)
            .map_err(|_| DemError::Unsupported(format!("{cap} candidate pairs")))?;
        self.queue
            .write_buffer(res.control(), 4 * 9, &cap_word.to_le_bytes());
        Ok(())
    }

    /// The wall-pair-sized buffers (`wall.wgsl`'s bindings 19..25) for `cap` wall pairs
    /// and `tri_cap` candidate triangles (pairs, histories and triangles given, or
    /// zeroed), checked against the binding limits.
    fn wall_buffers(
        &self,
        cap: usize,
        tri_cap: usize,
        contents: Option<[&[u8]; 3]>,
    ) -> Result<[wgpu::Buffer; 6], DemError> {
        let hist_len = cap * layout::MAX_CONTACTS * layout::HIST_BYTES;
        let out_len = cap * layout::WOUT_VEC4S * 32;
        for (name, len, per) in [
            ("wall-pair histories", hist_len, hist_len / cap.max(1)),
            ("wall-pair outputs", out_len, layout::WOUT_VEC4S * 32),
            ("wall candidate triangles", 4 * tri_cap, 4),
        ] {
            self.check_binding(name, len, per)?;
        }
        let [p, h, t] = contents.map_or([None; 3], |c| c.map(Some));
        Ok([
            self.buffer("wall pairs", p, cap * layout::PAIR_BYTES),
            self.buffer("wall pairs before", None, cap * layout::PAIR_BYTES),
            self.buffer("wall triangles", t, 4 * tri_cap),
            self.buffer("wall histories", h, hist_len),
            self.buffer("wall histories before", None, hist_len),
            self.buffer("wall out", None, out_len),
        ])
    }

    /// Grows the wall-pair-sized buffers of `res` to hold `pairs` wall pairs and `tris`
    /// candidate triangles, keeping the wall-pair list and its histories (the scratch,
    /// where the candidate triangles grow, is rebuilt by the caller).
    fn grow_walls(&self, res: &mut Resources, pairs: usize, tris: usize) -> Result<(), DemError> {
        let grown = |need: usize, have: usize| {
            if need > have {
                need.max(2 * have)
            } else {
                have
            }
        };
        let (cap, tri_cap) = (grown(pairs, res.wall_cap), grown(tris, res.tri_cap));
        let fresh = self.wall_buffers(cap, tri_cap, None)?;
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("grow walls"),
            });
        for (binding, len) in [
            (B_WPAIRS, res.wall_cap * layout::PAIR_BYTES),
            (
                B_WHIST,
                res.wall_cap * layout::MAX_CONTACTS * layout::HIST_BYTES,
            ),
        ] {
            let dst = &fresh[binding - B_WPAIRS];
            encoder.copy_buffer_to_buffer(&res.buffers[binding], 0, dst, 0, len as u64);
        }
        self.queue.submit([encoder.finish()]);
        for (k, buf) in fresh.into_iter().enumerate() {
            res.buffers[B_WPAIRS + k] = buf;
        }
        if tri_cap != res.tri_cap {
            // The scratch holds the triangle references (up to 4 per candidate triangle);
            // the caller recounts into the fresh one.
            let words = layout::scratch_words(res.n_bodies, res.cap, res.n_tris, tri_cap);
            self.check_binding("pair-list scratch", 4 * words, 16)?;
            res.buffers[B_SCRATCH] = self.buffer("scratch", None, 4 * words);
        }
        res.bind_group = self.bind_group(&res.buffers);
        res.wall_cap = cap;
        res.tri_cap = tri_cap;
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

    /// Records one compute pass (the step's bind group set) and submits it, after
    /// copying whole buffers `copies` (binding to binding).
    fn record_after(
        &self,
        res: &Resources,
        copies: &[(usize, usize)],
        f: impl FnOnce(&mut wgpu::ComputePass<'_>, &[wgpu::ComputePipeline]),
    ) {
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("steps"),
            });
        for &(src, dst) in copies {
            let size = res.buffers[src].size();
            encoder.copy_buffer_to_buffer(&res.buffers[src], 0, &res.buffers[dst], 0, size);
        }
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

    /// [`Self::record_after`] without copies.
    fn record(
        &self,
        res: &Resources,
        f: impl FnOnce(&mut wgpu::ComputePass<'_>, &[wgpu::ComputePipeline]),
    ) {
        self.record_after(res, &[], f);
    }

    /// The control block's words read back.
    fn control_words(&self, res: &Resources) -> Result<[u32; layout::CONTROL_WORDS], DemError> {
        let c = self.download(&[res.control()])?;
        let r = layout::Reader(&c[0]);
        Ok(std::array::from_fn(|k| r.u32(4 * k)))
    }

    /// The device's rebuild, after a step latched for one: the candidate pairs and the
    /// wall pairs with their candidate triangles (counted, the buffers grown if they do
    /// not fit, filled in the CPU's order), body pairs kept where the dilated cores are
    /// within the skin, the histories carried over by pair, the gather lists, the new
    /// Verlet reference; then the rest of the step.
    fn rebuild(&mut self) -> Result<(), DemError> {
        let mut res = self.res.take().ok_or_else(|| {
            DemError::Unsupported("GPU backend: no device state (internal)".into())
        })?;
        let n = res.n_bodies;
        let out = (|| {
            let candidates = loop {
                self.record(&res, |pass, pipes| {
                    for (name, g) in [
                        ("grid_clear", groups(layout::grid_buckets(n))),
                        ("grid_insert", groups(n)),
                        ("pair_count", groups(n)),
                        ("scan_counts", 1),
                        ("wall_count", groups(n)),
                        ("wall_scan", 1),
                    ] {
                        pass.set_pipeline(&pipes[kernel(name)]);
                        dispatch(pass, g, self.row);
                    }
                });
                let c = self.control_words(&res)?;
                let candidates = c[7] as usize;
                let (wall_pairs, wall_tris) = (c[C_NEW_WPAIRS] as usize, c[C_NEW_WTRIS] as usize);
                if candidates > res.cap {
                    self.grow(&mut res, candidates)?;
                } else if wall_pairs > res.wall_cap || wall_tris > res.tri_cap {
                    self.grow_walls(&mut res, wall_pairs, wall_tris)?;
                } else {
                    res.n_wpairs = wall_pairs;
                    break candidates;
                }
            };
            let copies = [
                (B_PAIRS, B_PAIRS_PREV),
                (B_HIST, B_HIST_PREV),
                (B_WPAIRS, B_WPAIRS_PREV),
                (B_WHIST, B_WHIST_PREV),
            ];
            self.record_after(&res, &copies, |pass, pipes| {
                let gc = groups(candidates);
                for (name, g) in [
                    ("pair_fill", groups(n)),
                    ("pair_near", gc),
                    ("scan_keep", 1),
                    ("pair_compact", gc),
                    ("pairs_commit", 1),
                    ("adj_clear", groups(n + 1)),
                    ("adj_count", gc),
                    ("scan_adj", 1),
                    ("adj_fill", gc),
                    ("adj_sort", groups(n)),
                    ("wall_fill", groups(n)),
                    ("wall_commit", 1),
                    ("rebuild_finish", groups(n)),
                ] {
                    pass.set_pipeline(&pipes[kernel(name)]);
                    dispatch(pass, g, self.row);
                }
                record_trefs(pass, pipes, &res, self.row);
                // The rest of the step (its drift and pose are done).
                for name in step_kernels(&res, 1) {
                    let g = if name == "contact_pairs" {
                        gc
                    } else {
                        step_groups(&res, name)
                    };
                    pass.set_pipeline(&pipes[kernel(name)]);
                    dispatch(pass, g, self.row);
                }
            });
            res.n_pairs = self.control_words(&res)?[8] as usize;
            Ok(())
        })();
        self.res = Some(res);
        out
    }

    /// Runs `steps` steps on the device and folds the result into `world`.
    fn run(&mut self, world: &mut World, steps: u64) -> Result<(), DemError> {
        {
            let res = self.res.as_ref().ok_or_else(|| {
                DemError::Unsupported("GPU backend: no device state (internal)".into())
            })?;
            self.queue.write_buffer(
                res.control(),
                0,
                &control_block(res, world.state.rebuild_pending),
            );
            if res.n_walls > 0 {
                // The sample sums and wear are the world's (a sample taken since the
                // last advance reset them there).
                self.queue
                    .write_buffer(&res.buffers[B_WACC], 0, &layout::wall_acc(world));
            }
        }
        let step0 = world.state.step;
        let dt = world.config.time_step_s;
        let mut rebuilds = 0u64;
        // The walls' vertices at the last rebuild (the wall term of the Verlet check),
        // and the walls posed by the host for each step's table entry.
        let mut wall_reference = world.state.wall_reference.clone();
        let mut posed = vec![krossa_contact::PosedWall::default(); world.walls.len()];
        // Steps per batch: a latched step makes the rest of its batch no-ops that still
        // cost their dispatches, so after a latch the batches start short and double back
        // to STEPS_PER_SUBMIT while none latches (rebuilds every few steps, as while a
        // disc breaks up, stay cheap). The results do not depend on it.
        let mut span = STEPS_PER_SUBMIT;
        // Steps in batches; after each, the control block alone is read: a latched step is
        // either a rebuild (the device does it, finishes the step and goes on) or a
        // refusal.
        loop {
            let res = self.res.as_ref().ok_or_else(|| {
                DemError::Unsupported("GPU backend: no device state (internal)".into())
            })?;
            let done = u64::from(self.control_words(res)?[0]);
            let left = steps - done.min(steps);
            if left == 0 {
                break;
            }
            // The walls at each step of the batch, posed by the CPU's code.
            let batch = left.min(span).min(res.table_steps);
            let mut table = layout::Bytes::default();
            for k in 0..batch {
                let t = dt * (step0 + done + k + 1) as f64;
                layout::wall_table_step(world, t, &wall_reference, &mut posed, &mut table);
            }
            self.queue.write_buffer(&res.buffers[B_WTABLE], 0, &table.0);
            self.queue.write_buffer(
                res.control(),
                4 * C_TABLE_BASE as u64,
                &(done as u32).to_le_bytes(),
            );
            self.record(res, |pass, pipes| {
                for _ in 0..batch {
                    for name in step_kernels(res, 0) {
                        pass.set_pipeline(&pipes[kernel(name)]);
                        dispatch(pass, step_groups(res, name), self.row);
                    }
                }
            });
            let c = self.control_words(res)?;
            let (latch_step, why, bad) = (c[1], c[2], c[4]);
            if latch_step == layout::NONE {
                span = (2 * span).min(STEPS_PER_SUBMIT);
                continue;
            }
            span = 4;
            let at = step0 + u64::from(latch_step) + 1;
            if why & 4 != 0 {
                return Err(DemError::NonFinite {
                    body: bad as usize,
                    step: at,
                });
            }
            if why & 32 != 0 {
                return Err(DemError::Unsupported(format!(
                    "step {at}: body pair {} has more than {} feature contacts, more than \
                     the GPU backend keeps per pair; the world is left at step {step0}",
                    c[11],
                    layout::MAX_CONTACTS
                )));
            }
            if why & 64 != 0 {
                return Err(DemError::Unsupported(format!(
                    "step {at}: wall pair {} has more than {} contacts, more than the GPU \
                     backend keeps per pair; the world is left at step {step0}",
                    c[C_OVERFLOW_WPAIR],
                    layout::MAX_CONTACTS
                )));
            }
            if why & 16 == 0 {
                let t_rebuild = std::time::Instant::now();
                self.rebuild()?;
                self.times.broad_phase_s += t_rebuild.elapsed().as_secs_f64();
                rebuilds += 1;
                // The rebuild's wall reference: the walls at the rebuilt step.
                let t = dt * at as f64;
                for ((wall, p), r) in world.walls.iter().zip(&mut posed).zip(&mut wall_reference) {
                    wall.pose_at(t, p);
                    r.clone_from(&p.vertices);
                }
                continue;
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
            reasons.push("the Verlet check is within round-off of half the skin");
            return Err(DemError::Unsupported(format!(
                "step {at} needs the CPU ({}), which the GPU backend does not do yet; the \
                 world is left at step {step0}",
                reasons.join("; ")
            )));
        }
        let res = self.res.as_ref().ok_or_else(|| {
            DemError::Unsupported("GPU backend: no device state (internal)".into())
        })?;
        let bufs = [
            res.control(),
            res.bodies(),
            res.springs(),
            res.face_out(),
            &res.buffers[B_PAIRS],
            &res.buffers[B_HIST],
            &res.buffers[B_WPAIRS],
            &res.buffers[B_WHIST],
            &res.buffers[B_WTRIS],
            &res.buffers[B_WACC],
        ];
        let down = self.download(&bufs)?;
        let r = layout::Reader(&down[0]);
        let (done, pending, left) = (r.u32(0), r.u32(12) != 0, r.u32(24));
        let (n_pairs, penetrations) = (r.u32(32) as usize, r.u32(40));
        let n_wpairs = r.u32(4 * C_NWPAIRS) as usize;
        if u64::from(done) != steps
            || n_pairs > res.cap
            || n_wpairs > res.wall_cap
            || r.u32(4 * C_NWTRIS) as usize > res.tri_cap
        {
            return Err(DemError::Unsupported(format!(
                "GPU backend: {done} of {steps} steps ran, {n_pairs} pairs (internal)"
            )));
        }
        let pairs = layout::read_pairs(&down[4], &down[5], n_pairs);
        self.witnessed = (layout::witnessed_pairs(&down[4], n_pairs), n_pairs);
        // Fold the result into the world (nothing above changed it).
        let n_faces = res.n_faces;
        let mut bond_update = None;
        if let Some(bonds) = world.state.bonds.as_ref() {
            let springs = layout::read_springs(&down[2], n_faces);
            let records = layout::read_face_out(&down[3], n_faces);
            let mut totals = res.totals_at_upload;
            let mut broke: Vec<(u32, u32)> = Vec::new();
            let mut released: Vec<u32> = Vec::new();
            let mut energy = 0.0;
            for (f, rec) in records.iter().enumerate() {
                if rec.released && !bonds.is_face_released(f) {
                    released.push(f as u32);
                }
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
            // The onset and break counts run from the upload; the broken faces are this
            // advance's only (earlier ones were marked broken-before), so they add to the
            // world's count, not the upload's.
            totals.broken_faces = bonds.totals().broken_faces + broke.len() as u64;
            let broken: Vec<u32> = broke.iter().map(|&(_, f)| f).collect();
            // On the device these faces are now broken before the next advance (whose
            // step numbers start again at 0).
            for &f in &broken {
                let at = f as u64 * layout::FACE_OUT_BYTES as u64 + 144;
                self.queue
                    .write_buffer(res.face_out(), at, &layout::BROKE_BEFORE.to_le_bytes());
            }
            let mut next = bonds.clone();
            next.apply_evaluated_state(springs, &broken, &released, totals)?;
            bond_update = Some((next, broken, energy));
        }
        layout::read_bodies(world, &down[1]);
        if res.n_walls > 0 {
            layout::read_wall_pairs(world, [&down[6], &down[7], &down[8]], n_wpairs);
            layout::read_wall_acc(world, &down[9]);
        }
        let st = &mut world.state;
        st.wall_reference = wall_reference;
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
        st.events.core_penetrations += u64::from(penetrations);
        st.pairs = pairs;
        Ok(())
    }
}

/// The control block as an advance starts it: nothing latched, the pair count and
/// capacity, `pending` the world's pending rebuild.
fn control_block(res: &Resources, pending: bool) -> Vec<u8> {
    let mut control = [0u32; layout::CONTROL_WORDS];
    control[1] = layout::NONE;
    control[3] = u32::from(pending);
    control[4] = layout::NONE;
    control[8] = res.n_pairs as u32;
    control[9] = res.cap as u32;
    control[11] = layout::NONE;
    control[C_NWPAIRS] = res.n_wpairs as u32;
    control[C_OVERFLOW_WPAIR] = layout::NONE;
    control.iter().flat_map(|w| w.to_le_bytes()).collect()
}

/// Records the build of the wall pairs' triangle references (`wall.wgsl`'s `tref_*`) for
/// the `res.n_wpairs` wall pairs on the device; nothing in a world without walls.
fn record_trefs(
    pass: &mut wgpu::ComputePass<'_>,
    pipes: &[wgpu::ComputePipeline],
    res: &Resources,
    row: u32,
) {
    if res.n_walls == 0 {
        return;
    }
    for name in TREF {
        let g = match name {
            "tref_clear" => groups(res.n_tris + 1),
            "tref_count" | "tref_fill" => groups(res.n_wpairs),
            "tref_scan" => 1,
            _ => groups(res.n_tris),
        };
        pass.set_pipeline(&pipes[kernel(name)]);
        dispatch(pass, g, row);
    }
}

/// The step's kernels in dispatch order, from `from` on (the wall kernels only where the
/// world has walls).
fn step_kernels(res: &Resources, from: usize) -> impl Iterator<Item = &'static str> + '_ {
    STEP[from..]
        .iter()
        .copied()
        .filter(|k| res.n_walls > 0 || !WALL_STEP.contains(k))
}

/// Workgroups of step kernel `name`.
fn step_groups(res: &Resources, name: &str) -> u32 {
    match name {
        "bond_faces" => groups(res.n_faces),
        "contact_pairs" => groups(res.n_pairs),
        "wall_contacts" => groups(res.n_wpairs),
        // The bodies, the (chunk, wall) load sums, the triangles and the step's close.
        "gather_sums" => groups(res.n_bodies + W_CHUNKS * res.n_walls + res.n_tris + 1),
        "wall_reduce" => groups(res.n_walls),
        _ => groups(res.n_bodies),
    }
}

impl Backend for GpuBackend {
    fn name(&self) -> &str {
        "gpu"
    }

    fn describe(&self) -> String {
        let a = &self.info;
        format!("gpu on {} ({}, {})", a.name, a.backend, a.device_type)
    }

    fn warning(&self) -> Option<String> {
        // Measured 2026-12-17, `krossa bench`, 2 cores, CPU backend (2 threads) against
        // lavapipe, element-steps/s: tetrahedra bed 1.10e6 / 7.2e4, icosahedra bed
        // 1.37e6 / 1.16e5, rock bed 2.48e6 / 5.5e5, bonded pairs 5.18e6 / 2.0e6.
        self.info.is_cpu().then(|| {
            format!(
                "the GPU backend runs on {}, a CPU adapter (no GPU found): its results are \
                 the CPU backend's, but it is slower (2 to 15 times on this project's \
                 benchmark beds with lavapipe on 2 cores); --backend cpu is faster here",
                self.info.name
            )
        })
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
        let broad0 = self.times.broad_phase_s;
        self.sync(world)?;
        // Until the steps succeed, the device state is not trusted.
        self.synced = None;
        self.run(world, steps)?;
        self.synced = Some(world.mark_changed());
        // The rebuilds (timed as they ran) are `broad_phase_s`; the rest of the advance is
        // `integrate_s`.
        self.times.integrate_s += t0.elapsed().as_secs_f64() - (self.times.broad_phase_s - broad0);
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
    use super::{FoundAdapter, choose_adapter};

    #[test]
    fn the_adapter_is_the_best_kind_with_f64_or_the_one_named() {
        let a = |name: &str, device_type, f64| FoundAdapter {
            name: name.into(),
            device_type,
            f64,
        };
        use wgpu::DeviceType::{Cpu, DiscreteGpu, IntegratedGpu};
        let found = [
            a("llvmpipe (LLVM 15.0.6, 256 bits)", Cpu, true),
            a("Intel(R) UHD Graphics 770", IntegratedGpu, false),
            a("NVIDIA H100 80GB HBM3", DiscreteGpu, true),
            a("NVIDIA H100 80GB HBM3", DiscreteGpu, true),
        ];
        assert_eq!(choose_adapter(&found, None), Ok(2));
        assert_eq!(choose_adapter(&found, Some("")), Ok(2));
        assert_eq!(choose_adapter(&found, Some("LLVMpipe")), Ok(0));
        assert_eq!(choose_adapter(&found, Some("h100")), Ok(2));
        let e = choose_adapter(&found, Some("intel")).unwrap_err();
        assert!(e.contains("no adapter named \"intel\" has 64-bit"), "{e}");
        assert!(
            e.contains("Intel(R) UHD Graphics 770 (IntegratedGpu, no f64)"),
            "{e}"
        );
        let e = choose_adapter(&found, Some("radeon")).unwrap_err();
        assert!(
            e.starts_with("WGPU_ADAPTER_NAME=\"radeon\" names no adapter"),
            "{e}"
        );
        assert!(
            e.contains("llvmpipe (LLVM 15.0.6, 256 bits) (Cpu, f64)"),
            "{e}"
        );
        let e = choose_adapter(&found[1..2], None).unwrap_err();
        assert!(e.starts_with("no adapter has 64-bit"), "{e}");
    }

    /// CPU-only: the step shader (the f64 bond and contact laws + `step.wgsl` +
    /// `contact.wgsl`) parses and validates with naga, has the entry points the backend
    /// dispatches, and every struct has the size `layout.rs` packs.
    #[test]
    fn shader_validates_and_matches_layouts() {
        let src = super::step_shader_source();
        let shader = validated(&src, naga::valid::Capabilities::FLOAT64, "step shader");
        assert_eq!(shader.struct_size("Params"), layout::PARAMS_BYTES);
        assert_eq!(shader.struct_size("Body"), layout::BODY_BYTES);
        assert_eq!(shader.struct_size("Face"), layout::FACE_BYTES);
        assert_eq!(shader.struct_size("SpringState"), layout::SPRING_BYTES);
        assert_eq!(shader.struct_size("FaceOut"), layout::FACE_OUT_BYTES);
        assert_eq!(shader.struct_size("PairOut"), layout::PAIR_OUT_BYTES);
        assert_eq!(shader.struct_size("Hist"), layout::HIST_BYTES);
        let entries: Vec<&str> = shader
            .module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        assert_eq!(entries, super::KERNELS);
    }
}
