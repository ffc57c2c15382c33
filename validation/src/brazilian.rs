//! The Brazilian disc test: a bonded disc compressed across a diameter between two rigid
//! platens.
//!
//! **Set-up.** A structured disc mesh ([`crate::disc_mesh`], axis z, loaded along y), one
//! bonded rock in the DEM world, no gravity; two square platens normal to y that start *in
//! contact* with the dilated disc (`platen_gap_m`, default 0) and move towards the centre
//! with a speed that rises linearly from 0 to `platen_speed_m_s` over `platen_ramp_s`
//! ([`krossa_dem::WallMotion::RampedTranslation`]). Starting in contact at rest means no
//! impact: the first thing the curve shows is the disc's elastic response, and the peak is
//! the disc's failure, not the spike of a platen striking it at full speed.
//!
//! **Platens.** Steel (the DEM's wall material), Coulomb friction `platen_friction` with
//! the disc (default 0.3, PHYSICS.md's sliding friction). The friction confines the
//! disc's ends, where it is compressed and sheared: after the wall-history fix (each wall
//! pair reading its own tangential springs) the default disc crushed there at μ = 0.3
//! (kinetic/elastic energy 0.69 at the peak, unsplit at 8 mm; μ = 0.1 split, μ = 0
//! crushed) while the energy cap bounded the whole shear energy of a bond; with the cap
//! on the cohesive part only ([`krossa_fracture`]'s law docs) it splits along the loaded
//! diameter at μ = 0.3.
//!
//! **Measured.** Every `sample_every_steps` steps: the platen approach (twice a platen's
//! displacement, less twice the gap) and the load F = mean of the two platens' y forces
//! averaged over the interval. Peak force F (of the load reading, below); tensile
//! strength `σ_t = 2F / (π D t)` (the elastic solution for a line load across a disc); at
//! the peak sample, the ratio of kinetic energy to the elastic energy in the bonds
//! (quasi-static when ≪ 1).
//!
//! **Load reading.** The peak, the failure and the stop rule read the load as a load cell
//! does: the sampled force averaged over the last `load_window_m` of platen approach
//! (default 50 µm, 1.5 % of the default disc's approach at its peak; at 1 m/s, 25 µs).
//! The raw sample force stays in the curve. Why: the disc fails with a burst of
//! energy-capped breaks at the platens, and the elements they free strike the steel
//! (76 GPa Hertz contacts against 0.26 GPa bonds) in force spikes of a few µs. The
//! slower the platens, the shorter a sample and the more of a spike it catches, so the
//! largest sample measured the spike, not the disc: on the default disc the raw peaks
//! were 11053, 11054 and 11912 N at 1, ½ and ¼ m/s (12824 N at ¼ m/s with the ramp
//! left at 0.2 ms) while the curves agree within 1.3 % until the failure. The same
//! curves read through the window: 10935, 10948, 10929 and 10942 N (0.2 %). A 25 µm
//! window still lets the spike through (11008 to 11573 N, 5 %), 100 µm agrees within
//! 0.7 % but lowers the reading on the rising branch; 2 m/s stays higher (11386 N at
//! 50 µm, a rate effect: its failure is dynamic). The window's cost is a lag: its mean
//! peaks half a window after the force, at the same value where the curve is smooth.
//!
//! **Peak = failure.** The peak is the largest reading up to the disc's failure: the first
//! sample where, with bonds broken, the reading falls below `failure_drop_fraction` (90 %)
//! of the peak so far. From then on the peak is frozen: fragments pinched between the
//! platens later give short force spikes (stiff rock-on-steel Hertz contacts) that can
//! exceed it and are not the disc's strength (`max_force_n` reports the largest). Why
//! 90 % and not a deeper drop: on a stronger disc the first failure can leave a plateau
//! of crushed platen zones at 85–95 % of the peak, on which such spikes rise above the
//! peak (coarse disc, σ̄ = 9 MPa with C and G_c scaled: linear to 15.4 kN, a drop to
//! 13.3 kN, then spikes to 18.1 kN with kinetic/elastic energy 0.5; a 75 % rule took the
//! spike, 9.20 MPa, the 90 % rule takes the failure, 7.83 MPa, at kinetic/elastic 1e-3).
//! The margin is thin: before the peak the curves measured dip below their running
//! maximum by at most 6.5 % (the default disc, at 0.89 mm of approach, a third of the
//! way to its peak), elsewhere by 0.04–2.3 % (coarse and default discs, several
//! strengths), so a dip of more than 10 % before the failure would freeze the peak too
//! early.
//!
//! **Partial cracks.** A crack may open and arrest: the reading dips, then the disc carries
//! more. One such curve was measured before the closed-crack fix (`krossa_fracture`'s
//! *Closed cracks*), on the default disc under similar scaling to σ̄ = 4.53 MPa: the
//! reading fell from 6.40 kN at 2.0 mm of approach to 5.8 kN and rose again, smoothly, to
//! 8.0 kN at 2.8 mm, where the disc failed; the frozen peak gave 3.26 MPa (with the fix,
//! σ̄ = 4.54 MPa gives 4.06 MPa, split, with no partial crack). So a failure is undone
//! when the disc, still whole (not split), carries more than the frozen peak again with
//! kinetic/elastic energy below [`RELOAD_KINETIC_FRACTION`] (0.05; the peaks measured lie at 5e-4 to 3.4e-3, the
//! spikes on crushed platen zones at 0.5): the peak goes on from there, and in a
//! two-speed run the search for the failure starts again at the first speed (a further
//! restart; at most four). `partial_cracks` lists each undone failure.
//!
//! **Two speeds** (`failure_speed_fraction`, default ⅛; `slow_from_fraction`, default
//! 0.85). The strength depends on the platen speed. At Table 1's β = 1e-5 s and one speed
//! throughout the default disc gave 11790, 11290 and 10821 N at 1, ½ and ¼ m/s (the
//! coarse disc 9859, 9359, 9108, 8849 and 8679 N down to 1/16 m/s). Mostly the failure
//! depends on the speed, the loading before it little: on the coarse disc the curves at 1
//! and ¼ m/s differ by about 100 N from 0.6 mm of approach on (1.3–2.7 %), the peaks
//! by 750 N (8 %). So the run loads the disc at `platen_speed_m_s` until it fails (the
//! first pass), then restarts from the last state whose load reading was at most
//! `slow_from_fraction` of that pass's peak (snapshots every 25 samples), slows the
//! platens there to `failure_speed_fraction × platen_speed_m_s` (linearly over
//! `platen_ramp_s`, no jolt), and fails the disc again at that speed; once that failure
//! is read the platens go back to the first speed to the split (after a partial crack,
//! below, the cycle repeats from there: `restarts` counts them). The curve is the second
//! pass's from the restart on; `first_pass_peak_force_n`, `slowed_from_approach_m` and
//! `discarded_steps` say what was redone. `failure_speed_fraction = 1` is one pass at one
//! speed. With the default bond damping (β = 3e-6 s, [`krossa_fracture::DEFAULT_DAMPING_BETA_S`])
//! the speed study (both speeds scaled) gives 10405, 10294 and 10246 N: 1.55 % from the
//! slowest. At β = 1e-5 s, failure pass at ¼, it gave 11016, 10644 and 10400 N (5.9 %).
//!
//! **Failure census** ([`FailureCensus`]): at the peak, at the failure sample, and at the
//! end, the node springs that have reached
//! onset and that have broken, by cause (tension cut-off, Mohr-Coulomb shear, energy cap:
//! [`krossa_fracture::OnsetMode`]) and by where their node is: `platen` (|y| ≥ 0.7 R and
//! |x| < 0.3 R, the loaded ends), `centre_line` (|x| < 0.15 R elsewhere: the band of the
//! splitting crack) and `elsewhere`.
//!
//! **Stop rule: past the global peak.** The run stops when the disc has failed, the force
//! has fallen below `stop_fraction` of the peak *and* the disc is split: its two
//! largest fragments each hold at least `split_fraction` of its mass. A dip that leaves the
//! disc whole (a transient) does not stop it; `max_approach_m` always does.
//!
//! **Time step.** `time_step_fraction` (0.8) × the world's stable estimate (contact and
//! bond stiffness, and the damped limit of the bond springs' viscous damping), unless
//! `time_step_s` is given. At Table 1's β = 1e-5 s the damped limit governs this disc: β
//! overdamps its elements' highest modes (ξ = β ω / 2 ≈ 9), where an explicit step is
//! stable only below (2/ω)(√(1 + ξ²) − ξ), not the 0.17/ω of the undamped rule: the
//! step is 4.07e-8 s. Before the estimate held it, the step at 1e-5 s (6.87e-8 s) was
//! past that limit: 801 springs reached onset by 0.4 mm of platen approach, a tenth of
//! the way to the peak. At the default 3e-6 s (ξ ≈ 2.7) the 0.17/ω rule governs: stable
//! 8.59e-8 s, step 6.87e-8 s.
//!
//! **Energy guard.** The platens are the only source of energy, so the elements' kinetic
//! energy plus the bonds' elastic energy can never exceed the platens' work ∫F d(approach)
//! (the load-cell integral, from the origin). A run where it exceeds [`ENERGY_GUARD`] ×
//! that work (1.25: the sampled work is a trapezoid over the samples) stops with
//! [`ValidationError::EnergyCreated`], naming the approach and the time step, instead of
//! reporting a strength. It caught the closed-crack hand-over (`krossa_fracture`'s
//! *Closed cracks*: on the default disc scaled to σ̄ = 4.53 MPa, 4.6 J of kinetic energy
//! at 2.05 mm where the platens had done 6.5 J, the same at 0.6 × the step) and would
//! catch an unstable step.
//!
//! **Local damping** (`local_damping`, α; default 0, off): Cundall's non-viscous damping
//! of the bodies ([`krossa_dem::DemConfig::local_damping`]), the usual tool of
//! quasi-static DEM tests: it takes kinetic energy out at a rate independent of the
//! speed. It is not the default: at Table 1's β it adds α of a net force that is
//! mostly viscous in the overdamped element modes (the stable estimate scales their k
//! and c by 1 + α), and what made the strength drift with the speed was the time step
//! (above), not the lack of such damping.
//!
//! **Invariant:** the same configuration gives the same curve whatever the thread count
//! (the engine and the bond kernel are deterministic).

