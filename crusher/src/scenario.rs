//! A crusher scenario (TOML) and its resolved set-up: the machine (set-up, CSS, throw,
//! speed, spin), the chamber (built-in coarse chamber, a CSV profile or STL liners), the feed, the
//! rock and bond materials, the engine settings and the output rates.
//!
//! ```toml
//! duration_s = 12.0
//! seed = 1
//! [machine]
//! setup = "hydrocone"      # or "symons"
//! css_m = 0.048
//! throw_m = 0.028          # OSS - CSS
//! speed_rpm = 290.0        # eccentric speed n_ecc
//! [chamber]                # built-in coarse chamber, or profile_csv = "liners.csv",
//!                          # or mantle_stl = "mantle.stl" with concave_stl = "concave.stl"
//! [feed]
//! mass_rate_kg_s = 16.0
//! distribution = { kind = "sector", center_deg = 90.0, width_deg = 120.0 }
//! size = { kind = "mono", size_m = 0.1 }
//! rock_mass_kg = 2.743
//! [rock]
//! elements_per_rock = 123
//! [bond]                   # fracture::BondMaterial, Table 1 by default
//! [dem]                    # dem::DemConfig (time step, materials, contact)
//! [output]
//! sample_rate_hz = 500.0
//! ```
//!
//! Unknown keys are an error; every value is checked by [`CrusherScenario::resolve`],
//! errors naming the key.

use krossa_dem::DemConfig;
use krossa_fracture::BondMaterial;
use krossa_geometry::{TriMesh, read_stl};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::chamber::{CoarseChamber, Liners, Profile, SetUp, Settings};
use crate::error::{CrusherError, Result, bad_key};
use crate::feeder::FeedSpec;

fn default_threads() -> usize {
    0
}

/// The machine: set-up and motion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachineSpec {
    /// Hydrocone (pivot above, default) or Symons (pivot below).
    #[serde(default = "default_setup")]
    pub setup: SetUp,
    /// Close side setting (m).
    pub css_m: f64,
    /// Eccentric throw OSS − CSS (m).
    pub throw_m: f64,
    /// Eccentric speed n_ecc (rpm).
    pub speed_rpm: f64,
    /// Spin of the mantle about its own axis (rpm, default 0: no net rotation).
    #[serde(default)]
    pub spin_rpm: f64,
    /// Pivot height (m; default: Hydrocone 2.1 m, the spider bushing of
    /// `loads::ShaftModel::default_hydrocone`; Symons 1.0 m below the discharge).
    #[serde(default)]
    pub pivot_z_m: Option<f64>,
    /// Archard coefficient k_w/H of both liners (1/Pa, default 0: wear work and peak
    /// pressure recorded, depth 0).
    #[serde(default)]
    pub wear_coefficient_per_pa: f64,
}

fn default_setup() -> SetUp {
    SetUp::Hydrocone
}

fn default_segments() -> usize {
    72
}
fn default_true() -> bool {
    true
}
fn default_spider_width() -> f64 {
    0.2
}

/// The chamber.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChamberSpec {
    /// The built-in coarse chamber's parameters (used without `profile_csv`).
    #[serde(default)]
    pub coarse: CoarseChamber,
    /// A CSV file of both profiles (`liner,r_m,z_m`), relative to the scenario file.
    #[serde(default)]
    pub profile_csv: Option<PathBuf>,
    /// The mantle liner as an STL surface (at rest, axis on z, before the height offset
    /// that sets the CSS), relative to the scenario file; with `concave_stl`, instead of
    /// `profile_csv` and the coarse chamber. The liners must be axisymmetric: CSS and OSS
    /// are computed on their envelope profiles.
    #[serde(default)]
    pub mantle_stl: Option<PathBuf>,
    /// The concave liner as an STL surface (fixed), relative to the scenario file.
    #[serde(default)]
    pub concave_stl: Option<PathBuf>,
    /// Facets round the axis of each liner.
    #[serde(default = "default_segments")]
    pub segments: usize,
    /// Whether the two-arm top-bearing spider spans the feed opening (Hydrocone).
    #[serde(default = "default_true")]
    pub spider: bool,
    /// Width of each spider arm (m).
    #[serde(default = "default_spider_width")]
    pub spider_width_m: f64,
}

