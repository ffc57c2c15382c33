//! Main shaft as a statically determinate beam: reactions, section forces and
//! surface stress at points round the circumference.
//!
//! # Frame and sign conventions
//!
//! World frame, z up along the crusher axis; the shaft axis is the z axis
//! (the small tilt of a gyrating shaft, ~1°, is neglected). Heights are in
//! metres in any datum the user likes; [`ShaftModel::default_hydrocone`]
//! puts z = 0 at the eccentric bushing.
//!
//! # Statics
//!
//! Supports:
//! - top, at `top_support_z_m` (spider bushing): radial force `R_t = (R_tx, R_ty, 0)`;
//! - bottom, at `bottom_support_z_m` (eccentric bushing): radial force
//!   `(R_bx, R_by)`, plus the axial step bearing on the axis below it, `R_bz`,
//!   and the torsional reaction `T_b` (friction in the step bearing and the
//!   eccentric bushing: the only support in this model that can take torque).
//!
//! Load: the DEM gives the mantle resultant **F** and its moment **M** about
//! the pivot `P = (0, 0, pivot_z_m)`. Applying **F** at P plus the couple **M**
//! is statically equivalent to the real distributed contact load. With
//! `L = z_t − z_b`, `a_b = z_b − z_p`:
//!
//! ```text
//! R_tx = (a_b F_x − M_y) / L      R_bx = −F_x − R_tx
//! R_ty = (a_b F_y + M_x) / L      R_by = −F_y − R_ty
//! R_bz = −F_z                     T_b  = −M_z
//! ```
//!
//! # Section forces
//!
//! The section at `section_z_m` lies between the supports, **under the mantle
//! seating**: the whole mantle load acts above it. The section resultant is
//! the force and moment (about the section centre) that the part above the
//! cut exerts on the part below, i.e. the stress resultant on the face with
//! outward normal +z. From the equilibrium of the part below the cut:
//!
//! ```text
//! N = −R_bz = F_z        (positive = tension)
//! V = −(R_bx, R_by)
//! M_b = (M_x, M_y) = ((z_b − z_s) R_by, −(z_b − z_s) R_bx)
//! T = −T_b = M_z
//! ```
//!
//! # Stress
//!
//! At the surface point θ (measured from +x towards +y, point k at
//! θ_k = 2πk/K), σ(θ) = N/A + (M_x sin θ − M_y cos θ)/W and τ = T/W_p, with
//! A = π(D² − d²)/4, W = π(D⁴ − d⁴)/(32 D), W_p = 2W. The largest normal
//! stress over θ is N/A + |M_b|/W (taken over continuous θ, not only over
//! the K points; the K-point maximum is lower by at most
//! |M_b|/W·(1 − cos(π/K)), 0.38 % of the bending part for K = 36).
//! Von Mises at the surface: √(σ² + 3τ²), largest over θ:
//! √((|N/A| + |M_b|/W)² + 3τ²).
//!
//! Transverse shear from V is **not** included in τ: it vanishes at the
//! surface points of largest bending stress, where fatigue cracks start, and
//! peaks on the neutral axis, where σ from bending is zero. For a solid
//! section its peak 4|V|/(3A) is |V|D/(6|M_b|) of the bending peak |M_b|/W;
//! with the bottom reaction as the only load below the cut, |M_b| =
//! |V|(z_s − z_b), so the ratio is D/(6(z_s − z_b)): 9 % for
//! [`ShaftModel::default_hydrocone`]. `SectionForces::shear_n` carries V for
//! anyone who needs it.
//!
//! A beam finite-element model (faer) for more supports or a stepped shaft is
//! out of scope for now: the two-support beam above is statically
//! determinate and needs no stiffness.

use serde::{Deserialize, Serialize};

use crate::{LoadSeries, LoadsError};

/// Default number of stress points round the circumference.
pub const DEFAULT_POINTS: usize = 36;

/// Largest number of circumference points accepted.
pub const MAX_POINTS: usize = 10_000;

fn default_points() -> usize {
    DEFAULT_POINTS
}

