//! The world: configuration, walls, and the structure-of-arrays state a checkpoint holds
//! (bodies, contact histories, bonds, wall loads and sample sums, wear, events); changes
//! made between steps (bodies added, broken, removed; velocities set; checkpoints
//! restored). Stepping is a backend's ([`crate::Backend::advance`]); what a backend
//! derives to step (posed walls and cores, gather lists, pair caches, scratch) is the
//! backend's, never the world's.
//!
//! What of the broad phase stays in [`WorldState`], and why: the candidate pair lists
//! are the keys of the contact histories (the tangential springs are physics); the Verlet
//! reference (body poses and wall vertices at the last rebuild) and `rebuild_pending`
//! decide at which step the next rebuild happens, and a resumed run is bit-identical only
//! if it rebuilds at the same steps (the candidate lists, the rebuild count and the pair
//! caches' reuse all follow from it); the candidate triangles of each wall pair are the
//! wall pairs' part of that same list (a wall pair is a body and a wall with triangles in
//! range at the rebuild). Everything else the step uses is re-derived from these.
//!
//! **Invariant:** every change of the state outside a step gives the world a new revision
//! ([`World::mark_changed`]); a backend re-derives its data when the revision is not the
//! one it stamped after its last step.

use std::sync::atomic::{AtomicU64, Ordering};

use glam::{DQuat, DVec3};
use krossa_contact::{ContactLaw, ContactParams, ConvexShape, Material, PairHistory, PosedWall};
use krossa_fracture::{BondSet, BondedRock, BreakableRock, ElementFrame, SpringLaw};
use krossa_geometry::TetMesh;
use serde::{Deserialize, Serialize};

use crate::DemError;
use crate::body::BodyInit;
use crate::integrate::{angular_velocity, rotational_energy};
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
    /// Non-viscous (Cundall's "local") damping coefficient α in [0, 1): after the forces of
    /// a step, each component of a body's net force F + m g and net torque τ is reduced by
    /// α times its magnitude against the sign of the body's velocity (angular velocity)
    /// component, F_d = −α |F| sign(v). It removes kinetic energy at a rate that does not
    /// depend on how fast the bodies move, so a quasi-static test converges in its loading
    /// speed (a viscous damping adds a stress that grows with the rate). 0 (the default)
    /// turns it off and leaves the step unchanged bit for bit: it is a tool for
    /// quasi-static tests (the Brazilian disc), not part of the rock model.
    pub local_damping: f64,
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
            local_damping: 0.0,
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

/// A DEM world: settings, walls and the checkpointed state, and nothing a backend derives
/// to step it (posed walls and cores, gather lists, pair caches, scratch: those belong to
/// the backend, e.g. [`crate::CpuBackend`]). A world is stepped only through
/// [`crate::Backend::advance`].
#[derive(Clone, Debug)]
pub struct World {
    pub(crate) config: DemConfig,
    pub(crate) walls: Vec<Wall>,
    pub(crate) state: WorldState,
    /// The body-body law (from `config`).
    pub(crate) body_law: ContactLaw,
    /// The body-wall law (from `config`).
    pub(crate) wall_law: ContactLaw,
    /// Verlet skin (m): from `config` and the bodies' radii, set when bodies are added.
    pub(crate) skin_m: f64,
    time_step_warning: Option<(f64, f64)>,
    /// Per shape slot, the face loops its core was built from (what a checkpoint stores
    /// to rebuild the core bit for bit).
    shape_faces: Vec<Vec<Vec<u32>>>,
    /// Identity of the scenario the world was built from (0: none), written into and
    /// checked against checkpoints.
    scenario_hash: u64,
    /// Stamp of the last change (see [`World::mark_changed`]).
    revision: u64,
}

