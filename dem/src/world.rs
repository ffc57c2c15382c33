//! The world: configuration, structure-of-arrays body state, walls, contact stores, and
//! the step of the CPU reference backend.

use glam::{DQuat, DVec3};
use krossa_contact::{
    ContactLaw, ContactParams, ConvexShape, FeatureContact, HistoryEntry, Material, NarrowScratch,
    PairCache, PairForce, PairHistory, PosedCores, PosedWall, RigidMotion, WallContact,
    WallScratch, matching_pairs, max_displacement, posed_contacts, posed_contacts_cached,
    resolve_pair, sphere_pairs, triangle_pairs, wall_contacts,
};
use krossa_fracture::{BodyStates, BondSet, BondedRock, BreakableRock, ElementFrame, SpringLaw};
use krossa_geometry::TetMesh;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::DemError;
use crate::body::BodyInit;
use crate::integrate::{angular_velocity, free_rotation, kick, rotational_energy};
use crate::wall::{Wall, WallMotion, WallWear, check_wear_coefficient};

/// Simulation settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DemConfig {
    /// Time step (s).
    pub time_step_s: f64,
    /// Gravity (m/s²).
    pub gravity_m_s2: DVec3,
    /// Material of the bodies.
    pub body_material: Material,
    /// Material of the walls.
    pub wall_material: Material,
    /// Restitution and friction between bodies.
    pub body_contact: ContactParams,
    /// Restitution and friction between bodies and walls.
    pub wall_contact: ContactParams,
    /// Verlet skin (m); default: the largest dilation radius (at least 1% of the largest
    /// bounding radius).
    pub skin_m: Option<f64>,
    /// Lower corner of the domain (m); a body whose centre leaves it is deactivated and
    /// counted.
    pub domain_min_m: DVec3,
    /// Upper corner of the domain (m).
    pub domain_max_m: DVec3,
    /// Largest overlap allowed between bodies when they are added (m); default a quarter
    /// of the smallest dilation radius.
    pub max_initial_overlap_m: Option<f64>,
    /// Impact speed used in the stable time-step estimate (m/s).
    pub characteristic_speed_m_s: f64,
    /// Run even when the time step exceeds twice the stable estimate.
    pub allow_unstable_time_step: bool,
}

impl Default for DemConfig {
    fn default() -> Self {
        Self {
            time_step_s: 5e-7,
            gravity_m_s2: DVec3::new(0.0, 0.0, -9.81),
            body_material: Material::default(),
            wall_material: Material {
                young_modulus_pa: 210e9,
                poisson_ratio: 0.3,
            },
            body_contact: ContactParams::default(),
            wall_contact: ContactParams::default(),
            skin_m: None,
            domain_min_m: DVec3::splat(-1e3),
            domain_max_m: DVec3::splat(1e3),
            max_initial_overlap_m: None,
            characteristic_speed_m_s: 5.0,
            allow_unstable_time_step: false,
        }
    }
}

/// Structure-of-arrays state of all bodies (elements and rigid rocks alike).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Bodies {
    /// Cores (body frame); `shape[i]` indexes this list. Not serialised with the rest: a
    /// checkpoint stores each distinct core once, as the input it is rebuilt from.
    #[serde(skip)]
    pub shapes: Vec<ConvexShape>,
    /// Core of each body.
    pub shape: Vec<u32>,
    /// Centre of mass (m).
    pub position: Vec<DVec3>,
    /// Velocity (m/s).
    pub velocity: Vec<DVec3>,
    /// Body → world rotation.
    pub rotation: Vec<DQuat>,
    /// Angular momentum in the body frame (kg m²/s).
    pub angular_momentum_body: Vec<DVec3>,
    /// Mass (kg).
    pub mass_kg: Vec<f64>,
    /// Principal inertia (kg m²).
    pub inertia_kg_m2: Vec<DVec3>,
    /// Dilation radius (m).
    pub dilation_m: Vec<f64>,
    /// Largest core vertex distance from the centre of mass (m); derived from the
    /// shape, so not serialised (a restore recomputes it).
    #[serde(skip)]
    pub core_radius_m: Vec<f64>,
    /// Whether the body takes part (false after it left the domain).
    pub active: Vec<bool>,
    /// Contact and bond force of the last force evaluation (N).
    pub force: Vec<DVec3>,
    /// Contact and bond moment about the centre of mass of the last force evaluation (N m).
    pub torque: Vec<DVec3>,
}

impl Bodies {
    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.position.len()
    }
    /// Whether there are no bodies.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// Force and moment on a wall.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WallLoad {
    /// Force exerted by the bodies on the wall (N).
    pub force_n: DVec3,
    /// Moment about the wall's (moving) reference point (N m).
    pub moment_nm: DVec3,
}

/// Counted, reported events (never silent).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Events {
    /// Bodies deactivated because their centre left the domain.
    pub left_domain: u64,
    /// Feature contacts whose cores interpenetrated (overlap beyond r_a + r_b), summed over steps.
    pub core_penetrations: u64,
    /// Broad-phase rebuilds.
    pub rebuilds: u64,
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

/// The dynamic, checkpointed part of the world.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WorldState {
    /// Simulated time (s).
    pub time_s: f64,
    /// Steps taken.
    pub step: u64,
    /// The bodies.
    pub bodies: Bodies,
    /// Body-body candidate pairs with contact histories.
    pub pairs: PairHistory<[u32; 2]>,
    /// (body, wall) candidate pairs with contact histories.
    pub wall_pairs: PairHistory<[u32; 2]>,
    /// Candidate triangles of each wall pair, `[start, len]` into `wall_pair_triangles`.
    pub wall_pair_triangle_ranges: Vec<[u32; 2]>,
    /// Candidate triangles, wall pair by wall pair.
    pub wall_pair_triangles: Vec<u32>,
    /// Body positions at the last rebuild.
    pub verlet_reference: Vec<DVec3>,
    /// Body orientations at the last rebuild.
    pub verlet_reference_rotation: Vec<DQuat>,
    /// Wall vertex positions at the last rebuild.
    pub wall_reference: Vec<Vec<DVec3>>,
    /// Force a rebuild at the next step.
    pub rebuild_pending: bool,
    /// Excluded pairs (e.g. bonded elements), sorted.
    pub excluded: Vec<[u32; 2]>,
    /// Wall loads of the last force evaluation.
    pub wall_loads: Vec<WallLoad>,
    /// Sums of wall loads since the last sample, and the number of steps summed.
    pub wall_sample_sum: Vec<WallLoad>,
    /// Steps in `wall_sample_sum`.
    pub wall_sample_steps: u64,
    /// Per wall, per triangle, the summed force since the last frame (N).
    pub triangle_force_sum: Vec<Vec<DVec3>>,
    /// Steps in `triangle_force_sum`.
    pub triangle_steps: u64,
    /// Per wall, the cumulative wear record of its triangles (never reset by frames).
    #[serde(default)]
    pub wall_wear: Vec<WallWear>,
    /// Counted events.
    pub events: Events,
    /// Face bonds between the elements of bonded rocks (`None` until the first
    /// [`World::add_bonded_rock`]).
    pub bonds: Option<BondSet>,
    /// Faces broken since the last [`World::take_broken_faces`], ascending within a step.
    pub broken_faces: Vec<u32>,
    /// Elastic energy stored in the bonds at the last force evaluation (J).
    pub bond_energy_j: f64,
    /// The bonded rocks, in the order they were added (element ranges ascending).
    #[serde(default)]
    pub rocks: Vec<RockRecord>,
}

/// One bonded rock: which bodies are its elements, and the id it is known by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RockRecord {
    /// The rock's id: the rigid body it replaced ([`World::break_rock`]), or its first
    /// element ([`World::add_bonded_rock`]).
    pub rock_id: u32,
    /// Index of its first element body.
    pub first_body: u32,
    /// Number of its element bodies (consecutive from `first_body`).
    pub bodies: u32,
}

