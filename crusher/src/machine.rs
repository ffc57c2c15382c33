//! The running crusher: builds the world (mantle, concave, spider as `dem` walls), and
//! at every sample instant feeds rocks, turns the rocks that entered the chamber into
//! bonded elements (the breakable trigger) and removes the fragments that left below it
//! (the discharge); it records what a crusher engineer reads: mantle force and moment
//! about the pivot, power, throughput, hold-up, the product and the liner wear.
//!
//! **Power.** The mantle's motion is a rotation about the pivot with angular velocity ω,
//! so the power of its contacts is Σ F_i · (ω × r_i) = ω · M with M the moment about the
//! pivot; the power the mantle puts into the rock is P = −ω · M_rocks→mantle. Each sample
//! takes ω at the sample's instant with the interval-mean moment (the 2 ms interval at
//! 500 Hz turns ω by 3.5° at 290 rpm: a 0.05 % difference from the exact mean of ω · M).
//! The specific energy is the energy put in (Σ P Δt) over the mass fed.
//!
//! **Invariant:** mass is conserved: fed = held up + discharged + lost (bodies that left
//! the domain, counted by the engine), to round-off (a rock's elements tile its hull).
//!
//! **Invariant:** every decision (which rock, where, when it breaks, what leaves) is
//! taken at a sample instant from the world's state and [`CrusherState`], so a run
//! restored from a checkpoint with its crusher state continues identically.

use std::collections::HashMap;

use glam::{DQuat, DVec3};
use krossa_dem::{BodyInit, DemConfig, Wall, WallLoad, WallMotion, World};
use krossa_fracture::{
    BreakTrigger, FragmentSize, FragmentTracker, PsdPoint, SpringLaw, size_distribution,
};
use krossa_geometry::TetMesh;
use serde::{Deserialize, Serialize};

use crate::chamber::{liner_wall_mesh, revolve, spider_mesh};
use crate::error::{CrusherError, Result, bad_key};
use crate::feeder::FeedRock;
use crate::scenario::{CrusherInfo, FreeRockTrial, Resolved};

/// Index of the mantle among the world's walls.
pub const MANTLE: usize = 0;
/// Index of the concave.
pub const CONCAVE: usize = 1;
/// Rocks whose elements the time-step check looks at before a run (a later rock with a
/// thinner element still stops the run with the engine's time-step error).
pub const TIME_STEP_ROCKS: u64 = 12;
/// A fragment with an element this far below the exit is discharged whole even when its
/// centre of mass is still above it (m): a damaged fragment whose elements hang on by
/// partly broken faces is strung out through the gap and would otherwise leave the
/// domain element by element.
pub const HANGING_M: f64 = 0.25;
/// Height of the feed hopper's lid above the feed level (m).
pub const LID_ABOVE_FEED_M: f64 = 0.6;
/// Magic bytes of a crusher checkpoint.
pub const CHECKPOINT_MAGIC: &[u8; 8] = b"KROSSACR";
/// Placement attempts per rock and sample before it is deferred.
pub const PLACEMENT_ATTEMPTS: u32 = 24;

/// A rock fed and still rigid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RigidRock {
    /// Its body.
    pub body: u32,
    /// Its index in the feed.
    pub rock: u64,
    /// Where its centroid was placed (m).
    pub center_m: [f64; 3],
    /// Its orientation at insertion (x, y, z, w).
    pub rotation: [f64; 4],
    /// Its sieve size (m).
    pub sieve_size_m: f64,
}

/// A piece that left the chamber.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Piece {
    /// When (s).
    pub time_s: f64,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Sieve size: the second-largest side of its oriented bounding box (m).
    pub sieve_size_m: f64,
    /// Elements (1 for a rigid rock).
    pub elements: u32,
}

/// The crusher's own state beside the world's (stored with every checkpoint).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CrusherState {
    /// The next rock of the feed.
    pub next_rock: u64,
    /// Mass fed (kg).
    pub fed_mass_kg: f64,
    /// Placements put off to a later sample because the feed zone was full.
    pub deferred: u64,
    /// Rocks fed and still rigid.
    pub rigid: Vec<RigidRock>,
    /// Rocks turned into bonded elements.
    pub rocks_broken: u64,
    /// Discharged mass (kg).
    pub discharged_mass_kg: f64,
    /// Discharged mass at the previous sample (kg).
    pub discharged_at_last_sample_kg: f64,
    /// Energy put into the rock by the mantle, Σ P Δt (J).
    pub energy_j: f64,
    /// The pieces that left, in order.
    pub product: Vec<Piece>,
    /// Time of the previous sample (s).
    pub last_sample_s: f64,
}