/// Geometry of the main shaft as a beam on the crusher axis.
///
/// Read from TOML or JSON with these keys (unknown keys are an error):
///
/// ```toml
/// pivot_z_m = 2.1            # pivot of the mantle load (F, M about it)
/// top_support_z_m = 2.1      # spider bushing (radial)
/// bottom_support_z_m = 0.0   # eccentric bushing (radial) + step bearing (axial)
/// section_z_m = 0.55         # analysed section, under the mantle seating
/// outer_diameter_m = 0.30
/// inner_diameter_m = 0.0     # optional, 0 = solid
/// points = 36                # optional, stress points round the circumference
/// ```
///
/// **Invariant:** [`ShaftModel::validate`] passes before any stress is
/// computed ([`shaft_stress`] checks it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShaftModel {
    /// Height of the pivot about which the mantle moment is given (m).
    pub pivot_z_m: f64,
    /// Height of the top radial support, the spider bushing (m).
    pub top_support_z_m: f64,
    /// Height of the bottom radial support, the eccentric bushing; the axial
    /// step bearing sits on the axis below it (m).
    pub bottom_support_z_m: f64,
    /// Height of the analysed section, under the mantle seating (m).
    pub section_z_m: f64,
    /// Outer diameter D of the section (m).
    pub outer_diameter_m: f64,
    /// Inner diameter d of a hollow section, 0 for a solid one (m).
    #[serde(default)]
    pub inner_diameter_m: f64,
    /// Number K of stress points round the circumference.
    #[serde(default = "default_points")]
    pub points: usize,
}

impl Default for ShaftModel {
    fn default() -> Self {
        Self::default_hydrocone()
    }
}

impl ShaftModel {
    /// A plausible main shaft for a Hydrocone-type crusher with a head
    /// (mantle) diameter of about 1.5 m. Not taken from a drawing: sized so
    /// that the numbers are realistic for demonstrations and tests.
    ///
    /// - z = 0 at the centre of the eccentric bushing (bottom radial support);
    ///   the step bearing is on the axis below it.
    /// - The head (mantle seating to top of mantle) spans about z = 0.6 … 1.6 m.
    /// - The spider bushing is at z = 2.1 m, and the Hydrocone shaft pivots
    ///   there, above the head: `pivot_z_m = top_support_z_m = 2.1`.
    /// - The section is at z = 0.55 m, just under the mantle seating, where
    ///   main shafts are known to crack.
    /// - Solid section, D = 0.30 m: W = 2.65·10⁻³ m³, so a 1 MN radial
    ///   crushing force at mid-head gives about 100 MPa of bending stress.
    pub fn default_hydrocone() -> Self {
        Self {
            pivot_z_m: 2.1,
            top_support_z_m: 2.1,
            bottom_support_z_m: 0.0,
            section_z_m: 0.55,
            outer_diameter_m: 0.30,
            inner_diameter_m: 0.0,
            points: DEFAULT_POINTS,
        }
    }

    /// Checks every key; the error names the key and what it must satisfy.
    ///
    /// All heights finite; `top_support_z_m > bottom_support_z_m`;
    /// `bottom_support_z_m < section_z_m < top_support_z_m`;
    /// `outer_diameter_m > 0`; `0 ≤ inner_diameter_m < outer_diameter_m`;
    /// `4 ≤ points ≤ MAX_POINTS`.
    pub fn validate(&self) -> Result<(), LoadsError> {
        let finite = [
            ("pivot_z_m", self.pivot_z_m),
            ("top_support_z_m", self.top_support_z_m),
            ("bottom_support_z_m", self.bottom_support_z_m),
            ("section_z_m", self.section_z_m),
            ("outer_diameter_m", self.outer_diameter_m),
            ("inner_diameter_m", self.inner_diameter_m),
        ];
        for (key, found) in finite {
            if !found.is_finite() {
                return Err(LoadsError::InvalidShaft {
                    key,
                    expected: "a finite number".into(),
                    found,
                });
            }
        }
        if self.top_support_z_m <= self.bottom_support_z_m {
            return Err(LoadsError::InvalidShaft {
                key: "top_support_z_m",
                expected: format!(
                    "above bottom_support_z_m ({} m): the supports must be distinct",
                    self.bottom_support_z_m
                ),
                found: self.top_support_z_m,
            });
        }
        if self.section_z_m <= self.bottom_support_z_m || self.section_z_m >= self.top_support_z_m {
            return Err(LoadsError::InvalidShaft {
                key: "section_z_m",
                expected: format!(
                    "strictly between bottom_support_z_m ({} m) and top_support_z_m ({} m)",
                    self.bottom_support_z_m, self.top_support_z_m
                ),
                found: self.section_z_m,
            });
        }
        if self.outer_diameter_m <= 0.0 {
            return Err(LoadsError::InvalidShaft {
                key: "outer_diameter_m",
                expected: "a positive diameter".into(),
                found: self.outer_diameter_m,
            });
        }
        if self.inner_diameter_m < 0.0 || self.inner_diameter_m >= self.outer_diameter_m {
            return Err(LoadsError::InvalidShaft {
                key: "inner_diameter_m",
                expected: format!(
                    "0 (solid) or a bore below outer_diameter_m ({} m)",
                    self.outer_diameter_m
                ),
                found: self.inner_diameter_m,
            });
        }
        if !(4..=MAX_POINTS).contains(&self.points) {
            return Err(LoadsError::InvalidShaft {
                key: "points",
                expected: format!("an integer from 4 to {MAX_POINTS}"),
                found: self.points as f64,
            });
        }
        Ok(())
    }

