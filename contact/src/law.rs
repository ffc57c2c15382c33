//! Contact force laws: Hertz normal force with restitution-calibrated damping, tangential
//! history spring with a Coulomb cap. Each law is a plain function of scalars and vectors,
//! so the WGSL twin (GPU backend) mirrors it line by line.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::ContactError;

/// Elastic constants of one contacting material.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Young's modulus (Pa).
    pub young_modulus_pa: f64,
    /// Poisson's ratio.
    pub poisson_ratio: f64,
}

impl Default for Material {
    /// Rock of the paper's Table 1: E_g = 76 GPa, ν = 0.25.
    fn default() -> Self {
        Self {
            young_modulus_pa: 76e9,
            poisson_ratio: 0.25,
        }
    }
}

/// Parameters of a contact law between two materials.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactParams {
    /// Coefficient of restitution of a normal impact (0 < e ≤ 1).
    pub restitution: f64,
    /// Coulomb sliding friction coefficient μ_s.
    pub friction: f64,
}

impl Default for ContactParams {
    /// e = 0.5, μ_s = 0.3 (PHYSICS.md defaults).
    fn default() -> Self {
        Self {
            restitution: 0.5,
            friction: 0.3,
        }
    }
}

/// A ready-to-evaluate contact law between two materials.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactLaw {
    /// Effective modulus E* (Pa): 1/E* = (1-ν_a²)/E_a + (1-ν_b²)/E_b.
    pub effective_modulus_pa: f64,
    /// Damping ratio ζ that yields the set restitution for a Hertz impact.
    pub damping_ratio: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Tangential to normal stiffness ratio κ (Mindlin: 4G*/E*).
    pub tangential_ratio: f64,
    /// The restitution the damping was calibrated for.
    pub restitution: f64,
}

impl ContactLaw {
    /// The law between materials `a` and `b`.
    ///
    /// # Errors
    /// [`ContactError::InvalidParameter`] for a non-positive modulus, ν outside (-1, 0.5),
    /// restitution outside [0.05, 1] or negative friction.
    pub fn new(a: Material, b: Material, params: ContactParams) -> Result<Self, ContactError> {
        for m in [a, b] {
            if !(m.young_modulus_pa > 0.0 && m.young_modulus_pa.is_finite()) {
                return Err(ContactError::InvalidParameter {
                    name: "young_modulus_pa",
                    reason: format!("must be positive and finite, got {}", m.young_modulus_pa),
                });
            }
            if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
                return Err(ContactError::InvalidParameter {
                    name: "poisson_ratio",
                    reason: format!("must lie in (-1, 0.5), got {}", m.poisson_ratio),
                });
            }
        }
        if !(0.05..=1.0).contains(&params.restitution) {
            return Err(ContactError::InvalidParameter {
                name: "restitution",
                reason: format!("must lie in [0.05, 1], got {}", params.restitution),
            });
        }
        if !(params.friction >= 0.0 && params.friction.is_finite()) {
            return Err(ContactError::InvalidParameter {
                name: "friction",
                reason: format!("must be non-negative, got {}", params.friction),
            });
        }
        let inv = |m: Material| (1.0 - m.poisson_ratio * m.poisson_ratio) / m.young_modulus_pa;
        let e_star = 1.0 / (inv(a) + inv(b));
        let shear = |m: Material| m.young_modulus_pa / (2.0 * (1.0 + m.poisson_ratio));
        let g_inv = |m: Material| (2.0 - m.poisson_ratio) / shear(m);
        let g_star = 1.0 / (g_inv(a) + g_inv(b));
        Ok(Self {
            effective_modulus_pa: e_star,
            damping_ratio: damping_ratio_for_restitution(params.restitution),
            friction: params.friction,
            tangential_ratio: 4.0 * g_star / e_star,
            restitution: params.restitution,
        })
    }
}

/// Hertz normal force and its tangent stiffness for overlap `overlap_m` and effective
/// radius `r_star_m`: F = 4/3 E* √R* δ^{3/2}, k = dF/dδ = 2 E* √(R* δ).
#[inline]
pub fn hertz_normal(overlap_m: f64, r_star_m: f64, e_star_pa: f64) -> (f64, f64) {
    let delta = overlap_m.max(0.0);
    let a = (r_star_m * delta).sqrt();
    (4.0 / 3.0 * e_star_pa * a * delta, 2.0 * e_star_pa * a)
}

/// Viscous normal damping coefficient of one feature contact of a body pair:
/// c_i = 2 ζ √m* k_i / √(Σ_j k_j). Over the pair the coefficients add up to
/// 2 ζ √(m* Σk), so a face-on impact with several feature contacts damps like a single
/// contact of the summed stiffness and keeps the calibrated restitution.
#[inline]
pub fn damping_coefficient(damping_ratio: f64, m_eff_kg: f64, k_i: f64, k_pair: f64) -> f64 {
    if k_pair > 0.0 {
        2.0 * damping_ratio * m_eff_kg.sqrt() * k_i / k_pair.sqrt()
    } else {
        0.0
    }
}

