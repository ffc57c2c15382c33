//! The CPU reference backend: the velocity-Verlet step on a rayon pool, and everything it
//! derives from a [`World`] to take that step.
//!
//! [`CpuBackend`] owns a [`CpuScratch`]: the walls posed at the current time, the posed
//! cores ([`krossa_contact::PosedCores`]), the per-body gather lists of the force
//! reduction, the narrow-phase pair caches, the chunk outputs and history buffers reused
//! from step to step, the bodies' world angular velocities and the phase timers. None of
//! it is state: each is a function of the world's state (or only skips work, like the
//! pair caches), so none of it is checkpointed and any of it can be thrown away.
//!
//! The step itself is split by phase: [`step`] (kicks, drift, NaN and domain guard, the
//! Verlet check), [`broad`] (posing, rebuilding the candidate lists, the overlap check
//! of new bodies) and [`forces`] (contact and bond forces, the deterministic reduction).
//!
//! A world changed outside a step (bodies added, broken or removed, a velocity set, a
//! checkpoint restored) takes a new *revision*; a backend stamps the world with a fresh
//! one after each [`Backend::advance`] and remembers it. Before stepping, the scratch is
//! re-derived whenever the world's revision is not the one it remembers (another world,
//! or this one changed since): walls re-posed, gather lists rebuilt, cores re-posed, the
//! angular velocities recomputed, and the pair caches carried over by pair from the list
//! they were built for. Adding bodies settles the world at once with the same code on a
//! fresh scratch, serially ([`settle`]: rebuild, overlap check, first forces), so the
//! world's state is complete when [`World::add_bodies`] returns whichever backend steps
//! it next.
//!
//! **Invariant:** results are bit-identical for any thread count: work is cut into fixed
//! chunks, and each body sums its pairs' forces in pair order (per-body gather lists
//! rebuilt with the pair list), so the sums are the same in any schedule.
//!
//! **Invariant:** the scratch never changes a result: the same world state stepped by a
//! fresh backend, by one that stepped it before, or by one that stepped another world in
//! between, gives bit-identical states (the pair caches only skip work; everything else
//! is re-derived from the state when the revision differs).

mod broad;
mod forces;
mod step;

use glam::DVec3;
use krossa_contact::{HistoryEntry, PairCache, PosedCores, PosedWall, matching_pairs};

use crate::integrate::angular_velocity;
use crate::{Backend, DemError, PhaseTimes, World};

/// The CPU reference backend: a rayon pool of a fixed size and the data the step derives
/// (its scratch: posed walls and cores, gather lists, pair caches, buffers). Results are
/// bit-identical for any thread count (fixed work chunks, reduction in pair order).
pub struct CpuBackend {
    pool: rayon::ThreadPool,
    threads: usize,
    scratch: CpuScratch,
}

impl CpuBackend {
    /// A backend with `threads` worker threads (0: rayon's default, the number of cores).
    ///
    /// # Errors
    /// [`DemError::InvalidConfig`] if the pool cannot be created.
    pub fn new(threads: usize) -> Result<Self, DemError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| DemError::InvalidConfig(format!("thread pool: {e}")))?;
        let threads = pool.current_num_threads();
        Ok(Self {
            pool,
            threads,
            scratch: CpuScratch::default(),
        })
    }

    /// Worker threads in the pool.
    pub fn threads(&self) -> usize {
        self.threads
    }
}

impl Backend for CpuBackend {
    fn name(&self) -> &str {
        "cpu"
    }

    fn describe(&self) -> String {
        let n = self.threads;
        format!("cpu, {n} thread{}", if n == 1 { "" } else { "s" })
    }

    fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), DemError> {
        let (pool, s) = (&self.pool, &mut self.scratch);
        s.sync(world);
        // Until the steps succeed, nothing derived is trusted (an error may stop a step
        // half way).
        s.synced = None;
        // One hand-over to the pool for all the steps (the step's parallel loops then
        // run on its workers without a cross-thread wake-up per loop).
        pool.install(|| {
            for _ in 0..steps {
                step::step(world, s, pool)?;
            }
            Ok::<(), DemError>(())
        })?;
        s.synced = Some(world.mark_changed());
        Ok(())
    }

    fn phase_times(&self) -> PhaseTimes {
        self.scratch.times
    }

    fn reset_phase_times(&mut self) {
        self.scratch.times = PhaseTimes::default();
    }
}

