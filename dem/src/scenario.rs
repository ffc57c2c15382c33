//! Scenario description (serde/TOML): settings, walls (box, drum, plane; each with an
//! optional Archard `wear_coefficient_per_pa`, validated finite and ≥ 0), feeds of rocks
//! inserted on a lattice without overlap, output rates. Until the geometry crate's rock
//! generator lands, rocks are randomly stretched and rotated tetrahedra, boxes,
//! octahedra or icosahedra (affine images of convex solids stay convex and planar).
//!
//! **Invariant:** a scenario that [`Scenario::from_toml`] accepts has every number finite
//! and in range, at most [`MAX_SCENARIO_BODIES`] rocks and walls of at most
//! [`MAX_DRUM_SEGMENTS`] facets round, so [`build_world`] runs in bounded time and
//! memory; every error names the key (`feed[0].count`, `dem.time_step_s`, ...) or, for
//! TOML syntax and type errors, the line and column.

use std::f64::consts::TAU;

use glam::{DQuat, DVec3};
use krossa_contact::WallMesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::wall::check_wear_coefficient;
use crate::{BackendKind, BodyInit, DemConfig, DemError, Wall, WallMotion, World};

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Simulated time (s).
    pub duration_s: f64,
    /// Worker threads (0: all cores).
    #[serde(default)]
    pub threads: usize,
    /// The backend that steps the run (`"cpu"`, the default, or `"gpu"`).
    #[serde(default, skip_serializing_if = "BackendKind::is_cpu")]
    pub backend: BackendKind,
    /// Seed of every random choice.
    #[serde(default)]
    pub seed: u64,
    /// Rock density (kg/m³).
    #[serde(default = "default_density")]
    pub density_kg_m3: f64,
    /// Dilation radius of the rocks (m).
    pub dilation_radius_m: f64,
    /// Engine settings.
    #[serde(default)]
    pub dem: DemConfig,
    /// Output rates.
    #[serde(default)]
    pub output: OutputSpec,
    /// Walls.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// Rock feeds (all inserted at t = 0).
    #[serde(default)]
    pub feed: Vec<FeedSpec>,
}

fn default_density() -> f64 {
    2700.0
}

/// Output rates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSpec {
    /// Interval between VTK frames (s).
    pub vtk_interval_s: f64,
    /// Wall load sampling rate f_s (Hz); each sample averages its interval.
    pub sample_rate_hz: f64,
    /// Interval between checkpoints (s); none if absent.
    pub checkpoint_interval_s: Option<f64>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            vtk_interval_s: 0.01,
            sample_rate_hz: 500.0,
            checkpoint_interval_s: None,
        }
    }
}

fn default_name() -> String {
    "wall".into()
}

/// A wall of a built-in kind.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WallSpec {
    /// An axis-aligned box (inside faces), optionally without a lid.
    Box {
        /// Name.
        #[serde(default = "default_name")]
        name: String,
        /// Lower corner (m).
        min_m: DVec3,
        /// Upper corner (m).
        max_m: DVec3,
        /// Leave out the top face.
        #[serde(default)]
        open_top: bool,
        /// Archard coefficient k_w/H of the liner (1/Pa, finite, ≥ 0; default 0: wear
        /// work and peak pressure are recorded, the depth stays 0). See
        /// [`Wall::wear_coefficient_per_pa`].
        #[serde(default)]
        wear_coefficient_per_pa: f64,
        /// Motion.
        #[serde(default = "fixed")]
        motion: WallMotion,
    },
    /// A closed cylinder (mantle and two end discs) about an axis through `center_m`.
    Drum {
        /// Name.
        #[serde(default = "default_name")]
        name: String,
        /// Centre (m).
        center_m: DVec3,
        /// Axis direction.
        axis: DVec3,
        /// Inner radius (m).
        radius_m: f64,
        /// Length along the axis (m).
        length_m: f64,
        /// Facets round the circumference.
        #[serde(default = "default_segments")]
        segments: u32,
        /// Archard coefficient k_w/H of the liner (1/Pa, finite, ≥ 0; default 0: wear
        /// work and peak pressure are recorded, the depth stays 0). See
        /// [`Wall::wear_coefficient_per_pa`].
        #[serde(default)]
        wear_coefficient_per_pa: f64,
        /// Motion (e.g. rotation about the axis).
        #[serde(default = "fixed")]
        motion: WallMotion,
    },
    /// A square plate.
    Plane {
        /// Name.
        #[serde(default = "default_name")]
        name: String,
        /// Centre (m).
        center_m: DVec3,
        /// Normal.
        normal: DVec3,
        /// Half side (m).
        half_size_m: f64,
        /// Archard coefficient k_w/H of the liner (1/Pa, finite, ≥ 0; default 0: wear
        /// work and peak pressure are recorded, the depth stays 0). See
        /// [`Wall::wear_coefficient_per_pa`].
        #[serde(default)]
        wear_coefficient_per_pa: f64,
        /// Motion.
        #[serde(default = "fixed")]
        motion: WallMotion,
    },
}

