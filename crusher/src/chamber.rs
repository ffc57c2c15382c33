//! The crushing chamber: mantle and concave as surfaces of revolution from (r, z)
//! profiles, the set-up (Hydrocone: pivot above the head, in the spider bushing;
//! Symons: pivot below), the spider arms, and the settings (CSS, OSS) the mantle's
//! precession gives.
//!
//! **Gap.** The concave is a surface of revolution about the z axis, so the distance of
//! any point to it is the distance, in the point's own meridian plane, from (r, z) to the
//! concave's profile. The gap at an azimuth is the smallest such distance over the
//! mantle's meridian curve at that azimuth, the mantle posed by its motion (tilted about
//! the pivot); [`Settings`] takes it at [`GAP_AZIMUTHS`] azimuths along a profile
//! refined to [`GAP_STEP_M`]: the close side setting is the smallest gap, the open side
//! setting the largest. Both are exact at profile vertices (the narrowest gap of a
//! chamber that narrows downwards is at the mantle's lower edge, a vertex).
//!
//! **Solving the set-up.** Like a Hydrocone's hydraulic shaft, the mantle is moved along
//! the axis (the pivot stays) until the CSS is the one asked, and tilted about the pivot
//! until OSS − CSS is the throw; both are secant iterations on the gap function (CSS
//! falls with the mantle's height because the mantle widens downwards; the throw rises
//! with the tilt), to [`SETTING_TOLERANCE_M`].
//!
//! **STL liners.** [`Profile::from_liner_mesh`] turns a liner surface into the profile the
//! gap is computed on (its envelope at every vertex height and a uniform sampling), and
//! refuses a surface that is not axisymmetric within max(2 mm, 2 %); the walls are then
//! the STL triangles ([`liner_wall_mesh`]). For an n-facet surface of revolution the
//! settings are exact up to the facets' chord sag r (1 − cos π/n) (0.36 mm at r = 1.5 m,
//! n = 144).
//!
//! **Invariant:** built [`Liners`] do not cross, leave a gap > 0
//! everywhere along the mantle and have the CSS and throw asked within
//! [`SETTING_TOLERANCE_M`].

use glam::{DQuat, DVec3};
use krossa_contact::WallMesh;
use krossa_geometry::TriMesh;
use serde::{Deserialize, Serialize};

use crate::error::{CrusherError, Result, bad_key};

/// Azimuths at which the gap is evaluated.
pub const GAP_AZIMUTHS: usize = 720;
/// Longest profile segment in the gap evaluation (m).
pub const GAP_STEP_M: f64 = 0.005;
/// Tolerance of the solved CSS and throw (m).
pub const SETTING_TOLERANCE_M: f64 = 1e-5;

/// Largest travel of the mantle along the axis to reach the CSS, as a fraction of its
/// height (a Hydrocone's hydraulic adjustment, liner wear included).
pub const MAX_SETTING_TRAVEL: f64 = 0.2;

/// A liner profile: (r, z) points from the top down, r ≥ 0 (m).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Points (r, z), m, top first.
    pub points: Vec<[f64; 2]>,
}

fn seg_intersect(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (o1, o2, o3, o4) = (
        orient(a, b, c),
        orient(a, b, d),
        orient(c, d, a),
        orient(c, d, b),
    );
    o1 * o2 < 0.0 && o3 * o4 < 0.0
}

/// Distance from (r, z) to the segment a–b in the meridian plane.
fn seg_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dz) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dz * dz;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dz) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ez) = (a[0] + t * dx - p[0], a[1] + t * dz - p[1]);
    (ex * ex + ez * ez).sqrt()
}