/// One row of `chamber.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ChamberSample {
    /// Time (s).
    pub time_s: f64,
    /// Mantle power into the rock (W).
    pub power_w: f64,
    /// Discharge rate over the interval (kg/s).
    pub throughput_kg_s: f64,
    /// Mass in the machine (kg).
    pub holdup_kg: f64,
    /// Mass fed so far (kg).
    pub fed_kg: f64,
    /// Mass discharged so far (kg).
    pub discharged_kg: f64,
    /// Active bodies (rigid rocks and elements).
    pub bodies: u64,
    /// Active bonded elements.
    pub elements: u64,
    /// Rigid rocks waiting above the chamber.
    pub rigid_rocks: u64,
    /// Broken node springs so far.
    pub broken_springs: u64,
}

impl ChamberSample {
    /// CSV header of `chamber.csv`.
    pub const HEADER: &'static str = "time_s,power_w,throughput_kg_s,holdup_kg,fed_kg,discharged_kg,bodies,elements,rigid_rocks,broken_springs";

    /// One CSV row (shortest round-trip numbers), newline-terminated.
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            self.time_s,
            self.power_w,
            self.throughput_kg_s,
            self.holdup_kg,
            self.fed_kg,
            self.discharged_kg,
            self.bodies,
            self.elements,
            self.rigid_rocks,
            self.broken_springs
        )
    }
}

/// One height bin of a liner's wear profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct WearBin {
    /// Wall index ([`MANTLE`], [`CONCAVE`]).
    pub wall: usize,
    /// Lower edge of the bin (m, the liner at rest).
    pub z_low_m: f64,
    /// Upper edge (m).
    pub z_high_m: f64,
    /// Liner area in the bin (m²).
    pub area_m2: f64,
    /// Archard wear work per area, Σ F_n |v_slip| dt / A (J/m²).
    pub work_per_area_j_m2: f64,
    /// Area-weighted mean wear depth (m).
    pub depth_m: f64,
    /// Largest interval-mean normal pressure of a triangle in the bin (Pa).
    pub peak_pressure_pa: f64,
}

/// Heights of the chamber's landmarks.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Levels {
    discharge_z: f64,
    exit_z: f64,
    trigger_z: f64,
    feed_z: f64,
    spider_z: f64,
    hopper_r: f64,
}

/// A crusher ready to run: set-up, materials, caches.
pub struct Crusher {
    resolved: Resolved,
    law: SpringLaw,
    levels: Levels,
    max_rock_radius_m: f64,
    cache: HashMap<u64, FeedRock>,
    info: CrusherInfo,
    /// The crusher's dynamic state.
    pub state: CrusherState,
}