fn fixed() -> WallMotion {
    WallMotion::Fixed
}
fn default_segments() -> u32 {
    48
}

/// A generated rock shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// A tetrahedral element (core shrunk by r; mass of the full tetrahedron).
    Tetrahedron,
    /// A box (6 faces).
    Box,
    /// An octahedron (8 faces).
    Octahedron,
    /// An icosahedron (20 faces).
    Icosahedron,
    /// A crushed-aggregate rock from `krossa_geometry::generate_rock` (default
    /// `RockShape`: L : I : S ≈ 1.35 : 1 : 0.8, one seed per rock drawn from the
    /// scenario seed), scaled so that its circumscribed diameter about the centroid is
    /// `size_m`; it is not stretched.
    Generated,
}

/// Rocks inserted on a lattice inside a region, randomly stretched and rotated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedSpec {
    /// Shape.
    pub shape: ShapeKind,
    /// Number of rocks.
    pub count: usize,
    /// Size: the diameter of the circumscribed sphere before stretching (m).
    pub size_m: f64,
    /// Largest stretch factor along each axis (≥ 1); each axis is stretched by a random
    /// factor in [1, stretch_max], then the rock is rescaled to `size_m`.
    #[serde(default = "default_stretch")]
    pub stretch_max: f64,
    /// Lower corner of the insertion region (m).
    pub region_min_m: DVec3,
    /// Upper corner (m).
    pub region_max_m: DVec3,
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity_m_s: DVec3,
}

fn default_stretch() -> f64 {
    1.4
}

/// Most rocks a scenario may insert (all feeds together): a bound on the time and memory
/// [`build_world`] takes, far above the paper's chambers (17,220 elements).
pub const MAX_SCENARIO_BODIES: usize = 1_000_000;

/// Most facets round a drum wall.
pub const MAX_DRUM_SEGMENTS: u32 = 100_000;

/// Most worker threads a scenario may ask for.
pub const MAX_SCENARIO_THREADS: usize = 4096;

fn bad_key(key: &str, expected: &str, found: impl std::fmt::Display) -> DemError {
    DemError::Scenario(format!("key `{key}`: expected {expected}, found {found}"))
}

fn positive(key: &str, v: f64) -> Result<(), DemError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad_key(key, "a finite value > 0", v))
    }
}

fn finite_vec(key: &str, v: DVec3) -> Result<(), DemError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad_key(key, "three finite numbers", v))
    }
}

fn direction(key: &str, v: DVec3) -> Result<(), DemError> {
    finite_vec(key, v)?;
    if v.length_squared() > 0.0 && v.length_squared().is_finite() {
        Ok(())
    } else {
        Err(bad_key(key, "a non-zero direction", v))
    }
}

fn ordered_box(key: &str, lo: DVec3, hi: DVec3) -> Result<(), DemError> {
    if lo.is_finite() && hi.is_finite() && lo.cmplt(hi).all() && (hi - lo).is_finite() {
        Ok(())
    } else {
        Err(bad_key(
            key,
            "finite corners with min < max on every axis",
            format!("{lo} .. {hi}"),
        ))
    }
}