/// Normal force magnitude with damping, tension clipped: max(0, F_e - c v_n), where
/// `v_n` is the normal relative velocity (b relative to a along n, negative approaching).
#[inline]
pub fn normal_force(f_elastic: f64, damping: f64, v_n: f64) -> f64 {
    (f_elastic - damping * v_n).max(0.0)
}

/// Tangential history spring. `xi` is the stored tangential displacement; it is rotated
/// onto the current tangent plane (keeping its length), incremented by `v_t dt`, and the
/// force F_t = -k_t ξ - c_t v_t is capped by μ F_n (the spring is then reset to the cap).
/// Returns (new ξ, tangential force on body b).
#[inline]
pub fn tangential_force(
    xi: DVec3,
    normal: DVec3,
    v_t: DVec3,
    dt: f64,
    k_t: f64,
    c_t: f64,
    coulomb_limit: f64,
) -> (DVec3, DVec3) {
    let old_len2 = xi.length_squared();
    let mut xi = xi - normal * xi.dot(normal);
    let proj_len2 = xi.length_squared();
    if proj_len2 > 0.0 {
        xi *= (old_len2 / proj_len2).sqrt();
    }
    xi += v_t * dt;
    let mut f = -xi * k_t - v_t * c_t;
    // Sticking (the common case) needs no square root.
    let f_len2 = f.length_squared();
    if f_len2 > coulomb_limit * coulomb_limit {
        let f_len = f_len2.sqrt();
        f = if f_len > 0.0 {
            f * (coulomb_limit / f_len)
        } else {
            DVec3::ZERO
        };
        xi = if k_t > 0.0 { -f / k_t } else { DVec3::ZERO };
    }
    (xi, f)
}

/// Kinematics of one feature contact, as the law sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactKinematics {
    /// Overlap δ (m).
    pub overlap_m: f64,
    /// Effective radius R* (m).
    pub r_star_m: f64,
    /// Unit normal from a to b.
    pub normal: DVec3,
    /// Velocity of b relative to a at the contact point.
    pub relative_velocity: DVec3,
}

impl ContactLaw {
    /// Force on body b (a gets the opposite) and the new tangential history of one feature
    /// contact. `k_pair` is the sum of the normal stiffnesses of all feature contacts of the
    /// body pair (see [`damping_coefficient`]), `m_eff_kg` the pair's reduced mass.
    #[inline]
    pub fn force(
        &self,
        c: &ContactKinematics,
        k_pair: f64,
        m_eff_kg: f64,
        xi: DVec3,
        dt: f64,
    ) -> (DVec3, DVec3) {
        let per_k = damping_coefficient(self.damping_ratio, m_eff_kg, 1.0, k_pair);
        self.force_scaled(c, per_k, self.tangential_ratio.sqrt(), xi, dt)
    }

    /// [`ContactLaw::force`] with the pair's constants hoisted: `damping_per_stiffness`
    /// = [`damping_coefficient`] per unit k_i (2 ζ √m* / √Σk), `sqrt_kappa` = √κ.
    #[inline]
    pub fn force_scaled(
        &self,
        c: &ContactKinematics,
        damping_per_stiffness: f64,
        sqrt_kappa: f64,
        xi: DVec3,
        dt: f64,
    ) -> (DVec3, DVec3) {
        let (fe, k_n) = hertz_normal(c.overlap_m, c.r_star_m, self.effective_modulus_pa);
        let c_n = damping_per_stiffness * k_n;
        let v_n = c.relative_velocity.dot(c.normal);
        let f_n = normal_force(fe, c_n, v_n);
        let v_t = c.relative_velocity - c.normal * v_n;
        let k_t = self.tangential_ratio * k_n;
        let c_t = sqrt_kappa * c_n;
        let (xi, f_t) = tangential_force(xi, c.normal, v_t, dt, k_t, c_t, self.friction * f_n);
        (c.normal * f_n + f_t, xi)
    }

    /// The law as the WGSL `ContactLaw` struct of [`crate::LAW_WGSL`] (E*, ζ, μ, κ, e,
    /// then three pads).
    pub fn to_wgsl_f32(&self) -> [f32; 8] {
        self.to_wgsl_f64().map(|x| x as f32)
    }