impl Crusher {
    /// Prepares a crusher: the levels of the chamber, the bond law, the first rocks
    /// (their mass and element count for [`Crusher::info`]) and the time-step check on
    /// one rock's elements.
    ///
    /// # Errors
    /// Invalid materials, rocks that cannot be generated or meshed, a time step above
    /// twice the stable one of a rock's elements (`dem.time_step_s`), a feed the chamber
    /// cannot take (`feed.mass_rate_kg_s`).
    pub fn new(resolved: Resolved) -> Result<Self> {
        let s = &resolved.scenario;
        let law = s
            .bond
            .spring_law(s.rock.dilation_radius_m)
            .map_err(|e| bad_key("bond", e.to_string()))?;
        let (m_top, _) = resolved.liners.mantle.z_range();
        let (c_top, c_bottom) = resolved.liners.concave.z_range();
        // The crushing surface's top: the highest mantle point with r > 0.
        let mantle_rim = resolved
            .liners
            .mantle
            .points
            .iter()
            .filter(|p| p[0] > 0.0)
            .map(|p| p[1])
            .fold(f64::NEG_INFINITY, f64::max)
            + resolved.offset_z;
        let hopper_r = resolved.liners.concave.points.first().map_or(1.0, |p| p[0]);
        let mut crusher = Self {
            law,
            levels: Levels {
                discharge_z: resolved.liners.mantle.z_range().1 + resolved.offset_z,
                exit_z: c_bottom - 0.05,
                trigger_z: mantle_rim,
                spider_z: c_top.max(m_top + resolved.offset_z) + 0.1,
                feed_z: 0.0,
                hopper_r,
            },
            max_rock_radius_m: 0.0,
            cache: HashMap::new(),
            info: CrusherInfo {
                setup: s.machine.setup,
                css_m: resolved.settings.css_m,
                oss_m: resolved.settings.oss_m,
                throw_m: resolved.settings.oss_m - resolved.settings.css_m,
                speed_rpm: s.machine.speed_rpm,
                eccentric_frequency_hz: s.machine.speed_rpm / 60.0,
                spin_rpm: s.machine.spin_rpm,
                pivot_z_m: resolved.liners.pivot_z_m,
                tilt_rad: resolved.tilt,
                mantle_offset_z_m: resolved.offset_z,
                discharge_z_m: 0.0,
                exit_z_m: 0.0,
                trigger_z_m: 0.0,
                feed_z_m: 0.0,
                time_step_s: s.dem.time_step_s,
                stable_time_step_s: f64::NAN,
                free_rock_trial: None,
                duration_s: s.duration_s,
                feed_rate_kg_s: s.feed.mass_rate_kg_s,
                sample_rate_hz: s.output.sample_rate_hz,
                rock_mass_kg: 0.0,
                elements_per_rock: s.rock.elements_per_rock,
                elements_per_rock_achieved: 0.0,
                rocks_expected: 0.0,
                density_kg_m3: s.rock.density_kg_m3,
                dilation_radius_m: s.rock.dilation_radius_m,
                rock_young_modulus_pa: s.dem.body_material.young_modulus_pa,
                bond: s.bond,
            },
            resolved,
            state: CrusherState::default(),
        };
        // Sample rocks: mass, elements, size.
        const SAMPLE_ROCKS: u64 = 4;
        let (mut mass, mut elements, mut radius) = (0.0, 0.0, 0.0f64);
        for k in 0..SAMPLE_ROCKS {
            let r = crusher.rock(k)?;
            mass += r.mass_kg;
            elements += r.mesh.tets.len() as f64;
            radius = radius.max(r.radius_m);
        }
        let s = &crusher.resolved.scenario;
        let mean_mass = mass / SAMPLE_ROCKS as f64;
        let feed_time = s.feed.stop_s.unwrap_or(s.duration_s).min(s.duration_s) - s.feed.start_s;
        crusher.max_rock_radius_m = 1.5 * radius;
        let r_d = s.rock.dilation_radius_m;
        let lv = &mut crusher.levels;
        lv.feed_z = lv.spider_z + 0.1 + crusher.max_rock_radius_m + r_d;
        crusher.info.discharge_z_m = lv.discharge_z;
        crusher.info.exit_z_m = lv.exit_z;
        crusher.info.trigger_z_m = lv.trigger_z;
        crusher.info.feed_z_m = lv.feed_z;
        crusher.info.rock_mass_kg = mean_mass;
        crusher.info.elements_per_rock_achieved = elements / SAMPLE_ROCKS as f64;
        crusher.info.rocks_expected =
            (s.feed.mass_rate_kg_s * feed_time.max(0.0) / mean_mass).max(0.0);
        // Capacity: rocks must arrive slower than one per sample interval per free place
        // in the feed annulus, and the feed opening must take them.
        let annulus = std::f64::consts::PI * (lv.hopper_r.powi(2) - (0.3 * lv.hopper_r).powi(2));
        let places = (annulus / (2.2 * crusher.max_rock_radius_m).powi(2))
            .floor()
            .max(1.0);
        let fall_s = (2.0 * (2.2 * crusher.max_rock_radius_m) / 9.81).sqrt();
        let max_rate = places * mean_mass / fall_s.max(1.0 / s.output.sample_rate_hz);
        if s.feed.mass_rate_kg_s > max_rate {
            return Err(bad_key(
                "feed.mass_rate_kg_s",
                format!(
                    "{} kg/s is more than the feed zone takes (about {max_rate:.1} kg/s: {places} places for rocks of {mean_mass:.3} kg, cleared every {fall_s:.3} s)",
                    s.feed.mass_rate_kg_s
                ),
            ));
        }
        crusher.check_time_step()?;
        Ok(crusher)
    }

    /// The resolved set-up.
    pub fn info(&self) -> &CrusherInfo {
        &self.info
    }

    /// The resolved scenario.
    pub fn resolved(&self) -> &Resolved {
        &self.resolved
    }

    fn rock(&mut self, k: u64) -> Result<FeedRock> {
        if let Some(r) = self.cache.get(&k) {
            return Ok(r.clone());
        }
        let s = &self.resolved.scenario;
        let r = s.feed.rock(
            s.seed,
            k,
            s.rock.elements_per_rock,
            s.rock.dilation_radius_m,
            s.rock.density_kg_m3,
        )?;
        self.cache.insert(k, r.clone());
        Ok(r)
    }