impl Profile {
    /// Checks the profile: at least two points, finite, r ≥ 0, z non-increasing from the
    /// top, no zero-length segment, and no two segments crossing. `key` names it in
    /// errors.
    ///
    /// # Errors
    /// [`CrusherError::InvalidKey`] naming `key` and the point.
    pub fn validate(&self, key: &str) -> Result<()> {
        let p = &self.points;
        if p.len() < 2 {
            return Err(bad_key(key, "a profile needs at least two (r, z) points"));
        }
        for (i, q) in p.iter().enumerate() {
            if !(q[0].is_finite() && q[1].is_finite()) || q[0] < 0.0 || q[0] > 50.0 {
                return Err(bad_key(
                    key,
                    format!("point {i} = {q:?}: expected finite r in [0, 50] m and finite z"),
                ));
            }
        }
        for i in 1..p.len() {
            if p[i][1] > p[i - 1][1] {
                return Err(bad_key(
                    key,
                    format!(
                        "point {i} (z = {} m) is above point {} (z = {} m): profiles go from the top down",
                        p[i][1],
                        i - 1,
                        p[i - 1][1]
                    ),
                ));
            }
            if (p[i][0] - p[i - 1][0]).hypot(p[i][1] - p[i - 1][1]) < 1e-6 {
                return Err(bad_key(key, format!("points {} and {i} coincide", i - 1)));
            }
        }
        for i in 2..p.len() {
            let (d0, d1) = (p[i - 1][0] - p[i - 2][0], p[i][0] - p[i - 1][0]);
            let flat = |a: [f64; 2], b: [f64; 2]| (a[1] - b[1]).abs() < 1e-12;
            if flat(p[i - 2], p[i - 1]) && flat(p[i - 1], p[i]) && d0 * d1 < 0.0 {
                return Err(bad_key(
                    key,
                    format!("the profile doubles back on itself at point {}", i - 1),
                ));
            }
        }
        for i in 1..p.len() {
            for j in i + 2..p.len() {
                if seg_intersect(p[i - 1], p[i], p[j - 1], p[j]) {
                    return Err(bad_key(
                        key,
                        format!(
                            "the profile intersects itself (segments {} and {})",
                            i - 1,
                            j - 1
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Distance from (r, z) to the profile (m).
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        self.points
            .windows(2)
            .map(|s| seg_distance(p, s[0], s[1]))
            .fold(f64::INFINITY, f64::min)
    }

    /// The profile's radius at height z (linear between points; `None` outside its z
    /// range or on a horizontal segment's height where it is ambiguous, the outermost
    /// is taken).
    pub fn radius_at(&self, z: f64) -> Option<f64> {
        let mut best: Option<f64> = None;
        for s in self.points.windows(2) {
            let (a, b) = (s[0], s[1]);
            if z <= a[1] && z >= b[1] {
                let r = if (a[1] - b[1]).abs() < 1e-12 {
                    a[0].max(b[0])
                } else {
                    a[0] + (b[0] - a[0]) * (a[1] - z) / (a[1] - b[1])
                };
                best = Some(best.map_or(r, |x: f64| x.max(r)));
            }
        }
        best
    }

    /// The profile with its segments split to at most `step` long.
    pub fn refined(&self, step: f64) -> Vec<[f64; 2]> {
        let mut out = vec![self.points[0]];
        for s in self.points.windows(2) {
            let (a, b) = (s[0], s[1]);
            let n = ((a[0] - b[0]).hypot(a[1] - b[1]) / step).ceil().max(1.0) as usize;
            for k in 1..=n {
                let t = k as f64 / n as f64;
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        out
    }

    /// Top and bottom heights.
    pub fn z_range(&self) -> (f64, f64) {
        let top = self.points.first().map_or(0.0, |p| p[1]);
        let bottom = self.points.last().map_or(0.0, |p| p[1]);
        (top, bottom)
    }

    /// Reads mantle and concave profiles from CSV text: a header `liner,r_m,z_m`, then one
    /// point per row, `mantle` or `concave` in the first column, each liner's points top
    /// first; `#` lines and blank lines are skipped.
    ///
    /// # Errors
    /// [`CrusherError::Profile`] with the 1-based line.
    pub fn read_csv_pair(text: &str) -> Result<(Profile, Profile)> {
        let mut header_seen = false;
        let (mut mantle, mut concave) = (Vec::new(), Vec::new());
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = l.split(',').map(str::trim).collect();
            if !header_seen {
                if fields != ["liner", "r_m", "z_m"] {
                    return Err(CrusherError::Profile {
                        line,
                        reason: format!("expected the header `liner,r_m,z_m`, found `{l}`"),
                    });
                }
                header_seen = true;
                continue;
            }
            if fields.len() != 3 {
                return Err(CrusherError::Profile {
                    line,
                    reason: format!("expected 3 fields (liner,r_m,z_m), found {}", fields.len()),
                });
            }
            let num = |s: &str, what: &str| {
                s.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| CrusherError::Profile {
                        line,
                        reason: format!("{what}: expected a finite number, found `{s}`"),
                    })
            };
            let p = [num(fields[1], "r_m")?, num(fields[2], "z_m")?];
            match fields[0] {
                "mantle" => mantle.push(p),
                "concave" => concave.push(p),
                other => {
                    return Err(CrusherError::Profile {
                        line,
                        reason: format!("liner: expected `mantle` or `concave`, found `{other}`"),
                    });
                }
            }
        }
        if !header_seen {
            return Err(CrusherError::Profile {
                line: 1,
                reason: "empty profile file: expected the header `liner,r_m,z_m`".into(),
            });
        }
        Ok((Profile { points: mantle }, Profile { points: concave }))
    }
}

/// Where the shaft pivots.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SetUp {
    /// Hydrocone: the shaft pivots above the head, in the top-bearing spider's bushing.
    Hydrocone,
    /// Symons: the head pivots below, on its spherical bearing.
    Symons,
}

/// The built-in parametric "coarse" chamber of a Hydrocone-class crusher with a 1.5 m
/// head: representative proportions, not a manufacturer's drawing. Heights in the frame
/// of `loads::ShaftModel::default_hydrocone` (z = 0 at the eccentric bushing, the
/// spider bushing and pivot at 2.1 m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CoarseChamber {
    /// Mantle diameter at its lower edge (m).
    pub head_diameter_m: f64,
    /// Height of the mantle's lower edge, the discharge (m).
    pub discharge_z_m: f64,
    /// Mantle surface angle from the horizontal (degrees).
    pub mantle_angle_deg: f64,
    /// Height of the crushing chamber, discharge to the top of the mantle (m).
    pub chamber_height_m: f64,
    /// Gap between the liners at the top of the chamber, normal to the mantle (m):
    /// the feed opening.
    pub feed_opening_m: f64,
    /// Height of the feed hopper above the chamber (the concave's vertical extension) (m).
    pub hopper_height_m: f64,
}

impl Default for CoarseChamber {
    fn default() -> Self {
        Self {
            head_diameter_m: 1.5,
            discharge_z_m: 0.6,
            mantle_angle_deg: 50.0,
            chamber_height_m: 0.5,
            feed_opening_m: 0.22,
            hopper_height_m: 0.35,
        }
    }
}

impl CoarseChamber {
    /// Mantle and concave profiles for a mean setting `mean_setting_m` at the discharge
    /// ((CSS + OSS)/2, before the set-up is solved).
    ///
    /// # Errors
    /// [`CrusherError::InvalidKey`] under `chamber.coarse.*`.
    pub fn profiles(&self, mean_setting_m: f64) -> Result<(Profile, Profile)> {
        let k = |name: &str| format!("chamber.coarse.{name}");
        let pos = |name: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(bad_key(
                    &k(name),
                    format!("expected a value in [{lo}, {hi}], got {v}"),
                ))
            }
        };
        pos("head_diameter_m", self.head_diameter_m, 0.2, 10.0)?;
        pos("discharge_z_m", self.discharge_z_m, -10.0, 10.0)?;
        pos("mantle_angle_deg", self.mantle_angle_deg, 20.0, 80.0)?;
        pos("chamber_height_m", self.chamber_height_m, 0.05, 5.0)?;
        pos("feed_opening_m", self.feed_opening_m, 0.01, 2.0)?;
        pos("hopper_height_m", self.hopper_height_m, 0.0, 5.0)?;
        let r_bottom = 0.5 * self.head_diameter_m;
        let th = self.mantle_angle_deg.to_radians();
        let z_d = self.discharge_z_m;
        let z_top = z_d + self.chamber_height_m;
        let r_top = r_bottom - self.chamber_height_m / th.tan();
        if r_top < 0.05 * r_bottom {
            return Err(bad_key(
                &k("chamber_height_m"),
                format!(
                    "a chamber {} m high at {}° leaves no mantle top (radius {r_top:.3} m): lower it or steepen the mantle",
                    self.chamber_height_m, self.mantle_angle_deg
                ),
            ));
        }
        if self.feed_opening_m <= mean_setting_m {
            return Err(bad_key(
                &k("feed_opening_m"),
                format!(
                    "the feed opening {} m must exceed the mean setting {mean_setting_m} m",
                    self.feed_opening_m
                ),
            ));
        }
        // A flat conical cap (15° from the horizontal) spreads the feed outwards.
        let apex = [0.0, z_top + r_top * 15f64.to_radians().tan()];
        let mantle = Profile {
            points: vec![apex, [r_top, z_top], [r_bottom, z_d]],
        };
        // Outward normal of the mantle generatrix in (r, z).
        let n = [th.sin(), th.cos()];
        let bottom = [
            r_bottom + mean_setting_m * n[0],
            z_d + mean_setting_m * n[1],
        ];
        let top = [
            r_top + self.feed_opening_m * n[0],
            z_top + self.feed_opening_m * n[1],
        ];
        let lip = 0.1 * self.chamber_height_m;
        let concave = Profile {
            points: vec![
                [top[0], top[1] + self.hopper_height_m],
                top,
                bottom,
                [bottom[0] + lip, bottom[1] - lip],
            ],
        };
        Ok((mantle, concave))
    }
}

/// The two liners and the pivot, before the motion is solved.
#[derive(Clone, Debug, PartialEq)]
pub struct Liners {
    /// Mantle profile at rest (axis vertical), before the height offset.
    pub mantle: Profile,
    /// Concave profile (fixed).
    pub concave: Profile,
    /// Pivot height on the axis (m).
    pub pivot_z_m: f64,
    /// The liners' own surfaces when they came from STL files (mantle at rest before the
    /// height offset, concave), used as the walls instead of revolving the profiles; the
    /// profiles are then their envelopes ([`Profile::from_liner_mesh`]).
    pub meshes: Option<(TriMesh, TriMesh)>,
}

/// Heights at which [`Profile::from_liner_mesh`] samples a liner surface.
pub const STL_PROFILE_LEVELS: usize = 96;

/// Most distinct vertex heights [`Profile::from_liner_mesh`] samples at (a revolved
/// profile has one per profile point; a scanned surface has too many to be useful).
pub const STL_MAX_VERTEX_LEVELS: usize = 4096;

/// Azimuth bins of the axisymmetry check of [`Profile::from_liner_mesh`].
const STL_AZIMUTH_BINS: usize = 24;

impl Profile {
    /// The working profile of an axisymmetric liner surface (the z axis is the machine's
    /// axis): at [`STL_PROFILE_LEVELS`] heights over its z range, the plane section of
    /// the triangles, and of the section's points the largest radius for a mantle
    /// (`outer`: its outside is the working face) or the smallest for a concave (its
    /// inside), top first. A liner whose working radius varies round the axis (per
    /// 15° bin) by more than max(2 mm, 2 % of the radius) at any height is refused: the
    /// settings are computed from the profile, which then would not describe it.
    ///
    /// # Errors
    /// A message naming the height for an empty section, a hole or a non-axisymmetric
    /// surface.
    pub fn from_liner_mesh(mesh: &TriMesh, outer: bool) -> std::result::Result<Profile, String> {
        mesh.validate("liner").map_err(|e| e.to_string())?;
        if mesh.triangles.is_empty() {
            return Err("the surface has no triangles".into());
        }
        let (z_lo, z_hi) = mesh
            .vertices
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v[2]), hi.max(v[2]))
            });
        if z_hi - z_lo <= 1e-3 {
            return Err(format!(
                "the surface spans {:.3e} m in z: a liner must span at least 1 mm of height",
                z_hi - z_lo
            ));
        }
        // The levels: every vertex height (so a revolved profile's kinks are kept exactly)
        // when there are at most STL_MAX_VERTEX_LEVELS of them, and a uniform sampling.
        let span = z_hi - z_lo;
        let tol = 1e-9 * span;
        let mut levels: Vec<f64> = mesh.vertices.iter().map(|v| v[2]).collect();
        levels.sort_by(|a, b| b.total_cmp(a));
        levels.dedup_by(|a, b| (*a - *b).abs() <= tol);
        if levels.len() > STL_MAX_VERTEX_LEVELS {
            levels.clear();
        }
        levels.extend(
            (0..STL_PROFILE_LEVELS)
                .map(|k| z_hi - span * k as f64 / (STL_PROFILE_LEVELS - 1) as f64),
        );
        levels.sort_by(|a, b| b.total_cmp(a));
        levels.dedup_by(|a, b| (*a - *b).abs() <= 1e-6 * span);
        let mut points = Vec::with_capacity(levels.len());
        for &z in &levels {
            let mut bins = [f64::NAN; STL_AZIMUTH_BINS];
            let mut on_axis = 0usize;
            let mut keep = |x: f64, y: f64| {
                let r = x.hypot(y);
                if r <= 1e-9 * span.max(1.0) {
                    on_axis += 1;
                    return;
                }
                let phi = y.atan2(x).rem_euclid(std::f64::consts::TAU);
                let b = ((phi / std::f64::consts::TAU * STL_AZIMUTH_BINS as f64) as usize)
                    .min(STL_AZIMUTH_BINS - 1);
                let old = bins[b];
                bins[b] = if old.is_nan() {
                    r
                } else if outer {
                    old.max(r)
                } else {
                    old.min(r)
                };
            };
            for v in &mesh.vertices {
                if (v[2] - z).abs() <= tol {
                    keep(v[0], v[1]);
                }
            }
            for t in &mesh.triangles {
                let v = t.map(|i| mesh.vertices[i as usize]);
                for e in 0..3 {
                    let (a, b) = (v[e], v[(e + 1) % 3]);
                    if (a[2] - z).abs() > tol
                        && (b[2] - z).abs() > tol
                        && (a[2] - z) * (b[2] - z) < 0.0
                    {
                        let u = (z - a[2]) / (b[2] - a[2]);
                        keep(a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]));
                    }
                }
            }
            if on_axis > 0 && bins.iter().all(|r| r.is_nan()) {
                // An apex on the axis (a mantle's top, a closed bottom).
                points.push([0.0, z]);
                continue;
            }
            let found: Vec<f64> = bins.iter().copied().filter(|r| !r.is_nan()).collect();
            if found.len() < STL_AZIMUTH_BINS {
                return Err(format!(
                    "at z = {z:.4} m the section covers {} of {STL_AZIMUTH_BINS} 15° sectors round \
                     the z axis: expected an axisymmetric liner, closed round the machine's axis",
                    found.len()
                ));
            }
            let (lo, hi) = found.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| {
                (lo.min(r), hi.max(r))
            });
            let r = if outer { hi } else { lo };
            if hi - lo > (0.02 * r).max(2e-3) {
                return Err(format!(
                    "at z = {z:.4} m the working radius varies from {lo:.4} to {hi:.4} m round \
                     the axis: expected an axisymmetric liner (within max(2 mm, 2 %))"
                ));
            }
            points.push([r, z]);
        }
        Ok(Profile { points })
    }
}