pub(crate) fn check_motion(key: &str, m: &WallMotion) -> Result<(), DemError> {
    match *m {
        WallMotion::Fixed => Ok(()),
        WallMotion::Translation { velocity_m_s } => {
            finite_vec(&format!("{key}.velocity_m_s"), velocity_m_s)
        }
        WallMotion::RampedTranslation {
            velocity_m_s,
            ramp_s,
        } => {
            finite_vec(&format!("{key}.velocity_m_s"), velocity_m_s)?;
            if ramp_s.is_finite() && ramp_s >= 0.0 {
                Ok(())
            } else {
                Err(bad_key(
                    &format!("{key}.ramp_s"),
                    "a finite value >= 0",
                    ramp_s,
                ))
            }
        }
        WallMotion::SpeedChange {
            offset_m,
            at_s,
            velocity_before_m_s,
            ramp_s,
            velocity_m_s,
        } => {
            finite_vec(&format!("{key}.offset_m"), offset_m)?;
            finite_vec(&format!("{key}.velocity_before_m_s"), velocity_before_m_s)?;
            finite_vec(&format!("{key}.velocity_m_s"), velocity_m_s)?;
            for (name, v) in [("at_s", at_s), ("ramp_s", ramp_s)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(bad_key(&format!("{key}.{name}"), "a finite value >= 0", v));
                }
            }
            Ok(())
        }
        WallMotion::Rotation {
            axis_point_m,
            axis,
            rate_rad_s,
        } => {
            finite_vec(&format!("{key}.axis_point_m"), axis_point_m)?;
            direction(&format!("{key}.axis"), axis)?;
            if rate_rad_s.is_finite() {
                Ok(())
            } else {
                Err(bad_key(
                    &format!("{key}.rate_rad_s"),
                    "a finite rate",
                    rate_rad_s,
                ))
            }
        }
        WallMotion::Precession {
            pivot_m,
            tilt_rad,
            precession_rad_s,
            spin_rad_s,
        } => {
            finite_vec(&format!("{key}.pivot_m"), pivot_m)?;
            for (name, v) in [
                ("tilt_rad", tilt_rad),
                ("precession_rad_s", precession_rad_s),
                ("spin_rad_s", spin_rad_s),
            ] {
                if !v.is_finite() {
                    return Err(bad_key(&format!("{key}.{name}"), "a finite value", v));
                }
            }
            Ok(())
        }
    }
}

fn check_material(key: &str, m: &krossa_contact::Material) -> Result<(), DemError> {
    positive(&format!("{key}.young_modulus_pa"), m.young_modulus_pa)?;
    if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
        return Err(bad_key(
            &format!("{key}.poisson_ratio"),
            "a value in (-1, 0.5)",
            m.poisson_ratio,
        ));
    }
    Ok(())
}

fn check_contact(key: &str, c: &krossa_contact::ContactParams) -> Result<(), DemError> {
    if !(0.05..=1.0).contains(&c.restitution) {
        return Err(bad_key(
            &format!("{key}.restitution"),
            "a value in [0.05, 1]",
            c.restitution,
        ));
    }
    if !(c.friction.is_finite() && c.friction >= 0.0) {
        return Err(bad_key(
            &format!("{key}.friction"),
            "a finite value >= 0",
            c.friction,
        ));
    }
    Ok(())
}

impl WallSpec {
    fn validate(&self, key: &str) -> Result<(), DemError> {
        check_wear_coefficient(self.name(), self.wear_coefficient_per_pa())
            .map_err(|e| DemError::Scenario(format!("key `{key}.wear_coefficient_per_pa`: {e}")))?;
        match self {
            WallSpec::Box {
                min_m,
                max_m,
                motion,
                ..
            } => {
                ordered_box(&format!("{key}.min_m/max_m"), *min_m, *max_m)?;
                check_motion(&format!("{key}.motion"), motion)
            }
            WallSpec::Drum {
                center_m,
                axis,
                radius_m,
                length_m,
                segments,
                motion,
                ..
            } => {
                finite_vec(&format!("{key}.center_m"), *center_m)?;
                direction(&format!("{key}.axis"), *axis)?;
                positive(&format!("{key}.radius_m"), *radius_m)?;
                positive(&format!("{key}.length_m"), *length_m)?;
                if !(3..=MAX_DRUM_SEGMENTS).contains(segments) {
                    return Err(bad_key(
                        &format!("{key}.segments"),
                        &format!("3 ..= {MAX_DRUM_SEGMENTS} facets"),
                        segments,
                    ));
                }
                check_motion(&format!("{key}.motion"), motion)
            }
            WallSpec::Plane {
                center_m,
                normal,
                half_size_m,
                motion,
                ..
            } => {
                finite_vec(&format!("{key}.center_m"), *center_m)?;
                direction(&format!("{key}.normal"), *normal)?;
                positive(&format!("{key}.half_size_m"), *half_size_m)?;
                check_motion(&format!("{key}.motion"), motion)
            }
        }
    }
}