/// A DEM world: settings, walls and state.
#[derive(Clone, Debug)]
pub struct World {
    config: DemConfig,
    walls: Vec<Wall>,
    state: WorldState,
    body_law: ContactLaw,
    wall_law: ContactLaw,
    posed: Vec<PosedWall>,
    /// World-frame cores of all bodies at the current poses (see `pose_cores`).
    cores: PosedCores,
    /// Whether `cores` lags behind the body poses.
    cores_stale: bool,
    /// Per body, its candidate pairs in pair order (CSR: starts, then `pair << 1 | side`
    /// with side 0 for the pair's first body): the force reduction's gather lists.
    adjacency: (Vec<u32>, Vec<u32>),
    /// Whether `adjacency` lags behind the pair list.
    adjacency_stale: bool,
    /// The body-pair chunk outputs of the last force evaluation, reused by the next.
    body_out: Vec<ChunkOut>,
    /// Per body pair, the narrow phase's cache (separating-axis witness, closest features:
    /// it only skips work and never changes a contact, so it is not part of the state).
    pair_cache: Vec<PairCache>,
    /// The body pairs' previous range and history buffers, reused by the next step.
    spare: (Vec<[u32; 2]>, Vec<HistoryEntry>),
    omega: Vec<DVec3>,
    skin_m: f64,
    time_step_warning: Option<(f64, f64)>,
    times: PhaseTimes,
    /// Per shape slot, the face loops its core was built from (what a checkpoint stores
    /// to rebuild the core bit for bit).
    shape_faces: Vec<Vec<Vec<u32>>>,
    /// Identity of the scenario the world was built from (0: none), written into and
    /// checked against checkpoints.
    scenario_hash: u64,
}

/// Pairs per parallel task: fixed, so results never depend on the thread count.
const CHUNK: usize = 128;

#[derive(Clone, Debug, Default)]
struct ChunkOut {
    forces: Vec<PairForce>,
    lens: Vec<u32>,
    history: Vec<HistoryEntry>,
    penetrations: u64,
    triangle_forces: Vec<(u32, DVec3)>,
    /// Per wall contact (beside `triangle_forces`): F_n and F_n |v_slip|.
    triangle_wear: Vec<[f64; 2]>,
    /// Per body pair: its narrow-phase cache after this step.
    pair_cache: Vec<PairCache>,
}

impl ChunkOut {
    fn clear(&mut self) {
        self.forces.clear();
        self.lens.clear();
        self.history.clear();
        self.penetrations = 0;
        self.triangle_forces.clear();
        self.triangle_wear.clear();
        self.pair_cache.clear();
    }

    fn with_capacity(pairs: usize) -> Self {
        Self {
            forces: Vec::with_capacity(pairs),
            lens: Vec::with_capacity(pairs),
            pair_cache: Vec::with_capacity(pairs),
            history: Vec::with_capacity(4 * pairs),
            ..Default::default()
        }
    }
}

impl World {
    /// Builds a world, checks the time step and the initial overlaps, and evaluates the
    /// first forces.
    ///
    /// # Errors
    /// Invalid parameters or shapes, a time step above twice the stable one (unless
    /// allowed), or bodies overlapping beyond the tolerance.
    pub fn new(
        config: DemConfig,
        walls: Vec<Wall>,
        bodies: Vec<BodyInit>,
    ) -> Result<Self, DemError> {
        let body_law = ContactLaw::new(
            config.body_material,
            config.body_material,
            config.body_contact,
        )?;
        let wall_law = ContactLaw::new(
            config.body_material,
            config.wall_material,
            config.wall_contact,
        )?;
        if !(config.time_step_s > 0.0 && config.time_step_s.is_finite()) {
            return Err(DemError::InvalidConfig(format!(
                "time_step_s must be positive, got {}",
                config.time_step_s
            )));
        }
        for w in &walls {
            if w.dilation_radius_m.is_nan() || w.dilation_radius_m < 0.0 {
                return Err(DemError::InvalidConfig(format!(
                    "wall `{}`: dilation radius must be ≥ 0",
                    w.name
                )));
            }
            check_wear_coefficient(&w.name, w.wear_coefficient_per_pa)
                .map_err(DemError::InvalidConfig)?;
            if let WallMotion::RampedTranslation { ramp_s, .. } = w.motion
                && !(ramp_s.is_finite() && ramp_s >= 0.0)
            {
                return Err(DemError::InvalidConfig(format!(
                    "wall `{}`: ramp_s must be a finite value >= 0, got {ramp_s}",
                    w.name
                )));
            }
        }
        let nw = walls.len();
        let mut world = Self {
            state: WorldState {
                wall_loads: vec![WallLoad::default(); nw],
                wall_sample_sum: vec![WallLoad::default(); nw],
                triangle_force_sum: walls
                    .iter()
                    .map(|w| vec![DVec3::ZERO; w.mesh.triangles().len()])
                    .collect(),
                wall_wear: walls
                    .iter()
                    .map(|w| WallWear::new(w.mesh.triangles().len()))
                    .collect(),
                ..Default::default()
            },
            config,
            walls,
            body_law,
            wall_law,
            posed: vec![PosedWall::default(); nw],
            cores: PosedCores::default(),
            cores_stale: true,
            spare: Default::default(),
            adjacency: Default::default(),
            adjacency_stale: true,
            pair_cache: Vec::new(),
            body_out: Vec::new(),
            omega: Vec::new(),
            skin_m: 0.0,
            time_step_warning: None,
            times: PhaseTimes::default(),
            shape_faces: Vec::new(),
            scenario_hash: 0,
        };
        world.pose_walls();
        world.add_bodies(bodies)?;
        Ok(world)
    }

    /// Adds bodies (e.g. a feed batch). The new bodies must not overlap any body beyond the
    /// tolerance; the time-step guard is re-evaluated.
    ///
    /// # Errors
    /// As [`World::new`].
    pub fn add_bodies(
        &mut self,
        bodies: Vec<BodyInit>,
    ) -> Result<std::ops::Range<usize>, DemError> {
        let range = self.push_bodies(bodies)?;
        self.settle_new_bodies(range.start)?;
        Ok(range)
    }

    fn push_bodies(&mut self, bodies: Vec<BodyInit>) -> Result<std::ops::Range<usize>, DemError> {
        let first = self.state.bodies.len();
        for (k, init) in bodies.into_iter().enumerate() {
            self.push_body(init).map_err(|e| match e {
                DemError::Contact(c) => DemError::InvalidBody {
                    body: first + k,
                    reason: c.to_string(),
                },
                other => other,
            })?;
        }
        Ok(first..self.state.bodies.len())
    }

    /// Skin, time-step guard, pair lists, overlap check and forces after adding bodies
    /// from index `first` on.
    fn settle_new_bodies(&mut self, first: usize) -> Result<(), DemError> {
        self.update_skin();
        self.check_time_step()?;
        self.omega = self.compute_omega();
        self.rebuild(None);
        self.check_overlaps(first)?;
        self.compute_forces(None, false)
    }

    fn push_body(&mut self, init: BodyInit) -> Result<(), DemError> {
        let i = self.state.bodies.len();
        let bad = |reason: String| DemError::InvalidBody { body: i, reason };
        if !(init.mass_kg > 0.0 && init.mass_kg.is_finite()) {
            return Err(bad(format!("mass must be positive, got {}", init.mass_kg)));
        }
        if !init.principal_inertia_kg_m2.is_finite()
            || init.principal_inertia_kg_m2.min_element() <= 0.0
        {
            return Err(bad("principal inertia must be positive".into()));
        }
        if !(init.dilation_radius_m > 0.0 && init.dilation_radius_m.is_finite()) {
            return Err(bad("dilation radius must be positive".into()));
        }
        if !(init.center_of_mass_m.is_finite()
            && init.velocity_m_s.is_finite()
            && init.angular_velocity_rad_s.is_finite()
            && init.principal_axes.is_finite())
        {
            return Err(bad("non-finite initial state".into()));
        }
        let shape = init.body_shape()?;
        self.shape_faces.push(
            init.faces
                .iter()
                .map(|f| f.iter().map(|&v| v as u32).collect())
                .collect(),
        );
        let q = init.principal_axes.normalize();
        let b = &mut self.state.bodies;
        b.core_radius_m.push(shape.bounding_radius());
        b.shape.push(b.shapes.len() as u32);
        b.shapes.push(shape);
        b.position.push(init.center_of_mass_m);
        b.velocity.push(init.velocity_m_s);
        b.rotation.push(q);
        b.angular_momentum_body
            .push(init.principal_inertia_kg_m2 * (q.conjugate() * init.angular_velocity_rad_s));
        b.mass_kg.push(init.mass_kg);
        b.inertia_kg_m2.push(init.principal_inertia_kg_m2);
        b.dilation_m.push(init.dilation_radius_m);
        b.active.push(true);
        b.force.push(DVec3::ZERO);
        b.torque.push(DVec3::ZERO);
        self.state.verlet_reference.push(init.center_of_mass_m);
        self.state.verlet_reference_rotation.push(q);
        self.state.rebuild_pending = true;
        self.cores_stale = true;
        Ok(())
    }

    fn update_skin(&mut self) {
        let b = &self.state.bodies;
        let r = b.dilation_m.iter().copied().fold(0.0, f64::max);
        let br = b.core_radius_m.iter().copied().fold(0.0, f64::max);
        self.skin_m = self.config.skin_m.unwrap_or(r.max(0.01 * br));
    }