    /// The stable step of one rock's bonded elements and of the rigid rock.
    fn check_time_step(&mut self) -> Result<()> {
        let mut dt_c = f64::INFINITY;
        for k in 0..TIME_STEP_ROCKS {
            dt_c = dt_c.min(self.rock_time_step(k)?);
        }
        let s = &self.resolved.scenario;
        self.info.stable_time_step_s = dt_c;
        if s.dem.time_step_s > 2.0 * dt_c && !s.dem.allow_unstable_time_step {
            return Err(bad_key(
                "dem.time_step_s",
                format!(
                    "{:e} s exceeds twice the stable step {dt_c:e} s of the first {TIME_STEP_ROCKS} rocks (lower it, or soften rock.* / bond.bond_modulus_pa)",
                    s.dem.time_step_s
                ),
            ));
        }
        if s.dem.time_step_s > 2.0 * dt_c {
            self.info.free_rock_trial = Some(self.free_rock_trial()?);
        }
        Ok(())
    }

    /// [`FreeRockTrial`] of the first rock at the scenario's step.
    fn free_rock_trial(&mut self) -> Result<FreeRockTrial> {
        let rock = self.rock(0)?;
        let s = &self.resolved.scenario;
        let cfg = DemConfig {
            gravity_m_s2: DVec3::ZERO,
            allow_unstable_time_step: true,
            ..s.dem.clone()
        };
        let mut w = self.with_elements(&rock, cfg, Vec::new(), DVec3::new(4.0, -7.0, 11.0))?;
        let mut cpu = krossa_dem::CpuBackend::new(1)?;
        let steps = FreeRockTrial::STEPS;
        let non_finite = match krossa_dem::Backend::advance(&mut cpu, &mut w, steps) {
            Ok(()) => false,
            Err(krossa_dem::DemError::NonFinite { .. }) => true,
            Err(e) => return Err(e.into()),
        };
        let totals = w.bonds().map(|b| b.totals()).unwrap_or_default();
        Ok(FreeRockTrial {
            steps,
            seconds: steps as f64 * s.dem.time_step_s,
            onsets: totals.onsets,
            broken_faces: totals.broken_faces,
            non_finite,
        })
    }

    /// The stable step of rock k's bonded elements and of the rigid rock.
    fn rock_time_step(&mut self, k: u64) -> Result<f64> {
        let rock = self.rock(k)?;
        let s = &self.resolved.scenario;
        let cfg = DemConfig {
            allow_unstable_time_step: true,
            ..s.dem.clone()
        };
        // The rigid rock too (its contact stiffness against the heaviest bodies), a metre
        // away from its elements.
        let (rigid, _) = self.placed(&rock, DVec3::new(1.0, 0.0, 0.0), DQuat::IDENTITY)?;
        let w = self.with_elements(&rock, cfg, vec![rigid], DVec3::ZERO)?;
        Ok(w.stable_time_step().unwrap_or(f64::INFINITY))
    }

    /// A world of `cfg` with `bodies`, then `rock`'s bonded elements at rest but for a
    /// rigid turn at `omega` (rad/s), bonded by the scenario's law.
    fn with_elements(
        &self,
        rock: &FeedRock,
        cfg: DemConfig,
        bodies: Vec<BodyInit>,
        omega: DVec3,
    ) -> Result<World> {
        let s = &self.resolved.scenario;
        let mut w = World::new(cfg, Vec::new(), bodies)?;
        w.add_bonded_rock(
            &rock.mesh,
            s.rock.dilation_radius_m,
            s.rock.density_kg_m3,
            &self.law,
            DVec3::ZERO,
            omega,
        )?;
        Ok(w)
    }