impl Default for ChamberSpec {
    fn default() -> Self {
        Self {
            coarse: CoarseChamber::default(),
            profile_csv: None,
            mantle_stl: None,
            concave_stl: None,
            segments: default_segments(),
            spider: true,
            spider_width_m: default_spider_width(),
        }
    }
}

fn default_density() -> f64 {
    2700.0
}
fn default_dilation() -> f64 {
    5e-4
}
fn default_elements() -> usize {
    123
}

/// The rock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RockSpec {
    /// Density ρ (kg/m³).
    #[serde(default = "default_density")]
    pub density_kg_m3: f64,
    /// Dilation radius r_d (m).
    #[serde(default = "default_dilation")]
    pub dilation_radius_m: f64,
    /// Elements per rock n_b (Table 1: 123).
    #[serde(default = "default_elements")]
    pub elements_per_rock: usize,
}

impl Default for RockSpec {
    fn default() -> Self {
        Self {
            density_kg_m3: default_density(),
            dilation_radius_m: default_dilation(),
            elements_per_rock: default_elements(),
        }
    }
}

fn default_rate() -> f64 {
    500.0
}

/// Output rates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrusherOutput {
    /// Sample rate f_s of the mantle loads and chamber records (Hz).
    #[serde(default = "default_rate")]
    pub sample_rate_hz: f64,
    /// Interval between VTU frames (s; none without it).
    #[serde(default)]
    pub vtk_interval_s: Option<f64>,
    /// Interval between checkpoints (s; always one at the end and on Ctrl-C).
    #[serde(default)]
    pub checkpoint_interval_s: Option<f64>,
}

impl Default for CrusherOutput {
    fn default() -> Self {
        Self {
            sample_rate_hz: default_rate(),
            vtk_interval_s: None,
            checkpoint_interval_s: None,
        }
    }
}

/// A crusher scenario as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrusherScenario {
    /// Simulated time (s).
    pub duration_s: f64,
    /// Seed of every random choice.
    #[serde(default)]
    pub seed: u64,
    /// Worker threads (0: all cores).
    #[serde(default = "default_threads")]
    pub threads: usize,
    /// The backend that steps the run (`"cpu"`, the default, or `"gpu"`; what the GPU
    /// backend refuses is in `krossa_dem`'s `gpu` module docs).
    #[serde(default, skip_serializing_if = "krossa_dem::BackendKind::is_cpu")]
    pub backend: krossa_dem::BackendKind,
    /// The machine.
    pub machine: MachineSpec,
    /// The chamber.
    #[serde(default)]
    pub chamber: ChamberSpec,
    /// The feed.
    pub feed: FeedSpec,
    /// The rock.
    #[serde(default)]
    pub rock: RockSpec,
    /// The bonds (Table 1 by default).
    #[serde(default)]
    pub bond: BondMaterial,
    /// Engine settings (time step, materials, contact parameters, gravity).
    #[serde(default)]
    pub dem: DemConfig,
    /// Output rates.
    #[serde(default)]
    pub output: CrusherOutput,
}

/// The first rock's bonded elements alone (no gravity, no walls), spinning at
/// (4, −7, 11) rad/s, stepped [`FreeRockTrial::STEPS`] steps at the scenario's step: a
/// stable step leaves every bond intact (no load acts), an unstable one lets the fastest
/// modes grow until bonds reach onset and break.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FreeRockTrial {
    /// Steps taken.
    pub steps: u64,
    /// Simulated time (s).
    pub seconds: f64,
    /// Bond onsets (none is the stable answer).
    pub onsets: u64,
    /// Broken faces.
    pub broken_faces: u64,
    /// The elements' state went non-finite (the run's guard would stop there).
    pub non_finite: bool,
}

