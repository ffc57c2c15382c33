//! Face bonds: the node springs of every shared face of the bonded rocks, their force
//! routine, and the bonded-pair query the contact filter uses.
//!
//! **Set-up.** For shared face F between elements a and b (normal n from a to b, area A_F),
//! node k at p_k gives material points `x_k^a = q_a⁻¹(p_k − c_a)` and
//! `x_k^b = q_b⁻¹(p_k − c_b)` in the two body frames, the normal in each body frame, and
//! the tributary area `A_i = A_F / 3`. Mesh nodes and element frames may be given in any
//! common frame (world at set-up, or the rock's own frame): body-frame quantities do not
//! depend on which.
//!
//! **Step.** With `r = q x` (world lever arm), `u = (c_b + r_b) − (c_a + r_a)`,
//! `n = normalise(q_a n^a + q_b n^b)`, `v_rel = (v_b + ω_b × r_b) − (v_a + ω_a × r_a)`, the
//! law ([`crate::node_spring_response`]) gives tractions `t`; the force `F = A_i (t_n n + t_s)`
//! acts on a at its material point, `−F` on b at its own.
//!
//! **Determinism.** Faces are evaluated independently (in parallel with rayon above
//! [`PARALLEL_MIN_FACES`] faces), each writing its own output record; the records are then
//! added to the element forces sequentially in face order. The result is bit-identical
//! whatever the thread count.
//!
//! **Release.** A broken face stays off the contact list while it is closed: its springs
//! push in compression (the law's *Closed cracks*). It is *released* to the contact law
//! when, evaluated broken, every spring is open (`u_n ≥ 0`, to round-off: the faces have
//! separated and the Hertz overlap starts from zero), or the faces have moved so far that
//! the springs no longer describe them: a spring's relative displacement |u| above ½√A_i
//! (half a node patch), or the two rotated face normals more than 30° apart. Before the
//! last two, a broken face of the coarse disc at σ̄ = 2 MPa that had flown apart while
//! tilting (one spring never open) read a centimetre-scale "compression" along its flipped
//! mean normal: 15.7 J of spring energy appeared in one sample, where the platens had done
//! 10.5 J of work in all. A released face is no longer evaluated.
//!
//! **Invariant:** a face bond is broken exactly when its three springs are; an element
//! pair is bonded (no contact between them) while their face bond is not released, and
//! only a broken face is released.

use glam::{DQuat, DVec3};
use krossa_geometry::{TetMesh, face_adjacency};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{FractureError, Result};
use crate::law::{OnsetMode, SpringEvent, SpringPhase, SpringState, node_spring_response};
use crate::material::SpringLaw;

/// Below this many faces the force routine runs on the calling thread.
pub const PARALLEL_MIN_FACES: usize = 2048;

/// A spring counts as open for the release when `u_n ≥ −OPEN_TOLERANCE_M` (1 pm: round-off
/// of a pure slide, not a compression).
pub const OPEN_TOLERANCE_M: f64 = 1e-12;

/// Cosine of the largest tilt between a face's two rotated normals (30°) before its
/// springs no longer describe it (module docs: *Release*).
pub const RELEASE_TILT_COS: f64 = 0.866_025_403_784_438_6;

/// Marks an element face slot with no bond (a boundary face, or an element of no rock).
pub const NO_FACE: u32 = u32::MAX;

/// Pose of an element at set-up: centre of mass and orientation (body → frame rotation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementFrame {
    /// Centre of mass, m.
    pub position_m: DVec3,
    /// Unit quaternion rotating body-frame vectors into the frame of `position_m`.
    pub orientation: DQuat,
}

/// One rock to bond: its element mesh, where its elements start in the global element
/// numbering, and each element's frame (same frame as the mesh nodes).
#[derive(Debug, Clone, Copy)]
pub struct BondedRock<'a> {
    /// The rock's tetrahedra; element `t` is global element `first_element + t`.
    pub mesh: &'a TetMesh,
    /// Global index of the rock's element 0.
    pub first_element: u32,
    /// Frame of every element, `frames.len() == mesh.tets.len()`.
    pub frames: &'a [ElementFrame],
}

