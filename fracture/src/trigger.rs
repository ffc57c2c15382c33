//! The breakable trigger: a rock that travels as one rigid body is replaced by its bonded
//! elements, each given the rigid body's velocity field.
//!
//! **Mass properties.** Each element's mass and inertia are those of its tetrahedron (the
//! dilated element differs by O(r_d) at the edges: PHYSICS.md, Elements). The rigid rock is
//! built from the *same* elements: `M = Σ m_e`, `c = Σ m_e c_e / M`,
//! `I = Σ (R_e diag(I_e) R_eᵀ + m_e(|r_e|² 𝟙 − r_e r_eᵀ))`, `r_e = c_e − c`, so that
//! splitting conserves momentum exactly.
//!
//! **Split.** For a rigid state (x, q, v, ω): `x_e = x + q r_e`, `q_e = q q_e^rock`,
//! `v_e = v + ω × (x_e − x)`, `ω_e = ω`. Then `Σ m_e v_e = M v` (because `Σ m_e r_e = 0`)
//! and `Σ (m_e x_e × v_e + I_e^world ω) = M x × v + I^world ω`.
//!
//! **Invariant:** linear and angular momentum before and after the split agree to
//! round-off.

use glam::{DMat3, DQuat, DVec3};
use krossa_geometry::{TetMesh, tetrahedron_mass_properties};
use serde::{Deserialize, Serialize};

use crate::bonds::ElementFrame;
use crate::error::{FractureError, Result};

/// Rigid-body state of a rock or an element (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Centre of mass, m.
    pub position_m: DVec3,
    /// Unit orientation, body → world.
    pub orientation: DQuat,
    /// Velocity of the centre of mass, m/s.
    pub velocity_m_s: DVec3,
    /// Angular velocity (world frame), rad/s.
    pub angular_velocity_rad_s: DVec3,
}

/// One element of a breakable rock, in the rock's body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementBody {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass relative to the rock's centre of mass (rock axes), m.
    pub centre_m: DVec3,
    /// Rotation from the element's principal axes to the rock axes.
    pub orientation: DQuat,
    /// Principal moments of inertia about the element's centre, ascending, kg m².
    pub principal_inertia_kg_m2: DVec3,
}

impl ElementBody {
    /// Inertia tensor about the element centre in the rock axes, kg m².
    pub fn inertia_rock_axes_kg_m2(&self) -> DMat3 {
        let r = DMat3::from_quat(self.orientation);
        r * DMat3::from_diagonal(self.principal_inertia_kg_m2) * r.transpose()
    }
}

/// A rock that can be replaced by its bonded elements: the elements and the rigid body
/// built from them.
#[derive(Debug, Clone, PartialEq)]
pub struct BreakableRock {
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the mesh coordinates, m (the rock frame's origin).
    pub centre_of_mass_mesh_m: DVec3,
    /// Inertia tensor about the centre of mass, rock (= mesh) axes, kg m².
    pub inertia_kg_m2: DMat3,
    /// The elements, in mesh order.
    pub elements: Vec<ElementBody>,
}

fn to_dquat(q: &nalgebra::UnitQuaternion<f64>) -> DQuat {
    DQuat::from_xyzw(q.i, q.j, q.k, q.w).normalize()
}

impl BreakableRock {
    /// Builds the elements (tetrahedron mass properties, principal frames) and the rigid
    /// rock from a mesh of uniform density. The rock frame has the mesh's axes and its
    /// origin at the centre of mass.
    pub fn from_mesh(mesh: &TetMesh, density_kg_m3: f64) -> Result<Self> {
        if !(density_kg_m3.is_finite() && density_kg_m3 > 0.0) {
            return Err(FractureError::InvalidParameter {
                key: "density_kg_m3",
                value: density_kg_m3,
                expected: "a finite value > 0",
            });
        }
        mesh.validate()?;
        if mesh.tets.is_empty() {
            return Err(FractureError::InvalidInput(
                "a breakable rock needs at least one element".into(),
            ));
        }
        let mut raw = Vec::with_capacity(mesh.tets.len());
        let mut mass = 0.0;
        let mut first = DVec3::ZERO;
        for t in 0..mesh.tets.len() {
            let mp = tetrahedron_mass_properties(&mesh.tet_points(t));
            let p = mp.principal();
            let m = mp.mass_kg(density_kg_m3);
            let c = DVec3::new(mp.centroid_m.x, mp.centroid_m.y, mp.centroid_m.z);
            let moments = p.moments_per_density_m5 * density_kg_m3;
            raw.push((
                m,
                c,
                to_dquat(&p.orientation()),
                DVec3::new(moments.x, moments.y, moments.z),
            ));
            mass += m;
            first += c * m;
        }
        let cm = first / mass;
        let mut inertia = DMat3::ZERO;
        let elements: Vec<ElementBody> = raw
            .into_iter()
            .map(|(m, c, q, moments)| {
                let e = ElementBody {
                    mass_kg: m,
                    centre_m: c - cm,
                    orientation: q,
                    principal_inertia_kg_m2: moments,
                };
                let r = e.centre_m;
                inertia += e.inertia_rock_axes_kg_m2()
                    + (DMat3::IDENTITY * r.length_squared() - outer(r, r)) * m;
                e
            })
            .collect();
        Ok(Self {
            mass_kg: mass,
            centre_of_mass_mesh_m: cm,
            inertia_kg_m2: inertia,
            elements,
        })
    }