/// A liner surface as a wall mesh, raised by `offset_z`.
///
/// # Errors
/// [`CrusherError::Chamber`] for a degenerate mesh.
pub fn liner_wall_mesh(mesh: &TriMesh, offset_z: f64) -> Result<WallMesh> {
    WallMesh::new(
        mesh.vertices
            .iter()
            .map(|v| DVec3::new(v[0], v[1], v[2] + offset_z))
            .collect(),
        mesh.triangles.clone(),
    )
    .map_err(|e| CrusherError::Chamber(e.to_string()))
}

/// CSS and OSS of a posed mantle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Settings {
    /// Close side setting: the smallest gap (m).
    pub css_m: f64,
    /// Open side setting: the largest of the per-azimuth smallest gaps (m).
    pub oss_m: f64,
    /// Azimuth of the close side (rad, world).
    pub css_azimuth_rad: f64,
}

impl Liners {
    /// The per-azimuth gap of the mantle raised by `offset_z` and tilted by `tilt` about
    /// the pivot towards +x (the precession's pose at t = 0).
    ///
    /// # Errors
    /// [`CrusherError::Chamber`] when a mantle point inside the concave's height range is
    /// outside the concave (the liners cross).
    pub fn settings(&self, offset_z: f64, tilt: f64) -> Result<Settings> {
        let pivot = DVec3::new(0.0, 0.0, self.pivot_z_m);
        let q = DQuat::from_rotation_y(tilt);
        let pts = self.mantle.refined(GAP_STEP_M);
        let (c_top, c_bottom) = self.concave.z_range();
        let mut css = (f64::INFINITY, 0.0);
        let mut oss: f64 = 0.0;
        for k in 0..GAP_AZIMUTHS {
            let phi = std::f64::consts::TAU * k as f64 / GAP_AZIMUTHS as f64;
            let (s, c) = phi.sin_cos();
            let mut gap = f64::INFINITY;
            let mut azimuth = phi;
            for p in &pts {
                let x = DVec3::new(p[0] * c, p[0] * s, p[1] + offset_z);
                let y = pivot + q * (x - pivot);
                let (r, z) = (y.x.hypot(y.y), y.z);
                if z > c_top || z < c_bottom {
                    continue;
                }
                if let Some(rc) = self.concave.radius_at(z)
                    && r >= rc
                {
                    return Err(CrusherError::Chamber(format!(
                        "the mantle crosses the concave at z = {z:.4} m (mantle r = {r:.4} m, concave r = {rc:.4} m): no gap"
                    )));
                }
                let d = self.concave.distance([r, z]);
                if d < gap {
                    gap = d;
                    azimuth = y.y.atan2(y.x);
                }
            }
            if gap.is_finite() {
                if gap < css.0 {
                    css = (gap, azimuth);
                }
                oss = oss.max(gap);
            }
        }
        if !css.0.is_finite() {
            return Err(CrusherError::Chamber(
                "the mantle and the concave share no height: no crushing chamber".into(),
            ));
        }
        Ok(Settings {
            css_m: css.0,
            oss_m: oss,
            css_azimuth_rad: css.1,
        })
    }