use std::time::Instant;

use glam::DVec3;
use krossa_contact::{Material, WallMesh};
use krossa_dem::{BackendKind, DemConfig, Wall, WallMotion, World};
use krossa_fracture::{BondMaterial, FragmentTracker, OnsetMode, SpringPhase};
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
    /// Bond material (the paper's Table 1 with β = 3e-6 s by default:
    /// [`krossa_fracture::DEFAULT_DAMPING_BETA_S`]).
    pub bond: BondMaterial,
    /// Speed of each platen towards the centre after the ramp, m/s.
    pub platen_speed_m_s: f64,
    /// Time over which the platen speed rises linearly from 0, s.
    pub platen_ramp_s: f64,
    /// Initial clearance between each platen and the dilated disc, m (0: in contact).
    pub platen_gap_m: f64,
    /// Coulomb friction between the platens and the disc (module docs: *Platens*).
    pub platen_friction: f64,
    /// Speed of the failure pass as a fraction of `platen_speed_m_s` (module docs:
    /// *Two speeds*); 1 runs one pass at one speed.
    pub failure_speed_fraction: f64,
    /// The failure pass starts from the last state whose load reading was at most this
    /// fraction of the first pass's peak (module docs: *Two speeds*).
    pub slow_from_fraction: f64,
    /// Time step as a fraction of the stable estimate (when `time_step_s` is unset).
    pub time_step_fraction: f64,
    /// Fixed time step, s (overrides `time_step_fraction`).
    pub time_step_s: Option<f64>,
    /// Steps per curve sample.
    pub sample_every_steps: usize,
    /// The load is read as a load cell reads it: the force averaged over the last
    /// `load_window_m` of platen approach, m. The peak, the failure and the stop rule use
    /// this reading; the raw per-sample force is kept in the curve (module docs: *Load
    /// reading*).
    pub load_window_m: f64,
    /// The disc has failed when, with bonds broken, the force falls below this fraction of
    /// the peak so far: the peak is then frozen (the strength), whatever the force does
    /// later.
    pub failure_drop_fraction: f64,
    /// Stop once the disc has failed, the force has fallen below this fraction of the peak
    /// and the disc is split.
    pub stop_fraction: f64,
    /// The disc counts as split when its two largest fragments each hold at least this
    /// fraction of its mass.
    pub split_fraction: f64,
    /// Largest platen approach before the run stops, m.
    pub max_approach_m: f64,
    /// Non-viscous local damping α of the bodies ([`krossa_dem::DemConfig::local_damping`]).
    pub local_damping: f64,
    /// Worker threads of the engine (the CPU backend's pool).
    pub threads: usize,
    /// The backend that steps the disc, `"cpu"` (default) or `"gpu"` (it steps the platens
    /// too; what it refuses is in `krossa_dem::gpu`'s docs).
    #[serde(skip_serializing_if = "BackendKind::is_cpu")]
    pub backend: BackendKind,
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
            bond: BondMaterial::default(),
            platen_speed_m_s: DEFAULT_PLATEN_SPEED_M_S,
            platen_ramp_s: DEFAULT_PLATEN_RAMP_S,
            platen_gap_m: 0.0,
            platen_friction: DEFAULT_PLATEN_FRICTION,
            failure_speed_fraction: DEFAULT_FAILURE_SPEED_FRACTION,
            slow_from_fraction: DEFAULT_SLOW_FROM_FRACTION,
            time_step_fraction: 0.8,
            time_step_s: None,
            sample_every_steps: 20,
            load_window_m: DEFAULT_LOAD_WINDOW_M,
            failure_drop_fraction: 0.9,
            stop_fraction: 0.3,
            split_fraction: 0.3,
            max_approach_m: 8e-3,
            local_damping: 0.0,
            threads: 2,
            backend: BackendKind::Cpu,
        }
    }
}