impl FeedSpec {
    fn validate(&self, key: &str) -> Result<(), DemError> {
        if self.count > MAX_SCENARIO_BODIES {
            return Err(bad_key(
                &format!("{key}.count"),
                &format!("at most {MAX_SCENARIO_BODIES} rocks"),
                self.count,
            ));
        }
        positive(&format!("{key}.size_m"), self.size_m)?;
        if !(self.stretch_max.is_finite() && self.stretch_max >= 1.0) {
            return Err(bad_key(
                &format!("{key}.stretch_max"),
                "a finite value >= 1",
                self.stretch_max,
            ));
        }
        ordered_box(
            &format!("{key}.region_min_m/region_max_m"),
            self.region_min_m,
            self.region_max_m,
        )?;
        finite_vec(&format!("{key}.velocity_m_s"), self.velocity_m_s)
    }
}

impl Scenario {
    /// Parses a TOML scenario and checks it ([`Scenario::validate`]).
    ///
    /// # Errors
    /// [`DemError::Scenario`] with the parser's message (line and column) or the key of
    /// the first invalid value.
    pub fn from_toml(text: &str) -> Result<Self, DemError> {
        let s: Self = toml::from_str(text).map_err(|e| DemError::Scenario(e.to_string()))?;
        s.validate()?;
        Ok(s)
    }

    /// A stable identity of the scenario's content: FNV-1a 64 ([`crate::fnv1a64`]) of its
    /// canonical JSON (every key, defaults filled in, in declaration order; floats in
    /// shortest round-trip form), so comments, key order and formatting of the TOML do not
    /// matter. `threads` and `duration_s` are left out: a run may be resumed on another
    /// thread count (results are bit-identical) or extended to a longer end time; nor is
    /// `backend` (a run may be resumed on the other backend, whose results agree within the
    /// GPU parity tolerances; a CPU scenario's hash is the one it had before the key
    /// existed).
    pub fn content_hash(&self) -> u64 {
        let canonical = Self {
            threads: 0,
            backend: BackendKind::Cpu,
            duration_s: 0.0,
            ..self.clone()
        };
        // Serialising plain data to a Vec cannot fail (no maps with non-string keys).
        let text = serde_json::to_vec(&canonical).unwrap_or_default();
        crate::fnv1a64(&text)
    }