    /// The stable time step dt_c = 0.17 √(m / k), smallest over the bodies: m is the body's
    /// mass or its smallest rotational mass I_a / d_a² (I_a a principal moment, d_a the
    /// largest distance of a core vertex from that axis plus the dilation: the longest arm
    /// a contact force has about it), whichever is smaller; k the Hertz stiffness of a
    /// vertex contact (R* = largest dilation radius) at the overlap of an undamped impact
    /// at the characteristic speed, of the body
    /// against the heaviest body (effective mass m m_max / (m + m_max)) or a wall (its own
    /// mass), whichever is stiffer. Each body is paired with the stiffest contact it can
    /// have (a light element's impact on a heavy rock is softer than the heavy rock's on
    /// a wall), so a mixed world of rigid rocks and their small elements is not held to
    /// the lightest mass against the heaviest impact; for equal bodies this is
    /// 0.17 √(m_min / k(m_max / 2)). A bonded element is also held to its springs:
    /// 0.17 √(min(m, I_min/ρ²) / k), k their translational stiffness. `None` without
    /// bodies.
    pub fn stable_time_step(&self) -> Option<f64> {
        let b = &self.state.bodies;
        let mut m_max: f64 = 0.0;
        let mut r_max: f64 = 0.0;
        for i in 0..b.len() {
            m_max = m_max.max(b.mass_kg[i]);
            r_max = r_max.max(b.dilation_m[i]);
        }
        if b.is_empty() {
            return None;
        }
        let v = self.config.characteristic_speed_m_s;
        let k = |law: &ContactLaw, m_eff: f64| {
            law.normal_stiffness(law.impact_overlap(m_eff, v, r_max), r_max)
        };
        let mut dt_c = f64::INFINITY;
        for i in 0..b.len() {
            let m = b.mass_kg[i];
            // Rotational mass about principal axis a: I_a / d_a², d_a the largest arm a
            // contact can have about that axis (core vertex distance from it + r).
            let mut arm = DVec3::ZERO;
            if let Some(shape) = b.shapes.get(b.shape[i] as usize) {
                for v in shape.vertices() {
                    let q = *v * *v;
                    arm = arm.max(DVec3::new(q.y + q.z, q.x + q.z, q.x + q.y));
                }
            }
            let arm = DVec3::new(arm.x.sqrt(), arm.y.sqrt(), arm.z.sqrt()) + b.dilation_m[i];
            let rot = (b.inertia_kg_m2[i] / (arm * arm)).min_element();
            let k_i = k(&self.body_law, m * m_max / (m + m_max)).max(k(&self.wall_law, m));
            dt_c = dt_c.min(0.17 * (m.min(rot) / k_i).sqrt());
        }
        if !dt_c.is_finite() {
            return None;
        }
        if let Some(bonds) = &self.state.bonds {
            // Each element against the sum of its bond springs (in parallel), with its
            // mass or its rotational mass I_min / ρ², whichever is smaller. (A tighter
            // rotational bound, per principal axis with the springs' real arms, raised
            // the Brazilian disc's estimate by 10 % and its step of 0.8 × the estimate
            // then diverged: with Table 1's damping β = 1e-5 s the highest modes are
            // overdamped, ξ = β ω / 2 ≈ 9, and the damped stability limit
            // (2/ω)(√(1 + ξ²) − ξ) ≈ 0.11/ω eats the margin of the 0.17 rule; this
            // conservative form is the one the studies were validated with.)
            for (i, k_e) in bonds.element_stiffness_n_m().iter().enumerate() {
                if *k_e > 0.0 && i < b.len() {
                    let rho = b.core_radius_m[i] + b.dilation_m[i];
                    let m = b.mass_kg[i].min(b.inertia_kg_m2[i].min_element() / (rho * rho));
                    dt_c = dt_c.min(0.17 * (m / k_e).sqrt());
                }
            }
        }
        Some(dt_c)
    }

    fn check_time_step(&mut self) -> Result<(), DemError> {
        self.time_step_warning = None;
        let Some(dt_c) = self.stable_time_step() else {
            return Ok(());
        };
        let dt = self.config.time_step_s;
        if dt > 2.0 * dt_c && !self.config.allow_unstable_time_step {
            return Err(DemError::TimeStepTooLarge {
                time_step_s: dt,
                stable_s: dt_c,
            });
        }
        if dt > dt_c {
            self.time_step_warning = Some((dt, dt_c));
        }
        Ok(())
    }

    /// `Some((dt, dt_c))` when the time step exceeds the stable estimate (a warning to
    /// report; above 2 dt_c the world refuses to run unless allowed).
    pub fn time_step_warning(&self) -> Option<(f64, f64)> {
        self.time_step_warning
    }

    fn tolerance(&self) -> f64 {
        self.config.max_initial_overlap_m.unwrap_or(
            0.25 * self
                .state
                .bodies
                .dilation_m
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
        )
    }

    fn check_overlaps(&self, first_new: usize) -> Result<(), DemError> {
        let tol = self.tolerance();
        let b = &self.state.bodies;
        let mut scratch = NarrowScratch::default();
        let mut buf: Vec<FeatureContact> = Vec::new();
        for &[i, j] in &self.state.pairs.pairs {
            let (i, j) = (i as usize, j as usize);
            if j < first_new {
                continue;
            }
            buf.clear();
            self.pair_contacts_within(i, j, 0.0, &mut scratch, &mut buf);
            if let Some(c) = buf.iter().max_by(|x, y| x.overlap.total_cmp(&y.overlap))
                && c.overlap > tol
            {
                return Err(DemError::InitialOverlap {
                    a: i,
                    b: Some(j),
                    overlap_m: c.overlap,
                    tolerance_m: tol,
                });
            }
        }
        let mut ws = WallScratch::default();
        let mut wbuf: Vec<WallContact> = Vec::new();
        for (p, &[i, w]) in self.state.wall_pairs.pairs.iter().enumerate() {
            if (i as usize) < first_new {
                continue;
            }
            wbuf.clear();
            self.wall_pair_contacts(p, i as usize, w as usize, &mut ws, &mut wbuf);
            if let Some(c) = wbuf.iter().map(|c| c.contact.overlap).reduce(f64::max)
                && c > tol
            {
                return Err(DemError::InitialOverlap {
                    a: i as usize,
                    b: None,
                    overlap_m: c,
                    tolerance_m: tol,
                });
            }
        }
        let _ = b;
        Ok(())
    }

    /// Whether the bounding spheres of bodies i and j (dilated by `extra_m` more) are apart:
    /// the cheap reject before the narrow phase.
    fn spheres_apart(&self, i: usize, j: usize, extra_m: f64) -> bool {
        let b = &self.state.bodies;
        let reach = b.core_radius_m[i]
            + b.dilation_m[i]
            + b.core_radius_m[j]
            + b.dilation_m[j]
            + 2.0 * extra_m;
        (b.position[j] - b.position[i]).length_squared() >= reach * reach
    }

    /// Contacts of pair (i, j) with both dilation radii inflated by `extra_m`.
    fn pair_contacts_within(
        &self,
        i: usize,
        j: usize,
        extra_m: f64,
        scratch: &mut NarrowScratch,
        out: &mut Vec<FeatureContact>,
    ) {
        if self.spheres_apart(i, j, extra_m) {
            return;
        }
        let b = &self.state.bodies;
        posed_contacts(
            &self.cores.core(i),
            b.dilation_m[i] + extra_m,
            &self.cores.core(j),
            b.dilation_m[j] + extra_m,
            scratch,
            out,
        );
    }

    /// The per-body pair lists of the force reduction, from the current pair list.
    fn build_adjacency(&mut self) {
        let n = self.state.bodies.len();
        let pairs = &self.state.pairs.pairs;
        let (starts, adj) = &mut self.adjacency;
        starts.clear();
        starts.resize(n + 1, 0);
        for &[i, j] in pairs {
            starts[i as usize + 1] += 1;
            starts[j as usize + 1] += 1;
        }
        for k in 0..n {
            starts[k + 1] += starts[k];
        }
        adj.clear();
        adj.resize(starts[n] as usize, 0);
        let mut fill: Vec<u32> = starts[..n].to_vec();
        for (p, &[i, j]) in pairs.iter().enumerate() {
            for (body, side) in [(i, 0), (j, 1)] {
                adj[fill[body as usize] as usize] = (p as u32) << 1 | side;
                fill[body as usize] += 1;
            }
        }
        self.adjacency_stale = false;
    }