impl FreeRockTrial {
    /// Steps of the trial: at the paper's 5e-7 s (47 × its estimate) the first
    /// 123-element rock reaches 165 onsets and breaks 14 faces in these 20,000 steps
    /// (10 ms); at 2e-7 and 1e-7 s it keeps every bond.
    pub const STEPS: u64 = 20_000;

    /// Whether the rock broke or blew up on its own.
    pub fn unstable(&self) -> bool {
        self.onsets > 0 || self.non_finite
    }
}

/// The resolved set-up: what `krossa crusher info` prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CrusherInfo {
    /// Set-up.
    pub setup: SetUp,
    /// Close side setting from the posed liners (m).
    pub css_m: f64,
    /// Open side setting from the posed liners (m).
    pub oss_m: f64,
    /// OSS − CSS (m).
    pub throw_m: f64,
    /// Eccentric speed (rpm).
    pub speed_rpm: f64,
    /// Eccentric frequency (Hz).
    pub eccentric_frequency_hz: f64,
    /// Mantle spin (rpm).
    pub spin_rpm: f64,
    /// Pivot height (m).
    pub pivot_z_m: f64,
    /// Tilt of the mantle axis (rad).
    pub tilt_rad: f64,
    /// Vertical offset of the mantle from its profile (m).
    pub mantle_offset_z_m: f64,
    /// Height of the discharge (the mantle's lower edge) (m).
    pub discharge_z_m: f64,
    /// Height below which a fragment has left the chamber (m).
    pub exit_z_m: f64,
    /// Height at which a rock turns breakable (the top of the mantle's crushing surface) (m).
    pub trigger_z_m: f64,
    /// Height at which rocks are inserted (m).
    pub feed_z_m: f64,
    /// Time step (s).
    pub time_step_s: f64,
    /// Stable step estimate of one rock's bonded elements (s): the run refuses a time
    /// step above twice it.
    pub stable_time_step_s: f64,
    /// Where `dem.allow_unstable_time_step` lets a step above twice the estimate run: the
    /// first rock's bonded elements alone, spinning, at that step (the estimate is
    /// conservative; this measures). `None` where the step is within twice the estimate.
    pub free_rock_trial: Option<FreeRockTrial>,
    /// Simulated time (s).
    pub duration_s: f64,
    /// Feed rate (kg/s).
    pub feed_rate_kg_s: f64,
    /// Sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Mean rock mass of the feed (kg; from the first rocks generated).
    pub rock_mass_kg: f64,
    /// Elements per rock asked.
    pub elements_per_rock: usize,
    /// Mean element count of the first rocks generated.
    pub elements_per_rock_achieved: f64,
    /// Rocks the feed delivers in the run.
    pub rocks_expected: f64,
    /// Rock density (kg/m³).
    pub density_kg_m3: f64,
    /// Dilation radius (m).
    pub dilation_radius_m: f64,
    /// Rock Young's modulus E_g (Pa).
    pub rock_young_modulus_pa: f64,
    /// Bond material.
    pub bond: BondMaterial,
}