    /// The walls: mantle (precessing about the pivot), concave, the feed hopper with its
    /// lid, and the spider.
    ///
    /// # Errors
    /// Degenerate liner meshes.
    pub fn walls(&self) -> Result<Vec<Wall>> {
        let r = &self.resolved;
        let m = &r.scenario.machine;
        let segs = r.scenario.chamber.segments;
        let pivot = DVec3::new(0.0, 0.0, r.liners.pivot_z_m);
        let rpm = std::f64::consts::TAU / 60.0;
        let mut walls = vec![
            Wall {
                name: "mantle".into(),
                mesh: match &r.liners.meshes {
                    Some((mantle, _)) => liner_wall_mesh(mantle, r.offset_z)?,
                    None => revolve(&r.liners.mantle, r.offset_z, segs)?,
                },
                dilation_radius_m: 0.0,
                motion: WallMotion::Precession {
                    pivot_m: pivot,
                    tilt_rad: r.tilt,
                    precession_rad_s: m.speed_rpm * rpm,
                    spin_rad_s: m.spin_rpm * rpm,
                },
                reference_point_m: pivot,
                wear_coefficient_per_pa: m.wear_coefficient_per_pa,
            },
            Wall {
                name: "concave".into(),
                mesh: match &r.liners.meshes {
                    Some((_, concave)) => liner_wall_mesh(concave, 0.0)?,
                    None => revolve(&r.liners.concave, 0.0, segs)?,
                },
                dilation_radius_m: 0.0,
                motion: WallMotion::Fixed,
                reference_point_m: pivot,
                wear_coefficient_per_pa: m.wear_coefficient_per_pa,
            },
        ];
        // The feed hopper: a cylinder continuing the concave's top edge up past the feed
        // level, under a lid, so that nothing thrown up by the crushing leaves the machine.
        let (c_top, _) = r.liners.concave.z_range();
        let lid = self.levels.feed_z + LID_ABOVE_FEED_M;
        walls.push(Wall {
            name: "hopper".into(),
            mesh: revolve(
                &crate::chamber::Profile {
                    points: vec![
                        [0.0, lid],
                        [self.levels.hopper_r, lid],
                        [self.levels.hopper_r, c_top],
                    ],
                },
                0.0,
                segs,
            )?,
            dilation_radius_m: 0.0,
            motion: WallMotion::Fixed,
            reference_point_m: pivot,
            wear_coefficient_per_pa: 0.0,
        });
        if r.scenario.chamber.spider {
            walls.push(Wall {
                name: "spider".into(),
                mesh: spider_mesh(
                    self.levels.hopper_r + 0.05,
                    self.levels.spider_z,
                    r.scenario.chamber.spider_width_m,
                    0.08,
                )?,
                dilation_radius_m: 0.0,
                motion: WallMotion::Fixed,
                reference_point_m: pivot,
                wear_coefficient_per_pa: 0.0,
            });
        }
        Ok(walls)
    }

    /// A world with the walls and no rock yet; bodies that leave the box round the
    /// machine are lost (counted by the engine).
    ///
    /// # Errors
    /// Invalid engine settings.
    pub fn build_world(&self) -> Result<World> {
        let s = &self.resolved.scenario;
        let reach = self.levels.hopper_r + 1.0;
        let cfg = DemConfig {
            domain_min_m: DVec3::new(-reach, -reach, self.levels.exit_z - 1.0),
            domain_max_m: DVec3::new(reach, reach, self.levels.feed_z + 1.0),
            ..s.dem.clone()
        };
        let mut world = World::new(cfg, self.walls()?, Vec::new())?;
        world.set_scenario_hash(s.content_hash());
        Ok(world)
    }

    /// Feed, trigger and discharge at the current instant (the driver's
    /// [`krossa_dem::RunSink::interact`]).
    ///
    /// # Errors
    /// Engine errors (e.g. a rock that cannot be placed without overlap).
    pub fn interact(&mut self, world: &mut World) -> Result<()> {
        self.trigger(world)?;
        self.discharge(world)?;
        self.feed(world)
    }

    fn trigger(&mut self, world: &mut World) -> Result<()> {
        let trigger = BreakTrigger::Below {
            z_m: self.levels.trigger_z,
        };
        let t = world.time_s();
        let s = &self.resolved.scenario;
        let (r_d, rho) = (s.rock.dilation_radius_m, s.rock.density_kg_m3);
        let mut keep = Vec::with_capacity(self.state.rigid.len());
        let rigid = std::mem::take(&mut self.state.rigid);
        for r in rigid {
            let i = r.body as usize;
            if !world.bodies().active[i] {
                continue;
            }
            if trigger.fires(t, world.bodies().position[i]) {
                let mesh = self.body_frame_mesh(&r)?;
                world.break_rock(i, &mesh, r_d, rho, &self.law)?;
                self.state.rocks_broken += 1;
            } else {
                keep.push(r);
            }
        }
        self.state.rigid = keep;
        Ok(())
    }

    /// The rock's element mesh in its rigid body's frame (centre of mass, principal axes),
    /// rebuilt from the rock and its insertion pose.
    fn body_frame_mesh(&mut self, r: &RigidRock) -> Result<TetMesh> {
        let rock = self.rock(r.rock)?;
        let (init, placed) = self.placed(
            &rock,
            DVec3::from_array(r.center_m),
            DQuat::from_array(r.rotation),
        )?;
        let q = init.principal_axes.normalize().conjugate();
        let x = init.center_of_mass_m;
        Ok(TetMesh {
            nodes: placed
                .nodes
                .iter()
                .map(|p| (q * (DVec3::from_array(*p) - x)).to_array())
                .collect(),
            tets: placed.tets,
        })
    }