    /// The contacts of pair (i, j) with the pair's narrow-phase cache.
    fn pair_contacts_cached(
        &self,
        i: usize,
        j: usize,
        cache: &mut PairCache,
        scratch: &mut NarrowScratch,
        out: &mut Vec<FeatureContact>,
    ) {
        if self.spheres_apart(i, j, 0.0) {
            return;
        }
        let b = &self.state.bodies;
        posed_contacts_cached(
            &self.cores.core(i),
            b.dilation_m[i],
            &self.cores.core(j),
            b.dilation_m[j],
            cache,
            scratch,
            out,
        );
    }

    /// Poses every body's core in the world frame (after the bodies moved or changed),
    /// chunk by chunk in parallel.
    fn pose_cores(&mut self, pool: Option<&rayon::ThreadPool>) {
        let b = &self.state.bodies;
        if !self.cores.matches(&b.shape) {
            self.cores.layout(&b.shapes, &b.shape);
        }
        let chunks = self.cores.chunks_mut();
        let pose = |c: &mut krossa_contact::PosedChunk| c.pose(&b.shapes, &b.position, &b.rotation);
        match pool {
            Some(pool) => pool.install(|| chunks.par_iter_mut().for_each(pose)),
            None => chunks.iter_mut().for_each(pose),
        }
        self.cores_stale = false;
    }

    fn wall_pair_contacts(
        &self,
        p: usize,
        i: usize,
        w: usize,
        scratch: &mut WallScratch,
        out: &mut Vec<WallContact>,
    ) {
        let b = &self.state.bodies;
        let [s, l] = self.state.wall_pair_triangle_ranges[p];
        let tris = &self.state.wall_pair_triangles[s as usize..(s + l) as usize];
        wall_contacts(
            &self.cores.core(i),
            b.dilation_m[i],
            &self.walls[w].mesh,
            &self.posed[w],
            self.walls[w].dilation_radius_m,
            tris,
            scratch,
            out,
        );
    }

    fn pose_walls(&mut self) {
        let t = self.state.time_s;
        for (w, wall) in self.walls.iter().enumerate() {
            let pl = wall.placement(t);
            wall.mesh
                .pose_into(pl.rotation, pl.translation, &mut self.posed[w]);
        }
    }

