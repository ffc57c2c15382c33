//! Kinematic walls: a triangle mesh, its dilation, a prescribed rigid motion and the
//! reference point about which its moment is summed.

use glam::{DQuat, DVec3};
use krossa_contact::{PosedWall, RigidMotion, WallMesh};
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
    /// Translation whose speed rises linearly from 0 to `velocity_m_s` over `ramp_s`, then
    /// stays: displacement `v t²/(2 t_r)` during the ramp, `v (t − t_r/2)` after it (a
    /// loading platen that starts in contact without an impact).
    RampedTranslation {
        /// Velocity after the ramp (m/s).
        velocity_m_s: DVec3,
        /// Ramp duration (s, ≥ 0; 0 is [`WallMotion::Translation`]).
        ramp_s: f64,
    },
    /// A translation whose velocity changes at `at_s`, linearly over `ramp_s`, from
    /// `velocity_before_m_s` to `velocity_m_s`, and then stays; the displacement at `at_s`
    /// is `offset_m`. [`crate::World::change_wall_speed`] builds it from a wall's current
    /// motion, so that the displacement and velocity are continuous and any number of
    /// changes chain (a loading platen slowed before a failure and sped up after it).
    /// Before `at_s` it extrapolates `velocity_before_m_s` (the motion it replaced governed
    /// then).
    SpeedChange {
        /// Displacement at `at_s` (m).
        offset_m: DVec3,
        /// When the change begins (s).
        at_s: f64,
        /// Velocity at `at_s` (m/s).
        velocity_before_m_s: DVec3,
        /// Duration of the change (s, ≥ 0; 0 is a jump in velocity).
        ramp_s: f64,
        /// Velocity after the change (m/s).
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
            WallMotion::RampedTranslation {
                velocity_m_s,
                ramp_s,
            } => {
                let (displacement, speed) = if t < ramp_s {
                    (0.5 * t * t / ramp_s, t / ramp_s)
                } else {
                    (t - 0.5 * ramp_s, 1.0)
                };
                (
                    DVec3::ZERO,
                    velocity_m_s * displacement,
                    DQuat::IDENTITY,
                    velocity_m_s * speed,
                    DVec3::ZERO,
                )
            }
            WallMotion::SpeedChange {
                offset_m,
                at_s,
                velocity_before_m_s,
                ramp_s,
                velocity_m_s,
            } => {
                let dt = t - at_s;
                let (displacement, velocity) = if dt <= 0.0 {
                    (offset_m + velocity_before_m_s * dt, velocity_before_m_s)
                } else if dt < ramp_s {
                    let dv = velocity_m_s - velocity_before_m_s;
                    (
                        offset_m + velocity_before_m_s * dt + dv * (0.5 * dt * dt / ramp_s),
                        velocity_before_m_s + dv * (dt / ramp_s),
                    )
                } else {
                    (
                        offset_m
                            + (velocity_before_m_s + velocity_m_s) * (0.5 * ramp_s)
                            + velocity_m_s * (dt - ramp_s),
                        velocity_m_s,
                    )
                };
                (
                    DVec3::ZERO,
                    displacement,
                    DQuat::IDENTITY,
                    velocity,
                    DVec3::ZERO,
                )
            }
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
    /// Archard coefficient k_w/H of the liner (1/Pa): wear depth rate = (k_w/H) p v_slip
    /// (finite, ≥ 0). Default 0 (the wear work and peak pressure are still recorded, the
    /// depth stays 0): there is no literature value to default to — for manganese-steel
    /// liners against rock the coefficient is calibrated per rock and steel from measured
    /// liner profiles (Lindqvist & Evertsson, Minerals Engineering 16 (2003) 1355–1361, who
    /// also find cone-crusher liners wear by squeezing rather than sliding).
    #[serde(default)]
    pub wear_coefficient_per_pa: f64,
}

/// Cumulative wear record of one wall, per triangle (part of the checkpointed state).
///
/// Archard: the worn volume of a liner is V = (k_w/H) ∫ F_n |v_slip| dt, so per
/// triangle the depth is (k_w/H) W / A with the wear work W = Σ F_n |v_slip| dt over the
/// contacts on it (F_n the normal component of the contact force, v_slip the tangential
/// velocity of the body surface relative to the wall surface at the contact point).
/// Cone crushers slide little, so the peak normal pressure a squeeze-wear law needs is
/// kept too.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WallWear {
    /// Wear work Σ F_n |v_slip| dt since the start of the run (J).
    pub work_j: Vec<f64>,
    /// Largest interval-mean normal pressure seen (Pa): over the sample intervals closed
    /// by [`crate::World::take_wall_samples`], the mean normal force / triangle area.
    pub peak_pressure_pa: Vec<f64>,
    /// Normal force summed over the force evaluations of the open sample interval (N).
    pub normal_force_sum_n: Vec<f64>,
}