    /// The rigid body of a rock placed with its centroid at `c`, turned by `q`, and its
    /// mesh at that pose (world).
    fn placed(&self, rock: &FeedRock, c: DVec3, q: DQuat) -> Result<(BodyInit, TetMesh)> {
        let s = &self.resolved.scenario;
        let verts: Vec<DVec3> = rock
            .hull
            .vertices
            .iter()
            .map(|v| c + q * DVec3::from_array(*v))
            .collect();
        let mut init = BodyInit::convex_polyhedron(
            verts,
            &rock.hull.faces,
            s.rock.dilation_radius_m,
            s.rock.density_kg_m3,
        )?;
        init.velocity_m_s = DVec3::new(0.0, 0.0, -s.feed.speed_m_s);
        let mesh = TetMesh {
            nodes: rock
                .mesh
                .nodes
                .iter()
                .map(|v| (c + q * DVec3::from_array(*v)).to_array())
                .collect(),
            tets: rock.mesh.tets.clone(),
        };
        Ok((init, mesh))
    }

    fn discharge(&mut self, world: &mut World) -> Result<()> {
        let t = world.time_s();
        let exit = self.levels.exit_z;
        let b = world.bodies();
        // Rigid rocks below the exit leave whole.
        let mut leaving: Vec<usize> = Vec::new();
        let mut pieces: Vec<Piece> = Vec::new();
        let mut rigid_keep = Vec::new();
        for r in std::mem::take(&mut self.state.rigid) {
            let i = r.body as usize;
            if b.active[i] && b.position[i].z < exit {
                leaving.push(i);
                pieces.push(Piece {
                    time_s: t,
                    mass_kg: b.mass_kg[i],
                    sieve_size_m: r.sieve_size_m,
                    elements: 1,
                });
            } else {
                rigid_keep.push(r);
            }
        }
        self.state.rigid = rigid_keep;
        if let Some(bonds) = world.bonds() {
            let n = bonds.element_count().min(b.len());
            // One union-find for the fragment of each element and, when some leave, their
            // sizes.
            let mut tracker = FragmentTracker::new(bonds, &b.mass_kg[..n])?;
            let ids: Vec<u32> = (0..n as u32)
                .map(|e| tracker.fragment_of(bonds, e).unwrap_or(e))
                .collect();
            // Per fragment: mass, Σ m z and the lowest element over its active elements.
            let mut frag: HashMap<u32, (f64, f64, f64)> = HashMap::new();
            for (e, &id) in ids.iter().enumerate().take(n) {
                if b.active[e] && bonds.element_in_rock(e) {
                    let f = frag.entry(id).or_insert((0.0, 0.0, f64::INFINITY));
                    f.0 += b.mass_kg[e];
                    f.1 += b.mass_kg[e] * b.position[e].z;
                    f.2 = f.2.min(b.position[e].z);
                }
            }
            // Out when the centre of mass is below the exit, or when an element hangs
            // [`HANGING_M`] below it (a damaged fragment strung out through the gap).
            let mut out: Vec<u32> = frag
                .iter()
                .filter(|(_, (m, mz, low))| *m > 0.0 && (mz / m < exit || *low < exit - HANGING_M))
                .map(|(id, _)| *id)
                .collect();
            out.sort_unstable();
            if !out.is_empty() {
                let sizes: HashMap<u32, FragmentSize> = tracker
                    .sizes(bonds, &b.position[..n], &b.rotation[..n])?
                    .into_iter()
                    .map(|s| (s.id, s))
                    .collect();
                for id in &out {
                    let (m, _, _) = frag[id];
                    let mut count = 0;
                    for (e, &owner) in ids.iter().enumerate().take(n) {
                        if owner == *id && b.active[e] {
                            leaving.push(e);
                            count += 1;
                        }
                    }
                    pieces.push(Piece {
                        time_s: t,
                        mass_kg: m,
                        sieve_size_m: sizes.get(id).map_or(0.0, |s| s.sieve_size_m),
                        elements: count,
                    });
                }
            }
        }
        world.remove_bodies(&leaving);
        for p in pieces {
            self.state.discharged_mass_kg += p.mass_kg;
            self.state.product.push(p);
        }
        Ok(())
    }