    /// Cross-section area A = π(D² − d²)/4 (m²).
    pub fn area_m2(&self) -> f64 {
        let (d_o, d_i) = (self.outer_diameter_m, self.inner_diameter_m);
        std::f64::consts::PI * (d_o * d_o - d_i * d_i) / 4.0
    }

    /// Second moment of area about a diameter I = π(D⁴ − d⁴)/64 (m⁴).
    pub fn second_moment_m4(&self) -> f64 {
        let (d_o, d_i) = (self.outer_diameter_m, self.inner_diameter_m);
        std::f64::consts::PI * (d_o.powi(4) - d_i.powi(4)) / 64.0
    }

    /// Bending section modulus W = I/(D/2) = π(D⁴ − d⁴)/(32 D) (m³).
    pub fn section_modulus_m3(&self) -> f64 {
        2.0 * self.second_moment_m4() / self.outer_diameter_m
    }

    /// Torsional section modulus W_p = J/(D/2) = 2W (m³).
    pub fn polar_section_modulus_m3(&self) -> f64 {
        2.0 * self.section_modulus_m3()
    }

    /// Angles θ_k = 2πk/K of the stress points (rad), from +x towards +y.
    pub fn point_angles_rad(&self) -> Vec<f64> {
        let k = self.points.max(1) as f64;
        (0..self.points)
            .map(|i| std::f64::consts::TAU * i as f64 / k)
            .collect()
    }
}

/// Support reactions on the shaft for one load sample (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reactions {
    /// Force of the top (spider) bushing on the shaft `[x, y, 0]` (N).
    pub top_n: [f64; 3],
    /// Force of the bottom supports on the shaft: radial from the eccentric
    /// bushing, axial from the step bearing (N).
    pub bottom_n: [f64; 3],
    /// Torque of the bottom supports on the shaft about +z (N·m).
    pub bottom_torque_nm: f64,
}

/// Stress resultant at the section for one load sample (see the module
/// docs for the sign conventions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionResultant {
    /// Axial force N, positive in tension (N).
    pub axial_n: f64,
    /// Transverse shear force `[V_x, V_y]` (N).
    pub shear_n: [f64; 2],
    /// Bending moment `[M_x, M_y]` about the section centre (N·m).
    pub bending_nm: [f64; 2],
    /// Torque T about +z (N·m).
    pub torsion_nm: f64,
}

impl SectionResultant {
    /// Magnitude of the bending moment |M_b| (N·m).
    pub fn bending_magnitude_nm(&self) -> f64 {
        self.bending_nm[0].hypot(self.bending_nm[1])
    }
}

/// Support reactions from statics for one sample of mantle force `force_n`
/// and moment about the pivot `moment_nm` (see the module docs).
pub fn reactions(shaft: &ShaftModel, force_n: [f64; 3], moment_nm: [f64; 3]) -> Reactions {
    let span_m = shaft.top_support_z_m - shaft.bottom_support_z_m;
    let arm_bottom_m = shaft.bottom_support_z_m - shaft.pivot_z_m;
    let top_x = (arm_bottom_m * force_n[0] - moment_nm[1]) / span_m;
    let top_y = (arm_bottom_m * force_n[1] + moment_nm[0]) / span_m;
    Reactions {
        top_n: [top_x, top_y, 0.0],
        bottom_n: [-force_n[0] - top_x, -force_n[1] - top_y, -force_n[2]],
        bottom_torque_nm: -moment_nm[2],
    }
}

/// Section resultant at `section_z_m` for one load sample, from the
/// equilibrium of the shaft below the cut.
pub fn section_resultant(
    shaft: &ShaftModel,
    force_n: [f64; 3],
    moment_nm: [f64; 3],
) -> SectionResultant {
    let r = reactions(shaft, force_n, moment_nm);
    let arm_m = shaft.bottom_support_z_m - shaft.section_z_m;
    SectionResultant {
        axial_n: -r.bottom_n[2],
        shear_n: [-r.bottom_n[0], -r.bottom_n[1]],
        bending_nm: [arm_m * r.bottom_n[1], -arm_m * r.bottom_n[0]],
        torsion_nm: -r.bottom_torque_nm,
    }
}