    /// Solves the mantle's height offset and tilt for `css_m` and `throw_m`
    /// (OSS − CSS). Returns `(offset_z, tilt, settings)`.
    ///
    /// # Errors
    /// [`CrusherError::Chamber`] when the liners cross or no offset/tilt reaches the
    /// settings (e.g. a CSS wider than the chamber allows).
    pub fn solve(&self, css_m: f64, throw_m: f64) -> Result<(f64, f64, Settings)> {
        let lever = (self.pivot_z_m - self.mantle.z_range().1).abs().max(0.1);
        let tilt_for = |offset: f64| -> Result<f64> {
            if throw_m == 0.0 {
                return Ok(0.0);
            }
            // Secant on throw(tilt), from the small-angle guess.
            let f = |tilt: f64| -> Result<f64> {
                let s = self.settings(offset, tilt)?;
                Ok(s.oss_m - s.css_m - throw_m)
            };
            let mut a = 0.5 * throw_m / lever;
            let mut fa = f(a)?;
            let mut b = 1.1 * a;
            let mut fb = f(b)?;
            for _ in 0..30 {
                if fb.abs() < SETTING_TOLERANCE_M * 0.1 {
                    break;
                }
                let slope = (fb - fa) / (b - a);
                if !(slope.is_finite() && slope > 0.0) {
                    return Err(CrusherError::Chamber(format!(
                        "the throw does not grow with the tilt near {b:.5} rad: cannot reach {throw_m} m"
                    )));
                }
                let c = (b - fb / slope).clamp(0.2 * b, 5.0 * b.max(1e-6));
                (a, fa) = (b, fb);
                b = c;
                fb = f(b)?;
            }
            if fb.abs() > SETTING_TOLERANCE_M {
                return Err(CrusherError::Chamber(format!(
                    "no tilt gives the throw {throw_m} m (off by {fb:e} m)"
                )));
            }
            Ok(b)
        };
        let css_for = |offset: f64| -> Result<(f64, Settings)> {
            let tilt = tilt_for(offset)?;
            let s = self.settings(offset, tilt)?;
            Ok((tilt, s))
        };
        let mut a = 0.0;
        let mut fa = css_for(a)?.1.css_m - css_m;
        let mut b = a + 0.01;
        let (mut tb, mut sb) = match css_for(b) {
            Ok(v) => v,
            Err(_) => {
                b = a - 0.01;
                css_for(b)?
            }
        };
        let mut fb = sb.css_m - css_m;
        for _ in 0..40 {
            if fb.abs() < SETTING_TOLERANCE_M * 0.1 {
                break;
            }
            let slope = (fb - fa) / (b - a);
            if !(slope.is_finite() && slope < 0.0) {
                return Err(CrusherError::Chamber(format!(
                    "the CSS does not close as the mantle rises (at offset {b:.4} m): cannot set it to {css_m} m"
                )));
            }
            let c = b + (-fb / slope).clamp(-0.1, 0.1);
            (a, fa) = (b, fb);
            b = c;
            (tb, sb) = css_for(b).map_err(|e| {
                CrusherError::Chamber(format!(
                    "no mantle height gives CSS {css_m} m with throw {throw_m} m ({e})"
                ))
            })?;
            fb = sb.css_m - css_m;
        }
        if fb.abs() > SETTING_TOLERANCE_M {
            return Err(CrusherError::Chamber(format!(
                "no mantle height gives CSS {css_m} m (off by {fb:e} m)"
            )));
        }
        let (top, bottom) = self.mantle.z_range();
        let travel = MAX_SETTING_TRAVEL * (top - bottom);
        if b.abs() > travel {
            return Err(CrusherError::Chamber(format!(
                "CSS {css_m} m needs the mantle moved {b:.3} m along the axis, beyond the {travel:.3} m (±{MAX_SETTING_TRAVEL} × its height) a setting adjustment allows"
            )));
        }
        Ok((b, tb, sb))
    }
}

