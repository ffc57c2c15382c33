//! The Brazilian disc test: a bonded disc compressed across a diameter between two rigid
//! platens moving towards each other at constant speed.
//!
//! **Set-up.** A structured disc mesh ([`crate::disc_mesh`], axis z), one bonded rock in
//! the DEM world, no gravity; two square platens normal to y just clear of the disc
//! (`platen_gap_m`), each moving towards the centre at `platen_speed_m_s`.
//!
//! **Measured.** Every `sample_every_steps` steps: the platen approach (total, from first
//! possible contact) and the load F = mean of the two platens' y forces averaged over the
//! interval. Peak force F; tensile strength `σ_t = 2F / (π D t)` (the elastic solution for
//! a line load across a disc); at the peak sample, the ratio of kinetic energy to the
//! elastic energy in the bonds (quasi-static when ≪ 1). The run stops when bonds have
//! broken and the force has fallen below `stop_fraction` of the peak after the peak, or at
//! `max_approach_m`.
//!
//! **Time step.** `time_step_fraction` × the world's stable estimate (contact and bond
//! stiffness), unless `time_step_s` is given.
//!
//! **Invariant:** the same configuration gives the same curve whatever the thread count
//! (the engine and the bond kernel are deterministic).

use std::time::Instant;

use glam::DVec3;
use krossa_contact::{Material, WallMesh};
use krossa_dem::{DemConfig, Wall, WallMotion, World};
use krossa_fracture::{BondMaterial, FragmentTracker};
use krossa_geometry::tet_incentre;
use serde::{Deserialize, Serialize};

use crate::disc::disc_mesh;
use crate::error::{Result, ValidationError};

/// Brazilian test settings (SI units; missing keys take the defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BrazilianConfig {
    /// Disc diameter D, m.
    pub diameter_m: f64,
    /// Disc thickness t, m.
    pub thickness_m: f64,
    /// Radial divisions of the structured mesh (element size ≈ D / (2 rings)).
    pub rings: usize,
    /// Element layers through the thickness.
    pub layers: usize,
    /// Element dilation radius r_d, m (sets the bond stiffness E_b / 2r_d).
    pub dilation_radius_m: f64,
    /// Rock density, kg/m³.
    pub density_kg_m3: f64,
    /// Rock Young's modulus for contacts E_g, Pa.
    pub rock_young_modulus_pa: f64,
    /// Bond material (the paper's Table 1 by default).
    pub bond: BondMaterial,
    /// Speed of each platen towards the centre, m/s.
    pub platen_speed_m_s: f64,
    /// Initial clearance between each platen and the disc, m.
    pub platen_gap_m: f64,
    /// Time step as a fraction of the stable estimate (when `time_step_s` is unset).
    pub time_step_fraction: f64,
    /// Fixed time step, s (overrides `time_step_fraction`).
    pub time_step_s: Option<f64>,
    /// Steps per curve sample.
    pub sample_every_steps: usize,
    /// Stop once the force has fallen below this fraction of the peak after the peak.
    pub stop_fraction: f64,
    /// Largest platen approach before the run stops, m.
    pub max_approach_m: f64,
    /// Worker threads of the engine.
    pub threads: usize,
}

impl Default for BrazilianConfig {
    fn default() -> Self {
        Self {
            diameter_m: 0.05,
            thickness_m: 0.025,
            rings: 7,
            layers: 3,
            dilation_radius_m: 0.5e-3,
            density_kg_m3: 2700.0,
            rock_young_modulus_pa: 76e9,
            bond: BondMaterial::paper_table1(),
            platen_speed_m_s: 2.0,
            platen_gap_m: 1e-5,
            time_step_fraction: 0.8,
            time_step_s: None,
            sample_every_steps: 20,
            stop_fraction: 0.3,
            max_approach_m: 8e-3,
            threads: 2,
        }
    }
}

/// Most elements of a disc mesh ([`BrazilianConfig::validate`] refuses larger `rings` and
/// `layers`): a bound on memory and run time far above the mesh study's 2,646.
pub const MAX_DISC_ELEMENTS: usize = 1_000_000;

/// Most worker threads a configuration may ask for.
pub const MAX_THREADS: usize = 4096;