    /// Element frames in the *mesh* coordinates (for [`crate::BondSet::build`] with the
    /// same mesh).
    pub fn element_frames_mesh(&self) -> Vec<ElementFrame> {
        self.elements
            .iter()
            .map(|e| ElementFrame {
                position_m: self.centre_of_mass_mesh_m + e.centre_m,
                orientation: e.orientation,
            })
            .collect()
    }

    /// Linear momentum (kg m/s) and angular momentum about the world origin (kg m²/s) of
    /// the rock moving rigidly with `state` (orientation: rock frame → world).
    pub fn rigid_momentum(&self, state: &BodyState) -> (DVec3, DVec3) {
        let r = DMat3::from_quat(state.orientation);
        let world_inertia = r * self.inertia_kg_m2 * r.transpose();
        let p = state.velocity_m_s * self.mass_kg;
        (
            p,
            state.position_m.cross(p) + world_inertia * state.angular_velocity_rad_s,
        )
    }

    /// Element states of the rock moving rigidly with `state`: the breakable trigger.
    pub fn break_into_elements(&self, state: &BodyState) -> Vec<BodyState> {
        self.elements
            .iter()
            .map(|e| {
                let offset = state.orientation * e.centre_m;
                BodyState {
                    position_m: state.position_m + offset,
                    orientation: (state.orientation * e.orientation).normalize(),
                    velocity_m_s: state.velocity_m_s + state.angular_velocity_rad_s.cross(offset),
                    angular_velocity_rad_s: state.angular_velocity_rad_s,
                }
            })
            .collect()
    }

    /// Linear and angular momentum (about the world origin) of the elements in `states`
    /// (same order as [`Self::elements`]), including each element's spin `I_e ω_e`.
    pub fn elements_momentum(&self, states: &[BodyState]) -> (DVec3, DVec3) {
        let mut p = DVec3::ZERO;
        let mut l = DVec3::ZERO;
        for (e, s) in self.elements.iter().zip(states) {
            let pe = s.velocity_m_s * e.mass_kg;
            let r = DMat3::from_quat(s.orientation);
            let i_world = r * DMat3::from_diagonal(e.principal_inertia_kg_m2) * r.transpose();
            p += pe;
            l += s.position_m.cross(pe) + i_world * s.angular_velocity_rad_s;
        }
        (p, l)
    }
}

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// When a rigid rock is replaced by its bonded elements.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum BreakTrigger {
    /// At a simulated time.
    AtTime {
        /// Time, s.
        time_s: f64,
    },
    /// When the rock's centre of mass is inside an axis-aligned box.
    EnterBox {
        /// Lower corner, m.
        min_m: [f64; 3],
        /// Upper corner, m.
        max_m: [f64; 3],
    },
    /// When the rock's centre of mass is at or below a height (the crushing chamber
    /// below the feed level).
    Below {
        /// Height z, m.
        z_m: f64,
    },
}

impl BreakTrigger {
    /// Whether the trigger fires at `time_s` for a rock with centre of mass `centre_m`.
    pub fn fires(&self, time_s: f64, centre_m: DVec3) -> bool {
        match *self {
            BreakTrigger::AtTime { time_s: t } => time_s >= t,
            BreakTrigger::EnterBox { min_m, max_m } => {
                let c = centre_m.to_array();
                (0..3).all(|k| c[k] >= min_m[k] && c[k] <= max_m[k])
            }
            BreakTrigger::Below { z_m } => centre_m.z <= z_m,
        }
    }
}
