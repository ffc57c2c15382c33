//! Byte layouts of the device buffers: the world's state packed into the structs of
//! `step.wgsl` (WGSL storage layout: `vec4<f64>` 32 bytes, a struct's size rounded to its
//! largest alignment), and read back. The naga test (`shader_validates_and_matches_layouts`
//! in `gpu/mod.rs`) checks every size here against the shader's own layouter.

use glam::{DQuat, DVec3};
use krossa_fracture::{BondSet, OnsetMode, SpringPhase, SpringState};

use crate::World;

/// Bytes of one `Body`.
pub(super) const BODY_BYTES: usize = 10 * 32;
/// Bytes of one `Face`.
pub(super) const FACE_BYTES: usize = 288;
/// Bytes of one `SpringState` of the f64 law.
pub(super) const SPRING_BYTES: usize = 64;
/// Bytes of one `FaceOut`.
pub(super) const FACE_OUT_BYTES: usize = 160;
/// Bytes of `Params`.
pub(super) const PARAMS_BYTES: usize = 256;
/// Words of the control block.
pub(super) const CONTROL_WORDS: usize = 8;
/// `FaceOut.broke.x` of a face broken before the upload.
pub(super) const BROKE_BEFORE: u32 = u32::MAX;
/// "No step/body" in the control block.
pub(super) const NONE: u32 = u32::MAX;

/// A little-endian byte writer with WGSL's alignment.
#[derive(Default)]
pub(super) struct Bytes(pub(super) Vec<u8>);

impl Bytes {
    pub(super) fn f64(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    pub(super) fn u32(&mut self, x: u32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    pub(super) fn vec4(&mut self, v: DVec3, w: f64) {
        for x in [v.x, v.y, v.z, w] {
            self.f64(x);
        }
    }
    pub(super) fn quat(&mut self, q: DQuat) {
        for x in [q.x, q.y, q.z, q.w] {
            self.f64(x);
        }
    }
    pub(super) fn pad_to(&mut self, len: usize) {
        debug_assert!(self.0.len() <= len);
        self.0.resize(len, 0);
    }
}

/// Reads little-endian words out of a mapped buffer.
pub(super) struct Reader<'a>(pub(super) &'a [u8]);

impl Reader<'_> {
    pub(super) fn f64(&self, at: usize) -> f64 {
        let mut b = [0u8; 8];
        b.copy_from_slice(&self.0[at..at + 8]);
        f64::from_le_bytes(b)
    }
    pub(super) fn u32(&self, at: usize) -> u32 {
        let mut b = [0u8; 4];
        b.copy_from_slice(&self.0[at..at + 4]);
        u32::from_le_bytes(b)
    }
    pub(super) fn vec3(&self, at: usize) -> DVec3 {
        DVec3::new(self.f64(at), self.f64(at + 8), self.f64(at + 16))
    }
    pub(super) fn quat(&self, at: usize) -> DQuat {
        DQuat::from_xyzw(
            self.f64(at),
            self.f64(at + 8),
            self.f64(at + 16),
            self.f64(at + 24),
        )
    }
}

/// Words of the broad phase's hash table for `n` bodies (a power of two, at least 2n).
pub(super) fn grid_buckets(n: usize) -> usize {
    (2 * n).max(64).next_power_of_two()
}

/// `Params`: the bond law (a zero law without bonds), gravity, domain, dt, half skin,
/// counts, the broad phase's hash mask and cell (the CPU's: 2 r_max + skin, r_max over
/// the active bodies' bounding radii).
pub(super) fn params(world: &World, n_faces: u32) -> Vec<u8> {
    let mut w = Bytes::default();
    let law = world
        .state
        .bonds
        .as_ref()
        .map(|b| b.law().to_wgsl_f64())
        .unwrap_or([0.0; 12]);
    for x in law {
        w.f64(x);
    }
    let c = &world.config;
    w.vec4(c.gravity_m_s2, 0.0);
    w.vec4(c.domain_min_m, 0.0);
    w.vec4(c.domain_max_m, 0.0);
    w.f64(c.time_step_s);
    w.f64(0.5 * world.skin_m);
    let b = &world.state.bodies;
    w.u32(b.len() as u32);
    w.u32(n_faces);
    w.u32(grid_buckets(b.len()) as u32 - 1);
    w.u32(0);
    let r_max = (0..b.len())
        .filter(|&i| b.active[i])
        .map(|i| b.core_radius_m[i] + b.dilation_m[i])
        .fold(0.0f64, f64::max);
    w.f64(2.0 * r_max + world.skin_m);
    w.f64(c.local_damping);
    w.pad_to(PARAMS_BYTES);
    w.0
}

/// The `Body` array (state, mass and inertia, the Verlet reference).
pub(super) fn bodies(world: &World, omega: &[DVec3]) -> Vec<u8> {
    let st = &world.state;
    let b = &st.bodies;
    let mut w = Bytes(Vec::with_capacity(b.len() * BODY_BYTES));
    for (i, omega) in omega.iter().enumerate().take(b.len()) {
        w.vec4(b.position[i], b.mass_kg[i]);
        w.vec4(b.velocity[i], if b.active[i] { 1.0 } else { 0.0 });
        w.quat(b.rotation[i]);
        w.vec4(
            b.angular_momentum_body[i],
            b.core_radius_m[i] + b.dilation_m[i],
        );
        w.vec4(b.inertia_kg_m2[i], b.core_radius_m[i]);
        w.vec4(b.force[i], 0.0);
        w.vec4(b.torque[i], 0.0);
        w.vec4(*omega, 0.0);
        w.vec4(st.verlet_reference[i], 0.0);
        w.quat(st.verlet_reference_rotation[i]);
    }
    w.0
}

