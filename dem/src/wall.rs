//! Kinematic walls: a triangle mesh, its dilation, a prescribed rigid motion and the
//! reference point about which its moment is summed.

use glam::{DQuat, DVec3};
use krossa_contact::{RigidMotion, WallMesh};
use serde::{Deserialize, Serialize};

/// Prescribed rigid motion of a wall. The mesh is given at t = 0 in world coordinates;
/// at time t a wall point x₀ is at p(t) + R(t)(x₀ − p₀) for the motion's pivot p.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WallMotion {
    /// At rest.
    Fixed,
    /// Uniform translation.
    Translation {
        /// Velocity (m/s).
        velocity_m_s: DVec3,
    },
    /// Uniform rotation about a fixed axis.
    Rotation {
        /// A point of the axis (m).
        axis_point_m: DVec3,
        /// Axis direction (normalised internally).
        axis: DVec3,
        /// Rate (rad/s, right-handed about `axis`).
        rate_rad_s: f64,
    },
    /// The mantle's motion: the mesh is given with its axis vertical (z); its axis is
    /// tilted by `tilt_rad` and precesses about the vertical through `pivot_m` at
    /// `precession_rad_s`, and the mantle spins about its own axis at `spin_rad_s`
    /// (0: no net rotation about z over a cycle). R(t) = R_z(Ωt) R_y(α) R_z((s − Ω)t),
    /// so the angular velocity is ω = Ω ẑ + (s − Ω) a(t), a(t) = R_z(Ωt) R_y(α) ẑ.
    Precession {
        /// Pivot on the vertical axis (m).
        pivot_m: DVec3,
        /// Tilt of the mantle axis from the vertical (rad).
        tilt_rad: f64,
        /// Precession rate Ω (rad/s).
        precession_rad_s: f64,
        /// Spin rate s about the mantle's own axis (rad/s).
        spin_rad_s: f64,
    },
}

impl WallMotion {
    /// (pivot at t, rotation R(t), pivot velocity, angular velocity) of the motion.
    pub fn state(&self, t: f64) -> (DVec3, DVec3, DQuat, DVec3, DVec3) {
        match *self {
            WallMotion::Fixed => (
                DVec3::ZERO,
                DVec3::ZERO,
                DQuat::IDENTITY,
                DVec3::ZERO,
                DVec3::ZERO,
            ),
            WallMotion::Translation { velocity_m_s } => (
                DVec3::ZERO,
                velocity_m_s * t,
                DQuat::IDENTITY,
                velocity_m_s,
                DVec3::ZERO,
            ),
            WallMotion::Rotation {
                axis_point_m,
                axis,
                rate_rad_s,
            } => {
                let a = axis.normalize_or(DVec3::Z);
                (
                    axis_point_m,
                    axis_point_m,
                    DQuat::from_axis_angle(a, rate_rad_s * t),
                    DVec3::ZERO,
                    a * rate_rad_s,
                )
            }
            WallMotion::Precession {
                pivot_m,
                tilt_rad,
                precession_rad_s,
                spin_rad_s,
            } => {
                let outer =
                    DQuat::from_rotation_z(precession_rad_s * t) * DQuat::from_rotation_y(tilt_rad);
                let r = outer * DQuat::from_rotation_z((spin_rad_s - precession_rad_s) * t);
                let axis = outer * DVec3::Z;
                let omega = DVec3::Z * precession_rad_s + axis * (spin_rad_s - precession_rad_s);
                (pivot_m, pivot_m, r, DVec3::ZERO, omega)
            }
        }
    }
}

/// A wall as given by the user.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Name (used in output columns and file names).
    pub name: String,
    /// Triangles at t = 0 (world).
    pub mesh: WallMesh,
    /// Dilation radius of the wall triangles (m, default 0).
    pub dilation_radius_m: f64,
    /// Prescribed motion.
    pub motion: WallMotion,
    /// Point (at t = 0) about which the wall's moment is summed; it moves with the wall.
    pub reference_point_m: DVec3,
}

/// Where a wall is at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallPlacement {
    /// Rotation of the mesh from its t = 0 placement.
    pub rotation: DQuat,
    /// Translation: x(t) = translation + rotation · x₀.
    pub translation: DVec3,
    /// The reference point's rigid motion (its position, velocity, and the angular velocity).
    pub motion: RigidMotion,
}

impl Wall {
    /// Placement at time t.
    pub fn placement(&self, t: f64) -> WallPlacement {
        let (p0, p, r, v_p, omega) = self.motion.state(t);
        let translation = p - r * p0;
        let reference = translation + r * self.reference_point_m;
        WallPlacement {
            rotation: r,
            translation,
            motion: RigidMotion {
                position: reference,
                velocity: v_p + omega.cross(reference - p),
                angular_velocity: omega,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form angular velocity of the precession equals the numerical derivative
    /// of R(t) (central difference, 1e-6 relative).
    #[test]
    fn precession_angular_velocity_matches_derivative() {
        let m = WallMotion::Precession {
            pivot_m: DVec3::new(0.0, 0.0, 1.0),
            tilt_rad: 0.02,
            precession_rad_s: 30.0,
            spin_rad_s: 0.5,
        };
        let (t, h) = (0.123, 1e-6);
        let (_, _, r0, _, w) = m.state(t);
        let (_, _, rp, _, _) = m.state(t + h);
        let (_, _, rm, _, _) = m.state(t - h);
        // dR/dt R^T = [ω]×, via the quaternion: ω = 2 (dq/dt) q*.
        let dq = (rp - rm) * (0.5 / h);
        let wq = dq * r0.conjugate() * 2.0;
        let w_num = DVec3::new(wq.x, wq.y, wq.z);
        assert!((w_num - w).length() < 1e-6 * w.length(), "{w_num} vs {w}");
        // A material point moves with v = ω × (x − pivot).
        let x0 = DVec3::new(0.3, 0.1, 0.4);
        let pos = |t: f64| {
            let (p0, p, r, _, _) = m.state(t);
            p + r * (x0 - p0)
        };
        let v_num = (pos(t + h) - pos(t - h)) / (2.0 * h);
        let v = w.cross(pos(t) - DVec3::new(0.0, 0.0, 1.0));
        assert!((v_num - v).length() < 1e-6 * v.length());
    }
}
