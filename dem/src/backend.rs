//! The backend seam: a backend advances a [`World`] by a number of steps, and
//! [`Backend::advance`] is the only way a world is stepped. The world holds the state a
//! checkpoint needs; a backend owns what it derives from it to step (the CPU backend's
//! [`crate::CpuBackend`] its posed cores, gather lists, pair caches and scratch). The CPU
//! backend (rayon) is the reference; the GPU backend (`GpuBackend`, wgpu, feature `gpu`)
//! implements the same trait, keeps the state on the device between calls, and reads back
//! only at the end of each `advance` (sampling boundaries), using the same laws (the WGSL
//! twins next to the Rust ones in `krossa-fracture` and `krossa-contact`); what exceeds
//! its fixed sizes it refuses with [`DemError::Unsupported`]. [`BackendKind`] names the
//! two; [`Backend::describe`] and [`Backend::warning`] say what a run is stepped on.

use crate::{DemError, World};

/// Something that runs the step schedule on a world.
pub trait Backend {
    /// Short name for reports ("cpu", "gpu").
    fn name(&self) -> &str;
    /// What steps the world, for a run's log: the CPU's thread count, the GPU's adapter.
    fn describe(&self) -> String {
        self.name().to_owned()
    }
    /// What a user should know before a long run on this backend (the GPU backend on a
    /// CPU adapter: correct, and slower than the CPU backend); `None` for nothing.
    fn warning(&self) -> Option<String> {
        None
    }
    /// Advances `world` by `steps` time steps; the world's state is current on return.
    /// The world may have been changed since the last call (bodies added, a checkpoint
    /// restored) or be another world: a backend re-derives what it keeps whenever the
    /// world is not as it left it.
    ///
    /// # Errors
    /// Whatever the step reports (non-finite state, ...).
    fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), DemError>;
    /// Wall-clock time per phase of the steps taken since the backend was made or
    /// [`Backend::reset_phase_times`].
    fn phase_times(&self) -> PhaseTimes;
    /// Resets the phase timers.
    fn reset_phase_times(&mut self);
}

/// Wall-clock time spent in each phase of the step (not part of the state: timings are
/// not deterministic).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Kicks, drift, NaN/domain checks, angular velocities (s).
    pub integrate_s: f64,
    /// Verlet check and broad-phase rebuilds (s).
    pub broad_phase_s: f64,
    /// Body-body narrow phase and laws (s).
    pub body_contacts_s: f64,
    /// Body-wall narrow phase and laws (s).
    pub wall_contacts_s: f64,
    /// Sequential reduction of pair forces and histories (s).
    pub reduce_s: f64,
    /// Steps timed.
    pub steps: u64,
}

/// Which backend steps a world: the CPU reference or the GPU (wgpu). In scenario files
/// `backend = "cpu"` (the default) or `backend = "gpu"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    /// [`crate::CpuBackend`], the reference.
    #[default]
    Cpu,
    /// The wgpu backend (`GpuBackend`, with the default cargo feature `gpu`); it steps
    /// what it implements and refuses the rest with [`DemError::Unsupported`].
    Gpu,
}

impl BackendKind {
    /// Whether this is the CPU backend (the default, not written into scenarios).
    pub fn is_cpu(&self) -> bool {
        *self == Self::Cpu
    }

    /// The name of the backend ("cpu", "gpu").
    pub fn name(self) -> &'static str {
        match self {
            Self::Cpu => "cpu",
            Self::Gpu => "gpu",
        }
    }

    /// A backend of this kind; `threads` is the CPU backend's pool size (0: all cores)
    /// and is not used by the GPU backend.
    ///
    /// # Errors
    /// [`DemError::InvalidConfig`] when the CPU pool cannot be created;
    /// [`DemError::GpuUnavailable`] when there is no adapter or this build has no `gpu`
    /// feature; [`DemError::Gpu`] when the device fails.
    pub fn create(self, threads: usize) -> Result<Box<dyn Backend>, DemError> {
        match self {
            Self::Cpu => Ok(Box::new(crate::CpuBackend::new(threads)?)),
            #[cfg(feature = "gpu")]
            Self::Gpu => Ok(Box::new(crate::GpuBackend::new()?)),
            #[cfg(not(feature = "gpu"))]
            Self::Gpu => Err(DemError::GpuUnavailable(
                "this build of krossa-dem has no `gpu` feature".into(),
            )),
        }
    }
}

impl BackendKind {
    /// Whether a backend of this kind can start on `world`, before any output is
    /// written: the CPU always; the GPU unless the world lacks a Verlet reference or has
    /// too many bodies for u32 indices (`GpuBackend::unsupported`). A later step may still
    /// be refused (a core over 64 vertices, a pair over 16 contacts, the adapter's
    /// binding size).
    ///
    /// # Errors
    /// [`DemError::Unsupported`] naming what the GPU backend lacks;
    /// [`DemError::GpuUnavailable`] for `Gpu` in a build without the `gpu` feature.
    pub fn check(self, world: &crate::World) -> Result<(), DemError> {
        match self {
            Self::Cpu => Ok(()),
            #[cfg(feature = "gpu")]
            Self::Gpu => match crate::GpuBackend::unsupported(world) {
                Some(why) => Err(DemError::Unsupported(why)),
                None => Ok(()),
            },
            #[cfg(not(feature = "gpu"))]
            Self::Gpu => {
                let _ = world;
                Err(DemError::GpuUnavailable(
                    "this build of krossa-dem has no `gpu` feature".into(),
                ))
            }
        }
    }
}

impl std::str::FromStr for BackendKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "cpu" => Ok(Self::Cpu),
            "gpu" => Ok(Self::Gpu),
            _ => Err(format!("backend must be \"cpu\" or \"gpu\", got \"{s}\"")),
        }
    }
}