/// Default platen speed of the first pass, m/s (module docs: *Two speeds*).
pub const DEFAULT_PLATEN_SPEED_M_S: f64 = 1.0;
/// Default failure-pass speed fraction (module docs: *Two speeds*).
pub const DEFAULT_FAILURE_SPEED_FRACTION: f64 = 0.125;
/// Default reading fraction the failure pass starts from (module docs: *Two speeds*).
pub const DEFAULT_SLOW_FROM_FRACTION: f64 = 0.85;
/// Curve samples between the first pass's snapshots (40 µm of approach at 1 m/s).
const SNAPSHOT_EVERY_SAMPLES: usize = 25;
/// Default platen friction (module docs: *Platens*).
pub const DEFAULT_PLATEN_FRICTION: f64 = 0.3;
/// Default load-cell window, m of platen approach (module docs: *Load reading*).
pub const DEFAULT_LOAD_WINDOW_M: f64 = 50e-6;
/// Default platen speed ramp, s.
pub const DEFAULT_PLATEN_RAMP_S: f64 = 2.0e-4;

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
            ("load_window_m", self.load_window_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(key, v, "a finite value > 0"));
            }
        }
        for (key, v) in [
            ("platen_gap_m", self.platen_gap_m),
            ("platen_ramp_s", self.platen_ramp_s),
            ("platen_friction", self.platen_friction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(key, v, "a finite value >= 0"));
            }
        }
        if !(self.failure_speed_fraction > 0.0 && self.failure_speed_fraction <= 1.0) {
            return Err(invalid(
                "failure_speed_fraction",
                self.failure_speed_fraction,
                "a value in (0, 1]",
            ));
        }
        if !(self.slow_from_fraction > 0.0 && self.slow_from_fraction < 1.0) {
            return Err(invalid(
                "slow_from_fraction",
                self.slow_from_fraction,
                "a value in (0, 1)",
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
        if !(self.failure_drop_fraction > self.stop_fraction && self.failure_drop_fraction < 1.0) {
            return Err(invalid(
                "failure_drop_fraction",
                self.failure_drop_fraction,
                "a value in (stop_fraction, 1)",
            ));
        }
        if !(self.local_damping >= 0.0 && self.local_damping < 1.0) {
            return Err(invalid(
                "local_damping",
                self.local_damping,
                "a value in [0, 1)",
            ));
        }
        if !(self.split_fraction > 0.0 && self.split_fraction <= 0.5) {
            return Err(invalid(
                "split_fraction",
                self.split_fraction,
                "a value in (0, 0.5]",
            ));
        }
        for (key, v, max) in [
            ("rings", self.rings, MAX_DISC_ELEMENTS),
            ("layers", self.layers, MAX_DISC_ELEMENTS),
            ("sample_every_steps", self.sample_every_steps, 1_000_000),
            ("threads", self.threads, MAX_THREADS),
        ] {
            if v == 0 || v > max {
                return Err(invalid(key, v as f64, format!("an integer in 1..={max}")));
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

    /// The displacement of one platen at time `t`, m, at `platen_speed_m_s` after its ramp (the
    /// first pass; the run itself reads the walls' motions, which the failure pass changes).
    pub fn platen_displacement_m(&self, t: f64) -> f64 {
        let ramp = self.platen_ramp_s;
        if t < ramp {
            self.platen_speed_m_s * 0.5 * t * t / ramp
        } else {
            self.platen_speed_m_s * (t - 0.5 * ramp)
        }
    }
}

/// Spring counts by onset cause.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ModeCounts {
    /// Onset by the tension cut-off.
    pub tension: u64,
    /// Onset by Mohr-Coulomb shear.
    pub shear: u64,
    /// Onset by the energy cap.
    pub energy_cap: u64,
}

impl ModeCounts {
    fn add(&mut self, mode: OnsetMode) {
        match mode {
            OnsetMode::None => {}
            OnsetMode::Tension => self.tension += 1,
            OnsetMode::Shear => self.shear += 1,
            OnsetMode::EnergyCap => self.energy_cap += 1,
        }
    }
    /// All causes together.
    pub fn total(&self) -> u64 {
        self.tension + self.shear + self.energy_cap
    }
}

/// The springs of one region of the disc.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionCensus {
    /// `platen`, `centre_line` or `elsewhere` (see the module docs).
    pub region: String,
    /// Node springs whose node lies in the region.
    pub springs: u64,
    /// Springs past onset and not broken, by cause.
    pub softening: ModeCounts,
    /// Broken springs, by the cause of their onset.
    pub broken: ModeCounts,
}

/// Which springs have failed, how and where, at one sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureCensus {
    /// Platen approach, m.
    pub approach_m: f64,
    /// Platen force, N.
    pub force_n: f64,
    /// By region: `platen`, `centre_line`, `elsewhere`.
    pub regions: Vec<RegionCensus>,
    /// Energy the broken springs have dissipated, Σ A_i G_c, J (each broken spring
    /// dissipates exactly its G_c per area: there is no snap-back).
    pub fracture_energy_j: f64,
}

const REGIONS: [&str; 3] = ["platen", "centre_line", "elsewhere"];

fn region_of(p: DVec3, radius: f64) -> usize {
    if p.y.abs() >= 0.7 * radius && p.x.abs() < 0.3 * radius {
        0
    } else if p.x.abs() < 0.15 * radius {
        1
    } else {
        2
    }
}

/// The failure census of the disc world now.
fn census(world: &World, radius: f64, approach_m: f64, force_n: f64) -> FailureCensus {
    let mut regions: Vec<RegionCensus> = REGIONS
        .iter()
        .map(|r| RegionCensus {
            region: r.to_string(),
            springs: 0,
            softening: ModeCounts::default(),
            broken: ModeCounts::default(),
        })
        .collect();
    let mut fracture_energy_j = 0.0;
    if let Some(bonds) = world.bonds() {
        let b = world.bodies();
        for (face, springs) in bonds.faces().iter().zip(bonds.spring_states()) {
            let a = face.elements[0] as usize;
            for (k, s) in springs.iter().enumerate() {
                let p = b.position[a] + b.rotation[a] * face.points_a_m[k];
                let r = &mut regions[region_of(p, radius)];
                r.springs += 1;
                match s.phase {
                    SpringPhase::Intact => {}
                    SpringPhase::Softening => r.softening.add(s.onset),
                    SpringPhase::Broken => {
                        r.broken.add(s.onset);
                        fracture_energy_j += s.g_c_j_m2 * face.node_area_m2;
                    }
                }
            }
        }
    }
    FailureCensus {
        approach_m,
        force_n,
        regions,
        fracture_energy_j,
    }
}

/// One element at the end of a run, for a picture of the crack pattern.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ElementOutline {
    /// The element's core projected on the disc plane (x, y), m: a convex polygon.
    pub polygon_m: Vec<[f64; 2]>,
    /// Mean z of the core, m (to draw the front layer last).
    pub z_m: f64,
    /// Its fragment's rank by mass (0 = the largest).
    pub fragment_rank: usize,
}

