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

/// One exact sub-rotation about body axis `k` for time `h`.
#[inline]
fn rotate_about_axis(q: &mut DQuat, l: &mut DVec3, inertia: DVec3, k: usize, h: f64) {
    let phi = l[k] / inertia[k] * h;
    let (s, c) = phi.sin_cos();
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    // L_b ← R_k(−φ) L_b.
    let (li, lj) = (l[i], l[j]);
    l[i] = c * li + s * lj;
    l[j] = -s * li + c * lj;
    let (sh, ch) = (0.5 * phi).sin_cos();
    let mut axis = DVec3::ZERO;
    axis[k] = sh;
    *q *= DQuat::from_xyzw(axis.x, axis.y, axis.z, ch);
}

/// Free rotation of a body with principal inertia `inertia` over `dt` (see module docs).
#[inline]
pub fn free_rotation(q: &mut DQuat, l_body: &mut DVec3, inertia: DVec3, dt: f64) {
    rotate_about_axis(q, l_body, inertia, 0, 0.5 * dt);
    rotate_about_axis(q, l_body, inertia, 1, 0.5 * dt);
    rotate_about_axis(q, l_body, inertia, 2, dt);
    rotate_about_axis(q, l_body, inertia, 1, 0.5 * dt);
    rotate_about_axis(q, l_body, inertia, 0, 0.5 * dt);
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