/// Triangulated surface of revolution of `profile` (raised by `offset_z`) with `segments`
/// facets round the axis; points on the axis become one vertex (a fan).
///
/// # Errors
/// [`CrusherError::Chamber`] for a degenerate mesh.
pub fn revolve(profile: &Profile, offset_z: f64, segments: usize) -> Result<WallMesh> {
    let mut vertices = Vec::new();
    let mut rings: Vec<Vec<u32>> = Vec::new();
    for p in &profile.points {
        if p[0] < 1e-9 {
            vertices.push(DVec3::new(0.0, 0.0, p[1] + offset_z));
            rings.push(vec![(vertices.len() - 1) as u32; segments]);
        } else {
            let ring = (0..segments)
                .map(|k| {
                    let phi = std::f64::consts::TAU * k as f64 / segments as f64;
                    vertices.push(DVec3::new(
                        p[0] * phi.cos(),
                        p[0] * phi.sin(),
                        p[1] + offset_z,
                    ));
                    (vertices.len() - 1) as u32
                })
                .collect();
            rings.push(ring);
        }
    }
    let mut triangles = Vec::new();
    for w in rings.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        for k in 0..segments {
            let k1 = (k + 1) % segments;
            let tri = [[a[k], b[k], b[k1]], [a[k], b[k1], a[k1]]];
            for t in tri {
                if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                    triangles.push(t);
                }
            }
        }
    }
    WallMesh::new(vertices, triangles).map_err(|e| CrusherError::Chamber(e.to_string()))
}