impl WallWear {
    /// A zero record for `triangles` triangles.
    pub fn new(triangles: usize) -> Self {
        Self {
            work_j: vec![0.0; triangles],
            peak_pressure_pa: vec![0.0; triangles],
            normal_force_sum_n: vec![0.0; triangles],
        }
    }

    /// Whether the record has `triangles` entries in each field.
    pub fn fits(&self, triangles: usize) -> bool {
        self.work_j.len() == triangles
            && self.peak_pressure_pa.len() == triangles
            && self.normal_force_sum_n.len() == triangles
    }

    /// Wear depth per triangle (m): (k_w/H) W / A.
    pub fn depth_m(&self, wear_coefficient_per_pa: f64, mesh: &WallMesh) -> Vec<f64> {
        self.work_j
            .iter()
            .enumerate()
            .map(|(t, w)| wear_coefficient_per_pa * w / mesh.triangle_area(t))
            .collect()
    }

    /// Closes a sample interval of `steps` force evaluations: the mean normal force per
    /// area updates the peak pressure, and the sums restart.
    pub(crate) fn close_sample(&mut self, steps: u64, mesh: &WallMesh) {
        let n = steps.max(1) as f64;
        for (t, (sum, peak)) in self
            .normal_force_sum_n
            .iter_mut()
            .zip(&mut self.peak_pressure_pa)
            .enumerate()
        {
            *peak = peak.max(*sum / n / mesh.triangle_area(t));
            *sum = 0.0;
        }
    }
}

/// Checks a wear coefficient (finite, ≥ 0), naming the key and the wall.
pub(crate) fn check_wear_coefficient(wall: &str, k: f64) -> Result<(), String> {
    if k.is_finite() && k >= 0.0 {
        Ok(())
    } else {
        Err(format!(
            "wall `{wall}`: wear_coefficient_per_pa must be finite and ≥ 0 (1/Pa), got {k}"
        ))
    }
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

    /// Places the mesh at time t into `out` (world vertices, normals and edge directions:
    /// the same posed wall for the same t, bit for bit).
    pub fn pose_at(&self, t: f64, out: &mut PosedWall) {
        let pl = self.placement(t);
        self.mesh.pose_into(pl.rotation, pl.translation, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A speed change continues the ramped platen: displacement and velocity continuous at
    /// the change and at the end of its ramp, the velocity the numerical derivative of the
    /// displacement (central difference), and the closed form after the ramp; a second
    /// change chains on the first.
    #[test]
    fn speed_changes_are_continuous_and_chain() {
        let ramped = WallMotion::RampedTranslation {
            velocity_m_s: DVec3::new(0.0, -1.0, 0.0),
            ramp_s: 2e-4,
        };
        let change = |m: &WallMotion, at: f64, ramp: f64, v: f64| {
            let (_, d, _, vb, _) = m.state(at);
            WallMotion::SpeedChange {
                offset_m: d,
                at_s: at,
                velocity_before_m_s: vb,
                ramp_s: ramp,
                velocity_m_s: DVec3::new(0.0, -v, 0.0),
            }
        };
        let slow = change(&ramped, 1e-3, 2e-4, 0.25);
        let fast = change(&slow, 3e-3, 1e-4, 1.0);
        let eps = 1e-9;
        for (before, after, at) in [(&ramped, &slow, 1e-3), (&slow, &fast, 3e-3)] {
            let (_, d0, _, v0, _) = before.state(at);
            let (_, d1, _, v1, _) = after.state(at);
            assert!((d0 - d1).length() < 1e-18 && (v0 - v1).length() < 1e-15);
        }
        for m in [&slow, &fast] {
            for t in [1.05e-3, 1.1e-3, 1.19e-3, 1.2e-3, 1.5e-3, 3.05e-3, 3.2e-3] {
                let (_, _, _, v, _) = m.state(t);
                let d = (m.state(t + eps).1 - m.state(t - eps).1) / (2.0 * eps);
                assert!((d - v).length() < 1e-6, "t {t}: {d} vs {v}");
            }
        }
        // Closed form after both ramps: d(1 ms) + (1 + 0.25)/2 · 0.2 ms + 0.25 · 1.8 ms
        // + (0.25 + 1)/2 · 0.1 ms + 1 · (t − 3.1 ms).
        let d_c = -(1e-3 - 1e-4);
        let t = 4e-3;
        let expect = d_c - 0.625 * 2e-4 - 0.25 * 1.8e-3 - 0.625 * 1e-4 - 1.0 * (t - 3.1e-3);
        let (_, d, _, v, _) = fast.state(t);
        assert!((d.y - expect).abs() < 1e-15, "{} vs {expect}", d.y);
        assert_eq!(v, DVec3::new(0.0, -1.0, 0.0));
    }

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