/// Convex hull of points in the plane (monotone chain), counter-clockwise.
fn hull_2d(mut p: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// Outcome of one Brazilian test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BrazilianResult {
    /// `(platen approach m, force N)` samples: the raw force, averaged over each
    /// sample's steps.
    pub curve: Vec<(f64, f64)>,
    /// The load-cell reading at each sample of `curve`, N: the force averaged over the
    /// last `load_window_m` of approach (module docs: *Load reading*).
    pub load_reading_n: Vec<f64>,
    /// Peak force F, N: the largest load-cell reading up to the failure.
    pub peak_force_n: f64,
    /// Platen approach at the peak reading (the end of its window), m.
    pub peak_displacement_m: f64,
    /// σ_t = 2F / (π D t), Pa.
    pub tensile_strength_pa: f64,
    /// Disc diameter, m.
    pub diameter_m: f64,
    /// Disc thickness, m.
    pub thickness_m: f64,
    /// Face bonds broken.
    pub broken_bonds: u64,
    /// Node springs that reached onset by the tension cut-off.
    pub tension_onsets: u64,
    /// Node springs that reached onset by Mohr-Coulomb shear.
    pub shear_onsets: u64,
    /// Node springs whose onset the energy cap set.
    pub energy_cap_onsets: u64,
    /// Node springs broken (all by damage: the law has no snap-back).
    pub broken_springs: u64,
    /// Fragments at the end (connected components over unbroken bonds).
    pub fragments: usize,
    /// Fragments holding at least 5% of the disc mass.
    pub large_fragments: usize,
    /// Mass fractions of the (up to five) largest fragments, largest first.
    pub largest_fragment_mass_fractions: Vec<f64>,
    /// Whether the run ended with the disc split (two fragments of ≥ `split_fraction`).
    pub split: bool,
    /// The largest raw sample force up to the failure, N (above `peak_force_n` where the
    /// failure starts with a short contact spike the load cell averages out).
    pub peak_sample_force_n: f64,
    /// Kinetic energy / bond elastic energy at the peak sample.
    pub kinetic_to_elastic_at_peak: f64,
    /// The failure census at the peak.
    pub census_at_peak: FailureCensus,
    /// The census at the failure: the first sample past the peak with less than
    /// `failure_drop_fraction` of its force (absent if the force never fell that far).
    pub census_after_peak: Option<FailureCensus>,
    /// The largest force of the whole run, N (after the failure, fragments struck by the
    /// platens can exceed the peak: this is not the strength).
    pub max_force_n: f64,
    /// The census at the end of the run.
    pub census_at_end: FailureCensus,
    /// Elements.
    pub elements: usize,
    /// Time step used, s.
    pub time_step_s: f64,
    /// The world's stable estimate, s.
    pub stable_time_step_s: f64,
    /// Steps run, both passes (module docs: *Two speeds*).
    pub steps: u64,
    /// Of `steps`, those of the first pass after the state the failure pass started from
    /// (run, then discarded).
    pub discarded_steps: u64,
    /// Platen approach at which the failure pass started, m (`None`: one pass).
    pub slowed_from_approach_m: Option<f64>,
    /// Load reading there, N.
    pub slowed_from_force_n: Option<f64>,
    /// The first pass's peak reading, N (`None`: one pass); with several restarts, the
    /// peak of the pass before the last.
    pub first_pass_peak_force_n: Option<f64>,
    /// Restarts of the failure pass (0: one pass; more than one after a partial crack).
    pub restarts: usize,
    /// Failures read and then carried past (module docs: *Peak = failure*), first first.
    pub partial_cracks: Vec<PartialCrack>,
    /// Wall-clock time of the stepping, s (not a result: for the speed figure).
    pub wall_time_s: f64,
    /// Every element at the end, projected on the disc plane (for the crack picture).
    #[serde(skip)]
    pub final_elements: Vec<ElementOutline>,
}