    /// Checks every value that [`build_world`] and a run use: finite and in range, at most
    /// [`MAX_SCENARIO_BODIES`] rocks in all, at most [`MAX_SCENARIO_THREADS`] threads.
    ///
    /// # Errors
    /// [`DemError::Scenario`] naming the key (`feed[1].size_m`, `walls[0].radius_m`,
    /// `dem.time_step_s`, ...), what was expected and what was found.
    pub fn validate(&self) -> Result<(), DemError> {
        positive("duration_s", self.duration_s)?;
        if self.threads > MAX_SCENARIO_THREADS {
            return Err(bad_key(
                "threads",
                &format!("0 (all cores) ..= {MAX_SCENARIO_THREADS}"),
                self.threads,
            ));
        }
        positive("density_kg_m3", self.density_kg_m3)?;
        positive("dilation_radius_m", self.dilation_radius_m)?;
        let d = &self.dem;
        positive("dem.time_step_s", d.time_step_s)?;
        finite_vec("dem.gravity_m_s2", d.gravity_m_s2)?;
        check_material("dem.body_material", &d.body_material)?;
        check_material("dem.wall_material", &d.wall_material)?;
        check_contact("dem.body_contact", &d.body_contact)?;
        check_contact("dem.wall_contact", &d.wall_contact)?;
        if let Some(skin) = d.skin_m {
            positive("dem.skin_m", skin)?;
        }
        ordered_box(
            "dem.domain_min_m/domain_max_m",
            d.domain_min_m,
            d.domain_max_m,
        )?;
        if let Some(o) = d.max_initial_overlap_m
            && !(o.is_finite() && o >= 0.0)
        {
            return Err(bad_key(
                "dem.max_initial_overlap_m",
                "a finite value >= 0",
                o,
            ));
        }
        positive("dem.characteristic_speed_m_s", d.characteristic_speed_m_s)?;
        positive("output.vtk_interval_s", self.output.vtk_interval_s)?;
        positive("output.sample_rate_hz", self.output.sample_rate_hz)?;
        if let Some(c) = self.output.checkpoint_interval_s {
            positive("output.checkpoint_interval_s", c)?;
        }
        for (i, w) in self.walls.iter().enumerate() {
            w.validate(&format!("walls[{i}]"))?;
        }
        let mut total = 0usize;
        for (i, f) in self.feed.iter().enumerate() {
            f.validate(&format!("feed[{i}]"))?;
            total = total.saturating_add(f.count);
        }
        if total > MAX_SCENARIO_BODIES {
            return Err(bad_key(
                "feed[].count",
                &format!("at most {MAX_SCENARIO_BODIES} rocks in all feeds"),
                total,
            ));
        }
        Ok(())
    }
}

