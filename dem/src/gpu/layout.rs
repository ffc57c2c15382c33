//! Byte layouts of the device buffers: the world's state packed into the structs of
//! `step.wgsl` (WGSL storage layout: `vec4<f64>` 32 bytes, a struct's size rounded to its
//! largest alignment), and read back. The naga test (`shader_validates_and_matches_layouts`
//! in `gpu/mod.rs`) checks every size here against the shader's own layouter.

use glam::{DQuat, DVec3};
use krossa_contact::{HistoryEntry, PairHistory, Pose, PosedBuffer};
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
pub(super) const PARAMS_BYTES: usize = 320;
/// Words of the control block.
pub(super) const CONTROL_WORDS: usize = 16;
/// Bytes of one pair of the pair list (`vec4<u32>`: i, j, history length, 0).
pub(super) const PAIR_BYTES: usize = 16;
/// Bytes of one `PairOut`.
pub(super) const PAIR_OUT_BYTES: usize = 96;
/// Bytes of one `Hist`.
pub(super) const HIST_BYTES: usize = 32;
/// `MAX_CONTACTS` of `contact.wgsl`: history slots per pair.
pub(super) const MAX_CONTACTS: usize = 16;
/// `MAX_VERTICES` of `contact.wgsl`: vertices of a core the device narrow phase takes.
pub(super) const MAX_VERTICES: usize = 64;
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
pub(super) fn params(world: &World, n_faces: u32, excluded_at: u32) -> Vec<u8> {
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
    for x in world.body_law().to_wgsl_f64() {
        w.f64(x);
    }
    w.u32(world.state.excluded.len() as u32);
    w.u32(excluded_at);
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
        w.vec4(st.verlet_reference[i], b.dilation_m[i]);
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

/// The cores for the device narrow phase: `topo` (per body its shape header and posed
/// base, then per shape the header `nv, nf, ne, ns, faces_at, sides_at, edges_at,
/// geo_at`, its faces (first side, count), sides (face across, edge) and edges
/// (v0, v1, f0 | f1 << 16, flip), then the excluded pairs), `geo` (per shape its
/// body-frame vertices, face normals with the offsets in w, side cosines, edge
/// (1/length, cos)), the posed cores' length in vec4s, and where the excluded pairs
/// start in `topo`. The topology is the CPU's own (`PosedCore` of the shape), so the
/// device walks the faces, sides and edges in the CPU's order.
pub(super) struct Cores {
    pub(super) topo: Vec<u8>,
    pub(super) geo: Vec<u8>,
    pub(super) posed_vec4s: usize,
    pub(super) excluded_at: u32,
}

/// The [`Cores`] of `world`'s bodies, or the first shape the device cannot take.
pub(super) fn cores(world: &World) -> Result<Cores, String> {
    let b = &world.state.bodies;
    let mut topo: Vec<u32> = vec![0; 2 * b.len()];
    let mut geo = Bytes::default();
    let mut header_of = Vec::with_capacity(b.shapes.len());
    let mut sizes = Vec::with_capacity(b.shapes.len());
    let mut buffer = PosedBuffer::default();
    let identity = Pose {
        position: DVec3::ZERO,
        rotation: DQuat::IDENTITY,
    };
    for (k, shape) in b.shapes.iter().enumerate() {
        let core = buffer.pose(shape, &identity);
        let (nv, nf, ne, ns) = (
            core.vertices.len(),
            core.faces.len(),
            core.edges.len(),
            core.sides.len(),
        );
        if nv > MAX_VERTICES || nf >= 1 << 16 {
            return Err(format!(
                "core {k} has {nv} vertices and {nf} faces; the device narrow phase takes at                  most {MAX_VERTICES} vertices"
            ));
        }
        let h = topo.len() as u32;
        let geo_at = (geo.0.len() / 32) as u32;
        let faces_at = h + 8;
        let sides_at = faces_at + 2 * nf as u32;
        let edges_at = sides_at + 2 * ns as u32;
        topo.extend([
            nv as u32, nf as u32, ne as u32, ns as u32, faces_at, sides_at, edges_at, geo_at,
        ]);
        topo.extend(
            core.faces
                .iter()
                .flat_map(|f| [u32::from(f[0]), u32::from(f[1])]),
        );
        topo.extend(
            core.sides
                .iter()
                .flat_map(|s| [u32::from(s.across), u32::from(s.edge)]),
        );
        topo.extend(core.edges.iter().flat_map(|e| {
            [
                u32::from(e.v[0]),
                u32::from(e.v[1]),
                u32::from(e.faces[0]) | u32::from(e.faces[1]) << 16,
                u32::from(e.flip),
            ]
        }));
        for v in shape.vertices() {
            geo.vec4(*v, 0.0);
        }
        for f in shape.faces() {
            geo.vec4(f.normal, f.offset);
        }
        for s in core.sides {
            geo.vec4(DVec3::new(s.cos, 0.0, 0.0), 0.0);
        }
        for e in core.edges {
            geo.vec4(DVec3::new(e.inv_len, e.cos, 0.0), 0.0);
        }
        header_of.push(h);
        sizes.push(nv + nf);
    }
    let mut posed = 0usize;
    for i in 0..b.len() {
        let s = b.shape[i] as usize;
        topo[2 * i] = header_of[s];
        topo[2 * i + 1] = posed as u32;
        posed += sizes[s];
    }
    let excluded_at = topo.len() as u32;
    topo.extend(world.state.excluded.iter().flatten());
    let mut t = Bytes::default();
    for x in topo {
        t.u32(x);
    }
    Ok(Cores {
        topo: t.0,
        geo: geo.0,
        posed_vec4s: posed,
        excluded_at,
    })
}

/// The world's pair list and histories as the `pairs` and `hist` arrays of capacity
/// `cap` pairs, or the first pair whose history the device cannot hold.
pub(super) fn pair_list(
    pairs: &PairHistory<[u32; 2]>,
    cap: usize,
) -> Result<(Vec<u8>, Vec<u8>), String> {
    let mut pw = Bytes(Vec::with_capacity(cap * PAIR_BYTES));
    let mut hw = Bytes(vec![0; cap * MAX_CONTACTS * HIST_BYTES]);
    for (p, &[i, j]) in pairs.pairs.iter().enumerate() {
        let h = pairs.history(p);
        if h.len() > MAX_CONTACTS {
            return Err(format!(
                "pair ({i}, {j}) has {} feature contacts; the device keeps at most                  {MAX_CONTACTS} per pair",
                h.len()
            ));
        }
        for x in [i, j, h.len() as u32, 0] {
            pw.u32(x);
        }
        for (k, e) in h.iter().enumerate() {
            let mut w = Bytes::default();
            w.vec4(e.tangential, 0.0);
            w.0.truncate(24);
            w.u32(e.key as u32);
            w.u32((e.key >> 32) as u32);
            let at = (p * MAX_CONTACTS + k) * HIST_BYTES;
            hw.0[at..at + HIST_BYTES].copy_from_slice(&w.0);
        }
    }
    pw.pad_to(cap * PAIR_BYTES);
    Ok((pw.0, hw.0))
}

/// The pair list and histories read back (`n` pairs).
pub(super) fn read_pairs(pairs: &[u8], hist: &[u8], n: usize) -> PairHistory<[u32; 2]> {
    let (rp, rh) = (Reader(pairs), Reader(hist));
    let mut out = PairHistory {
        pairs: Vec::with_capacity(n),
        ranges: Vec::with_capacity(n),
        entries: Vec::new(),
    };
    for p in 0..n {
        let at = p * PAIR_BYTES;
        out.pairs.push([rp.u32(at), rp.u32(at + 4)]);
        let len = rp.u32(at + 8);
        out.ranges.push([out.entries.len() as u32, len]);
        for k in 0..len as usize {
            let at = (p * MAX_CONTACTS + k) * HIST_BYTES;
            out.entries.push(HistoryEntry {
                key: u64::from(rh.u32(at + 24)) | u64::from(rh.u32(at + 28)) << 32,
                tangential: rh.vec3(at),
            });
        }
    }
    out
}

/// Words of the rebuild's and the gather's scratch for `n` bodies and `cap` pairs (the
/// regions of `contact.wgsl`).
pub(super) fn scratch_words(n: usize, cap: usize) -> usize {
    4 * n + 4 + 4 * cap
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
