//! # krossa-crusher: the cone crusher
//!
//! This crate owns the machine around the DEM: the crushing chamber (mantle and concave
//! as surfaces of revolution from (r, z) profiles — the built-in parametric coarse
//! chamber of a Hydrocone-class crusher or a CSV profile — or STL liner surfaces whose
//! envelope profiles give the settings, and the top-bearing spider),
//! the set-ups (Hydrocone: pivot above the head; Symons: pivot below), the mantle's
//! precession as a `dem` kinematic wall ([`krossa_dem::WallMotion::Precession`]), the
//! settings the motion gives (CSS and OSS from the posed liners, [`chamber`]), the
//! feeder (mass flow, angular distribution, size distribution and segregation,
//! [`feeder`]), the breakable trigger (a rigid rock becomes bonded elements when it
//! enters the chamber, [`krossa_dem::World::break_rock`]), the discharge (fragments that
//! leave below the chamber are recorded and removed) and what is sampled at f_s: the
//! mantle force and moment about the pivot (written in `loads`' record format), power,
//! throughput, hold-up, the product size distribution and the liner wear profile
//! ([`machine`]).
//!
//! A time step the engine's (conservative) estimate does not cover runs only with
//! `dem.allow_unstable_time_step`, and then the crusher measures it: its first rock's
//! elements alone, unloaded, at that step ([`FreeRockTrial`], in [`CrusherInfo`]).
//!
//! Nothing crusher-specific lives in `dem`: the crusher drives the world through the
//! run driver's [`krossa_dem::RunSink::interact`] hook at sample instants.
//!
//! **Invariant:** SI units inside; scenario keys name their unit; every invalid key is an
//! error naming it ([`CrusherError::InvalidKey`]); nothing panics on user input.
//!
//! **Invariant:** a run is a pure function of the scenario (seed included) whatever the
//! thread count, and resuming from a checkpoint (world + [`CrusherState`]) continues it
//! identically.

pub mod chamber;
mod error;
pub mod feeder;
pub mod machine;
pub mod scenario;

pub use chamber::{
    CoarseChamber, Liners, Profile, STL_PROFILE_LEVELS, SetUp, Settings, liner_wall_mesh, revolve,
};
pub use error::{CrusherError, Result};
pub use feeder::{AngularDistribution, FeedRock, FeedSize, FeedSpec};
pub use machine::{
    CONCAVE, ChamberSample, Crusher, CrusherState, MANTLE, Piece, RigidRock, WearBin,
};
pub use scenario::{CrusherInfo, CrusherScenario, FreeRockTrial, Resolved};