/// The source of world revisions: unique over the process, so two worlds share a
/// revision only as clones of one another, unchanged since.
static NEXT_REVISION: AtomicU64 = AtomicU64::new(1);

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
        if !(config.local_damping >= 0.0 && config.local_damping < 1.0) {
            return Err(DemError::InvalidConfig(format!(
                "local_damping must be in [0, 1), got {}",
                config.local_damping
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
            skin_m: 0.0,
            time_step_warning: None,
            shape_faces: Vec::new(),
            scenario_hash: 0,
            revision: 0,
        };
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

    /// Pushes bodies; the world takes a new revision first, so that a push that fails half
    /// way leaves no backend trusting its derived data.
    fn push_bodies(&mut self, bodies: Vec<BodyInit>) -> Result<std::ops::Range<usize>, DemError> {
        self.mark_changed();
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
    /// from index `first` on: the pair lists and forces by the CPU reference code, serially
    /// ([`crate::cpu`]), so the state is complete whichever backend steps the world next.
    fn settle_new_bodies(&mut self, first: usize) -> Result<(), DemError> {
        self.update_skin();
        self.check_time_step()?;
        crate::cpu::settle(self, first)
    }

    /// Gives the world a new revision: every change of the state made outside a step
    /// calls it, and a backend after stepping, so a backend's derived data are current
    /// exactly when the revision is the one it last saw. Returns the new revision.
    pub(crate) fn mark_changed(&mut self) -> u64 {
        self.revision = NEXT_REVISION.fetch_add(1, Ordering::Relaxed);
        self.revision
    }

    /// Changes wall `w`'s velocity from now on: linearly over `ramp_s` from the velocity
    /// its motion has now to `velocity_m_s` ([`WallMotion::SpeedChange`], continuous in
    /// displacement and velocity). For translating walls (a rotating wall's rotation is
    /// dropped: refused).
    ///
    /// # Errors
    /// [`DemError::InvalidConfig`] for a wall index out of range, a rotating wall, or a
    /// non-finite velocity or ramp; the world is then unchanged.
    pub fn change_wall_speed(
        &mut self,
        w: usize,
        velocity_m_s: DVec3,
        ramp_s: f64,
    ) -> Result<(), DemError> {
        let wall = self.walls.get(w).ok_or_else(|| {
            DemError::InvalidConfig(format!("wall {w}: only {} walls", self.walls.len()))
        })?;
        let t = self.time_s();
        let (_, offset_m, rotation, velocity_before_m_s, omega) = wall.motion.state(t);
        if omega != DVec3::ZERO || rotation != DQuat::IDENTITY {
            return Err(DemError::InvalidConfig(format!(
                "wall `{}`: only a translating wall's speed can be changed",
                wall.name
            )));
        }
        let motion = WallMotion::SpeedChange {
            offset_m,
            at_s: t,
            velocity_before_m_s,
            ramp_s,
            velocity_m_s,
        };
        crate::scenario::check_motion(&format!("walls[{w}].motion"), &motion)
            .map_err(|e| DemError::InvalidConfig(format!("wall `{}`: {e}", wall.name)))?;
        self.walls[w].motion = motion;
        self.mark_changed();
        Ok(())
    }

    /// The world's revision ([`World::mark_changed`]).
    pub(crate) fn revision(&self) -> u64 {
        self.revision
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
    /// 0.17 √(min(m, I_min/ρ²) / k), k their translational stiffness, and to the stability
    /// limit of that oscillator with the springs' viscous damping c = β k,
    /// (2/ω)(√(1 + ξ²) − ξ) with ω = √(k/m), ξ = β ω / 2, which is the smaller for small
    /// elements (ξ > 5.8). With local damping α ([`DemConfig::local_damping`]) the
    /// forces are up to 1 + α times larger: k and c are scaled by it. `None` without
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
        // Local damping: see below.
        let amplify = 1.0 + self.config.local_damping.max(0.0);
        dt_c /= amplify.sqrt();
        if let Some(bonds) = &self.state.bonds {
            // Each element against the sum of its bond springs (in parallel), with its
            // mass or its rotational mass I_min / ρ², whichever is smaller: the 0.17 rule,
            // and the stability limit of the damped oscillator. The springs' viscous
            // damping c = β k (Table 1's β = 1e-5 s) overdamps the highest modes of small
            // elements, ξ = β ω / 2 (ξ ≈ 9 on the default Brazilian disc), and for an
            // explicit step the limit falls to (2/ω)(√(1 + ξ²) − ξ) ≈ 1/(ξ ω) = 2/(β ω²),
            // below the 0.17 rule once ξ > 5.8. Measured on the default disc: at 0.8 ×
            // the 0.17 rule alone (0.136/ω, past the damped limit 0.111/ω) 801 springs
            // reached onset by 0.4 mm of platen approach, a tenth of the way to the peak;
            // at 0.7 × (0.119/ω) 47 did; at 0.6 × (0.102/ω) and below none did.
            //
            // Local damping α acts as (1 + α) times the force (elastic and viscous alike)
            // on a body whose force opposes its velocity: ω and ξ both grow by √(1 + α),
            // so the damped limit shrinks by up to 1 + α, the 0.17 rule by √(1 + α).
            // (Measured: β = 1e-5 s with α = 0.3 at 0.8 × the estimate scaled by √1.3
            // alone had 2,000 springs at onset at 0.83 mm.)
            let beta = bonds.law().damping_beta_s.max(0.0);
            for (i, k_e) in bonds.element_stiffness_n_m().iter().enumerate() {
                if *k_e > 0.0 && i < b.len() {
                    let rho = b.core_radius_m[i] + b.dilation_m[i];
                    let m = b.mass_kg[i].min(b.inertia_kg_m2[i].min_element() / (rho * rho));
                    let omega = (k_e * amplify / m).sqrt();
                    let xi = 0.5 * beta * amplify * (k_e / m).sqrt();
                    let damped = 2.0 / omega * ((1.0 + xi * xi).sqrt() - xi);
                    dt_c = dt_c.min((0.17 / omega).min(damped));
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

    /// The largest overlap allowed between bodies when they are added (m):
    /// [`DemConfig::max_initial_overlap_m`], by default a quarter of the smallest
    /// dilation radius.
    pub(crate) fn initial_overlap_tolerance(&self) -> f64 {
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
        let w = angular_velocity(
            b.rotation[i],
            b.angular_momentum_body[i],
            b.inertia_kg_m2[i],
        );
        let (x, q, v) = (b.position[i], b.rotation[i], b.velocity[i]);
        let world = TetMesh {
            nodes: mesh_body
                .nodes
                .iter()
                .map(|p| (x + q * DVec3::new(p[0], p[1], p[2])).to_array())
                .collect(),
            tets: mesh_body.tets.clone(),
        };
        deactivate(b, i);
        self.mark_changed();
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
                deactivate(b, i);
                removed += 1;
            }
        }
        if removed > 0 {
            self.mark_changed();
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
            self.mark_changed();
        }
    }

    /// Lets bodies a and b interact by contact again (e.g. after their bond broke).
    pub fn include_pair(&mut self, a: u32, b: u32) {
        let p = [a.min(b), a.max(b)];
        if let Ok(k) = self.state.excluded.binary_search(&p) {
            self.state.excluded.remove(k);
            self.state.rebuild_pending = true;
            self.mark_changed();
        }
    }

    /// Sets the velocity and angular velocity (world) of body i, e.g. to hand a rock's
    /// velocity field to the elements that replace it. Not validated here: a non-finite
    /// value is caught by the next step's guard. The state keeps the angular momentum
    /// I (Rᵀ ω), so [`World::angular_velocity`] reads ω back to round-off.
    pub fn set_velocity(&mut self, i: usize, velocity_m_s: DVec3, angular_velocity_rad_s: DVec3) {
        let b = &mut self.state.bodies;
        if i < b.len() {
            b.velocity[i] = velocity_m_s;
            b.angular_momentum_body[i] =
                b.inertia_kg_m2[i] * (b.rotation[i].conjugate() * angular_velocity_rad_s);
            self.mark_changed();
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
    /// Wall `w` placed at the current time (`None` for an unknown wall): the same
    /// posed wall, bit for bit, that the step uses.
    pub fn posed_wall(&self, w: usize) -> Option<PosedWall> {
        let wall = self.walls.get(w)?;
        let mut posed = PosedWall::default();
        wall.pose_at(self.state.time_s, &mut posed);
        Some(posed)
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
    /// World angular velocity of body i, R (L_b / I) from the state: what the step
    /// computes after each kick.
    pub fn angular_velocity(&self, i: usize) -> DVec3 {
        let b = &self.state.bodies;
        angular_velocity(
            b.rotation[i],
            b.angular_momentum_body[i],
            b.inertia_kg_m2[i],
        )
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
        self.mark_changed();
        self.update_skin();
        self.check_time_step()
    }
}

/// Takes body i out of the run: inactive, at rest, no force (it keeps its index and its
/// last pose). The one place that does it, for a body that left the domain, a rigid rock
/// replaced by its elements and a removed body.
pub(crate) fn deactivate(b: &mut Bodies, i: usize) {
    b.active[i] = false;
    b.velocity[i] = DVec3::ZERO;
    b.angular_momentum_body[i] = DVec3::ZERO;
    b.force[i] = DVec3::ZERO;
    b.torque[i] = DVec3::ZERO;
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