    /// The law as the `ContactLaw` struct of [`crate::law_wgsl_f64`] (the same fields as
    /// [`Self::to_wgsl_f32`], in f64).
    pub fn to_wgsl_f64(&self) -> [f64; 8] {
        [
            self.effective_modulus_pa,
            self.damping_ratio,
            self.friction,
            self.tangential_ratio,
            self.restitution,
            0.0,
            0.0,
            0.0,
        ]
    }

    /// Normal stiffness k = 2E*√(R*δ) of a feature contact (for the pair sum).
    #[inline]
    pub fn normal_stiffness(&self, overlap_m: f64, r_star_m: f64) -> f64 {
        hertz_normal(overlap_m, r_star_m, self.effective_modulus_pa).1
    }

    /// Largest Hertz overlap of a head-on impact at `speed` (m/s) between bodies of reduced
    /// mass `m_eff_kg` touching with radius `r_star_m`, undamped:
    /// δ_max = (15 m* v² / (16 E* √R*))^{2/5}.
    pub fn impact_overlap(&self, m_eff_kg: f64, speed: f64, r_star_m: f64) -> f64 {
        (15.0 * m_eff_kg * speed * speed / (16.0 * self.effective_modulus_pa * r_star_m.sqrt()))
            .powf(0.4)
    }
}

/// Restitution of a Hertz impact with damping ratio ζ (damping c = 2ζ√(m k(δ)),
/// tension clipped): integrates the dimensionless impact x'' = -max(0, x^{3/2} +
/// 2ζ√1.5 x^{1/4} x'), x(0) = 0, x'(0) = 1 (m = K = v₀ = 1; the result is scale free).
pub fn restitution_of_damping_ratio(zeta: f64) -> f64 {
    let accel = |x: f64, v: f64| -> f64 {
        let x = x.max(0.0);
        -(x * x.sqrt() + 2.0 * zeta * 1.5f64.sqrt() * x.sqrt().sqrt() * v).max(0.0)
    };
    let h = 5e-4;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    for _ in 0..80_000 {
        let (k1x, k1v) = (v, accel(x, v));
        let (k2x, k2v) = (
            v + 0.5 * h * k1v,
            accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v),
        );
        let (k3x, k3v) = (
            v + 0.5 * h * k2v,
            accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v),
        );
        let (k4x, k4v) = (v + h * k3v, accel(x + h * k3x, v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if x <= 0.0 && v < 0.0 {
            break;
        }
    }
    -v
}

/// The damping ratio ζ that gives restitution `e` (bisection on
/// [`restitution_of_damping_ratio`], which decreases monotonically in ζ).
pub fn damping_ratio_for_restitution(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 4.0f64);
    for _ in 0..36 {
        let mid = 0.5 * (lo + hi);
        if restitution_of_damping_ratio(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Undamped Hertz impact is elastic: e(0) = 1 within the RK4 error.
    #[test]
    fn zero_damping_is_elastic() {
        assert!((restitution_of_damping_ratio(0.0) - 1.0).abs() < 1e-6);
    }

    /// The calibration inverts the map to 1e-6 (bisection tolerance 4/2^36 ≈ 6e-11 in ζ).
    #[test]
    fn calibration_inverts() {
        for e in [0.2, 0.5, 0.9] {
            let z = damping_ratio_for_restitution(e);
            assert!((restitution_of_damping_ratio(z) - e).abs() < 1e-6, "e={e}");
        }
    }

    /// Coulomb cap: the tangential force never exceeds μF_n and the spring is reset.
    #[test]
    fn coulomb_cap() {
        let n = DVec3::Z;
        let (xi, f) = tangential_force(DVec3::ZERO, n, DVec3::X, 1.0, 10.0, 0.0, 2.0);
        assert!((f.length() - 2.0).abs() < 1e-12);
        assert!((xi.x - 0.2).abs() < 1e-12);
        // Under the cap the spring is linear.
        let (_, f) = tangential_force(DVec3::ZERO, n, DVec3::X * 0.1, 1.0, 10.0, 0.0, 2.0);
        assert!((f.x + 1.0).abs() < 1e-12);
    }

    /// Tension is clipped: a fast-separating contact exerts no pull.
    #[test]
    fn tension_clipped() {
        assert_eq!(normal_force(1.0, 10.0, 1.0), 0.0);
        assert_eq!(normal_force(1.0, 0.0, 1.0), 1.0);
    }

    /// Hertz stiffness is the derivative of the force (central difference, rel 1e-6).
    #[test]
    fn hertz_stiffness_is_derivative() {
        let (d, r, e) = (1e-5, 5e-4, 4e10);
        let h = 1e-10;
        let fd = (hertz_normal(d + h, r, e).0 - hertz_normal(d - h, r, e).0) / (2.0 * h);
        let k = hertz_normal(d, r, e).1;
        assert!(((fd - k) / k).abs() < 1e-6);
    }
}