    fn feed(&mut self, world: &mut World) -> Result<()> {
        let s = self.resolved.scenario.clone();
        let t = world.time_s();
        let f = &s.feed;
        if t < f.start_s {
            return Ok(());
        }
        let t_feed = f.stop_s.map_or(t, |stop| t.min(stop)) - f.start_s;
        let due_mass = f.mass_rate_kg_s * t_feed;
        loop {
            let k = self.state.next_rock;
            let rock = self.rock(k)?;
            if self.state.fed_mass_kg + 0.5 * rock.mass_kg > due_mass {
                break;
            }
            let q = f.orientation(s.seed, k);
            let mut placed = None;
            let lv = self.levels;
            let reach = rock.radius_m + s.rock.dilation_radius_m;
            let (r_lo, r_hi) = (
                0.3 * lv.hopper_r,
                (lv.hopper_r - reach - 0.01).max(0.3 * lv.hopper_r),
            );
            for attempt in 0..PLACEMENT_ATTEMPTS {
                let phi = f.angle(s.seed, k, attempt, rock.quantile);
                let rad = r_lo + (r_hi - r_lo) * f.radial(s.seed, k, attempt);
                let c = DVec3::new(rad * phi.cos(), rad * phi.sin(), lv.feed_z);
                if self.free(world, c, reach) {
                    placed = Some(c);
                    break;
                }
            }
            let Some(c) = placed else {
                self.state.deferred += 1;
                break;
            };
            let (init, _) = self.placed(&rock, c, q)?;
            let mass = init.mass_kg;
            let range = world.add_bodies(vec![init])?;
            self.state.rigid.push(RigidRock {
                body: range.start as u32,
                rock: k,
                center_m: c.to_array(),
                rotation: q.to_array(),
                sieve_size_m: rock.sieve_size_m,
            });
            self.state.fed_mass_kg += mass;
            self.state.next_rock += 1;
            self.cache.retain(|&j, _| j + 8 > k);
        }
        Ok(())
    }

    /// Whether a sphere of radius `reach` at `c` clears every active body.
    fn free(&self, world: &World, c: DVec3, reach: f64) -> bool {
        let b = world.bodies();
        (0..b.len()).all(|i| {
            !b.active[i]
                || (b.position[i] - c).length()
                    > reach + b.core_radius_m[i] + b.dilation_m[i] + 0.01
        })
    }

    /// The sample at the world's instant from the interval-mean wall loads.
    pub fn sample(&mut self, world: &World, loads: &[WallLoad]) -> ChamberSample {
        let t = world.time_s();
        let omega = world.walls()[MANTLE].placement(t).motion.angular_velocity;
        let m = loads.get(MANTLE).map_or(DVec3::ZERO, |l| l.moment_nm);
        let power = -omega.dot(m);
        let dt = t - self.state.last_sample_s;
        self.state.energy_j += power * dt;
        let b = world.bodies();
        let (mut holdup, mut bodies, mut elements) = (0.0, 0u64, 0u64);
        let in_rock = |i: usize| {
            world
                .bonds()
                .is_some_and(|bs| i < bs.element_count() && bs.element_in_rock(i))
        };
        for i in 0..b.len() {
            if b.active[i] {
                holdup += b.mass_kg[i];
                bodies += 1;
                if in_rock(i) {
                    elements += 1;
                }
            }
        }
        let throughput = if dt > 0.0 {
            (self.state.discharged_mass_kg - self.state.discharged_at_last_sample_kg) / dt
        } else {
            0.0
        };
        self.state.discharged_at_last_sample_kg = self.state.discharged_mass_kg;
        self.state.last_sample_s = t;
        let totals = world.bonds().map(|bs| bs.totals());
        ChamberSample {
            time_s: t,
            power_w: power,
            throughput_kg_s: throughput,
            holdup_kg: holdup,
            fed_kg: self.state.fed_mass_kg,
            discharged_kg: self.state.discharged_mass_kg,
            bodies,
            elements,
            rigid_rocks: self.state.rigid.len() as u64,
            broken_springs: totals.map_or(0, |t| t.damage_breaks),
        }
    }

    /// The product's cumulative size distribution (by sieve size).
    pub fn product_psd(&self) -> Vec<PsdPoint> {
        let sizes: Vec<FragmentSize> = self
            .state
            .product
            .iter()
            .enumerate()
            .map(|(k, p)| FragmentSize {
                id: k as u32,
                mass_kg: p.mass_kg,
                element_count: p.elements as usize,
                box_extents_m: [p.sieve_size_m; 3],
                sieve_size_m: p.sieve_size_m,
            })
            .collect();
        size_distribution(&sizes)
    }

    /// The mass held up in the machine (kg).
    pub fn holdup_kg(world: &World) -> f64 {
        let b = world.bodies();
        (0..b.len())
            .filter(|&i| b.active[i])
            .map(|i| b.mass_kg[i])
            .sum()
    }