fn box_mesh(lo: DVec3, hi: DVec3, open_top: bool) -> Result<WallMesh, DemError> {
    let v: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    let mut quads = vec![
        [0, 1, 3, 2],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    if !open_top {
        quads.push([4, 6, 7, 5]);
    }
    let tris = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Ok(WallMesh::new(v, tris)?)
}

fn drum_mesh(
    c: DVec3,
    axis: DVec3,
    radius: f64,
    length: f64,
    n: u32,
) -> Result<WallMesh, DemError> {
    let a = axis.normalize_or(DVec3::Z);
    let (u, w) = a.any_orthonormal_pair();
    let n = n.max(3);
    let mut v = Vec::new();
    for end in [-0.5, 0.5] {
        for k in 0..n {
            let phi = TAU * k as f64 / n as f64;
            v.push(c + a * (end * length) + (u * phi.cos() + w * phi.sin()) * radius);
        }
    }
    v.push(c - a * (0.5 * length));
    v.push(c + a * (0.5 * length));
    let (c0, c1) = (2 * n, 2 * n + 1);
    let mut tris = Vec::new();
    for k in 0..n {
        let k1 = (k + 1) % n;
        tris.push([k, k1, n + k1]);
        tris.push([k, n + k1, n + k]);
        tris.push([c0, k1, k]);
        tris.push([c1, n + k, n + k1]);
    }
    Ok(WallMesh::new(v, tris)?)
}

fn plane_mesh(c: DVec3, normal: DVec3, half: f64) -> Result<WallMesh, DemError> {
    let n = normal.normalize_or(DVec3::Z);
    let (u, w) = n.any_orthonormal_pair();
    let v = vec![
        c + (-u - w) * half,
        c + (u - w) * half,
        c + (u + w) * half,
        c + (-u + w) * half,
    ];
    Ok(WallMesh::new(v, vec![[0, 1, 2], [0, 2, 3]])?)
}

impl WallSpec {
    /// The wall this spec describes; the reference point is the motion's pivot (or the
    /// wall centre for fixed and translating walls).
    ///
    /// # Errors
    /// Invalid mesh parameters.
    pub fn build(&self) -> Result<Wall, DemError> {
        let (name, mesh, motion, centre) = match self {
            WallSpec::Box {
                name,
                min_m,
                max_m,
                open_top,
                motion,
                ..
            } => (
                name,
                box_mesh(*min_m, *max_m, *open_top)?,
                motion,
                (*min_m + *max_m) * 0.5,
            ),
            WallSpec::Drum {
                name,
                center_m,
                axis,
                radius_m,
                length_m,
                segments,
                motion,
                ..
            } => (
                name,
                drum_mesh(*center_m, *axis, *radius_m, *length_m, *segments)?,
                motion,
                *center_m,
            ),
            WallSpec::Plane {
                name,
                center_m,
                normal,
                half_size_m,
                motion,
                ..
            } => (
                name,
                plane_mesh(*center_m, *normal, *half_size_m)?,
                motion,
                *center_m,
            ),
        };
        let reference_point_m = match motion {
            WallMotion::Rotation { axis_point_m, .. } => *axis_point_m,
            WallMotion::Precession { pivot_m, .. } => *pivot_m,
            _ => centre,
        };
        Ok(Wall {
            name: name.clone(),
            mesh,
            dilation_radius_m: 0.0,
            motion: *motion,
            reference_point_m,
            wear_coefficient_per_pa: self.wear_coefficient_per_pa(),
        })
    }

    /// The wall's name.
    pub fn name(&self) -> &str {
        match self {
            WallSpec::Box { name, .. }
            | WallSpec::Drum { name, .. }
            | WallSpec::Plane { name, .. } => name,
        }
    }

    /// The Archard coefficient k_w/H (1/Pa) of the wall.
    pub fn wear_coefficient_per_pa(&self) -> f64 {
        match self {
            WallSpec::Box {
                wear_coefficient_per_pa,
                ..
            }
            | WallSpec::Drum {
                wear_coefficient_per_pa,
                ..
            }
            | WallSpec::Plane {
                wear_coefficient_per_pa,
                ..
            } => *wear_coefficient_per_pa,
        }
    }
}

/// Unit-circumradius template of a shape: vertices and outward triangles.
fn template(kind: ShapeKind) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let orient = |v: &[DVec3], t: [u32; 3]| {
        let [a, b, c] = t.map(|i| v[i as usize]);
        if (b - a).cross(c - a).dot(a + b + c) < 0.0 {
            [t[0], t[2], t[1]]
        } else {
            t
        }
    };
    // Brute-force faces of a small point set with no four coplanar points.
    let faces_of = |v: &[DVec3]| {
        let n = v.len() as u32;
        let mut tris = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    let [a, b, c] = [i, j, k].map(|x| v[x as usize]);
                    let nn = (b - a).cross(c - a);
                    let side = v.iter().map(|p| nn.dot(*p - a)).collect::<Vec<_>>();
                    let tol = 1e-9;
                    if side.iter().all(|s| *s <= tol) || side.iter().all(|s| *s >= -tol) {
                        tris.push(orient(v, [i, j, k]));
                    }
                }
            }
        }
        tris
    };
    match kind {
        ShapeKind::Generated => (Vec::new(), Vec::new()),
        ShapeKind::Tetrahedron => {
            let s = 1.0 / 3f64.sqrt();
            let v = vec![
                DVec3::new(s, s, s),
                DVec3::new(s, -s, -s),
                DVec3::new(-s, s, -s),
                DVec3::new(-s, -s, s),
            ];
            let t = faces_of(&v);
            (v, t)
        }
        ShapeKind::Box => {
            let s = 1.0 / 3f64.sqrt();
            let v: Vec<DVec3> = (0..8)
                .map(|i| {
                    DVec3::new(
                        if i & 1 == 0 { -s } else { s },
                        if i & 2 == 0 { -s } else { s },
                        if i & 4 == 0 { -s } else { s },
                    )
                })
                .collect();
            let quads = [
                [0, 2, 3, 1],
                [4, 5, 7, 6],
                [0, 1, 5, 4],
                [2, 6, 7, 3],
                [0, 4, 6, 2],
                [1, 3, 7, 5],
            ];
            let t = quads
                .iter()
                .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
                .map(|t| orient(&v, t))
                .collect();
            (v, t)
        }
        ShapeKind::Octahedron => {
            let v = vec![
                DVec3::X,
                -DVec3::X,
                DVec3::Y,
                -DVec3::Y,
                DVec3::Z,
                -DVec3::Z,
            ];
            let t = faces_of(&v);
            (v, t)
        }
        ShapeKind::Icosahedron => {
            let phi = 0.5 * (1.0 + 5f64.sqrt());
            let mut v = Vec::new();
            for a in [-1.0, 1.0] {
                for b in [-phi, phi] {
                    v.push(DVec3::new(0.0, a, b));
                    v.push(DVec3::new(a, b, 0.0));
                    v.push(DVec3::new(b, 0.0, a));
                }
            }
            let r = v[0].length();
            let v: Vec<DVec3> = v.into_iter().map(|p| p / r).collect();
            let t = faces_of(&v);
            (v, t)
        }
    }
}

