//! krossa-dem: the DEM engine for dilated polyhedra — world state, integrator, kinematic
//! walls, the CPU backend, VTK/CSV output and checkpoints.
//!
//! The seam: a [`World`] holds the settings, the walls and the state a checkpoint needs
//! ([`WorldState`]); a [`Backend`] steps it, and [`Backend::advance`] is the only way a
//! world is stepped (the run driver, validation, the CLI, benches and tests alike). What
//! a backend derives to take a step (posed walls and cores, per-body gather lists,
//! narrow-phase pair caches, chunk outputs, scratch, the angular velocities, phase
//! timers) is the backend's: [`CpuBackend`], the reference, owns it in its `cpu` module
//! and re-derives it whenever the world was changed outside its steps or is another
//! world. The GPU backend (`GpuBackend`, wgpu, default feature `gpu`) keeps its copy of the
//! state on the device and runs the whole step there (integration, contacts with bodies
//! and walls, bond law, wear, rebuilds), matching the CPU to round-off; it refuses with
//! [`DemError::Unsupported`] only what exceeds its fixed sizes (cores over 64 vertices,
//! pairs over 16 feature contacts, the adapter's binding limits); [`BackendKind`] picks
//! one by name.
//!
//! Each element and each rigid rock is a rigid body (centre of mass x, velocity v,
//! orientation q, body-frame angular momentum L_b, principal inertia I) whose core is a
//! [`krossa_contact::ConvexShape`] dilated by r. One step (velocity Verlet):
//!
//! 1. half kick v += (F/m + g) dt/2, L_b += Rᵀ τ dt/2;
//! 2. drift x += v dt and the free rotation by the symplectic splitting x·y·z·y·x of
//!    Dullweber-Leimkuhler-McLachlan (world angular momentum conserved exactly);
//! 3. walls move to t + dt; NaN guard; bodies outside the domain are deactivated and
//!    counted; the candidate list is rebuilt when some core point (|Δx| + θρ for a body
//!    turned by θ, core radius ρ) plus some wall vertex moved more than half the Verlet
//!    skin since the last rebuild. A rebuild takes the cell-grid sphere pairs and keeps
//!    those whose dilated cores are within the skin (the narrow phase with radii grown by
//!    half the skin), so each step only visits near pairs;
//! 4. every core is posed in the world frame once ([`krossa_contact::PosedCores`], parallel
//!    over chunks of bodies, in the backend); contact forces from `krossa-contact` (parallel over fixed
//!    chunks of pairs, gathered per body in pair order), then the
//!    face-bond forces of `krossa-fracture` ([`World::add_bonded_rock`]): bonded element
//!    pairs have no contact; a pair whose face bond broke enters the contact pair list at
//!    the next step after its face is released (open, so the Hertz overlap starts from
//!    zero, or moved too far for its springs; until then its broken springs push, see
//!    `krossa_fracture`'s *Closed cracks*);
//! 5. half kick with the new forces.
//!
//! Wear: each step, every body-wall feature contact adds F_n |v_slip| dt to the
//! Archard wear work of its triangle (F_n the normal component of its force, v_slip the
//! tangential velocity of the wall surface relative to the body's, v + ω × (x − c), at
//! the contact point); the depth is (k_w/H) W / A with the wall's
//! [`Wall::wear_coefficient_per_pa`], and each sample interval closed by
//! [`World::take_wall_samples`] raises the triangle's peak pressure to its mean normal
//! force / area if larger ([`World::wall_wear`], [`World::wear_depth_m`], [`WallWear`]).
//!
//! Frames: [`bodies_vtu`] and [`wall_vtu`] write VTK unstructured grids, binary (raw
//! appended) by default or ASCII ([`VtuEncoding`]); tetrahedral cores are `VTK_TETRA`
//! cells, other cores `VTK_POLYHEDRON`. The bodies carry `rock_id` ([`World::rock_ids`]:
//! the rock an element belongs to, recorded per bonded rock in [`RockRecord`]),
//! `fragment_id` ([`World::fragment_ids`]) and `damage` ([`World::element_damage`]),
//! computed when a frame is written, never in the step.
//!
//! Stable step: dt_c = 0.17 √(m_min/k_max) ([`World::stable_time_step`]); a larger
//! dt is reported by [`World::time_step_warning`], above 2 dt_c the world refuses to run
//! unless [`DemConfig::allow_unstable_time_step`].
//!
//! **Invariant:** the CPU backend's results are bit-identical for any thread count: work
//! is cut into fixed chunks, and each body sums its pairs' forces in pair order (per-body
//! gather lists rebuilt with the pair list), so the sums are the same in any schedule.
//!
//! Runs: [`RunDriver`] steps a world along a [`Schedule`] (samples every 1/f_s, frames,
//! checkpoints, the end) through a [`Backend`] and hands each event to a [`RunSink`]
//! (`krossa run`'s run directory, a crusher's records); it never prints. Checkpoints are
//! binary ([`CheckpointHeader`]: magic, format version, the scenario's
//! [`Scenario::content_hash`], step, time, checksum; then MessagePack with each distinct
//! core once).
//!
//! **Invariant:** a checkpoint holds the whole dynamic state (including contact histories,
//! the pair lists and their Verlet reference, the sample sums and the wear record) and no
//! derived data (cores once each as the input they are rebuilt from, referred to by
//! index; none of a backend's posed cores, gather lists, caches or scratch), so
//! restore → continue is bit-identical to the uninterrupted run; reading one never panics.
//!
//! **Invariant:** a world is stepped only by [`Backend::advance`]; changes between calls
//! (adding, breaking, removing bodies; [`World::set_velocity`]; a restore) are settled in
//! the world's state before the call returns (new bodies' pair lists and forces by the CPU
//! reference code), so any backend can take the world from there.
//!
//! **Invariant:** the driver's events depend only on the schedule and the step: a run
//! resumed from any of its checkpoints continues the uninterrupted run's samples, frames
//! and checkpoints.
//!
//! **Invariant:** the wear record is cumulative over the run (frames never reset it),
//! checkpointed, and accumulated in the same pair-order reduction as the wall forces, so
//! it is bit-identical for any thread count and across a restart.
//!
//! **Invariant:** `dem` schedules the contact laws; it never re-implements them.
//!
//! **Invariant:** no silent NaN run: non-finite state is an error, bodies leaving the
//! domain and interpenetrating cores are counted in [`Events`].

