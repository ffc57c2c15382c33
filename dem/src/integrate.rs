//! Time integration of one rigid body: velocity Verlet for translation, and the
//! symplectic splitting of Dullweber, Leimkuhler and McLachlan (J. Chem. Phys. 107, 5840,
//! 1997) for rotation.
//!
//! The body-frame angular momentum L_b and the orientation q are the rotational state.
//! A torque kick is L_b += Rᵀ τ h. The free rotation over dt is split into exact rotations
//! about the principal axes, x(dt/2) y(dt/2) z(dt) y(dt/2) x(dt/2); each sub-flow rotates
//! the body by φ = L_k/I_k h about body axis k (q ← q·R_k(φ)) and L_b by −φ, so the world
//! angular momentum R L_b is conserved exactly (to round-off) and the scheme is
//! time-reversible and symplectic: the energy error stays bounded, O(dt²).

use glam::{DQuat, DVec3};

/// (sin x, cos x), by their Taylor series below |x| = 10⁻³ (the next terms, x⁷/5040 and
/// x⁸/40320, are below 10⁻²⁰ relative: the result is the correctly rounded value or one
/// ulp off) and by `sin_cos` above. A DEM step turns a body by far less than 10⁻³ rad, so
/// this skips the library call on almost every sub-rotation.
#[inline]
pub fn sin_cos_small(x: f64) -> (f64, f64) {
    if x.abs() < 1e-3 {
        let x2 = x * x;
        (
            x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0)),
            1.0 - 0.5 * x2 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0)),
        )
    } else {
        x.sin_cos()
    }
}

/// One exact sub-rotation about body axis `K` for time `h`.
#[inline]
fn rotate_about_axis<const K: usize>(q: &mut DQuat, l: &mut DVec3, inertia: DVec3, h: f64) {
    let phi = l[K] / inertia[K] * h;
    // Half-angle sine and cosine for the quaternion; the full angle's from them.
    let (sh, ch) = sin_cos_small(0.5 * phi);
    let (s, c) = (2.0 * sh * ch, 1.0 - 2.0 * sh * sh);
    let (i, j) = ((K + 1) % 3, (K + 2) % 3);
    // L_b ← R_k(−φ) L_b.
    let (li, lj) = (l[i], l[j]);
    l[i] = c * li + s * lj;
    l[j] = -s * li + c * lj;
    // q ← q ⊗ (sh e_K + ch), the Hamilton product written out for the one nonzero
    // vector component.
    let v = [q.x, q.y, q.z];
    let mut out = [0.0; 3];
    out[K] = q.w * sh + v[K] * ch;
    out[i] = v[i] * ch + v[j] * sh;
    out[j] = v[j] * ch - v[i] * sh;
    *q = DQuat::from_xyzw(out[0], out[1], out[2], q.w * ch - v[K] * sh);
}

/// Free rotation of a body with principal inertia `inertia` over `dt` (see module docs).
#[inline]
pub fn free_rotation(q: &mut DQuat, l_body: &mut DVec3, inertia: DVec3, dt: f64) {
    rotate_about_axis::<0>(q, l_body, inertia, 0.5 * dt);
    rotate_about_axis::<1>(q, l_body, inertia, 0.5 * dt);
    rotate_about_axis::<2>(q, l_body, inertia, dt);
    rotate_about_axis::<1>(q, l_body, inertia, 0.5 * dt);
    rotate_about_axis::<0>(q, l_body, inertia, 0.5 * dt);
    *q = q.normalize();
}

/// Half kick: v += (F/m + g) h, L_b += Rᵀ τ h.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn kick(
    v: &mut DVec3,
    l_body: &mut DVec3,
    q: DQuat,
    force: DVec3,
    torque: DVec3,
    mass: f64,
    gravity: DVec3,
    h: f64,
) {
    *v += (force / mass + gravity) * h;
    *l_body += q.conjugate() * torque * h;
}

/// World angular velocity ω = R (L_b / I).
#[inline]
pub fn angular_velocity(q: DQuat, l_body: DVec3, inertia: DVec3) -> DVec3 {
    q * (l_body / inertia)
}

/// Rotational kinetic energy ½ Σ L_k² / I_k.
#[inline]
pub fn rotational_energy(l_body: DVec3, inertia: DVec3) -> f64 {
    0.5 * (l_body * l_body / inertia).element_sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The small-angle series agrees with the library's sin_cos to 2 ulp (relative 4.5e-16)
    /// on both sides of the switch, and sin² + cos² = 1 to 4.5e-16.
    #[test]
    fn small_angle_sin_cos_is_exact_to_rounding() {
        for k in -2000..=2000 {
            let x = k as f64 * 5.01e-7;
            let (s, c) = sin_cos_small(x);
            let (s0, c0) = x.sin_cos();
            assert!((s - s0).abs() <= 4.5e-16 * s0.abs(), "sin {x}: {s} vs {s0}");
            assert!((c - c0).abs() <= 4.5e-16, "cos {x}: {c} vs {c0}");
            assert!((s * s + c * c - 1.0).abs() <= 4.5e-16);
        }
    }
}