    fn compute_omega(&self) -> Vec<DVec3> {
        let b = &self.state.bodies;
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

    /// Rebuilds the candidate lists: sphere pairs from the cell grid, then kept only where
    /// the dilated cores are closer than the skin (the narrow phase with both radii grown
    /// by half the skin), so the per-step list holds near pairs only. It stays valid until
    /// some core point has moved more than half the skin (translation plus rotation).
    fn rebuild(&mut self, pool: Option<&rayon::ThreadPool>) {
        if self.cores_stale {
            self.pose_cores(pool);
        }
        let b = &self.state.bodies;
        let radii: Vec<f64> = (0..b.len())
            .map(|i| b.core_radius_m[i] + b.dilation_m[i])
            .collect();
        let mut pairs = Vec::new();
        sphere_pairs(&b.position, &radii, &b.active, self.skin_m, &mut pairs);
        if !self.state.excluded.is_empty() {
            pairs.retain(|p| self.state.excluded.binary_search(p).is_err());
        }
        if let Some(bonds) = &self.state.bonds {
            pairs.retain(|p| !bonds.is_bonded(p[0], p[1]));
        }
        let half_skin = 0.5 * self.skin_m;
        let near = |chunk: &[[u32; 2]], s: &mut (NarrowScratch, Vec<FeatureContact>)| {
            chunk
                .iter()
                .filter(|&&[i, j]| {
                    s.1.clear();
                    self.pair_contacts_within(
                        i as usize, j as usize, half_skin, &mut s.0, &mut s.1,
                    );
                    !s.1.is_empty()
                })
                .copied()
                .collect::<Vec<_>>()
        };
        let kept: Vec<Vec<[u32; 2]>> = match pool {
            Some(pool) => pool.install(|| {
                pairs
                    .par_chunks(4 * CHUNK)
                    .map_init(Default::default, |s, c| near(c, s))
                    .collect()
            }),
            None => {
                let mut s = Default::default();
                pairs.chunks(4 * CHUNK).map(|c| near(c, &mut s)).collect()
            }
        };
        let pairs: Vec<[u32; 2]> = kept.into_iter().flatten().collect();
        // The narrow-phase caches of pairs in both lists carry over (each use re-checks a
        // cache, so any cache is safe; a kept one saves the searches of a fresh pair).
        let carried: Vec<PairCache> = matching_pairs(&self.state.pairs.pairs, &pairs)
            .map(|k| {
                k.and_then(|k| self.pair_cache.get(k).copied())
                    .unwrap_or_default()
            })
            .collect();
        self.state.pairs.rebuild(pairs);
        self.adjacency_stale = true;
        self.pair_cache = carried;
        let mut triples: Vec<(u32, u32, u32)> = Vec::new();
        let mut tmp = Vec::new();
        for (w, wall) in self.walls.iter().enumerate() {
            tmp.clear();
            triangle_pairs(
                &b.position,
                &radii,
                &b.active,
                &wall.mesh,
                &self.posed[w],
                self.skin_m + wall.dilation_radius_m,
                &mut tmp,
            );
            triples.extend(tmp.iter().map(|&[i, t]| (i, w as u32, t)));
        }
        triples.sort_unstable();
        let mut wall_pairs: Vec<[u32; 2]> = Vec::new();
        let mut ranges: Vec<[u32; 2]> = Vec::new();
        let mut tris: Vec<u32> = Vec::with_capacity(triples.len());
        for &(i, w, t) in &triples {
            if wall_pairs.last() != Some(&[i, w]) {
                wall_pairs.push([i, w]);
                ranges.push([tris.len() as u32, 0]);
            }
            tris.push(t);
            if let Some(r) = ranges.last_mut() {
                r[1] += 1;
            }
        }
        self.state.wall_pairs.rebuild(wall_pairs);
        self.state.wall_pair_triangle_ranges = ranges;
        self.state.wall_pair_triangles = tris;
        self.state.verlet_reference = b.position.clone();
        self.state.verlet_reference_rotation = b.rotation.clone();
        self.state.wall_reference = self.posed.iter().map(|p| p.vertices.clone()).collect();
        self.state.rebuild_pending = false;
        self.state.events.rebuilds += 1;
    }

    fn motion(&self, i: usize) -> RigidMotion {
        RigidMotion {
            position: self.state.bodies.position[i],
            velocity: self.state.bodies.velocity[i],
            angular_velocity: self.omega[i],
        }
    }

    /// Evaluates all contact forces at the current state (parallel over fixed chunks of
    /// pairs, reduced in pair order: bit-identical for any thread count). `closes_step`:
    /// the evaluation ends a step, so its wear power counts for dt in the wear work
    /// (evaluations after adding bodies do not: they repeat an instant).
    fn compute_forces(
        &mut self,
        pool: Option<&rayon::ThreadPool>,
        closes_step: bool,
    ) -> Result<(), DemError> {
        if self.cores_stale {
            self.pose_cores(pool);
        }
        let dt = self.config.time_step_s;
        let n_pairs = self.state.pairs.pairs.len();
        // The chunk outputs are reused from step to step (no allocation in the loop).
        let mut chunks = std::mem::take(&mut self.body_out);
        let body_chunk =
            |c: usize, out: &mut ChunkOut, scratch: &mut (NarrowScratch, Vec<FeatureContact>)| {
                let b = &self.state.bodies;
                out.clear();
                for p in c * CHUNK..((c + 1) * CHUNK).min(n_pairs) {
                    let [i, j] = self.state.pairs.pairs[p];
                    let (i, j) = (i as usize, j as usize);
                    let (scr, buf) = scratch;
                    buf.clear();
                    let mut cache = self.pair_cache.get(p).copied().unwrap_or_default();
                    if b.active[i] && b.active[j] {
                        self.pair_contacts_cached(i, j, &mut cache, scr, buf);
                    }
                    out.pair_cache.push(cache);
                    if buf.is_empty() {
                        out.lens.push(0);
                        out.forces.push(PairForce::default());
                        continue;
                    }
                    let start = out.history.len();
                    let m_eff = b.mass_kg[i] * b.mass_kg[j] / (b.mass_kg[i] + b.mass_kg[j]);
                    let f = resolve_pair(
                        &self.body_law,
                        buf,
                        &self.motion(i),
                        &self.motion(j),
                        m_eff,
                        self.state.pairs.history(p),
                        dt,
                        &mut out.history,
                        None,
                    );
                    out.penetrations += buf.iter().filter(|c| c.core_distance < 0.0).count() as u64;
                    out.lens.push((out.history.len() - start) as u32);
                    out.forces.push(f);
                }
            };
        let t0 = std::time::Instant::now();
        let n_chunks = n_pairs.div_ceil(CHUNK);
        chunks.resize_with(n_chunks, || ChunkOut::with_capacity(CHUNK));
        match pool {
            Some(pool) => pool.install(|| {
                chunks
                    .par_iter_mut()
                    .enumerate()
                    .for_each_init(Default::default, |s, (c, out)| body_chunk(c, out, s))
            }),
            None => {
                let mut s = Default::default();
                chunks
                    .iter_mut()
                    .enumerate()
                    .for_each(|(c, out)| body_chunk(c, out, &mut s));
            }
        }

        let n_wp = self.state.wall_pairs.pairs.len();
        let placements: Vec<RigidMotion> = self
            .walls
            .iter()
            .map(|w| w.placement(self.state.time_s).motion)
            .collect();
        let wall_chunk = |c: usize,
                          scratch: &mut (
            WallScratch,
            Vec<WallContact>,
            Vec<FeatureContact>,
            Vec<DVec3>,
        )| {
            let b = &self.state.bodies;
            let mut out = ChunkOut::default();
            for p in c * CHUNK..((c + 1) * CHUNK).min(n_wp) {
                let [i, w] = self.state.wall_pairs.pairs[p];
                let (i, w) = (i as usize, w as usize);
                let (scr, wbuf, buf, fbuf) = scratch;
                wbuf.clear();
                if b.active[i] {
                    self.wall_pair_contacts(p, i, w, scr, wbuf);
                }
                if wbuf.is_empty() {
                    out.lens.push(0);
                    out.forces.push(PairForce::default());
                    continue;
                }
                buf.clear();
                buf.extend(wbuf.iter().map(|c| c.contact));
                fbuf.clear();
                let start = out.history.len();
                let f = resolve_pair(
                    &self.wall_law,
                    buf,
                    &self.motion(i),
                    &placements[w],
                    b.mass_kg[i],
                    self.state.wall_pairs.history(p),
                    dt,
                    &mut out.history,
                    Some(fbuf),
                );
                out.triangle_forces
                    .extend(wbuf.iter().zip(fbuf.iter()).map(|(c, f)| (c.triangle, *f)));
                // Archard wear power F_n |v_slip| (slip: wall surface relative to the body
                // surface at the contact point, tangential part).
                let body = self.motion(i);
                out.triangle_wear
                    .extend(wbuf.iter().zip(fbuf.iter()).map(|(c, f)| {
                        let (p, n) = (c.contact.point, c.contact.normal);
                        let f_n = f.dot(n).max(0.0);
                        let v = placements[w].velocity_at(p) - body.velocity_at(p);
                        [f_n, f_n * (v - n * n.dot(v)).length()]
                    }));
                out.penetrations += buf.iter().filter(|c| c.core_distance < 0.0).count() as u64;
                out.lens.push((out.history.len() - start) as u32);
                out.forces.push(f);
            }
            out
        };
        let t1 = std::time::Instant::now();
        let n_wchunks = n_wp.div_ceil(CHUNK);
        let wchunks: Vec<ChunkOut> = match pool {
            Some(pool) => pool.install(|| {
                (0..n_wchunks)
                    .into_par_iter()
                    .map_init(Default::default, |s, c| wall_chunk(c, s))
                    .collect()
            }),
            None => {
                let mut s = Default::default();
                (0..n_wchunks).map(|c| wall_chunk(c, &mut s)).collect()
            }
        };

        let t2 = std::time::Instant::now();
        // Deterministic reduction: each body sums its pairs' forces in pair order (the
        // per-body adjacency lists are in pair order), in parallel over bodies; the same
        // sums, in the same order, for any thread count.
        if self.adjacency_stale {
            self.build_adjacency();
        }
        let st = &mut self.state;
        {
            let (starts, adj) = (&self.adjacency.0, &self.adjacency.1);
            let chunks = &chunks;
            let gather = |(i, (f, t)): (usize, (&mut DVec3, &mut DVec3))| {
                let (mut fs, mut ts) = (DVec3::ZERO, DVec3::ZERO);
                for &code in &adj[starts[i] as usize..starts[i + 1] as usize] {
                    let p = (code >> 1) as usize;
                    let ch = &chunks[p / CHUNK];
                    if ch.lens[p % CHUNK] == 0 {
                        continue;
                    }
                    let pf = &ch.forces[p % CHUNK];
                    if code & 1 == 0 {
                        fs -= pf.force_on_b;
                        ts += pf.moment_on_a;
                    } else {
                        fs += pf.force_on_b;
                        ts += pf.moment_on_b;
                    }
                }
                *f = fs;
                *t = ts;
            };
            let b = &mut st.bodies;
            match pool {
                Some(pool) => pool.install(|| {
                    b.force
                        .par_iter_mut()
                        .zip(b.torque.par_iter_mut())
                        .enumerate()
                        .with_min_len(1024)
                        .for_each(gather)
                }),
                None => b
                    .force
                    .iter_mut()
                    .zip(b.torque.iter_mut())
                    .enumerate()
                    .for_each(gather),
            }
        }
        self.pair_cache.clear();
        for ch in &chunks {
            self.pair_cache.extend_from_slice(&ch.pair_cache);
        }
        // The new histories and ranges, chunk by chunk into disjoint slices of the reused
        // buffers (resized, not cleared: only a length change writes).
        let mut ranges = std::mem::take(&mut self.spare.0);
        ranges.resize(n_pairs, [0, 0]);
        let mut entries = std::mem::take(&mut self.spare.1);
        let total: usize = chunks.iter().map(|c| c.history.len()).sum();
        entries.resize(
            total,
            HistoryEntry {
                key: 0,
                tangential: DVec3::ZERO,
            },
        );
        {
            let mut jobs = Vec::with_capacity(chunks.len());
            let (mut e_rest, mut r_rest) = (&mut entries[..], &mut ranges[..]);
            let mut base = 0u32;
            for ch in &chunks {
                let (e, er) = e_rest.split_at_mut(ch.history.len());
                let (r, rr) = r_rest.split_at_mut(ch.lens.len());
                jobs.push((ch, e, r, base));
                base += ch.history.len() as u32;
                (e_rest, r_rest) = (er, rr);
                st.events.core_penetrations += ch.penetrations;
            }
            let fill =
                |(ch, e, r, base): (&ChunkOut, &mut [HistoryEntry], &mut [[u32; 2]], u32)| {
                    e.copy_from_slice(&ch.history);
                    let mut start = base;
                    for (slot, len) in r.iter_mut().zip(&ch.lens) {
                        *slot = [start, *len];
                        start += len;
                    }
                };
            match pool {
                Some(pool) => pool.install(|| jobs.into_par_iter().for_each(fill)),
                None => jobs.into_iter().for_each(fill),
            }
        }
        self.body_out = chunks;
        self.spare = (
            std::mem::replace(&mut st.pairs.ranges, ranges),
            std::mem::replace(&mut st.pairs.entries, entries),
        );

        for l in st.wall_loads.iter_mut() {
            *l = WallLoad::default();
        }
        let mut ranges = Vec::with_capacity(n_wp);
        let mut entries = Vec::with_capacity(st.wall_pairs.entries.len());
        let mut p = 0usize;
        let wear_dt = if closes_step { dt } else { 0.0 };
        for ch in wchunks {
            let mut tf = ch.triangle_forces.iter().zip(&ch.triangle_wear);
            for (f, len) in ch.forces.iter().zip(&ch.lens) {
                let [i, w] = st.wall_pairs.pairs[p];
                if *len > 0 {
                    st.bodies.force[i as usize] -= f.force_on_b;
                    st.bodies.torque[i as usize] += f.moment_on_a;
                    let load = &mut st.wall_loads[w as usize];
                    load.force_n += f.force_on_b;
                    load.moment_nm += f.moment_on_b;
                    let sums = &mut st.triangle_force_sum[w as usize];
                    let wear = &mut st.wall_wear[w as usize];
                    for _ in 0..*len {
                        if let Some((&(t, fc), &[f_n, power])) = tf.next() {
                            let t = t as usize;
                            sums[t] += fc;
                            wear.normal_force_sum_n[t] += f_n;
                            wear.work_j[t] += power * wear_dt;
                        }
                    }
                }
                ranges.push([entries.len() as u32, *len]);
                p += 1;
            }
            entries.extend_from_slice(&ch.history);
            st.events.core_penetrations += ch.penetrations;
        }
        st.wall_pairs.ranges = ranges;
        st.wall_pairs.entries = entries;
        for (sum, load) in st.wall_sample_sum.iter_mut().zip(&st.wall_loads) {
            sum.force_n += load.force_n;
            sum.moment_nm += load.moment_nm;
        }
        st.wall_sample_steps += 1;
        st.triangle_steps += 1;
        self.times.body_contacts_s += (t1 - t0).as_secs_f64();
        self.times.wall_contacts_s += (t2 - t1).as_secs_f64();
        self.times.reduce_s += t2.elapsed().as_secs_f64();
        if let Some(bonds) = st.bonds.as_mut() {
            let b = &mut st.bodies;
            let states = BodyStates {
                positions_m: &b.position,
                orientations: &b.rotation,
                velocities_m_s: &b.velocity,
                angular_velocities_rad_s: &self.omega,
            };
            let mut run = || bonds.accumulate(&states, &mut b.force, &mut b.torque);
            let report = match pool {
                Some(pool) => pool.install(run),
                None => run(),
            }?;
            st.bond_energy_j = report.elastic_energy_j;
            if !report.broken_faces.is_empty() {
                st.rebuild_pending = true;
                st.broken_faces.extend_from_slice(&report.broken_faces);
            }
        }
        Ok(())
    }

    /// One velocity-Verlet step on the CPU (the reference backend's step).
    ///
    /// # Errors
    /// [`DemError::NonFinite`] when a body's state is no longer finite.
    pub fn step(&mut self, pool: &rayon::ThreadPool) -> Result<(), DemError> {
        let dt = self.config.time_step_s;
        let g = self.config.gravity_m_s2;
        let t_start = std::time::Instant::now();
        {
            let b = &mut self.state.bodies;
            let omega = &mut self.omega;
            pool.install(|| {
                b.position
                    .par_iter_mut()
                    .zip(b.velocity.par_iter_mut())
                    .zip(b.rotation.par_iter_mut())
                    .zip(b.angular_momentum_body.par_iter_mut())
                    .zip(b.force.par_iter().zip(omega.par_iter_mut()))
                    .zip(
                        b.torque.par_iter().zip(
                            b.mass_kg
                                .par_iter()
                                .zip(b.inertia_kg_m2.par_iter().zip(b.active.par_iter())),
                        ),
                    )
                    .with_min_len(256)
                    .for_each(
                        |(((((x, v), q), l), (f, w)), (t, (m, (inertia, active))))| {
                            if *active {
                                kick(v, l, *q, *f, *t, *m, g, 0.5 * dt);
                                *x += *v * dt;
                                free_rotation(q, l, *inertia, dt);
                            }
                            *w = angular_velocity(*q, *l, *inertia);
                        },
                    )
            });
        }
        self.cores_stale = true;
        self.state.time_s = self.config.time_step_s * (self.state.step + 1) as f64;
        self.state.step += 1;
        self.pose_walls();
        self.check_bodies(pool)?;
        let t_broad = std::time::Instant::now();
        let moved = {
            let b = &self.state.bodies;
            // A core point moves by at most |Δx| + θ ρ (θ the rotation angle since the
            // rebuild, ρ the core radius).
            let body = pool.install(|| {
                (0..b.len())
                    .into_par_iter()
                    .with_min_len(1024)
                    .filter(|&i| b.active[i])
                    .map(|i| {
                        // θ = 2 asin |v| for the relative rotation's vector part v, and
                        // 2 asin x <= π x: the cheap bound, exact θ only where it matters.
                        let dq =
                            self.state.verlet_reference_rotation[i].conjugate() * b.rotation[i];
                        let dx = (b.position[i] - self.state.verlet_reference[i]).length();
                        let rho = b.core_radius_m[i];
                        let mut d = dx + std::f64::consts::PI * dq.xyz().length() * rho;
                        if d > 0.25 * self.skin_m {
                            d = dx
                                + b.rotation[i]
                                    .angle_between(self.state.verlet_reference_rotation[i])
                                    * rho;
                        }
                        if d.is_finite() { d } else { f64::INFINITY }
                    })
                    // The maximum is exact, so any reduction order gives the same value.
                    .reduce(|| 0.0, f64::max)
            });
            let wall = self
                .posed
                .iter()
                .zip(&self.state.wall_reference)
                .map(|(p, r)| max_displacement(r, &p.vertices))
                .fold(0.0, f64::max);
            body + wall
        };
        if self.state.rebuild_pending || moved > 0.5 * self.skin_m {
            self.rebuild(Some(pool));
        }
        let t_forces = std::time::Instant::now();
        self.compute_forces(Some(pool), true)?;
        let t_kick = std::time::Instant::now();
        {
            let b = &mut self.state.bodies;
            let omega = &mut self.omega;
            pool.install(|| {
                b.velocity
                    .par_iter_mut()
                    .zip(b.angular_momentum_body.par_iter_mut())
                    .zip(b.rotation.par_iter().zip(omega.par_iter_mut()))
                    .zip(b.force.par_iter().zip(b.torque.par_iter()))
                    .zip(
                        b.mass_kg
                            .par_iter()
                            .zip(b.inertia_kg_m2.par_iter().zip(b.active.par_iter())),
                    )
                    .with_min_len(256)
                    .for_each(|((((v, l), (q, w)), (f, t)), (m, (inertia, active)))| {
                        if *active {
                            kick(v, l, *q, *f, *t, *m, g, 0.5 * dt);
                        }
                        *w = angular_velocity(*q, *l, *inertia);
                    })
            });
        }
        self.times.integrate_s +=
            (t_broad - t_start).as_secs_f64() + t_kick.elapsed().as_secs_f64();
        self.times.broad_phase_s += (t_forces - t_broad).as_secs_f64();
        self.times.steps += 1;
        Ok(())
    }

    /// Time spent per phase since the world was built (or the last reset).
    pub fn phase_times(&self) -> PhaseTimes {
        self.times
    }

    /// Resets the phase timers.
    pub fn reset_phase_times(&mut self) {
        self.times = PhaseTimes::default();
    }

    /// NaN guard and domain check: a body whose centre left the domain is deactivated
    /// (counted in [`Events::left_domain`]).
    fn check_bodies(&mut self, pool: &rayon::ThreadPool) -> Result<(), DemError> {
        let (lo, hi) = (self.config.domain_min_m, self.config.domain_max_m);
        let step = self.state.step;
        let b = &mut self.state.bodies;
        // The first body needing attention, found in parallel (usually none).
        let flagged = |i: usize| {
            b.active[i]
                && !(b.position[i].is_finite()
                    && b.velocity[i].is_finite()
                    && b.angular_momentum_body[i].is_finite()
                    && b.rotation[i].is_finite()
                    && !b.position[i].cmplt(lo).any()
                    && !b.position[i].cmpgt(hi).any())
        };
        let Some(first) = pool.install(|| {
            (0..b.len())
                .into_par_iter()
                .with_min_len(1024)
                .position_first(flagged)
        }) else {
            return Ok(());
        };
        for i in first..b.len() {
            if !b.active[i] {
                continue;
            }
            if !(b.position[i].is_finite()
                && b.velocity[i].is_finite()
                && b.angular_momentum_body[i].is_finite()
                && b.rotation[i].is_finite())
            {
                return Err(DemError::NonFinite { body: i, step });
            }
            let x = b.position[i];
            if x.cmplt(lo).any() || x.cmpgt(hi).any() {
                deactivate(b, &mut self.omega, i);
                self.state.events.left_domain += 1;
                self.state.rebuild_pending = true;
            }
        }
        Ok(())
    }

    /// Adds a rock as bonded tetrahedral elements: one body per tetrahedron of `mesh`
    /// (world coordinates; cores shrunk by `dilation_radius_m`, mass and inertia of the
    /// tetrahedra at `density_kg_m3`), moving with the rigid velocity field
    /// `v + ω × (x − c)` about the elements' centre of mass c, bonded across every shared
    /// face by `law`. All bonded rocks of a world share one law (the first call sets it).
    /// Returns the new bodies' indices.
    ///
    /// # Errors
    /// Invalid mesh or density, thin elements, a law different from the world's, and the
    /// errors of [`World::add_bodies`].
    pub fn add_bonded_rock(
        &mut self,
        mesh: &TetMesh,
        dilation_radius_m: f64,
        density_kg_m3: f64,
        law: &SpringLaw,
        velocity_m_s: DVec3,
        angular_velocity_rad_s: DVec3,
    ) -> Result<std::ops::Range<usize>, DemError> {
        if let Some(bonds) = &self.state.bonds
            && bonds.law() != law
        {
            return Err(DemError::InvalidConfig(
                "all bonded rocks of a world share one bond law".into(),
            ));
        }
        let rock = BreakableRock::from_mesh(mesh, density_kg_m3)?;
        let centre = rock.centre_of_mass_mesh_m;
        let mut inits = Vec::with_capacity(mesh.tets.len());
        for t in 0..mesh.tets.len() {
            let corners = mesh.tet_points(t).map(|p| DVec3::new(p[0], p[1], p[2]));
            let mut init = BodyInit::tetrahedron(corners, dilation_radius_m, density_kg_m3)?;
            init.velocity_m_s =
                velocity_m_s + angular_velocity_rad_s.cross(init.center_of_mass_m - centre);
            init.angular_velocity_rad_s = angular_velocity_rad_s;
            inits.push(init);
        }
        // Bonds first (from the exact frames the bodies get), so that the new elements
        // never see each other as contacts.
        let range = self.push_bodies(inits)?;
        let first = range.start;
        let b = &self.state.bodies;
        let frames: Vec<ElementFrame> = range
            .clone()
            .map(|i| ElementFrame {
                position_m: b.position[i],
                orientation: b.rotation[i],
            })
            .collect();
        let bonds = self.state.bonds.get_or_insert_with(|| BondSet::new(*law));
        bonds.add_rocks(&[BondedRock {
            mesh,
            first_element: first as u32,
            frames: &frames,
        }])?;
        self.settle_new_bodies(first)?;
        self.state.rocks.push(RockRecord {
            rock_id: first as u32,
            first_body: first as u32,
            bodies: range.len() as u32,
        });
        Ok(range)
    }

    /// The mesh `mesh_world`, given in world coordinates at body i's *current* pose, in
    /// body i's frame (origin at its centre of mass, its principal axes): what
    /// [`World::break_rock`] takes. Call it when the rigid rock is added.
    pub fn to_body_frame(&self, i: usize, mesh_world: &TetMesh) -> TetMesh {
        let b = &self.state.bodies;
        let (x, q) = (b.position[i], b.rotation[i].conjugate());
        TetMesh {
            nodes: mesh_world
                .nodes
                .iter()
                .map(|p| (q * (DVec3::new(p[0], p[1], p[2]) - x)).to_array())
                .collect(),
            tets: mesh_world.tets.clone(),
        }
    }

    /// The breakable trigger: replaces rigid body i by the bonded elements of
    /// `mesh_body` (its element mesh in the body's frame, see [`World::to_body_frame`]),
    /// placed at the body's pose and given its velocity field `v + ω × (x_e − x)`, `ω`.
    /// Body i is deactivated (it keeps its index, like a body that left the domain).
    /// Linear and angular momentum are conserved to the difference between the rigid
    /// body's mass properties and the sum of the elements' (round-off when the mesh fills
    /// the body's shape exactly).
    ///
    /// # Errors
    /// An inactive or unknown body, and the errors of [`World::add_bonded_rock`].
    pub fn break_rock(
        &mut self,
        i: usize,
        mesh_body: &TetMesh,
        dilation_radius_m: f64,
        density_kg_m3: f64,
        law: &SpringLaw,
    ) -> Result<std::ops::Range<usize>, DemError> {
        let b = &mut self.state.bodies;
        if i >= b.len() || !b.active[i] {
            return Err(DemError::InvalidBody {
                body: i,
                reason: "only an active rigid body can be broken into elements".into(),
            });
        }
        let (x, q, v, w) = (b.position[i], b.rotation[i], b.velocity[i], self.omega[i]);
        let world = TetMesh {
            nodes: mesh_body
                .nodes
                .iter()
                .map(|p| (x + q * DVec3::new(p[0], p[1], p[2])).to_array())
                .collect(),
            tets: mesh_body.tets.clone(),
        };
        deactivate(b, &mut self.omega, i);
        self.state.rebuild_pending = true;
        // The velocity field about the body's centre; add_bonded_rock uses the elements'
        // centre, which is the same point for a mesh that fills the body.
        let rock = BreakableRock::from_mesh(&world, density_kg_m3)?;
        let v_c = v + w.cross(rock.centre_of_mass_mesh_m - x);
        let range = self.add_bonded_rock(&world, dilation_radius_m, density_kg_m3, law, v_c, w)?;
        if let Some(record) = self.state.rocks.last_mut() {
            // The elements keep the rock's identity: the rigid body they replace.
            record.rock_id = i as u32;
        }
        Ok(range)
    }

    /// Removes bodies from the run (e.g. fragments that left a crusher's discharge): each
    /// is deactivated like a body that left the domain (it keeps its index, its last
    /// position and no velocity) but is not counted in [`Events::left_domain`], and its
    /// face bonds are retired ([`krossa_fracture::BondSet::retire_elements`]: no longer
    /// evaluated, so removed fragments cost nothing). Returns the number of bodies that
    /// were active. Remove a bonded fragment whole (all the elements its unbroken bonds
    /// join), or the bonds it had to the rest stop holding.
    pub fn remove_bodies(&mut self, bodies: &[usize]) -> usize {
        let mut removed = 0;
        let mut retired = Vec::new();
        let b = &mut self.state.bodies;
        for &i in bodies {
            if i < b.len() && b.active[i] {
                retired.push(i as u32);
                deactivate(b, &mut self.omega, i);
                removed += 1;
            }
        }
        if removed > 0 {
            self.state.rebuild_pending = true;
            if let Some(bonds) = self.state.bonds.as_mut() {
                bonds.retire_elements(&retired);
            }
        }
        removed
    }

    /// The face bonds (`None` before the first bonded rock).
    pub fn bonds(&self) -> Option<&BondSet> {
        self.state.bonds.as_ref()
    }

    /// The faces broken since the last call (for a fragment tracker), emptying the list.
    pub fn take_broken_faces(&mut self) -> Vec<u32> {
        std::mem::take(&mut self.state.broken_faces)
    }

    /// Excludes the contact between bodies a and b (e.g. bonded elements) until
    /// [`World::include_pair`].
    pub fn exclude_pair(&mut self, a: u32, b: u32) {
        let p = [a.min(b), a.max(b)];
        if let Err(k) = self.state.excluded.binary_search(&p) {
            self.state.excluded.insert(k, p);
            self.state.rebuild_pending = true;
        }
    }

    /// Lets bodies a and b interact by contact again (e.g. after their bond broke).
    pub fn include_pair(&mut self, a: u32, b: u32) {
        let p = [a.min(b), a.max(b)];
        if let Ok(k) = self.state.excluded.binary_search(&p) {
            self.state.excluded.remove(k);
            self.state.rebuild_pending = true;
        }
    }

    /// Sets the velocity and angular velocity (world) of body i, e.g. to hand a rock's
    /// velocity field to the elements that replace it. Not validated here: a non-finite
    /// value is caught by the next step's guard.
    pub fn set_velocity(&mut self, i: usize, velocity_m_s: DVec3, angular_velocity_rad_s: DVec3) {
        let b = &mut self.state.bodies;
        if i < b.len() {
            b.velocity[i] = velocity_m_s;
            b.angular_momentum_body[i] =
                b.inertia_kg_m2[i] * (b.rotation[i].conjugate() * angular_velocity_rad_s);
            self.omega[i] = angular_velocity_rad_s;
        }
    }

    /// Settings.
    pub fn config(&self) -> &DemConfig {
        &self.config
    }
    /// Walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }
    /// Walls placed at the current time.
    pub fn posed_walls(&self) -> &[PosedWall] {
        &self.posed
    }
    /// The state.
    pub fn state(&self) -> &WorldState {
        &self.state
    }
    /// The bodies.
    pub fn bodies(&self) -> &Bodies {
        &self.state.bodies
    }
    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.state.time_s
    }
    /// Verlet skin in use (m).
    pub fn skin_m(&self) -> f64 {
        self.skin_m
    }
    /// World angular velocity of body i.
    pub fn angular_velocity(&self, i: usize) -> DVec3 {
        self.omega[i]
    }
    /// Number of live feature contacts (body-body, body-wall).
    pub fn contact_counts(&self) -> (usize, usize) {
        (
            self.state.pairs.contact_count(),
            self.state.wall_pairs.contact_count(),
        )
    }
    /// The body-body contact law.
    pub fn body_law(&self) -> &ContactLaw {
        &self.body_law
    }