/// Writes the downloaded `Body` array back into the world's bodies and Verlet reference.
pub(super) fn read_bodies(world: &mut World, bytes: &[u8]) {
    let r = Reader(bytes);
    let st = &mut world.state;
    let b = &mut st.bodies;
    for i in 0..b.len() {
        let at = i * BODY_BYTES;
        b.position[i] = r.vec3(at);
        b.velocity[i] = r.vec3(at + 32);
        b.active[i] = r.f64(at + 56) != 0.0;
        b.rotation[i] = r.quat(at + 64);
        b.angular_momentum_body[i] = r.vec3(at + 96);
        b.force[i] = r.vec3(at + 160);
        b.torque[i] = r.vec3(at + 192);
        st.verlet_reference[i] = r.vec3(at + 256);
        st.verlet_reference_rotation[i] = r.quat(at + 288);
    }
}

/// The `Face` array, the springs, the initial `FaceOut` array (broken faces marked) and
/// the per-body incidence (CSR, face order).
pub(super) fn bonds(bonds: &BondSet, n_bodies: usize) -> [Vec<u8>; 4] {
    let faces = bonds.faces();
    let mut fw = Bytes(Vec::with_capacity(faces.len() * FACE_BYTES));
    let mut ow = Bytes(Vec::with_capacity(faces.len() * FACE_OUT_BYTES));
    for (f, face) in faces.iter().enumerate() {
        let start = fw.0.len();
        for p in face.points_a_m {
            fw.vec4(p, 0.0);
        }
        for p in face.points_b_m {
            fw.vec4(p, 0.0);
        }
        fw.vec4(face.normal_a, face.node_area_m2);
        fw.vec4(face.normal_b, 0.0);
        for x in [
            face.elements[0],
            face.elements[1],
            u32::from(bonds.is_face_retired(f)),
            0,
        ] {
            fw.u32(x);
        }
        fw.pad_to(start + FACE_BYTES);
        let start = ow.0.len();
        ow.pad_to(start + 128 + 16);
        ow.u32(if bonds.is_face_broken(f) {
            BROKE_BEFORE
        } else {
            0
        });
        ow.pad_to(start + FACE_OUT_BYTES);
    }
    let mut sw = Bytes(Vec::with_capacity(faces.len() * 3 * SPRING_BYTES));
    for springs in bonds.spring_states() {
        for s in springs {
            let start = sw.0.len();
            sw.u32(s.phase as u32);
            sw.pad_to(start + 8);
            for x in [
                s.damage,
                s.delta_0_m,
                s.delta_f_m,
                s.delta_max_m,
                s.traction_0_pa,
                s.g_c_j_m2,
            ] {
                sw.f64(x);
            }
            sw.u32(s.onset as u32);
            sw.pad_to(start + SPRING_BYTES);
        }
    }
    let mut counts = vec![0u32; n_bodies + 1];
    for face in faces {
        for e in face.elements {
            counts[e as usize + 1] += 1;
        }
    }
    for k in 0..n_bodies {
        counts[k + 1] += counts[k];
    }
    let mut codes = vec![0u32; counts[n_bodies] as usize];
    let mut fill: Vec<u32> = counts[..n_bodies].to_vec();
    for (f, face) in faces.iter().enumerate() {
        for (side, e) in face.elements.iter().enumerate() {
            codes[fill[*e as usize] as usize] = (f as u32) << 1 | side as u32;
            fill[*e as usize] += 1;
        }
    }
    let mut iw = Bytes::default();
    for x in counts.iter().chain(&codes) {
        iw.u32(*x);
    }
    [fw.0, sw.0, ow.0, iw.0]
}

/// The springs read back.
pub(super) fn read_springs(bytes: &[u8], n_faces: usize) -> Vec<[SpringState; 3]> {
    let r = Reader(bytes);
    (0..n_faces)
        .map(|f| {
            std::array::from_fn(|k| {
                let at = (3 * f + k) * SPRING_BYTES;
                SpringState {
                    phase: match r.u32(at) {
                        0 => SpringPhase::Intact,
                        1 => SpringPhase::Softening,
                        _ => SpringPhase::Broken,
                    },
                    damage: r.f64(at + 8),
                    delta_0_m: r.f64(at + 16),
                    delta_f_m: r.f64(at + 24),
                    delta_max_m: r.f64(at + 32),
                    traction_0_pa: r.f64(at + 40),
                    g_c_j_m2: r.f64(at + 48),
                    onset: match r.u32(at + 56) {
                        1 => OnsetMode::Tension,
                        2 => OnsetMode::Shear,
                        3 => OnsetMode::EnergyCap,
                        _ => OnsetMode::None,
                    },
                }
            })
        })
        .collect()
}

/// One face's output read back: energy of the last evaluation, event counts (tension,
/// shear and energy-cap onsets, damage breaks) since the upload, and the device step it
/// broke in (`None`: intact, or broken before the upload).
pub(super) struct FaceRecord {
    pub(super) energy_j: f64,
    pub(super) counts: [u32; 4],
    pub(super) broke_in_step: Option<u32>,
}

/// The `FaceOut` array read back.
pub(super) fn read_face_out(bytes: &[u8], n_faces: usize) -> Vec<FaceRecord> {
    let r = Reader(bytes);
    (0..n_faces)
        .map(|f| {
            let at = f * FACE_OUT_BYTES;
            let broke = r.u32(at + 144);
            FaceRecord {
                energy_j: r.f64(at + 24),
                counts: std::array::from_fn(|k| r.u32(at + 128 + 4 * k)),
                broke_in_step: (broke != 0 && broke != BROKE_BEFORE).then(|| broke - 1),
            }
        })
        .collect()
}