    /// The wear profiles of mantle and concave along their height, in `bins` bins over
    /// the chamber (the liners at rest).
    pub fn wear_profile(&self, world: &World, bins: usize) -> Vec<WearBin> {
        let bins = bins.max(1);
        let (lo, hi) = (self.levels.discharge_z - 0.1, self.levels.trigger_z + 0.1);
        let h = (hi - lo) / bins as f64;
        let mut out = Vec::new();
        for w in [MANTLE, CONCAVE] {
            let wall = &world.walls()[w];
            let wear = &world.wall_wear()[w];
            let depth = world.wear_depth_m(w);
            let mut acc = vec![[0.0f64; 4]; bins];
            for (t, tri) in wall.mesh.triangles().iter().enumerate() {
                let z = tri
                    .iter()
                    .map(|&v| wall.mesh.vertices()[v as usize].z)
                    .sum::<f64>()
                    / 3.0;
                let k = ((z - lo) / h).floor();
                if !(k >= 0.0 && (k as usize) < bins) {
                    continue;
                }
                let a = wall.mesh.triangle_area(t);
                let cell = &mut acc[k as usize];
                cell[0] += a;
                cell[1] += wear.work_j.get(t).copied().unwrap_or(0.0);
                cell[2] += a * depth.get(t).copied().unwrap_or(0.0);
                cell[3] = cell[3].max(wear.peak_pressure_pa.get(t).copied().unwrap_or(0.0));
            }
            for (k, c) in acc.iter().enumerate() {
                if c[0] > 0.0 {
                    out.push(WearBin {
                        wall: w,
                        z_low_m: lo + k as f64 * h,
                        z_high_m: lo + (k + 1) as f64 * h,
                        area_m2: c[0],
                        work_per_area_j_m2: c[1] / c[0],
                        depth_m: c[2] / c[0],
                        peak_pressure_pa: c[3],
                    });
                }
            }
        }
        out
    }

    /// A crusher checkpoint: [`CHECKPOINT_MAGIC`], the world checkpoint's length (u64,
    /// little-endian), the world checkpoint (`world_bytes`, [`World::checkpoint_bytes`]:
    /// its own header, scenario hash and checksum), then the crusher state (MessagePack).
    ///
    /// # Errors
    /// [`CrusherError::Checkpoint`] if encoding fails.
    pub fn checkpoint_bytes(&self, world_bytes: &[u8]) -> Result<Vec<u8>> {
        let state = self.state_bytes()?;
        let mut out = Vec::with_capacity(16 + world_bytes.len() + state.len());
        out.extend_from_slice(CHECKPOINT_MAGIC);
        out.extend_from_slice(&(world_bytes.len() as u64).to_le_bytes());
        out.extend_from_slice(world_bytes);
        out.extend_from_slice(&state);
        Ok(out)
    }

    /// Restores `world` and the crusher state from [`Crusher::checkpoint_bytes`]. The
    /// world part checks its scenario hash, version and checksum.
    ///
    /// # Errors
    /// [`CrusherError::Checkpoint`] for a file that is not a crusher checkpoint or is cut
    /// short; the world's restore errors (another scenario, a newer format).
    pub fn restore_checkpoint(&mut self, world: &mut World, bytes: &[u8]) -> Result<()> {
        if bytes.len() < 16 || &bytes[..8] != CHECKPOINT_MAGIC {
            return Err(CrusherError::Checkpoint(
                "not a crusher checkpoint (expected the KROSSACR header)".into(),
            ));
        }
        let mut len = [0u8; 8];
        len.copy_from_slice(&bytes[8..16]);
        let n = u64::from_le_bytes(len);
        let end = 16u64
            .checked_add(n)
            .filter(|&e| e <= bytes.len() as u64)
            .ok_or_else(|| {
                CrusherError::Checkpoint(format!(
                    "cut short: the world part is {n} bytes, the file holds {}",
                    bytes.len() - 16
                ))
            })? as usize;
        world.restore_checkpoint(&bytes[16..end])?;
        self.restore_state(&bytes[end..])
    }

    /// The crusher state as bytes (MessagePack) for a checkpoint.
    ///
    /// # Errors
    /// [`CrusherError::Checkpoint`] if encoding fails.
    pub fn state_bytes(&self) -> Result<Vec<u8>> {
        rmp_serde::to_vec_named(&self.state).map_err(|e| CrusherError::Checkpoint(e.to_string()))
    }

    /// Restores the crusher state from [`Crusher::state_bytes`].
    ///
    /// # Errors
    /// [`CrusherError::Checkpoint`] for bytes that do not decode.
    pub fn restore_state(&mut self, bytes: &[u8]) -> Result<()> {
        self.state =
            rmp_serde::from_slice(bytes).map_err(|e| CrusherError::Checkpoint(e.to_string()))?;
        self.cache.clear();
        Ok(())
    }
}