    /// World angular momentum of body i about its centre of mass.
    pub fn angular_momentum(&self, i: usize) -> DVec3 {
        self.state.bodies.rotation[i] * self.state.bodies.angular_momentum_body[i]
    }

    /// Kinetic energy of the active bodies (translation + rotation, J).
    pub fn kinetic_energy(&self) -> f64 {
        let b = &self.state.bodies;
        (0..b.len())
            .filter(|&i| b.active[i])
            .map(|i| {
                0.5 * b.mass_kg[i] * b.velocity[i].length_squared()
                    + rotational_energy(b.angular_momentum_body[i], b.inertia_kg_m2[i])
            })
            .sum()
    }

    /// The average wall loads since the last call (over the steps since then) and resets
    /// the sums; `None` if no step was summed. Closes the sample interval of the peak
    /// pressures ([`WallWear::peak_pressure_pa`]) too.
    pub fn take_wall_samples(&mut self) -> Option<Vec<WallLoad>> {
        let n = self.state.wall_sample_steps;
        if n == 0 {
            return None;
        }
        let out = self
            .state
            .wall_sample_sum
            .iter_mut()
            .map(|s| {
                let avg = WallLoad {
                    force_n: s.force_n / n as f64,
                    moment_nm: s.moment_nm / n as f64,
                };
                *s = WallLoad::default();
                avg
            })
            .collect();
        for (wear, wall) in self.state.wall_wear.iter_mut().zip(&self.walls) {
            wear.close_sample(n, &wall.mesh);
        }
        self.state.wall_sample_steps = 0;
        Some(out)
    }