impl BrazilianResult {
    /// Element-steps per second of wall-clock time.
    pub fn element_steps_per_s(&self) -> f64 {
        self.elements as f64 * self.steps as f64 / self.wall_time_s.max(1e-12)
    }
}

/// Platen `w` (0: upper, 1: lower; [`platen_velocity`]) at height `y`.
fn platen(w: usize, y: f64, half: f64, cfg: &BrazilianConfig, name: &str) -> Result<Wall> {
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
        motion: WallMotion::RampedTranslation {
            velocity_m_s: platen_velocity(w, cfg.platen_speed_m_s),
            ramp_s: cfg.platen_ramp_s,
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
    let walls = vec![
        platen(0, y_max + cfg.platen_gap_m, half, cfg, "upper_platen")?,
        platen(1, y_min - cfg.platen_gap_m, half, cfg, "lower_platen")?,
    ];
    let dem = DemConfig {
        time_step_s: dt,
        gravity_m_s2: DVec3::ZERO,
        body_material: Material {
            young_modulus_pa: cfg.rock_young_modulus_pa,
            poisson_ratio: 0.25,
        },
        wall_contact: krossa_contact::ContactParams {
            friction: cfg.platen_friction,
            ..Default::default()
        },
        characteristic_speed_m_s: cfg.platen_speed_m_s,
        allow_unstable_time_step: cfg.time_step_s.is_some() || cfg.time_step_fraction > 1.0,
        local_damping: cfg.local_damping,
        ..DemConfig::default()
    };
    let mut world = World::new(dem, walls, vec![])?;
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

/// Mass fractions of the fragments, largest first, and each element's fragment rank.
fn fragment_ranks(world: &World, masses: &[f64]) -> Result<(Vec<f64>, Vec<usize>)> {
    let bonds = world
        .bonds()
        .ok_or_else(|| ValidationError::NoResult("the disc has no bonds".into()))?;
    let mut tracker = FragmentTracker::new(bonds, masses)?;
    let mut fragments = tracker.fragments(bonds);
    fragments.sort_by(|a, b| b.mass_kg.total_cmp(&a.mass_kg).then(a.id.cmp(&b.id)));
    let total: f64 = masses.iter().sum();
    let mut rank = vec![0usize; masses.len()];
    for (r, f) in fragments.iter().enumerate() {
        for &e in &f.elements {
            rank[e as usize] = r;
        }
    }
    Ok((fragments.iter().map(|f| f.mass_kg / total).collect(), rank))
}

/// The curve and its load-cell reading: at each sample, the mean of the sampled force
/// over the last `window` of platen approach (trapezoid rule between samples, the
/// window's start interpolated), or over the whole curve while it is shorter than the
/// window.
#[derive(Debug, Clone)]
struct LoadCell {
    window: f64,
    /// `(approach m, force N)` samples.
    curve: Vec<(f64, f64)>,
    /// ∫ f dx from the first sample to each sample.
    integral: Vec<f64>,
    /// The reading at each sample, N.
    readings: Vec<f64>,
}

impl LoadCell {
    fn new(window: f64) -> Self {
        Self {
            window,
            curve: Vec::new(),
            integral: Vec::new(),
            readings: Vec::new(),
        }
    }

    /// The platens' work on the disc up to the last sample, ∫F d(approach) from the origin
    /// (the force is 0 there: the platens start at rest in contact), J.
    fn work_j(&self) -> f64 {
        match (self.curve.first(), self.integral.last()) {
            (Some(&(x0, f0)), Some(&i)) => 0.5 * x0 * f0 + i,
            _ => 0.0,
        }
    }

    /// Adds a sample (approach `x` never decreasing) and returns the reading there.
    fn push(&mut self, x: f64, f: f64) -> f64 {
        let total = match (self.curve.last(), self.integral.last()) {
            (Some(&(x0, f0)), Some(&i0)) => i0 + 0.5 * (f + f0) * (x - x0),
            _ => 0.0,
        };
        self.curve.push((x, f));
        self.integral.push(total);
        let x_first = self.curve[0].0;
        let start = x - self.window;
        let reading = if start <= x_first {
            let span = x - x_first;
            if span > 0.0 { total / span } else { f }
        } else {
            // x[k] ≤ start < x[k + 1] ≤ x.
            let k = self.curve.partition_point(|&(xi, _)| xi <= start) - 1;
            let ((xk, fk), (xn, fn_)) = (self.curve[k], self.curve[k + 1]);
            let f_start = fk + (start - xk) / (xn - xk) * (fn_ - fk);
            let at_start = self.integral[k] + 0.5 * (fk + f_start) * (start - xk);
            (total - at_start) / self.window
        };
        self.readings.push(reading);
        reading
    }
}

fn is_split(fractions: &[f64], split_fraction: f64) -> bool {
    fractions.len() >= 2 && fractions[1] >= split_fraction
}

/// Where the two-speed run is (module docs: *Two speeds*).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Mode {
    /// At the first speed, keeping snapshots, until a failure (then a restart, slower).
    Fast,
    /// At the failure speed, until a failure.
    Slow,
    /// After the failure, at the first speed, to the split.
    After,
}

/// Kinetic plus bond elastic energy above this multiple of the platens' work stops a run
/// (module docs: *Energy guard*).
pub const ENERGY_GUARD: f64 = 1.25;

/// Most restarts of a run: each follows a failure read at the first speed.
const MAX_RESTARTS: usize = 4;
/// Most partial cracks a run passes (each unfreezes the peak once).
const MAX_PARTIAL_CRACKS: usize = 8;
/// Kinetic over bond elastic energy below which a reload past the frozen peak is
/// quasi-static (module docs: *Peak = failure*).
pub const RELOAD_KINETIC_FRACTION: f64 = 0.05;

/// Whether a failure read earlier was a partial crack (module docs: *Partial cracks*):
/// the reading is above the frozen peak again, quasi-statically (kinetic/elastic below
/// [`RELOAD_KINETIC_FRACTION`]), and the disc is still whole (`whole`, asked last: it
/// counts the fragments).
fn carried_again(
    reading: f64,
    frozen_peak: f64,
    kinetic_to_elastic: f64,
    whole: impl FnOnce() -> Result<bool>,
) -> Result<bool> {
    if reading <= frozen_peak
        || kinetic_to_elastic.is_nan()
        || kinetic_to_elastic >= RELOAD_KINETIC_FRACTION
    {
        return Ok(false);
    }
    whole()
}

/// A failure read that was not the disc's (module docs: *Peak = failure*).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PartialCrack {
    /// The peak reading before it, N.
    pub peak_force_n: f64,
    /// Platen approach there, m.
    pub peak_approach_m: f64,
    /// Approach at which the reading fell below `failure_drop_fraction` of that peak, m.
    pub failed_at_approach_m: f64,
    /// The reading there, N.
    pub failed_at_force_n: f64,
    /// Approach at which the disc, still whole, carried more than that peak again, m.
    pub carried_again_at_approach_m: f64,
}