mod backend;
mod body;
mod checkpoint;
mod cpu;
mod driver;
#[cfg(feature = "gpu")]
mod gpu;
mod integrate;
mod output;
mod rocks;
mod scenario;
pub mod scenes;
mod wall;
mod world;

pub use backend::{Backend, BackendKind, PhaseTimes};
pub use body::BodyInit;
pub use checkpoint::{
    CHECKPOINT_FORMAT_VERSION, CHECKPOINT_HEADER_LEN, CHECKPOINT_MAGIC, CheckpointHeader, fnv1a64,
};
pub use cpu::CpuBackend;
pub use driver::{RunDriver, RunOutcome, RunReport, RunSink, Schedule};
#[cfg(feature = "gpu")]
pub use gpu::{GpuAdapterInfo, GpuBackend, step_shader_source};
pub use integrate::{angular_velocity, free_rotation, kick, rotational_energy};
pub use output::{VtuEncoding, WallSeries, bodies_vtu, pvd_collection, wall_vtu};
pub use scenario::{
    FeedSpec, MAX_DRUM_SEGMENTS, MAX_SCENARIO_BODIES, MAX_SCENARIO_THREADS, OutputSpec, Scenario,
    ShapeKind, WallSpec, build_world, feed_bodies, generated_rock_body, random_rotation, rock_body,
};
pub use wall::{Wall, WallMotion, WallPlacement, WallWear};
pub use world::{Bodies, DemConfig, Events, RockRecord, WallLoad, World, WorldState};

/// Errors of the DEM engine.
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    /// A contact-layer error (shape, wall mesh, law parameter).
    #[error(transparent)]
    Contact(#[from] krossa_contact::ContactError),
    /// A bond-layer error (bond material, bonded rock set-up).
    #[error(transparent)]
    Fracture(#[from] krossa_fracture::FractureError),
    /// A geometry-layer error (mass properties, dilation).
    #[error(transparent)]
    Geometry(#[from] krossa_geometry::GeometryError),
    /// A body's initial data are invalid.
    #[error("body {body}: {reason}")]
    InvalidBody {
        /// Index the body would have had.
        body: usize,
        /// What is wrong.
        reason: String,
    },
    /// A setting is invalid.
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// The time step exceeds twice the stable estimate.
    #[error(
        "time step {time_step_s:e} s exceeds twice the stable estimate {stable_s:e} s \
         (set allow_unstable_time_step to run anyway)"
    )]
    TimeStepTooLarge {
        /// The requested step (s).
        time_step_s: f64,
        /// The stable estimate dt_c (s).
        stable_s: f64,
    },
    /// Bodies overlap beyond the tolerance when added.
    #[error(
        "body {a} overlaps {} by {overlap_m:e} m (tolerance {tolerance_m:e} m)",
        b.map_or("a wall".to_string(), |b| format!("body {b}"))
    )]
    InitialOverlap {
        /// First body.
        a: usize,
        /// Second body (`None`: a wall).
        b: Option<usize>,
        /// The overlap (m).
        overlap_m: f64,
        /// The tolerance (m).
        tolerance_m: f64,
    },
    /// A body's state became non-finite (NaN or infinite).
    #[error("body {body} has a non-finite state at step {step}")]
    NonFinite {
        /// The body.
        body: usize,
        /// The step at which it was found.
        step: u64,
    },
    /// A checkpoint could not be written, or its decoded state does not fit this world.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A checkpoint file is short, corrupt or not a checkpoint: what was expected at
    /// which byte.
    #[error("checkpoint byte {offset}: expected {expected}")]
    CheckpointFormat {
        /// Byte offset in the file.
        offset: u64,
        /// What was expected there.
        expected: String,
    },
    /// A checkpoint of a format version this build does not read.
    #[error(
        "checkpoint format version {found}; this build reads version {supported} \
         (written by {} krossa)",
        if *found > *supported { "a newer" } else { "another" }
    )]
    CheckpointVersion {
        /// The file's version.
        found: u32,
        /// The version this build reads.
        supported: u32,
    },
    /// A checkpoint written by a run of another scenario.
    #[error(
        "the checkpoint was written by a run of another scenario (its scenario hash is \
         {found:016x}, this scenario's is {expected:016x}); resume with the scenario \
         file the run started from"
    )]
    CheckpointScenario {
        /// The hash in the checkpoint.
        found: u64,
        /// The hash of the scenario of this world.
        expected: u64,
    },
    /// A scenario file is invalid.
    #[error("scenario: {0}")]
    Scenario(String),
    /// No GPU to run on: no adapter, none with the features the GPU backend needs, or its
    /// device or shader could not be created (the sentence says which, naming the adapter).
    #[error("GPU backend unavailable: {0}")]
    GpuUnavailable(String),
    /// The GPU device failed (a shader that does not build, a lost device, a failed
    /// read-back): a bug or a broken driver, not a missing GPU.
    #[error("GPU: {0}")]
    Gpu(String),
    /// A backend cannot step this world (yet): what it lacks. The world is left as it was
    /// at the call.
    #[error("not supported: {0}")]
    Unsupported(String),
}