    /// Per wall and triangle, the average force since the last call (N), and resets.
    pub fn take_triangle_forces(&mut self) -> Vec<Vec<DVec3>> {
        let n = self.state.triangle_steps.max(1) as f64;
        let out = self
            .state
            .triangle_force_sum
            .iter_mut()
            .map(|v| {
                let avg = v.iter().map(|f| *f / n).collect();
                v.iter_mut().for_each(|f| *f = DVec3::ZERO);
                avg
            })
            .collect();
        self.state.triangle_steps = 0;
        out
    }

    /// Per wall, the cumulative wear record: wear work (J), peak interval-mean normal
    /// pressure (Pa) per triangle; see [`World::wear_depth_m`] for the depth.
    pub fn wall_wear(&self) -> &[WallWear] {
        &self.state.wall_wear
    }

    /// Archard wear depth of each triangle of wall `w` (m): (k_w/H) W / A, with the
    /// wall's [`Wall::wear_coefficient_per_pa`]. Empty for an unknown wall.
    pub fn wear_depth_m(&self, w: usize) -> Vec<f64> {
        match (self.walls.get(w), self.state.wall_wear.get(w)) {
            (Some(wall), Some(wear)) => wear.depth_m(wall.wear_coefficient_per_pa, &wall.mesh),
            _ => Vec::new(),
        }
    }