fn invalid(key: &'static str, value: f64, expected: impl Into<String>) -> ValidationError {
    ValidationError::InvalidParameter {
        key,
        value,
        expected: expected.into(),
    }
}

impl BrazilianConfig {
    /// Checks every value; the error names the key. Includes the check that the elements
    /// are thick enough to be dilated (inradius > r_d), reported against `thickness_m`.
    pub fn validate(&self) -> Result<()> {
        for (key, v) in [
            ("diameter_m", self.diameter_m),
            ("thickness_m", self.thickness_m),
            ("dilation_radius_m", self.dilation_radius_m),
            ("density_kg_m3", self.density_kg_m3),
            ("rock_young_modulus_pa", self.rock_young_modulus_pa),
            ("platen_speed_m_s", self.platen_speed_m_s),
            ("max_approach_m", self.max_approach_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(key, v, "a finite value > 0"));
            }
        }
        if !(self.platen_gap_m.is_finite() && self.platen_gap_m >= 0.0) {
            return Err(invalid(
                "platen_gap_m",
                self.platen_gap_m,
                "a finite value >= 0",
            ));
        }
        if !(self.time_step_fraction > 0.0 && self.time_step_fraction <= 2.0) {
            return Err(invalid(
                "time_step_fraction",
                self.time_step_fraction,
                "a value in (0, 2]",
            ));
        }
        if let Some(dt) = self.time_step_s
            && !(dt.is_finite() && dt > 0.0)
        {
            return Err(invalid("time_step_s", dt, "a finite value > 0"));
        }
        if !(self.stop_fraction > 0.0 && self.stop_fraction < 1.0) {
            return Err(invalid(
                "stop_fraction",
                self.stop_fraction,
                "a value in (0, 1)",
            ));
        }
        for (key, v) in [
            ("rings", self.rings),
            ("layers", self.layers),
            ("sample_every_steps", self.sample_every_steps),
            ("threads", self.threads),
        ] {
            if v == 0 {
                return Err(invalid(key, 0.0, "at least 1"));
            }
        }
        if self.threads > MAX_THREADS {
            return Err(invalid(
                "threads",
                self.threads as f64,
                format!("at most {MAX_THREADS}"),
            ));
        }
        // The structured disc has 6 k triangles in ring k, so 6 rings² per layer, and
        // 3 tetrahedra per prism: bound the mesh before building it.
        let elements = self
            .rings
            .checked_mul(self.rings)
            .and_then(|r2| r2.checked_mul(18))
            .and_then(|n| n.checked_mul(self.layers));
        if elements.is_none_or(|n| n > MAX_DISC_ELEMENTS) {
            let key =
                if self.rings.saturating_mul(self.rings).saturating_mul(18) > MAX_DISC_ELEMENTS {
                    "rings"
                } else {
                    "layers"
                };
            return Err(invalid(
                key,
                if key == "rings" {
                    self.rings
                } else {
                    self.layers
                } as f64,
                format!(
                    "a disc of at most {MAX_DISC_ELEMENTS} elements (18 rings² layers; rings = {}, layers = {})",
                    self.rings, self.layers
                ),
            ));
        }
        self.bond.validate()?;
        let mesh = disc_mesh(
            0.5 * self.diameter_m,
            self.thickness_m,
            self.rings,
            self.layers,
        );
        let r_min = (0..mesh.tets.len())
            .map(|t| tet_incentre(&mesh.tet_points(t)).1)
            .fold(f64::INFINITY, f64::min);
        if r_min <= self.dilation_radius_m {
            return Err(invalid(
                "thickness_m",
                self.thickness_m,
                format!(
                    "the disc is too thin for its elements: with rings = {}, layers = {} the smallest \
                     element inradius is {r_min:.3e} m, not above dilation_radius_m = {:.3e} m \
                     (fewer layers or rings, or a smaller dilation radius)",
                    self.rings, self.layers, self.dilation_radius_m
                ),
            ));
        }
        Ok(())
    }
}