/// The two spider arms (one box) over the feed opening along the x axis, at height
/// `z_m`, each `width_m` wide and `thickness_m` thick, spanning `-radius_m..radius_m`.
///
/// # Errors
/// [`CrusherError::Chamber`] for a degenerate box.
pub fn spider_mesh(radius_m: f64, z_m: f64, width_m: f64, thickness_m: f64) -> Result<WallMesh> {
    let spec = krossa_dem::WallSpec::Box {
        name: "spider".into(),
        min_m: DVec3::new(-radius_m, -0.5 * width_m, z_m - 0.5 * thickness_m),
        max_m: DVec3::new(radius_m, 0.5 * width_m, z_m + 0.5 * thickness_m),
        open_top: false,
        wear_coefficient_per_pa: 0.0,
        motion: krossa_dem::WallMotion::Fixed,
    };
    Ok(spec.build()?.mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coarse() -> Liners {
        let (mantle, concave) = CoarseChamber::default().profiles(0.062).unwrap();
        Liners {
            mantle,
            concave,
            pivot_z_m: 2.1,
            meshes: None,
        }
    }

    /// Untilted, the gap is the same all round and equals the mean setting built in.
    #[test]
    fn untilted_gap_is_the_mean_setting() {
        let s = coarse().settings(0.0, 0.0).unwrap();
        assert!((s.css_m - 0.062).abs() < 1e-9, "{s:?}");
        assert!((s.oss_m - s.css_m).abs() < 1e-9, "{s:?}");
    }

    /// The solved set-up has the CSS and throw asked (the paper's 48 mm and 28 mm).
    #[test]
    fn solve_reaches_css_and_throw() {
        let l = coarse();
        let (offset, tilt, s) = l.solve(0.048, 0.028).unwrap();
        assert!((s.css_m - 0.048).abs() < 5e-4, "{s:?}");
        assert!((s.oss_m - s.css_m - 0.028).abs() < 5e-4, "{s:?}");
        // About half a degree of tilt for 28 mm of throw 1.5 m below the pivot.
        assert!(tilt > 0.005 && tilt < 0.015, "tilt {tilt}");
        assert!(offset.abs() < 0.05, "offset {offset}");
        // Tilted towards +x about a pivot above: the lower edge moves to -x, the close
        // side is at azimuth π.
        assert!(
            (s.css_azimuth_rad.abs() - std::f64::consts::PI).abs() < 0.02,
            "{s:?}"
        );
    }

    /// A Symons head pivots below: the same settings are reached, and the lower edge
    /// moves with the tilt (towards +x), so the close side is at azimuth 0.
    #[test]
    fn symons_pivot_below() {
        let mut l = coarse();
        l.pivot_z_m = -0.4;
        let (_, tilt, s) = l.solve(0.048, 0.028).unwrap();
        assert!(
            (s.css_m - 0.048).abs() < 5e-4 && (s.oss_m - s.css_m - 0.028).abs() < 5e-4,
            "{s:?}"
        );
        // A lever of 1.0 m instead of 1.5 m: a larger tilt than the Hydrocone's.
        assert!(tilt > 0.01, "{tilt}");
        assert!(s.css_azimuth_rad.abs() < 0.02, "{s:?}");
    }

    #[test]
    fn crossing_liners_are_an_error() {
        let l = coarse();
        assert!(matches!(
            l.settings(0.2, 0.0),
            Err(CrusherError::Chamber(_))
        ));
        assert!(l.solve(0.3, 0.028).is_err());
    }

    #[test]
    fn profile_checks() {
        let bad = Profile {
            points: vec![[0.1, 1.0], [0.5, 0.5], [0.0, 0.7]],
        };
        assert!(bad.validate("p").is_err());
        let cross = Profile {
            points: vec![[0.1, 1.0], [0.5, 0.5], [0.0, 0.5], [0.3, 0.5], [0.6, 0.2]],
        };
        let e = cross.validate("chamber.mantle").unwrap_err().to_string();
        assert!(e.contains("chamber.mantle"), "{e}");
        let (m, c) = Profile::read_csv_pair(
            "# liners\nliner,r_m,z_m\nmantle,0.3,1.0\nmantle,0.7,0.6\n\nconcave,0.5,1.2\nconcave,0.8,0.55\n",
        )
        .unwrap();
        assert_eq!(m.points.len(), 2);
        assert_eq!(c.points[1], [0.8, 0.55]);
        let e = Profile::read_csv_pair("liner,r_m,z_m\nmantle,0.3,x\n").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }

    #[test]
    fn revolved_mesh_is_closed_at_the_apex() {
        let (m, _) = CoarseChamber::default().profiles(0.062).unwrap();
        let mesh = revolve(&m, 0.0, 48).unwrap();
        // One apex + 2 rings of 48; 48 cap triangles + 96 on the cone.
        assert_eq!(mesh.vertices().len(), 97);
        assert_eq!(mesh.triangles().len(), 144);
    }
}