/// The run's state between samples: what the failure pass restarts from (module docs:
/// *Two speeds*).
#[derive(Clone)]
struct Pass {
    world: World,
    cell: LoadCell,
    peak: f64,
    peak_disp: f64,
    ratio: f64,
    peak_sample: f64,
    census_at_peak: FailureCensus,
    census_after_peak: Option<FailureCensus>,
    failed: bool,
    max_force: f64,
    steps: u64,
}

impl Pass {
    /// The load reading at the last sample (0 before the first).
    fn reading(&self) -> f64 {
        self.cell.readings.last().copied().unwrap_or(0.0)
    }
}

/// Platen `w`'s velocity at `speed` towards the centre (0: the upper platen, moving −y).
fn platen_velocity(w: usize, speed: f64) -> DVec3 {
    DVec3::new(0.0, if w == 0 { -speed } else { speed }, 0.0)
}

/// Changes both platens' speed towards the centre to `speed`, linearly over
/// `platen_ramp_s` from now on.
fn set_platen_speed(world: &mut World, cfg: &BrazilianConfig, speed: f64) -> Result<()> {
    for w in 0..2 {
        world.change_wall_speed(w, platen_velocity(w, speed), cfg.platen_ramp_s)?;
    }
    Ok(())
}

/// The platen approach at the world's time: the two platens' displacements along y (their
/// prescribed motions), less twice the gap, m.
fn platen_approach_m(world: &World, cfg: &BrazilianConfig) -> f64 {
    let t = world.time_s();
    let moved: f64 = world
        .walls()
        .iter()
        .map(|w| w.motion.state(t).1.y.abs())
        .sum();
    (moved - 2.0 * cfg.platen_gap_m).max(0.0)
}

/// Runs one Brazilian test on a backend of `cfg.backend`'s kind made for it.
/// `on_sample(world, sample_index)` is called at every curve sample (e.g. to write VTK
/// frames or report progress).
pub fn run_brazilian(
    cfg: &BrazilianConfig,
    on_sample: impl FnMut(&World, usize),
) -> Result<BrazilianResult> {
    let mut backend = cfg.backend.create(cfg.threads)?;
    run_brazilian_on(cfg, &mut *backend, on_sample)
}