/// Outcome of one Brazilian test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BrazilianResult {
    /// `(platen approach m, force N)` samples.
    pub curve: Vec<(f64, f64)>,
    /// Peak force F, N.
    pub peak_force_n: f64,
    /// Platen approach at the peak, m.
    pub peak_displacement_m: f64,
    /// σ_t = 2F / (π D t), Pa.
    pub tensile_strength_pa: f64,
    /// Disc diameter, m.
    pub diameter_m: f64,
    /// Disc thickness, m.
    pub thickness_m: f64,
    /// Face bonds broken.
    pub broken_bonds: u64,
    /// Node springs broken at onset (snap-back branch).
    pub snap_back_springs: u64,
    /// Node springs broken by damage.
    pub damage_broken_springs: u64,
    /// Fragments at the end (connected components over unbroken bonds).
    pub fragments: usize,
    /// Fragments holding at least 5% of the disc mass.
    pub large_fragments: usize,
    /// Kinetic energy / bond elastic energy at the peak sample.
    pub kinetic_to_elastic_at_peak: f64,
    /// Elements.
    pub elements: usize,
    /// Time step used, s.
    pub time_step_s: f64,
    /// The world's stable estimate, s.
    pub stable_time_step_s: f64,
    /// Steps run.
    pub steps: u64,
    /// Wall-clock time of the stepping, s (not a result: for the speed figure).
    pub wall_time_s: f64,
}

impl BrazilianResult {
    /// Element-steps per second of wall-clock time.
    pub fn element_steps_per_s(&self) -> f64 {
        self.elements as f64 * self.steps as f64 / self.wall_time_s.max(1e-12)
    }
}

fn platen(y: f64, half: f64, speed: f64, name: &str) -> Result<Wall> {
    let v = |x: f64, z: f64| DVec3::new(x, y, z);
    let vertices = vec![
        v(-half, -half),
        v(half, -half),
        v(half, half),
        v(-half, half),
    ];
    // Normals face the disc: +y for the lower platen, −y for the upper.
    let triangles = if y < 0.0 {
        vec![[0, 2, 1], [0, 3, 2]]
    } else {
        vec![[0, 1, 2], [0, 2, 3]]
    };
    Ok(Wall {
        name: name.to_string(),
        mesh: WallMesh::new(vertices, triangles)?,
        dilation_radius_m: 0.0,
        motion: WallMotion::Translation {
            velocity_m_s: DVec3::new(0.0, -y.signum() * speed, 0.0),
        },
        reference_point_m: DVec3::new(0.0, y, 0.0),
        wear_coefficient_per_pa: 0.0,
    })
}

/// The disc world at time step `dt` (validated configuration).
fn build_world(cfg: &BrazilianConfig, dt: f64) -> Result<World> {
    let radius = 0.5 * cfg.diameter_m;
    let mesh = disc_mesh(radius, cfg.thickness_m, cfg.rings, cfg.layers);
    let law = cfg.bond.spring_law(cfg.dilation_radius_m)?;
    // The dilated elements are rounded at their corners (core ⊕ sphere): the disc's
    // extent in y is that of the cores plus r_d, a little inside the mesh nodes.
    let cores = krossa_geometry::dilate(&mesh, cfg.dilation_radius_m)?;
    let core_y = cores.iter().flat_map(|c| c.core.iter().map(|p| p[1]));
    let y_max = core_y.clone().fold(f64::NEG_INFINITY, f64::max) + cfg.dilation_radius_m;
    let y_min = core_y.fold(f64::INFINITY, f64::min) - cfg.dilation_radius_m;
    let half = cfg.diameter_m.max(cfg.thickness_m);
    let walls = || -> Result<Vec<Wall>> {
        Ok(vec![
            platen(
                y_max + cfg.platen_gap_m,
                half,
                cfg.platen_speed_m_s,
                "upper_platen",
            )?,
            platen(
                y_min - cfg.platen_gap_m,
                half,
                cfg.platen_speed_m_s,
                "lower_platen",
            )?,
        ])
    };
    let dem = |dt: f64| DemConfig {
        time_step_s: dt,
        gravity_m_s2: DVec3::ZERO,
        body_material: Material {
            young_modulus_pa: cfg.rock_young_modulus_pa,
            poisson_ratio: 0.25,
        },
        characteristic_speed_m_s: cfg.platen_speed_m_s,
        allow_unstable_time_step: cfg.time_step_s.is_some() || cfg.time_step_fraction > 1.0,
        ..DemConfig::default()
    };
    let mut world = World::new(dem(dt), walls()?, vec![])?;
    world.add_bonded_rock(
        &mesh,
        cfg.dilation_radius_m,
        cfg.density_kg_m3,
        &law,
        DVec3::ZERO,
        DVec3::ZERO,
    )?;
    Ok(world)
}