impl CrusherScenario {
    /// Parses TOML (unknown keys are errors naming the line).
    ///
    /// # Errors
    /// [`CrusherError::Toml`].
    pub fn from_toml(text: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| CrusherError::Toml(e.to_string()))
    }

    /// Identity of the scenario for checkpoints (threads, backend and duration excluded,
    /// so a run can be extended or run on another machine or backend).
    pub fn content_hash(&self) -> u64 {
        let canonical = Self {
            threads: 0,
            backend: krossa_dem::BackendKind::Cpu,
            duration_s: 0.0,
            ..self.clone()
        };
        let text = toml::to_string(&canonical).unwrap_or_default();
        krossa_dem::fnv1a64(text.as_bytes())
    }

    /// Checks the scalar keys.
    fn validate(&self) -> Result<()> {
        let d = self.duration_s;
        if !(d.is_finite() && d > 0.0 && d <= 3600.0) {
            return Err(bad_key(
                "duration_s",
                format!("expected (0, 3600] s, got {d}"),
            ));
        }
        if self.threads > krossa_dem::MAX_SCENARIO_THREADS {
            return Err(bad_key("threads", "too many threads"));
        }
        let m = &self.machine;
        if !(m.css_m.is_finite() && m.css_m > 0.0 && m.css_m < 1.0) {
            return Err(bad_key(
                "machine.css_m",
                format!("expected a CSS in (0, 1) m, got {}", m.css_m),
            ));
        }
        if !(m.throw_m.is_finite() && m.throw_m >= 0.0 && m.throw_m < 0.5) {
            return Err(bad_key(
                "machine.throw_m",
                format!("expected a throw in [0, 0.5) m, got {}", m.throw_m),
            ));
        }
        if !(m.speed_rpm.is_finite() && m.speed_rpm > 0.0 && m.speed_rpm <= 3000.0) {
            return Err(bad_key(
                "machine.speed_rpm",
                format!("expected (0, 3000] rpm, got {}", m.speed_rpm),
            ));
        }
        if !(m.spin_rpm.is_finite() && m.spin_rpm.abs() <= 3000.0) {
            return Err(bad_key(
                "machine.spin_rpm",
                "expected a finite spin within ±3000 rpm",
            ));
        }
        if let Some(z) = m.pivot_z_m
            && !z.is_finite()
        {
            return Err(bad_key("machine.pivot_z_m", "expected a finite height"));
        }
        if !(m.wear_coefficient_per_pa.is_finite() && m.wear_coefficient_per_pa >= 0.0) {
            return Err(bad_key(
                "machine.wear_coefficient_per_pa",
                "expected a finite value ≥ 0 (1/Pa)",
            ));
        }
        let c = &self.chamber;
        if !(12..=720).contains(&c.segments) {
            return Err(bad_key("chamber.segments", "expected 12 to 720 facets"));
        }
        if !(c.spider_width_m.is_finite() && c.spider_width_m > 0.0 && c.spider_width_m < 2.0) {
            return Err(bad_key("chamber.spider_width_m", "expected (0, 2) m"));
        }
        let r = &self.rock;
        if !(r.density_kg_m3.is_finite() && r.density_kg_m3 > 100.0 && r.density_kg_m3 < 30_000.0) {
            return Err(bad_key("rock.density_kg_m3", "expected (100, 30000) kg/m³"));
        }
        if !(r.dilation_radius_m.is_finite()
            && r.dilation_radius_m > 0.0
            && r.dilation_radius_m < 0.05)
        {
            return Err(bad_key("rock.dilation_radius_m", "expected (0, 0.05) m"));
        }
        if !(4..=2000).contains(&r.elements_per_rock) {
            return Err(bad_key(
                "rock.elements_per_rock",
                "expected 4 to 2000 elements",
            ));
        }
        self.feed.validate()?;
        self.bond
            .validate()
            .map_err(|e| bad_key("bond", e.to_string()))?;
        let o = &self.output;
        if !(o.sample_rate_hz.is_finite() && o.sample_rate_hz > 0.0) {
            return Err(bad_key(
                "output.sample_rate_hz",
                "expected a positive rate (Hz)",
            ));
        }
        if o.sample_rate_hz * self.dem.time_step_s > 1.0 {
            return Err(bad_key(
                "output.sample_rate_hz",
                "a sample interval shorter than the time step",
            ));
        }
        for (k, v) in [
            ("output.vtk_interval_s", o.vtk_interval_s),
            ("output.checkpoint_interval_s", o.checkpoint_interval_s),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(bad_key(k, "expected a positive interval (s)"));
            }
        }
        Ok(())
    }

    /// The liners: the coarse chamber, or the CSV profile (`base` is the scenario's
    /// directory, for a relative path).
    ///
    /// # Errors
    /// Invalid keys, an unreadable or malformed profile file (naming it and the line).
    pub fn liners(&self, base: &Path) -> Result<Liners> {
        let m = &self.machine;
        let c = &self.chamber;
        let mut meshes = None;
        let (mantle, concave) = match (&c.profile_csv, &c.mantle_stl, &c.concave_stl) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                return Err(bad_key(
                    "chamber.profile_csv",
                    "give either profile_csv or mantle_stl and concave_stl, not both",
                ));
            }
            (None, Some(_), None) => {
                return Err(bad_key(
                    "chamber.concave_stl",
                    "mantle_stl needs concave_stl (both liners from STL)",
                ));
            }
            (None, None, Some(_)) => {
                return Err(bad_key(
                    "chamber.mantle_stl",
                    "concave_stl needs mantle_stl (both liners from STL)",
                ));
            }
            (None, Some(ms), Some(cs)) => {
                let read = |key: &str, p: &PathBuf, outer: bool| -> Result<(TriMesh, Profile)> {
                    let path = base.join(p);
                    let mesh = read_stl(&path)
                        .map_err(|e| bad_key(key, format!("{}: {e}", path.display())))?;
                    let profile = Profile::from_liner_mesh(&mesh, outer)
                        .map_err(|e| bad_key(key, format!("{}: {e}", path.display())))?;
                    Ok((mesh, profile))
                };
                let (mm, mp) = read("chamber.mantle_stl", ms, true)?;
                let (cm, cp) = read("chamber.concave_stl", cs, false)?;
                meshes = Some((mm, cm));
                (mp, cp)
            }
            (None, None, None) => self.chamber.coarse.profiles(m.css_m + 0.5 * m.throw_m)?,
            (Some(p), None, None) => {
                let path = base.join(p);
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    bad_key(
                        "chamber.profile_csv",
                        format!("cannot read {}: {e}", path.display()),
                    )
                })?;
                Profile::read_csv_pair(&text).map_err(|e| {
                    bad_key("chamber.profile_csv", format!("{}: {e}", path.display()))
                })?
            }
        };
        mantle.validate("chamber mantle profile")?;
        concave.validate("chamber concave profile")?;
        let pivot_z_m = match (m.pivot_z_m, m.setup) {
            (Some(z), _) => z,
            (None, SetUp::Hydrocone) => 2.1,
            (None, SetUp::Symons) => mantle.z_range().1 - 1.0,
        };
        let (_, mantle_bottom) = mantle.z_range();
        let (mantle_top_z, _) = mantle.z_range();
        match m.setup {
            SetUp::Hydrocone if pivot_z_m <= mantle_top_z => {
                return Err(bad_key(
                    "machine.pivot_z_m",
                    format!(
                        "a Hydrocone pivots above the head (top at z = {mantle_top_z} m), got {pivot_z_m} m"
                    ),
                ));
            }
            SetUp::Symons if pivot_z_m >= mantle_bottom => {
                return Err(bad_key(
                    "machine.pivot_z_m",
                    format!(
                        "a Symons head pivots below its lower edge (z = {mantle_bottom} m), got {pivot_z_m} m"
                    ),
                ));
            }
            _ => {}
        }
        Ok(Liners {
            mantle,
            concave,
            pivot_z_m,
            meshes,
        })
    }

    /// Validates everything and solves the set-up.
    ///
    /// # Errors
    /// The first invalid key, or a chamber the settings cannot be reached in.
    pub fn resolve(&self, base: &Path) -> Result<Resolved> {
        self.validate()?;
        let liners = self.liners(base)?;
        let m = &self.machine;
        let (offset_z, tilt, settings) = liners.solve(m.css_m, m.throw_m).map_err(|e| {
            bad_key(
                "machine.css_m",
                format!("{e} (with machine.throw_m = {} m)", m.throw_m),
            )
        })?;
        Ok(Resolved {
            scenario: self.clone(),
            liners,
            offset_z,
            tilt,
            settings,
        })
    }
}

/// A validated scenario with its solved chamber.
#[derive(Clone, Debug)]
pub struct Resolved {
    /// The scenario.
    pub scenario: CrusherScenario,
    /// The liners.
    pub liners: Liners,
    /// Mantle height offset (m).
    pub offset_z: f64,
    /// Mantle tilt (rad).
    pub tilt: f64,
    /// CSS and OSS of the posed mantle.
    pub settings: Settings,
}