/// One generated rock of circumscribed diameter `size_m` (before stretching) centred at
/// `center_m`.
///
/// # Errors
/// Geometry errors (e.g. a tetrahedral element too thin for the dilation).
pub fn rock_body(
    kind: ShapeKind,
    size_m: f64,
    stretch: DVec3,
    rotation: DQuat,
    center_m: DVec3,
    dilation_radius_m: f64,
    density_kg_m3: f64,
) -> Result<BodyInit, DemError> {
    if kind == ShapeKind::Generated {
        return Err(DemError::Scenario(
            "a generated rock needs its own seed: use generated_rock_body".into(),
        ));
    }
    let (v, t) = template(kind);
    let scale = 0.5 * size_m / stretch.max_element();
    let v: Vec<DVec3> = v
        .iter()
        .map(|p| center_m + rotation * (*p * stretch * scale))
        .collect();
    match kind {
        ShapeKind::Tetrahedron => {
            BodyInit::tetrahedron([v[0], v[1], v[2], v[3]], dilation_radius_m, density_kg_m3)
        }
        _ => BodyInit::convex_polyhedron(v, &t, dilation_radius_m, density_kg_m3),
    }
}

/// One rock from the geometry crate's crushed-aggregate generator (seed `seed`), turned
/// by `rotation`, scaled so that twice its largest vertex distance from the centroid is
/// `size_m`, centred at `center_m`.
///
/// # Errors
/// Geometry errors (generation, mass properties).
pub fn generated_rock_body(
    size_m: f64,
    seed: u64,
    rotation: DQuat,
    center_m: DVec3,
    dilation_radius_m: f64,
    density_kg_m3: f64,
) -> Result<BodyInit, DemError> {
    let rock = krossa_geometry::generate_rock(&krossa_geometry::RockShape::default(), seed)?;
    let pts: Vec<DVec3> = rock
        .vertices
        .iter()
        .map(|p| DVec3::from_array(*p))
        .collect();
    let centroid = pts.iter().copied().sum::<DVec3>() / pts.len().max(1) as f64;
    let radius = pts
        .iter()
        .map(|p| (*p - centroid).length())
        .fold(0.0_f64, f64::max);
    if !(radius.is_finite() && radius > 0.0) {
        return Err(DemError::Scenario(format!(
            "generated rock (seed {seed}) is degenerate"
        )));
    }
    let scale = 0.5 * size_m / radius;
    let v = pts
        .iter()
        .map(|p| center_m + rotation * ((*p - centroid) * scale))
        .collect();
    BodyInit::convex_polyhedron(v, &rock.faces, dilation_radius_m, density_kg_m3)
}

/// A uniformly distributed random rotation (Shoemake's method) from `rng`.
pub fn random_rotation(rng: &mut ChaCha8Rng) -> DQuat {
    // Uniform random rotation (Shoemake).
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    DQuat::from_xyzw(
        a * (TAU * u2).sin(),
        a * (TAU * u2).cos(),
        b * (TAU * u3).sin(),
        b * (TAU * u3).cos(),
    )
    .normalize()
}