    /// The checkpoint of the dynamic state: the binary format of [`crate::CheckpointHeader`]
    /// (header with the format version, the world's scenario hash, step and time; then the
    /// state in MessagePack, each distinct core once). Floats round-trip bit for bit.
    ///
    /// # Errors
    /// [`DemError::Checkpoint`] if serialisation fails.
    pub fn checkpoint_bytes(&self) -> Result<Vec<u8>, DemError> {
        crate::checkpoint::encode(&self.state, &self.shape_faces, self.scenario_hash)
    }

    /// The identity of the scenario this world was built from ([`crate::build_world`]
    /// sets it to [`crate::Scenario::content_hash`]; 0 for a world built directly).
    pub fn scenario_hash(&self) -> u64 {
        self.scenario_hash
    }

    /// Sets the scenario identity written into checkpoints and required of restored ones.
    pub fn set_scenario_hash(&mut self, hash: u64) {
        self.scenario_hash = hash;
    }

    /// Restores a state written by [`World::checkpoint_bytes`] into a world built from the
    /// same scenario (settings and walls); the continuation is bit-identical to the
    /// uninterrupted run. On error the world is unchanged.
    ///
    /// # Errors
    /// [`DemError::CheckpointFormat`] (with the byte offset) for a truncated, corrupt or
    /// foreign file, [`DemError::CheckpointVersion`] for another format version,
    /// [`DemError::CheckpointScenario`] for a checkpoint of another scenario, and
    /// [`DemError::Checkpoint`] for a state that does not fit this world's walls or is
    /// inconsistent.
    pub fn restore_checkpoint(&mut self, bytes: &[u8]) -> Result<(), DemError> {
        let (mut state, shape_faces) = crate::checkpoint::decode(bytes, self.scenario_hash)?;
        if state.wall_loads.len() != self.walls.len()
            || state.wall_sample_sum.len() != self.walls.len()
            || state.triangle_force_sum.len() != self.walls.len()
            || state
                .triangle_force_sum
                .iter()
                .zip(&self.walls)
                .any(|(t, w)| t.len() != w.mesh.triangles().len())
            || state.wall_wear.len() != self.walls.len()
            || state
                .wall_wear
                .iter()
                .zip(&self.walls)
                .any(|(r, w)| !r.fits(w.mesh.triangles().len()))
            || state.wall_reference.len() != self.walls.len()
            || state
                .wall_reference
                .iter()
                .zip(&self.walls)
                .any(|(r, w)| r.len() != w.mesh.vertices().len())
        {
            return Err(DemError::Checkpoint(
                "the checkpoint's walls do not match this scenario's walls".into(),
            ));
        }
        let n = state.bodies.len();
        let b = &state.bodies;
        if [
            b.shape.len(),
            b.velocity.len(),
            b.rotation.len(),
            b.angular_momentum_body.len(),
            b.mass_kg.len(),
            b.inertia_kg_m2.len(),
            b.dilation_m.len(),
            b.active.len(),
            b.force.len(),
            b.torque.len(),
        ]
        .iter()
        .any(|&l| l != n)
            || b.shape.iter().any(|&s| s as usize >= b.shapes.len())
            || state.verlet_reference.len() != n
            || state.verlet_reference_rotation.len() != n
        {
            return Err(DemError::Checkpoint("inconsistent body arrays".into()));
        }
        check_pair_lists(&state, &self.walls)?;
        state.bodies.core_radius_m = b
            .shape
            .iter()
            .map(|&s| state.bodies.shapes[s as usize].bounding_radius())
            .collect();
        self.state = state;
        self.shape_faces = shape_faces;
        self.cores_stale = true;
        self.adjacency_stale = true;
        self.update_skin();
        self.check_time_step()?;
        self.pose_walls();
        self.omega = self.compute_omega();
        Ok(())
    }
}

/// Takes body i out of the run: inactive, at rest, no force (it keeps its index and its
/// last pose). The one place that does it, for a body that left the domain, a rigid rock
/// replaced by its elements and a removed body.
fn deactivate(b: &mut Bodies, omega: &mut [DVec3], i: usize) {
    b.active[i] = false;
    b.velocity[i] = DVec3::ZERO;
    b.angular_momentum_body[i] = DVec3::ZERO;
    b.force[i] = DVec3::ZERO;
    b.torque[i] = DVec3::ZERO;
    if let Some(w) = omega.get_mut(i) {
        *w = DVec3::ZERO;
    }
}

/// Checks that the pair lists of a restored state only name bodies, walls and triangles
/// that exist, and that their ranges lie inside their arrays (so no later step indexes
/// out of bounds).
fn check_pair_lists(state: &WorldState, walls: &[Wall]) -> Result<(), DemError> {
    let n = state.bodies.len() as u32;
    let bad = |what: &str| Err(DemError::Checkpoint(format!("inconsistent {what}")));
    let ranges_fit = |ranges: &[[u32; 2]], len: usize| {
        ranges.iter().all(|r| {
            (r[0] as usize)
                .checked_add(r[1] as usize)
                .is_some_and(|e| e <= len)
        })
    };
    let p = &state.pairs;
    if p.ranges.len() != p.pairs.len()
        || !ranges_fit(&p.ranges, p.entries.len())
        || p.pairs
            .iter()
            .any(|q| q[0] >= n || q[1] >= n || q[0] == q[1])
        || p.pairs.windows(2).any(|w| w[0] >= w[1])
    {
        return bad("body pair list");
    }
    let wp = &state.wall_pairs;
    if wp.ranges.len() != wp.pairs.len()
        || !ranges_fit(&wp.ranges, wp.entries.len())
        || wp.pairs.windows(2).any(|w| w[0] >= w[1])
        || wp
            .pairs
            .iter()
            .any(|q| q[0] >= n || q[1] as usize >= walls.len())
        || state.wall_pair_triangle_ranges.len() != wp.pairs.len()
        || !ranges_fit(
            &state.wall_pair_triangle_ranges,
            state.wall_pair_triangles.len(),
        )
        || wp
            .pairs
            .iter()
            .zip(&state.wall_pair_triangle_ranges)
            .any(|(q, r)| {
                let count = walls[q[1] as usize].mesh.triangles().len() as u32;
                state.wall_pair_triangles[r[0] as usize..(r[0] + r[1]) as usize]
                    .iter()
                    .any(|&t| t >= count)
            })
    {
        return bad("wall pair list");
    }
    if state.excluded.iter().any(|q| q[0] >= n || q[1] >= n)
        || state.excluded.windows(2).any(|w| w[0] >= w[1])
    {
        return bad("excluded pair list");
    }
    Ok(())
}