/// The stable time-step estimate of the configured disc world (contact and bond
/// stiffness), s.
pub fn brazilian_stable_time_step_s(cfg: &BrazilianConfig) -> Result<f64> {
    cfg.validate()?;
    build_world(cfg, 1e-12)?
        .stable_time_step()
        .ok_or_else(|| ValidationError::NoResult("no bodies: no stable time step".into()))
}

/// Runs one Brazilian test. `on_sample(world, sample_index)` is called at every curve
/// sample (e.g. to write VTK frames).
pub fn run_brazilian(
    cfg: &BrazilianConfig,
    mut on_sample: impl FnMut(&World, usize),
) -> Result<BrazilianResult> {
    let stable = brazilian_stable_time_step_s(cfg)?;
    let dt = cfg.time_step_s.unwrap_or(cfg.time_step_fraction * stable);
    let mut world = build_world(cfg, dt)?;
    let elements = world.bodies().len();
    let masses = world.bodies().mass_kg.clone();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build()
        .map_err(|e| ValidationError::NoResult(format!("thread pool: {e}")))?;
    let mut curve = Vec::new();
    let (mut peak, mut peak_disp, mut ratio) = (0.0f64, 0.0, f64::NAN);
    let started = Instant::now();
    let mut steps = 0u64;
    loop {
        for _ in 0..cfg.sample_every_steps {
            world.step(&pool)?;
        }
        steps += cfg.sample_every_steps as u64;
        let loads = world.take_wall_samples().unwrap_or_default();
        let force = match loads.as_slice() {
            [upper, lower] => 0.5 * (upper.force_n.y - lower.force_n.y),
            _ => 0.0,
        };
        let approach =
            (2.0 * cfg.platen_speed_m_s * world.time_s() - 2.0 * cfg.platen_gap_m).max(0.0);
        curve.push((approach, force));
        on_sample(&world, curve.len() - 1);
        if force > peak {
            peak = force;
            peak_disp = approach;
            let elastic = world.state().bond_energy_j;
            ratio = world.kinetic_energy() / elastic.max(f64::MIN_POSITIVE);
        }
        // Past the peak means failure: the force has dropped *and* bonds have broken (the
        // transient of the first platen contact can drop the force without any).
        let broken = world.bonds().is_some_and(|b| b.totals().broken_faces > 0);
        let past_peak =
            broken && peak > 0.0 && force < cfg.stop_fraction * peak && approach > peak_disp;
        if past_peak || approach >= cfg.max_approach_m {
            break;
        }
    }
    let wall_time_s = started.elapsed().as_secs_f64();
    if peak <= 0.0 {
        return Err(ValidationError::NoResult(format!(
            "the platens never loaded the disc within max_approach_m = {} m",
            cfg.max_approach_m
        )));
    }
    let bonds = world
        .bonds()
        .ok_or_else(|| ValidationError::NoResult("the disc has no bonds".into()))?;
    let totals = bonds.totals();
    let mut tracker = FragmentTracker::new(bonds, &masses)?;
    let fragments = tracker.fragments(bonds);
    let total_mass: f64 = masses.iter().sum();
    Ok(BrazilianResult {
        peak_force_n: peak,
        peak_displacement_m: peak_disp,
        tensile_strength_pa: 2.0 * peak / (std::f64::consts::PI * cfg.diameter_m * cfg.thickness_m),
        diameter_m: cfg.diameter_m,
        thickness_m: cfg.thickness_m,
        broken_bonds: totals.broken_faces,
        snap_back_springs: totals.snap_backs,
        damage_broken_springs: totals.damage_breaks,
        large_fragments: fragments
            .iter()
            .filter(|f| f.mass_kg >= 0.05 * total_mass)
            .count(),
        fragments: fragments.len(),
        kinetic_to_elastic_at_peak: ratio,
        elements,
        time_step_s: dt,
        stable_time_step_s: stable,
        steps,
        wall_time_s,
        curve,
    })
}