/// The geometry of one face bond (constant after set-up).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaceBond {
    /// Global element indices `[a, b]`, `a < b`; the normal points from a to b.
    pub elements: [u32; 2],
    /// The three material points in a's body frame, m.
    pub points_a_m: [DVec3; 3],
    /// The same three points in b's body frame, m.
    pub points_b_m: [DVec3; 3],
    /// Face normal (a → b) in a's body frame.
    pub normal_a: DVec3,
    /// Face normal (a → b) in b's body frame.
    pub normal_b: DVec3,
    /// Tributary area of each node spring A_i = A_F / 3, m².
    pub node_area_m2: f64,
}

/// Read-only per-element rigid-body state, indexed by global element id (world frame).
#[derive(Debug, Clone, Copy)]
pub struct BodyStates<'a> {
    /// Centres of mass, m.
    pub positions_m: &'a [DVec3],
    /// Unit orientations (body → world).
    pub orientations: &'a [DQuat],
    /// Linear velocities, m/s.
    pub velocities_m_s: &'a [DVec3],
    /// Angular velocities (world frame), rad/s.
    pub angular_velocities_rad_s: &'a [DVec3],
}

/// What one call of [`BondSet::accumulate`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BondStepReport {
    /// Springs that reached onset and began softening (every criterion).
    pub onsets: u32,
    /// Of those, the onsets set by the energy cap ([`OnsetMode::EnergyCap`]).
    pub energy_cap_onsets: u32,
    /// Springs broken by reaching `D_break`.
    pub damage_breaks: u32,
    /// Faces released to the contact law in this call (module docs: *Release*), ascending.
    pub released_faces: Vec<u32>,
    /// Faces whose last spring broke in this call, ascending.
    pub broken_faces: Vec<u32>,
    /// Elastic energy stored in all springs after the call, J.
    pub elastic_energy_j: f64,
}

/// Running totals since set-up.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BondTotals {
    /// Springs that began softening (every criterion).
    pub onsets: u64,
    /// Onsets by the tension cut-off ([`OnsetMode::Tension`]).
    pub tension_onsets: u64,
    /// Onsets by Mohr-Coulomb shear ([`OnsetMode::Shear`]).
    pub shear_onsets: u64,
    /// Onsets by the energy cap ([`OnsetMode::EnergyCap`]).
    pub energy_cap_onsets: u64,
    /// Springs broken by damage (every broken spring: there is no other way to break).
    pub damage_breaks: u64,
    /// Face bonds broken.
    pub broken_faces: u64,
}

#[derive(Debug, Clone, Copy, Default)]
struct FaceOut {
    force_a: DVec3,
    torque_a: DVec3,
    force_b: DVec3,
    torque_b: DVec3,
    energy_j: f64,
    events: [(SpringEvent, OnsetMode); 3],
}

/// All face bonds of a set of rocks, with their damage state.
///
/// Serialisable (for checkpoints): the geometry, the spring states and the totals; the
/// per-step scratch is not stored.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BondSet {
    law: SpringLaw,
    faces: Vec<FaceBond>,
    springs: Vec<[SpringState; 3]>,
    face_broken: Vec<bool>,
    /// Per face, whether it was released to the contact law (module docs: *Release*).
    /// Missing entries (a checkpoint from before the release) read as `face_broken`.
    #[serde(default)]
    face_released: Vec<bool>,
    element_faces: Vec<[u32; 4]>,
    element_vertices_body: Vec<[DVec3; 4]>,
    element_in_rock: Vec<bool>,
    totals: BondTotals,
    /// Per face, whether it was retired ([`Self::retire_elements`]): not evaluated.
    #[serde(default)]
    retired: Vec<bool>,
    #[serde(skip)]
    scratch: Vec<FaceOut>,
}

/// Equality of the stored state (the per-step scratch is not state).
impl PartialEq for BondSet {
    fn eq(&self, other: &Self) -> bool {
        self.law == other.law
            && self.faces == other.faces
            && self.springs == other.springs
            && self.face_broken == other.face_broken
            && (0..self.faces.len()).all(|f| self.is_face_released(f) == other.is_face_released(f))
            && self.element_faces == other.element_faces
            && self.element_vertices_body == other.element_vertices_body
            && self.element_in_rock == other.element_in_rock
            && self.totals == other.totals
            && self.retired == other.retired
    }
}