/// Section forces at `section_z_m` for every sample of a load series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SectionForces {
    /// Axial force N per sample, positive in tension (N).
    pub axial_n: Vec<f64>,
    /// Transverse shear `[V_x, V_y]` per sample (N).
    pub shear_n: Vec<[f64; 2]>,
    /// Bending moment `[M_x, M_y]` per sample (N·m).
    pub bending_nm: Vec<[f64; 2]>,
    /// Torque T about +z per sample (N·m).
    pub torsion_nm: Vec<f64>,
}

/// Reactions by statics, then the cut at `section_z_m`, for every sample.
///
/// Does not validate: call [`ShaftModel::validate`] first (coincident
/// supports give non-finite values, never a panic). A hand-built series with
/// columns of unequal length is read up to its shortest column.
pub fn section_forces(shaft: &ShaftModel, loads: &LoadSeries) -> SectionForces {
    let n = loads.force_n.len().min(loads.moment_nm.len());
    let mut out = SectionForces {
        axial_n: Vec::with_capacity(n),
        shear_n: Vec::with_capacity(n),
        bending_nm: Vec::with_capacity(n),
        torsion_nm: Vec::with_capacity(n),
    };
    for (&f, &m) in loads.force_n.iter().zip(&loads.moment_nm) {
        let s = section_resultant(shaft, f, m);
        out.axial_n.push(s.axial_n);
        out.shear_n.push(s.shear_n);
        out.bending_nm.push(s.bending_nm);
        out.torsion_nm.push(s.torsion_nm);
    }
    out
}

/// Surface stress signals at the section.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StressSeries {
    /// Sample times (s), copied from the load series.
    pub time_s: Vec<f64>,
    /// Angle θ_k of each point (rad), from +x towards +y.
    pub theta_rad: Vec<f64>,
    /// Normal stress σ(θ_k, t) at each point, `[point][sample]` (Pa).
    pub normal_pa: Vec<Vec<f64>>,
    /// Largest normal stress over continuous θ, N/A + |M_b|/W: the paper's
    /// "stress magnitude" (Pa).
    pub max_normal_pa: Vec<f64>,
    /// Largest von Mises stress over continuous θ at the surface,
    /// √((|N/A| + |M_b|/W)² + 3τ²) (Pa).
    pub von_mises_pa: Vec<f64>,
    /// Torsional shear stress at the surface τ = T/W_p, signed (Pa).
    pub shear_pa: Vec<f64>,
}

/// Surface stresses at the section for a whole load series (see the module
/// docs for the formulas). Checks the shaft and the series first.
pub fn shaft_stress(shaft: &ShaftModel, loads: &LoadSeries) -> Result<StressSeries, LoadsError> {
    shaft.validate()?;
    loads.validate()?;
    let forces = section_forces(shaft, loads);
    let area_m2 = shaft.area_m2();
    let w_m3 = shaft.section_modulus_m3();
    let wp_m3 = shaft.polar_section_modulus_m3();
    let theta_rad = shaft.point_angles_rad();
    let n = loads.len();

    let axial_pa: Vec<f64> = forces.axial_n.iter().map(|n| n / area_m2).collect();
    let normal_pa = theta_rad
        .iter()
        .map(|&theta| {
            let (sin, cos) = theta.sin_cos();
            let (sin_w, cos_w) = (sin / w_m3, cos / w_m3);
            axial_pa
                .iter()
                .zip(&forces.bending_nm)
                .map(|(&s_n, m)| s_n + m[0] * sin_w - m[1] * cos_w)
                .collect()
        })
        .collect();

    let mut max_normal_pa = Vec::with_capacity(n);
    let mut von_mises_pa = Vec::with_capacity(n);
    let mut shear_pa = Vec::with_capacity(n);
    for ((&s_n, m), &t) in axial_pa
        .iter()
        .zip(&forces.bending_nm)
        .zip(&forces.torsion_nm)
    {
        let s_b = m[0].hypot(m[1]) / w_m3;
        let tau = t / wp_m3;
        let s_abs = s_n.abs() + s_b;
        max_normal_pa.push(s_n + s_b);
        von_mises_pa.push((s_abs * s_abs + 3.0 * tau * tau).sqrt());
        shear_pa.push(tau);
    }

    Ok(StressSeries {
        time_s: loads.time_s.clone(),
        theta_rad,
        normal_pa,
        max_normal_pa,
        von_mises_pa,
        shear_pa,
    })
}