/// Generates the rocks of a feed on a lattice (one rock per cell of side size + 2r +
/// 10% gap), row by row from the region's lower corner.
///
/// # Errors
/// [`DemError::Scenario`] when the region cannot hold `count` rocks.
pub fn feed_bodies(
    feed: &FeedSpec,
    dilation_radius_m: f64,
    density_kg_m3: f64,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<BodyInit>, DemError> {
    let cell = 1.1 * (feed.size_m + 2.0 * dilation_radius_m);
    let ext = feed.region_max_m - feed.region_min_m;
    let n = (ext / cell).floor();
    let (nx, ny, nz) = (
        n.x.max(0.0) as usize,
        n.y.max(0.0) as usize,
        n.z.max(0.0) as usize,
    );
    let capacity = nx.saturating_mul(ny).saturating_mul(nz);
    if capacity < feed.count {
        return Err(DemError::Scenario(format!(
            "feed region holds {capacity} rocks of size {} m, {} requested",
            feed.size_m, feed.count
        )));
    }
    if !(feed.stretch_max.is_finite() && feed.stretch_max >= 1.0) {
        return Err(DemError::Scenario(
            "stretch_max must be finite and ≥ 1".into(),
        ));
    }
    if !(feed.size_m.is_finite() && feed.size_m > 0.0) {
        return Err(DemError::Scenario(format!(
            "size_m must be finite and > 0, got {}",
            feed.size_m
        )));
    }
    let mut out = Vec::with_capacity(feed.count);
    for k in 0..feed.count {
        let (ix, iy, iz) = (k % nx, (k / nx) % ny, k / (nx * ny));
        let c = feed.region_min_m
            + DVec3::new(ix as f64 + 0.5, iy as f64 + 0.5, iz as f64 + 0.5) * cell;
        let stretch = DVec3::new(
            rng.random_range(1.0..=feed.stretch_max),
            rng.random_range(1.0..=feed.stretch_max),
            rng.random_range(1.0..=feed.stretch_max),
        );
        let q = random_rotation(rng);
        let mut b = if feed.shape == ShapeKind::Generated {
            let seed: u64 = rng.random();
            generated_rock_body(feed.size_m, seed, q, c, dilation_radius_m, density_kg_m3)?
        } else {
            rock_body(
                feed.shape,
                feed.size_m,
                stretch,
                q,
                c,
                dilation_radius_m,
                density_kg_m3,
            )?
        };
        b.velocity_m_s = feed.velocity_m_s;
        out.push(b);
    }
    Ok(out)
}

/// Builds the world of a scenario (walls, then every feed) after
/// [`Scenario::validate`].
///
/// # Errors
/// Any invalid part of the scenario, naming its key: `walls[i]` or `feed[i]` for a wall
/// or a rock that cannot be built or placed, `dem.time_step_s` for a step above twice
/// the stable one.
pub fn build_world(s: &Scenario) -> Result<World, DemError> {
    s.validate()?;
    let in_key = |key: String| move |e: DemError| DemError::Scenario(format!("key `{key}`: {e}"));
    let walls = s
        .walls
        .iter()
        .enumerate()
        .map(|(i, w)| w.build().map_err(in_key(format!("walls[{i}]"))))
        .collect::<Result<Vec<_>, _>>()?;
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut bodies = Vec::new();
    // First body index of each feed, to name the feed of a body the world refuses.
    let mut feed_start = Vec::with_capacity(s.feed.len());
    for (i, f) in s.feed.iter().enumerate() {
        feed_start.push(bodies.len());
        bodies.extend(
            feed_bodies(f, s.dilation_radius_m, s.density_kg_m3, &mut rng)
                .map_err(in_key(format!("feed[{i}]")))?,
        );
    }
    let feed_of = |body: usize| feed_start.partition_point(|&start| start <= body).max(1) - 1;
    let mut world = World::new(s.dem.clone(), walls, bodies).map_err(|e| match e {
        DemError::InvalidBody { body, .. } | DemError::InitialOverlap { a: body, .. } => {
            in_key(format!("feed[{}]", feed_of(body)))(e)
        }
        DemError::TimeStepTooLarge { .. } => in_key("dem.time_step_s".into())(e),
        DemError::InvalidConfig(_) | DemError::Contact(_) => in_key("dem".into())(e),
        other => other,
    })?;
    world.set_scenario_hash(s.content_hash());
    Ok(world)
}