fn dv(p: [f64; 3]) -> DVec3 {
    DVec3::new(p[0], p[1], p[2])
}

impl BondSet {
    /// An empty set following `law` (rocks are added with [`Self::add_rocks`]).
    pub fn new(law: SpringLaw) -> Self {
        BondSet {
            law,
            faces: Vec::new(),
            springs: Vec::new(),
            face_broken: Vec::new(),
            face_released: Vec::new(),
            element_faces: Vec::new(),
            element_vertices_body: Vec::new(),
            element_in_rock: Vec::new(),
            totals: BondTotals::default(),
            retired: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Retires the faces of elements taken out of the run (e.g. a fragment discharged
    /// from a crusher): a face with a retired element is no longer evaluated, exerts no
    /// force and never breaks (its damage is frozen; it is not counted as broken). Retire
    /// a fragment whole: a face between a retired and an active element stops pulling on
    /// the active one.
    pub fn retire_elements(&mut self, elements: &[u32]) {
        self.retired.resize(self.faces.len(), false);
        for &e in elements {
            if let Some(faces) = self.element_faces.get(e as usize) {
                for &f in faces {
                    if f != NO_FACE {
                        self.retired[f as usize] = true;
                    }
                }
            }
        }
    }

    /// Bonds every shared face of every rock: [`Self::new`] then [`Self::add_rocks`].
    pub fn build(law: SpringLaw, rocks: &[BondedRock<'_>]) -> Result<Self> {
        let mut set = Self::new(law);
        set.add_rocks(rocks)?;
        Ok(set)
    }

    /// Adds rocks (e.g. when rigid rocks are converted by the breakable trigger). Global
    /// element ranges must not overlap each other or a rock already in the set; every
    /// frame must be finite with a unit quaternion (|q| within 1e-9 of 1). On error the
    /// set is unchanged.
    pub fn add_rocks(&mut self, rocks: &[BondedRock<'_>]) -> Result<()> {
        let mut n_elements = self.element_faces.len();
        let mut ranges: Vec<(usize, usize)> = Vec::with_capacity(rocks.len());
        let mut adjacencies = Vec::with_capacity(rocks.len());
        for (r, rock) in rocks.iter().enumerate() {
            rock.mesh.validate()?;
            if rock.frames.len() != rock.mesh.tets.len() {
                return Err(FractureError::InvalidInput(format!(
                    "rock {r}: {} element frames for {} tetrahedra",
                    rock.frames.len(),
                    rock.mesh.tets.len()
                )));
            }
            for (e, f) in rock.frames.iter().enumerate() {
                let ok = f.position_m.is_finite()
                    && f.orientation.is_finite()
                    && (f.orientation.length() - 1.0).abs() <= 1e-9;
                if !ok {
                    return Err(FractureError::InvalidInput(format!(
                        "rock {r}: element {e} frame is not finite or its quaternion is not unit ({f:?})"
                    )));
                }
            }
            let start = rock.first_element as usize;
            let end = start + rock.mesh.tets.len();
            if end > u32::MAX as usize {
                return Err(FractureError::InvalidInput(format!(
                    "rock {r}: element indices exceed u32"
                )));
            }
            if let Some(e) =
                (start..end.min(self.element_in_rock.len())).find(|&e| self.element_in_rock[e])
            {
                return Err(FractureError::InvalidInput(format!(
                    "rock {r}: element {e} already belongs to a bonded rock"
                )));
            }
            ranges.push((start, end));
            n_elements = n_elements.max(end);
            adjacencies.push(face_adjacency(rock.mesh)?);
        }
        let mut sorted = ranges.clone();
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[1].0 < w[0].1) {
            return Err(FractureError::InvalidInput(format!(
                "rocks overlap in the global element numbering: {:?} and {:?}",
                w[0], w[1]
            )));
        }
        let set = self;
        set.element_faces.resize(n_elements, [NO_FACE; 4]);
        set.element_vertices_body
            .resize(n_elements, [DVec3::ZERO; 4]);
        set.element_in_rock.resize(n_elements, false);
        for (rock, adjacency) in rocks.iter().zip(&adjacencies) {
            let base = rock.first_element as usize;
            let mesh = rock.mesh;
            for (t, frame) in rock.frames.iter().enumerate() {
                let inv = frame.orientation.inverse();
                let pts = mesh.tet_points(t);
                set.element_vertices_body[base + t] = pts.map(|p| inv * (dv(p) - frame.position_m));
                set.element_in_rock[base + t] = true;
            }
            for shared in &adjacency.shared {
                let [la, lb] = shared.elements.map(|e| e as usize);
                let (fa, fb) = (rock.frames[la], rock.frames[lb]);
                let (ia, ib) = (fa.orientation.inverse(), fb.orientation.inverse());
                let node = |k: usize| dv(mesh.nodes[shared.nodes[k] as usize]);
                let normal = dv(shared.normal);
                let face = FaceBond {
                    elements: [(base + la) as u32, (base + lb) as u32],
                    points_a_m: [0, 1, 2].map(|k| ia * (node(k) - fa.position_m)),
                    points_b_m: [0, 1, 2].map(|k| ib * (node(k) - fb.position_m)),
                    normal_a: ia * normal,
                    normal_b: ib * normal,
                    node_area_m2: shared.area_m2 / 3.0,
                };
                let index = set.faces.len() as u32;
                for (local, global) in [(la, base + la), (lb, base + lb)] {
                    let tet = mesh.tets[local];
                    // The slot of a face is the tet corner it does not contain.
                    let slot = (0..4)
                        .find(|&k| !shared.nodes.contains(&tet[k]))
                        .ok_or_else(|| {
                            FractureError::InvalidInput(format!(
                                "shared face {:?} does not belong to element {local}",
                                shared.nodes
                            ))
                        })?;
                    set.element_faces[global][slot] = index;
                }
                set.faces.push(face);
            }
        }
        set.springs
            .resize(set.faces.len(), [SpringState::default(); 3]);
        set.sync_released();
        set.face_broken.resize(set.faces.len(), false);
        set.face_released.resize(set.faces.len(), false);
        Ok(())
    }

    /// The law the springs follow.
    pub fn law(&self) -> &SpringLaw {
        &self.law
    }

    /// Number of global elements the set spans (the largest rock end index).
    pub fn element_count(&self) -> usize {
        self.element_faces.len()
    }

    /// The face bonds, in set-up order (per rock, faces sorted by node triple).
    pub fn faces(&self) -> &[FaceBond] {
        &self.faces
    }

    /// The three spring states of every face.
    pub fn spring_states(&self) -> &[[SpringState; 3]] {
        &self.springs
    }

    /// Whether face `f` is broken (all three springs broken).
    pub fn is_face_broken(&self, face: usize) -> bool {
        self.face_broken[face]
    }

    /// Whether face `f` was released to the contact law (module docs: *Release*).
    pub fn is_face_released(&self, face: usize) -> bool {
        match self.face_released.get(face) {
            Some(&r) => r,
            None => self.face_broken.get(face).copied().unwrap_or(false),
        }
    }

    /// Fills the release flags a checkpoint from before them lacks (as broken).
    fn sync_released(&mut self) {
        let n = self.face_released.len();
        if n < self.face_broken.len() {
            let missing: Vec<bool> = self.face_broken[n..].to_vec();
            self.face_released.extend(missing);
        }
    }

    /// Bond index of each of element `e`'s four faces (slot k: the face opposite corner
    /// k of its tetrahedron), [`NO_FACE`] where unbonded.
    pub fn element_faces(&self, element: usize) -> [u32; 4] {
        self.element_faces[element]
    }

    /// The element's four vertices in its body frame (zeros for an element of no rock).
    pub fn element_vertices_body(&self, element: usize) -> [DVec3; 4] {
        self.element_vertices_body[element]
    }

    /// The largest damage over the node springs of element `e`'s bonded faces (1 for a
    /// spring broken at onset); 0 for an element with no bonded face or out of range.
    /// For output (a crack in a VTU frame), not for the step.
    pub fn element_max_damage(&self, element: usize) -> f64 {
        let Some(faces) = self.element_faces.get(element) else {
            return 0.0;
        };
        faces
            .iter()
            .filter(|&&f| f != NO_FACE)
            .flat_map(|&f| self.springs[f as usize].iter().map(|s| s.damage))
            .fold(0.0, f64::max)
    }

    /// Whether element `e` belongs to one of the bonded rocks.
    pub fn element_in_rock(&self, element: usize) -> bool {
        self.element_in_rock.get(element).copied().unwrap_or(false)
    }

    /// Running totals since set-up.
    pub fn totals(&self) -> BondTotals {
        self.totals
    }

    /// Whether elements `a` and `b` share a face bond not released to the contact law
    /// (the contact filter: bonded pairs, and pairs across a closed crack, have no
    /// contact). At most four look-ups; false for ids out of range.
    #[inline]
    pub fn is_bonded(&self, a: u32, b: u32) -> bool {
        let Some(slots) = self.element_faces.get(a as usize) else {
            return false;
        };
        slots.iter().any(|&f| {
            f != NO_FACE && {
                let face = &self.faces[f as usize];
                (face.elements[0] == b || face.elements[1] == b)
                    && !self.is_face_released(f as usize)
            }
        })
    }

    /// The unbroken bonded pairs `(a, b)`, `a < b`, in face order.
    pub fn bonded_pairs(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.faces
            .iter()
            .zip(&self.face_broken)
            .filter(|(_, broken)| !**broken)
            .map(|(f, _)| (f.elements[0], f.elements[1]))
    }

    /// Stiffest single node spring `max(K_n, K_s) · A_i`, N/m (0 with no faces).
    pub fn max_spring_stiffness_n_m(&self) -> f64 {
        let k = self.law.max_stiffness_pa_m();
        self.faces
            .iter()
            .map(|f| k * f.node_area_m2)
            .fold(0.0, f64::max)
    }

    /// Per element, the sum of `max(K_n, K_s) · A_i` over the springs of its faces not
    /// released (a broken spring of a closed face pushes with K_n), N/m: the
    /// translational stiffness the bonds add to the element (springs in parallel), for the
    /// stable step `dt_c ≈ 0.17 sqrt(m / k)`.
    pub fn element_stiffness_n_m(&self) -> Vec<f64> {
        let k = self.law.max_stiffness_pa_m();
        let mut out = vec![0.0; self.element_faces.len()];
        for (f, (face, springs)) in self.faces.iter().zip(&self.springs).enumerate() {
            if self.is_face_retired(f) || self.is_face_released(f) {
                continue;
            }
            // Every spring of a face not released pushes (a broken one with K_n, closed).
            let kf = k * face.node_area_m2 * springs.len() as f64;
            out[face.elements[0] as usize] += kf;
            out[face.elements[1] as usize] += kf;
        }
        out
    }

    /// Whether face `f` was retired ([`Self::retire_elements`]): not evaluated.
    pub fn is_face_retired(&self, face: usize) -> bool {
        self.retired.get(face).copied().unwrap_or(false)
    }

    /// Takes the result of evaluations done elsewhere (the GPU backend runs this set's law
    /// on the device and reads the springs back at the end of an advance): the spring
    /// states, the faces that broke since (in the order they broke), and the running
    /// totals. The same bookkeeping as [`Self::accumulate`]'s, checked: a face listed as
    /// broken must have three broken springs and not be broken already, and every face
    /// whose springs all broke must be listed; a face listed as released must be broken
    /// (before or now) and not released already.
    ///
    /// # Errors
    /// [`FractureError::StateLength`] when `springs` does not have one entry per face;
    /// [`FractureError::InvalidInput`] for a broken-face list that does not match the
    /// springs. On error the set is unchanged.
    pub fn apply_evaluated_state(
        &mut self,
        springs: Vec<[SpringState; 3]>,
        newly_broken: &[u32],
        newly_released: &[u32],
        totals: BondTotals,
    ) -> Result<()> {
        if springs.len() != self.faces.len() {
            return Err(FractureError::StateLength {
                name: "springs",
                expected: self.faces.len(),
                got: springs.len(),
            });
        }
        let all_broken = |f: usize| springs[f].iter().all(|s| s.phase == SpringPhase::Broken);
        let mut listed = vec![false; self.faces.len()];
        for &f in newly_broken {
            let fi = f as usize;
            if fi >= self.faces.len() || self.face_broken[fi] || listed[fi] || !all_broken(fi) {
                return Err(FractureError::InvalidInput(format!(
                    "face {f} is listed as newly broken but is not (or is listed twice)"
                )));
            }
            listed[fi] = true;
        }
        if let Some(f) =
            (0..self.faces.len()).find(|&f| !self.face_broken[f] && !listed[f] && all_broken(f))
        {
            return Err(FractureError::InvalidInput(format!(
                "face {f} has three broken springs but is not listed as broken"
            )));
        }
        self.sync_released();
        let mut released = vec![false; self.faces.len()];
        for &f in newly_released {
            let fi = f as usize;
            if fi >= self.faces.len()
                || self.is_face_released(fi)
                || released[fi]
                || !(self.face_broken[fi] || listed[fi])
            {
                return Err(FractureError::InvalidInput(format!(
                    "face {f} is listed as newly released but is not broken, or is released \
                     already (or is listed twice)"
                )));
            }
            released[fi] = true;
        }
        for &f in newly_broken {
            self.face_broken[f as usize] = true;
        }
        for &f in newly_released {
            self.face_released[f as usize] = true;
        }
        self.springs = springs;
        self.totals = totals;
        Ok(())
    }

    /// Evaluates every spring, adds the bond forces and torques (about each element's
    /// centre of mass, world frame) to `forces_n` / `torques_n_m`, and advances the damage.
    ///
    /// All slices are indexed by global element id and must have at least
    /// [`Self::element_count`] entries.
    pub fn accumulate(
        &mut self,
        bodies: &BodyStates<'_>,
        forces_n: &mut [DVec3],
        torques_n_m: &mut [DVec3],
    ) -> Result<BondStepReport> {
        let n = self.element_faces.len();
        for (name, got) in [
            ("positions_m", bodies.positions_m.len()),
            ("orientations", bodies.orientations.len()),
            ("velocities_m_s", bodies.velocities_m_s.len()),
            (
                "angular_velocities_rad_s",
                bodies.angular_velocities_rad_s.len(),
            ),
            ("forces_n", forces_n.len()),
            ("torques_n_m", torques_n_m.len()),
        ] {
            if got < n {
                return Err(FractureError::StateLength {
                    name,
                    expected: n,
                    got,
                });
            }
        }
        let law = self.law;
        self.scratch.resize(self.faces.len(), FaceOut::default());
        self.retired.resize(self.faces.len(), false);
        self.sync_released();
        if self.faces.len() >= PARALLEL_MIN_FACES {
            self.faces
                .par_iter()
                .zip(self.springs.par_iter_mut())
                .zip(
                    self.scratch
                        .par_iter_mut()
                        .zip(self.retired.par_iter().zip(self.face_released.par_iter())),
                )
                .for_each(|((face, springs), (out, (&retired, &released)))| {
                    // Retired and released faces are not evaluated.
                    *out = if retired || released {
                        FaceOut::default()
                    } else {
                        face_response(&law, face, springs, bodies)
                    };
                });
        } else {
            for ((face, springs), (out, (&retired, &released))) in
                self.faces.iter().zip(self.springs.iter_mut()).zip(
                    self.scratch
                        .iter_mut()
                        .zip(self.retired.iter().zip(&self.face_released)),
                )
            {
                *out = if retired || released {
                    FaceOut::default()
                } else {
                    face_response(&law, face, springs, bodies)
                };
            }
        }
        let mut report = BondStepReport::default();
        for (f, (face, out)) in self.faces.iter().zip(&self.scratch).enumerate() {
            let [a, b] = face.elements.map(|e| e as usize);
            forces_n[a] += out.force_a;
            torques_n_m[a] += out.torque_a;
            forces_n[b] += out.force_b;
            torques_n_m[b] += out.torque_b;
            report.elastic_energy_j += out.energy_j;
            for (event, onset) in out.events {
                match onset {
                    OnsetMode::None => {}
                    OnsetMode::Tension => self.totals.tension_onsets += 1,
                    OnsetMode::Shear => self.totals.shear_onsets += 1,
                    OnsetMode::EnergyCap => {
                        self.totals.energy_cap_onsets += 1;
                        report.energy_cap_onsets += 1;
                    }
                }
                report.onsets += u32::from(onset != OnsetMode::None);
                report.damage_breaks += u32::from(event == SpringEvent::Broken);
            }
            if !self.face_broken[f]
                && self.springs[f]
                    .iter()
                    .all(|s| s.phase == SpringPhase::Broken)
            {
                self.face_broken[f] = true;
                report.broken_faces.push(f as u32);
            }
            let evaluated = !self.retired[f] && !self.face_released[f];
            if evaluated && self.face_broken[f] && releasable(&law, face, bodies) {
                self.face_released[f] = true;
                report.released_faces.push(f as u32);
            }
        }
        self.totals.onsets += u64::from(report.onsets);
        self.totals.damage_breaks += u64::from(report.damage_breaks);
        self.totals.broken_faces += report.broken_faces.len() as u64;
        Ok(report)
    }
}

/// The face's two normals rotated to the world, and their mean (the spring frame's n).
#[inline(always)]
fn face_normals(face: &FaceBond, qa: DQuat, qb: DQuat) -> (DVec3, DVec3, DVec3) {
    let na = qa * face.normal_a;
    let nb = qb * face.normal_b;
    // Antiparallel rotated normals (a 180° relative turn) leave no mean: keep a's.
    let n = (na + nb).try_normalize().unwrap_or(na);
    (na, nb, n)
}

/// Node `k`'s lever arms on a and b (world frame) and the relative displacement u of b's
/// material point from a's.
#[inline(always)]
fn node_offset(
    face: &FaceBond,
    k: usize,
    (qa, qb): (DQuat, DQuat),
    (ca, cb): (DVec3, DVec3),
) -> (DVec3, DVec3, DVec3) {
    let ra = qa * face.points_a_m[k];
    let rb = qb * face.points_b_m[k];
    (ra, rb, (cb + rb) - (ca + ra))
}

/// Whether a broken face is released to the contact law (module docs: *Release*): every
/// spring open, or one moved apart by half a node patch, or the face tilted past 30°;
/// always without closed cracks. Asked only of broken faces not yet released, in the
/// sequential pass of [`BondSet::accumulate`], from the same states as the evaluation.
fn releasable(law: &SpringLaw, face: &FaceBond, bodies: &BodyStates<'_>) -> bool {
    if !law.closed_cracks {
        return true;
    }
    let [a, b] = face.elements.map(|e| e as usize);
    let q = (bodies.orientations[a], bodies.orientations[b]);
    let c = (bodies.positions_m[a], bodies.positions_m[b]);
    let (na, nb, n) = face_normals(face, q.0, q.1);
    let moved2 = 0.25 * face.node_area_m2;
    let (mut open, mut moved) = (true, na.dot(nb) < RELEASE_TILT_COS);
    for k in 0..3 {
        let u = node_offset(face, k, q, c).2;
        open &= u.dot(n) >= -OPEN_TOLERANCE_M;
        moved |= u.length_squared() > moved2;
    }
    open || moved
}

/// Forces of one face on its two elements (world frame, torques about the centres).
#[inline]
fn face_response(
    law: &SpringLaw,
    face: &FaceBond,
    springs: &mut [SpringState; 3],
    bodies: &BodyStates<'_>,
) -> FaceOut {
    let [a, b] = face.elements.map(|e| e as usize);
    let q = (bodies.orientations[a], bodies.orientations[b]);
    let c = (bodies.positions_m[a], bodies.positions_m[b]);
    let (va, vb) = (bodies.velocities_m_s[a], bodies.velocities_m_s[b]);
    let (wa, wb) = (
        bodies.angular_velocities_rad_s[a],
        bodies.angular_velocities_rad_s[b],
    );
    let n = face_normals(face, q.0, q.1).2;
    let mut out = FaceOut::default();
    for (k, spring) in springs.iter_mut().enumerate() {
        let (ra, rb, u) = node_offset(face, k, q, c);
        let vrel = (vb + wb.cross(rb)) - (va + wa.cross(ra));
        let u_n = u.dot(n);
        let v_n = vrel.dot(n);
        let resp = node_spring_response(law, spring, u_n, u - n * u_n, v_n, vrel - n * v_n);
        out.events[k] = (resp.event, resp.onset);
        let force = (n * resp.t_n_pa + resp.t_s_pa) * face.node_area_m2;
        out.force_a += force;
        out.torque_a += ra.cross(force);
        out.force_b -= force;
        out.torque_b -= rb.cross(force);
        out.energy_j += resp.energy_j_m2 * face.node_area_m2;
    }
    out
}