/// [`run_brazilian`] on `backend` (made by the caller, e.g. to say what it runs on;
/// `cfg.backend` decides which worlds are refused before the run).
pub fn run_brazilian_on(
    cfg: &BrazilianConfig,
    backend: &mut dyn krossa_dem::Backend,
    mut on_sample: impl FnMut(&World, usize),
) -> Result<BrazilianResult> {
    let stable = brazilian_stable_time_step_s(cfg)?;
    let dt = cfg.time_step_s.unwrap_or(cfg.time_step_fraction * stable);
    let world = build_world(cfg, dt)?;
    let elements = world.bodies().len();
    let masses = world.bodies().mass_kg.clone();
    let radius = 0.5 * cfg.diameter_m;
    cfg.backend.check(&world)?;
    let census_at_peak = census(&world, radius, 0.0, 0.0);
    let mut pass = Pass {
        world,
        cell: LoadCell::new(cfg.load_window_m),
        peak: 0.0,
        peak_disp: 0.0,
        ratio: f64::NAN,
        peak_sample: 0.0,
        census_at_peak,
        census_after_peak: None,
        failed: false,
        max_force: 0.0,
        steps: 0,
    };
    let started = Instant::now();
    let two_speeds = cfg.failure_speed_fraction < 1.0;
    // The first pass's states the failure pass may start from (module docs: *Two speeds*).
    let mut snapshots: Vec<Pass> = if two_speeds {
        vec![pass.clone()]
    } else {
        Vec::new()
    };
    let mut slowed: Option<(f64, f64, f64)> = None;
    let mut mode = Mode::Fast;
    let mut restarts = 0usize;
    let mut partial_cracks: Vec<PartialCrack> = Vec::new();
    let mut discarded_steps = 0u64;
    let mut split = false;
    loop {
        backend.advance(&mut pass.world, cfg.sample_every_steps as u64)?;
        pass.steps += cfg.sample_every_steps as u64;
        let loads = pass.world.take_wall_samples().unwrap_or_default();
        let force = match loads.as_slice() {
            [upper, lower] => 0.5 * (upper.force_n.y - lower.force_n.y),
            _ => 0.0,
        };
        let approach = platen_approach_m(&pass.world, cfg);
        let reading = pass.cell.push(approach, force);
        on_sample(&pass.world, pass.cell.curve.len() - 1);
        // Energy: the platens are the only source (module docs: *Energy guard*).
        let work_j = pass.cell.work_j();
        let kinetic_j = pass.world.kinetic_energy();
        let elastic_j = pass.world.state().bond_energy_j;
        if kinetic_j + elastic_j > ENERGY_GUARD * work_j {
            return Err(ValidationError::EnergyCreated {
                kinetic_j,
                work_j,
                approach_mm: approach * 1e3,
                time_step_s: dt,
            });
        }
        let ratio = kinetic_j / elastic_j.max(f64::MIN_POSITIVE);
        let broken = pass
            .world
            .bonds()
            .is_some_and(|b| b.totals().broken_faces > 0);
        if pass.failed && partial_cracks.len() < MAX_PARTIAL_CRACKS {
            // A failure the disc carries more than, quasi-statically and still whole, was
            // a partial crack (module docs: *Peak = failure*): the peak goes on.
            let whole = || -> Result<bool> {
                Ok(!is_split(
                    &fragment_ranks(&pass.world, &masses)?.0,
                    cfg.split_fraction,
                ))
            };
            if carried_again(reading, pass.peak, ratio, whole)? {
                let at = pass.census_after_peak.take();
                partial_cracks.push(PartialCrack {
                    peak_force_n: pass.peak,
                    peak_approach_m: pass.peak_disp,
                    failed_at_approach_m: at.as_ref().map_or(approach, |c| c.approach_m),
                    failed_at_force_n: at.as_ref().map_or(reading, |c| c.force_n),
                    carried_again_at_approach_m: approach,
                });
                pass.failed = false;
                if two_speeds && mode == Mode::After {
                    // Search for the failure again from here, at the first speed.
                    mode = Mode::Fast;
                    snapshots = vec![pass.clone()];
                }
            }
        }
        if !pass.failed {
            pass.peak_sample = pass.peak_sample.max(force);
            if reading > pass.peak {
                pass.peak = reading;
                pass.peak_disp = approach;
                pass.ratio = ratio;
                pass.census_at_peak = census(&pass.world, radius, approach, reading);
            } else if broken && reading < cfg.failure_drop_fraction * pass.peak {
                // The disc has failed: later force spikes (fragments rattling against
                // the platens) are not its strength.
                pass.failed = true;
                pass.census_after_peak = Some(census(&pass.world, radius, approach, reading));
                if mode == Mode::Slow {
                    // The peak is frozen: the rest (to the split) goes at the first speed.
                    set_platen_speed(&mut pass.world, cfg, cfg.platen_speed_m_s)?;
                    mode = Mode::After;
                }
            }
        }
        pass.max_force = pass.max_force.max(force);
        if two_speeds && mode == Mode::Fast {
            let below = cfg.slow_from_fraction * pass.peak;
            if pass.failed && restarts < MAX_RESTARTS {
                // Rewind to the last state below the threshold and fail again, slower.
                let from = snapshots
                    .iter()
                    .rposition(|p| p.reading() <= below)
                    .unwrap_or(0);
                let first_peak = pass.peak;
                let mut resumed = snapshots.swap_remove(from);
                snapshots.clear();
                discarded_steps += pass.steps - resumed.steps;
                resumed.steps = pass.steps;
                set_platen_speed(
                    &mut resumed.world,
                    cfg,
                    cfg.platen_speed_m_s * cfg.failure_speed_fraction,
                )?;
                let restart_at = platen_approach_m(&resumed.world, cfg);
                slowed = Some((restart_at, resumed.reading(), first_peak));
                // Partial cracks after the restart point are run again.
                partial_cracks.retain(|c| c.carried_again_at_approach_m <= restart_at);
                restarts += 1;
                mode = Mode::Slow;
                pass = resumed;
                continue;
            }
            if pass.failed {
                // No restart left: this failure stands at the first speed.
                mode = Mode::After;
            } else if pass.cell.curve.len().is_multiple_of(SNAPSHOT_EVERY_SAMPLES) {
                // Keep the latest snapshot at or below the threshold and all above it.
                if let Some(k) = snapshots.iter().rposition(|p| p.reading() <= below) {
                    snapshots.drain(..k);
                }
                snapshots.push(pass.clone());
            }
        }
        if pass.failed && reading < cfg.stop_fraction * pass.peak {
            // A candidate stop: only a split disc is past its global peak.
            split = is_split(&fragment_ranks(&pass.world, &masses)?.0, cfg.split_fraction);
            if split {
                break;
            }
        }
        if approach >= cfg.max_approach_m {
            break;
        }
    }
    let Pass {
        world,
        cell,
        peak,
        peak_disp,
        ratio,
        peak_sample,
        census_at_peak,
        census_after_peak,
        max_force,
        steps,
        ..
    } = pass;
    let wall_time_s = started.elapsed().as_secs_f64();
    if peak <= 0.0 {
        return Err(ValidationError::NoResult(format!(
            "the platens never loaded the disc within max_approach_m = {} m",
            cfg.max_approach_m
        )));
    }
    let (fractions, rank) = fragment_ranks(&world, &masses)?;
    split = split || is_split(&fractions, cfg.split_fraction);
    let bonds = world
        .bonds()
        .ok_or_else(|| ValidationError::NoResult("the disc has no bonds".into()))?;
    let totals = bonds.totals();
    let LoadCell {
        curve,
        readings: load_reading_n,
        ..
    } = cell;
    let (last_disp, last_force) = curve.last().copied().unwrap_or_default();
    let census_at_end = census(&world, radius, last_disp, last_force);
    let b = world.bodies();
    let final_elements = (0..elements)
        .map(|i| {
            let shape = &b.shapes[b.shape[i] as usize];
            let pts: Vec<DVec3> = shape
                .vertices()
                .iter()
                .map(|v| b.position[i] + b.rotation[i] * *v)
                .collect();
            ElementOutline {
                polygon_m: hull_2d(pts.iter().map(|p| [p.x, p.y]).collect()),
                z_m: pts.iter().map(|p| p.z).sum::<f64>() / pts.len() as f64,
                fragment_rank: rank[i],
            }
        })
        .collect();
    Ok(BrazilianResult {
        peak_force_n: peak,
        peak_displacement_m: peak_disp,
        tensile_strength_pa: 2.0 * peak / (std::f64::consts::PI * cfg.diameter_m * cfg.thickness_m),
        diameter_m: cfg.diameter_m,
        thickness_m: cfg.thickness_m,
        broken_bonds: totals.broken_faces,
        tension_onsets: totals.tension_onsets,
        shear_onsets: totals.shear_onsets,
        energy_cap_onsets: totals.energy_cap_onsets,
        broken_springs: totals.damage_breaks,
        large_fragments: fractions.iter().filter(|&&f| f >= 0.05).count(),
        fragments: fractions.len(),
        largest_fragment_mass_fractions: fractions.iter().take(5).copied().collect(),
        split,
        peak_sample_force_n: peak_sample,
        kinetic_to_elastic_at_peak: ratio,
        census_at_peak,
        census_after_peak,
        max_force_n: max_force,
        census_at_end,
        elements,
        time_step_s: dt,
        stable_time_step_s: stable,
        steps,
        discarded_steps,
        slowed_from_approach_m: slowed.map(|x| x.0),
        slowed_from_force_n: slowed.map(|x| x.1),
        first_pass_peak_force_n: slowed.map(|x| x.2),
        restarts,
        partial_cracks,
        wall_time_s,
        curve,
        load_reading_n,
        final_elements,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The monotone-chain hull of a projected tetrahedron: a triangle when one vertex
    /// projects inside, a quadrilateral otherwise; counter-clockwise.
    #[test]
    fn hull_of_projected_tetrahedra() {
        let tri = hull_2d(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.2, 0.2]]);
        assert_eq!(tri, vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        let quad = hull_2d(vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]);
        assert_eq!(quad.len(), 4);
        let area: f64 = (0..4)
            .map(|k| {
                let (a, b) = (quad[k], quad[(k + 1) % 4]);
                0.5 * (a[0] * b[1] - b[0] * a[1])
            })
            .sum();
        assert!((area - 1.0).abs() < 1e-15);
    }

    /// The load cell's reading: a constant force reads as itself; a force linear in the
    /// approach, f = a x, reads a (x − w/2) once the curve is longer than the window w
    /// (the trapezoid rule is exact there), a (x − x₀)/2 + … before; a one-sample spike
    /// is spread over the window.
    #[test]
    fn load_cell_reads_the_window_mean() {
        let w = 50e-6;
        let mut flat = LoadCell::new(w);
        for i in 0..200 {
            let r = flat.push(i as f64 * 0.7e-6, 1234.5);
            assert!((r - 1234.5).abs() < 1e-9, "{r}");
        }
        let a = 3.3e6;
        let mut ramp = LoadCell::new(w);
        for i in 0..200 {
            let x = i as f64 * 0.7e-6;
            let r = ramp.push(x, a * x);
            let expected = if x > w {
                a * (x - 0.5 * w)
            } else {
                0.5 * a * x
            };
            assert!(
                (r - expected).abs() < 1e-9 * a * w,
                "x {x}: {r} vs {expected}"
            );
        }
        // A spike of 10⁴ N on one sample of 1 µm spacing, on a flat 10 kN: the window
        // holds it as a triangle of area 10⁴ N × 1 µm, so the reading rises by 200 N.
        let mut spike = LoadCell::new(w);
        let mut highest = 0.0f64;
        for i in 0..200 {
            let f = if i == 100 { 2e4 } else { 1e4 };
            highest = highest.max(spike.push(i as f64 * 1e-6, f));
        }
        assert!((highest - 1.02e4).abs() < 1e-6, "{highest}");
    }

    /// A partial crack is undone only when all three hold: the reading above the frozen
    /// peak, kinetic/elastic below 0.05 (a spike on a crushed zone measured 0.5), and the
    /// disc still whole; the fragment count is not asked for when the first two fail.
    #[test]
    fn a_failure_is_undone_only_by_a_quasi_static_reload_of_a_whole_disc() {
        let never = || -> Result<bool> { panic!("the split was asked for needlessly") };
        assert!(!carried_again(9.9e3, 1e4, 1e-3, never).unwrap());
        assert!(!carried_again(1e4, 1e4, 1e-3, never).unwrap());
        assert!(!carried_again(1.01e4, 1e4, 0.5, never).unwrap());
        assert!(!carried_again(1.01e4, 1e4, f64::NAN, never).unwrap());
        assert!(carried_again(1.01e4, 1e4, 1e-3, || Ok(true)).unwrap());
        assert!(!carried_again(1.01e4, 1e4, 1e-3, || Ok(false)).unwrap());
    }

    /// The ramped platen: v t²/(2 t_r) during the ramp, v (t − t_r/2) after, continuous.
    #[test]
    fn platen_displacement_is_the_ramp() {
        let cfg = BrazilianConfig {
            platen_speed_m_s: 2.0,
            platen_ramp_s: 1e-3,
            ..Default::default()
        };
        assert_eq!(cfg.platen_displacement_m(0.0), 0.0);
        assert!((cfg.platen_displacement_m(0.5e-3) - 2.0 * 0.25e-6 / 2e-3).abs() < 1e-18);
        assert!((cfg.platen_displacement_m(1e-3) - 1e-3).abs() < 1e-15);
        assert!((cfg.platen_displacement_m(3e-3) - 5e-3).abs() < 1e-15);
    }
}