/// What the CPU step derives from a world and keeps from step to step. Nothing here is
/// state (see the module docs): it is re-derived from the world whenever the world's
/// revision is not `synced`.
#[derive(Clone, Debug, Default)]
pub(crate) struct CpuScratch {
    /// The world revision these data belong to (`None`: to be re-derived).
    synced: Option<u64>,
    /// The walls posed at the world's time.
    posed: Vec<PosedWall>,
    /// World-frame cores of all bodies at the current poses.
    cores: PosedCores,
    /// Whether `cores` lags behind the body poses.
    cores_stale: bool,
    /// Per body, its candidate pairs in pair order (CSR: starts, then `pair << 1 | side`
    /// with side 0 for the pair's first body): the force reduction's gather lists.
    adjacency: (Vec<u32>, Vec<u32>),
    /// Whether `adjacency` lags behind the pair list.
    adjacency_stale: bool,
    /// The body-pair chunk outputs of the last force evaluation, reused by the next.
    body_out: Vec<forces::ChunkOut>,
    /// Per body pair of `cache_pairs`, the narrow phase's cache (separating-axis witness,
    /// closest features): it only skips work and never changes a contact.
    pair_cache: Vec<PairCache>,
    /// The pair list `pair_cache` is aligned with (the world's, once synced).
    cache_pairs: Vec<[u32; 2]>,
    /// The body pairs' previous range and history buffers, reused by the next step.
    spare: (Vec<[u32; 2]>, Vec<HistoryEntry>),
    /// World angular velocity of each body (recomputed after each kick).
    omega: Vec<DVec3>,
    /// Wall-clock time per phase.
    times: PhaseTimes,
}

impl CpuScratch {
    /// Re-derives everything from `world` unless it was derived for the world's current
    /// revision.
    fn sync(&mut self, world: &World) {
        if self.synced == Some(world.revision()) {
            return;
        }
        self.posed
            .resize_with(world.walls.len(), PosedWall::default);
        broad::pose_walls(world, &mut self.posed);
        self.cores_stale = true;
        self.adjacency_stale = true;
        let pairs = &world.state.pairs.pairs;
        if self.cache_pairs != *pairs {
            let carried = matching_pairs(&self.cache_pairs, pairs)
                .map(|k| {
                    k.and_then(|k| self.pair_cache.get(k).copied())
                        .unwrap_or_default()
                })
                .collect();
            self.pair_cache = carried;
            self.cache_pairs.clone_from(pairs);
        }
        self.omega = compute_omega(world);
        self.synced = Some(world.revision());
    }
}

/// World angular velocity of every body, from its orientation and angular momentum.
fn compute_omega(world: &World) -> Vec<DVec3> {
    let b = &world.state.bodies;
    (0..b.len())
        .map(|i| {
            angular_velocity(
                b.rotation[i],
                b.angular_momentum_body[i],
                b.inertia_kg_m2[i],
            )
        })
        .collect()
}

/// Settles a world after bodies were added from index `first_new` on, serially with the
/// CPU reference code on a fresh scratch: rebuilds the candidate lists, checks the new
/// bodies' overlaps and evaluates the forces at this instant (an evaluation that closes no
/// step: its wear power counts for no time).
///
/// # Errors
/// [`DemError::InitialOverlap`] when a new body overlaps beyond the tolerance, and the
/// errors of the bond law.
pub(crate) fn settle(world: &mut World, first_new: usize) -> Result<(), DemError> {
    let mut s = CpuScratch::default();
    s.sync(world);
    broad::rebuild(world, &mut s, None);
    broad::check_overlaps(world, &s, first_new)?;
    forces::compute_forces(world, &mut s, None, false)
}
