//! Resolving all feature contacts of one body pair into a force and two moments.

use glam::DVec3;

use crate::history::{HistoryEntry, lookup};
use crate::law::{ContactKinematics, ContactLaw};
use crate::narrow::FeatureContact;

/// Rigid motion of one side of a contact: the velocity field v(p) = velocity +
/// angular_velocity × (p − position). For a wall, `position` is its reference point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidMotion {
    /// Reference point (body centre of mass, or wall reference point).
    pub position: DVec3,
    /// Velocity of the reference point.
    pub velocity: DVec3,
    /// Angular velocity (world).
    pub angular_velocity: DVec3,
}

impl RigidMotion {
    /// Velocity of the material point at `p`.
    #[inline]
    pub fn velocity_at(&self, p: DVec3) -> DVec3 {
        self.velocity + self.angular_velocity.cross(p - self.position)
    }
}

/// Net action of a body pair's contacts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairForce {
    /// Force on b (a receives the opposite).
    pub force_on_b: DVec3,
    /// Moment on a about a's reference point.
    pub moment_on_a: DVec3,
    /// Moment on b about b's reference point.
    pub moment_on_b: DVec3,
}

/// Applies `law` to the contacts of one pair (sorted by key, as the narrow phase gives
/// them), reading old springs from `old` and appending the new ones to `new_history`.
/// When `per_contact` is given, the force on b of each contact is appended to it.
#[allow(clippy::too_many_arguments)]
pub fn resolve_pair(
    law: &ContactLaw,
    contacts: &[FeatureContact],
    a: &RigidMotion,
    b: &RigidMotion,
    m_eff_kg: f64,
    old: &[HistoryEntry],
    dt: f64,
    new_history: &mut Vec<HistoryEntry>,
    mut per_contact: Option<&mut Vec<DVec3>>,
) -> PairForce {
    let k_pair: f64 = contacts
        .iter()
        .map(|c| law.normal_stiffness(c.overlap, c.r_star))
        .sum();
    let mut out = PairForce::default();
    let per_k = crate::law::damping_coefficient(law.damping_ratio, m_eff_kg, 1.0, k_pair);
    let sqrt_kappa = law.tangential_ratio.sqrt();
    for c in contacts {
        let kin = ContactKinematics {
            overlap_m: c.overlap,
            r_star_m: c.r_star,
            normal: c.normal,
            relative_velocity: b.velocity_at(c.point) - a.velocity_at(c.point),
        };
        let (f, xi) = law.force_scaled(&kin, per_k, sqrt_kappa, lookup(old, c.key), dt);
        new_history.push(HistoryEntry {
            key: c.key,
            tangential: xi,
        });
        out.force_on_b += f;
        out.moment_on_a += (c.point - a.position).cross(-f);
        out.moment_on_b += (c.point - b.position).cross(f);
        if let Some(v) = per_contact.as_deref_mut() {
            v.push(f);
        }
    }
    out
}
