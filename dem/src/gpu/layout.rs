//! Byte layouts of the device buffers: the world's state packed into the structs of
//! `step.wgsl` (WGSL storage layout: `vec4<f64>` 32 bytes, a struct's size rounded to its
//! largest alignment), and read back. The naga test (`shader_validates_and_matches_layouts`
//! in `gpu/mod.rs`) checks every size here against the shader's own layouter.

use glam::{DMat3, DQuat, DVec3};
use krossa_contact::{HistoryEntry, PairHistory, Pose, PosedBuffer, PosedWall, max_displacement};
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
pub(super) const PARAMS_BYTES: usize = 384;
/// Words of the control block.
pub(super) const CONTROL_WORDS: usize = 20;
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
/// the active bodies' bounding radii), the body and wall contact laws, the wall count and
/// the wall table's stride (vec4s per step).
pub(super) fn params(
    world: &World,
    n_faces: u32,
    excluded_at: u32,
    table_stride: usize,
) -> Vec<u8> {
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
    for x in world.wall_law.to_wgsl_f64() {
        w.f64(x);
    }
    w.u32(world.walls.len() as u32);
    w.u32(table_stride as u32);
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
        ow.u32(u32::from(bonds.is_face_released(f)));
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
        write_hist(&mut hw, p, h);
    }
    pw.pad_to(cap * PAIR_BYTES);
    Ok((pw.0, hw.0))
}

/// Writes the histories `h` of pair slot `p` into the `hist` array `hw`.
fn write_hist(hw: &mut Bytes, p: usize, h: &[HistoryEntry]) {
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

/// Appends the `len` histories of pair slot `p` of the `hist` array read back.
fn read_hist(rh: &Reader<'_>, p: usize, len: usize, out: &mut Vec<HistoryEntry>) {
    for k in 0..len {
        let at = (p * MAX_CONTACTS + k) * HIST_BYTES;
        out.push(HistoryEntry {
            key: u64::from(rh.u32(at + 24)) | u64::from(rh.u32(at + 28)) << 32,
            tangential: rh.vec3(at),
        });
    }
}

/// How many of the `n` pairs read back carry a separating-plane witness (`pairs[p].w`,
/// `contact.wgsl`'s `witness_separates`).
pub(super) fn witnessed_pairs(pairs: &[u8], n: usize) -> usize {
    let rp = Reader(pairs);
    (0..n).filter(|p| rp.u32(p * PAIR_BYTES + 12) != 0).count()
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
        read_hist(&rh, p, len as usize, &mut out.entries);
    }
    out
}

/// Words of the rebuild's and the gather's scratch for `n` bodies and `cap` pairs (the
/// regions of `contact.wgsl`), then of `wall.wgsl`'s: the wall rebuild's two per-body
/// counts, and for `n_tris` wall triangles and `tri_cap` candidate triangles the triangle
/// references (per triangle its first and a cursor, up to 4 per candidate triangle).
pub(super) fn scratch_words(n: usize, cap: usize, n_tris: usize, tri_cap: usize) -> usize {
    6 * n + 6 + 4 * cap + 2 * n_tris + 1 + 4 * tri_cap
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
    /// Released to the contact law (`FaceOut.broke.y`), before or during the advance.
    pub(super) released: bool,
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
                released: r.u32(at + 148) != 0,
            }
        })
        .collect()
}

/// `WOUT_STRIDE` of `wall.wgsl`: vec4s of `wout` per wall pair.
pub(super) const WOUT_VEC4S: usize = 35;
/// Words of a wall's header in `wall_topo`.
const WALL_HEADER_WORDS: usize = 16;
/// f64 words per wall (load, sample sums) at the start of `wacc`.
const WALL_ACC_WORDS: usize = 12;
/// f64 words per triangle in `wacc` (force sum, normal-force sum, wear work).
const TRIANGLE_ACC_WORDS: usize = 5;

/// The walls for the device: `wall_topo` (per wall its header, triangles, triangle
/// edges, edges and vertex feature flags, the CPU's own [`krossa_contact::WallMesh`]
/// arrays), the wall table's stride (vec4s per step) and the f64 words of `wacc`.
pub(super) struct Walls {
    pub(super) topo: Vec<u8>,
    pub(super) stride: usize,
    pub(super) acc_words: usize,
}

/// The [`Walls`] of `world`.
pub(super) fn walls(world: &World) -> Walls {
    let nw = world.walls.len();
    let mut topo: Vec<u32> = vec![0; WALL_HEADER_WORDS * nw];
    let (mut table_at, mut acc_at) = (1usize, WALL_ACC_WORDS * nw);
    for (w, wall) in world.walls.iter().enumerate() {
        let m = &wall.mesh;
        let (nv, nt, ne) = (m.vertices().len(), m.triangles().len(), m.edges().len());
        let tris_at = topo.len();
        let tri_edges_at = tris_at + 3 * nt;
        let edges_at = tri_edges_at + 3 * nt;
        let vfeat_at = edges_at + 4 * ne;
        let grid_at = vfeat_at + nv;
        let grid = (nt >= GRID_MIN_TRIANGLES).then(|| triangle_grid(m));
        let header = [
            nv,
            nt,
            ne,
            tris_at,
            tri_edges_at,
            edges_at,
            vfeat_at,
            table_at,
            acc_at,
            if grid.is_some() { grid_at } else { 0 },
        ];
        for (k, x) in header.into_iter().enumerate() {
            topo[WALL_HEADER_WORDS * w + k] = x as u32;
        }
        topo.extend(m.triangles().iter().flatten());
        topo.extend(m.triangle_edges().iter().flatten());
        topo.extend(
            m.edges()
                .iter()
                .flat_map(|e| [e.v[0], e.v[1], e.triangles[0], u32::from(e.feature)]),
        );
        topo.extend(m.vertex_feature().iter().map(|&f| u32::from(f)));
        if let Some(g) = grid {
            topo.extend(g);
        }
        table_at += WALL_TABLE_FIXED + nv + 2 * nt + 2 * ne;
        acc_at += TRIANGLE_ACC_WORDS * nt;
    }
    let mut t = Bytes::default();
    for x in topo {
        t.u32(x);
    }
    Walls {
        topo: t.0,
        stride: table_at,
        acc_words: acc_at,
    }
}

/// vec4s of a wall's table entry besides its vertices, triangles and edges: its reference
/// point's motion (3) and its placement (3: the rotation's columns, w the translation).
const WALL_TABLE_FIXED: usize = 6;
/// Triangles from which a wall gets a triangle grid (fewer: every triangle is tested).
pub(super) const GRID_MIN_TRIANGLES: usize = 64;
/// Cells of a triangle grid per axis, at most (the cell coordinates pack in 10 bits).
const GRID_MAX_DIM: usize = 1023;

/// The rest-frame triangle grid of a wall mesh for `wall.wgsl`'s candidate search, as
/// words of `wall_topo`: the origin and the cell side (f32 bits: the host bins and the
/// device queries with the same f32 values, held exactly in f64), the cells per axis,
/// per cell the start of its triangles (cells + 1), the triangles cell by cell
/// (ascending in each), and per triangle its first cell (x | y << 10 | z << 20).
///
/// Cells of side h = the mean of the triangles' largest bounding-box extents, grown by
/// 1.25 while the grid has more than 8 cells per triangle (+ 64) or more than
/// `GRID_MAX_DIM` per axis; each triangle is binned into every cell of its rest-frame
/// bounding box (cell coordinates clamped to the grid). The motions are rigid (x =
/// translation + R x₀), so a body's centre taken into the rest frame finds every triangle
/// within reach in the cells of its reach box; the exact tests (in the world frame, as
/// the CPU's) then decide, so the grid changes no result.
fn triangle_grid(m: &krossa_contact::WallMesh) -> Vec<u32> {
    let v = m.vertices();
    let tris = m.triangles();
    let boxes: Vec<(DVec3, DVec3)> = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| v[i as usize]);
            (a.min(b).min(c), a.max(b).max(c))
        })
        .collect();
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for p in v {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let origin = lo.as_vec3().as_dvec3();
    let extent = (hi - origin).max(DVec3::ZERO);
    let mean = boxes
        .iter()
        .map(|(a, b)| (*b - *a).max_element())
        .sum::<f64>()
        / boxes.len() as f64;
    let cap = (8 * tris.len() + 64) as f64;
    let mut h = f64::from(mean.max(1e-6 * extent.max_element()).max(1e-9) as f32);
    let dims_of = |h: f64| (extent / h).floor() + DVec3::ONE;
    while dims_of(h).element_product() > cap || dims_of(h).max_element() > GRID_MAX_DIM as f64 {
        h = f64::from((1.25 * h) as f32);
    }
    let d = dims_of(h);
    let dims = [d.x as i64, d.y as i64, d.z as i64];
    let cell_of = |p: DVec3| -> [i64; 3] {
        let q = ((p - origin) / h).floor();
        [q.x, q.y, q.z].map(|c| (c as i64).max(0))
    };
    let clamp = |c: [i64; 3]| std::array::from_fn::<i64, 3, _>(|k| c[k].min(dims[k] - 1));
    let index = |c: [i64; 3]| ((c[2] * dims[1] + c[1]) * dims[0] + c[0]) as usize;
    let n_cells = (dims[0] * dims[1] * dims[2]) as usize;
    let mut binned: Vec<(u32, u32)> = Vec::new();
    let mut first = Vec::with_capacity(tris.len());
    for (t, (a, b)) in boxes.iter().enumerate() {
        let (c0, c1) = (clamp(cell_of(*a)), clamp(cell_of(*b)));
        first.push((c0[0] | c0[1] << 10 | c0[2] << 20) as u32);
        for z in c0[2]..=c1[2] {
            for y in c0[1]..=c1[1] {
                for x in c0[0]..=c1[0] {
                    binned.push((index([x, y, z]) as u32, t as u32));
                }
            }
        }
    }
    binned.sort_unstable();
    let mut out = vec![
        (origin.x as f32).to_bits(),
        (origin.y as f32).to_bits(),
        (origin.z as f32).to_bits(),
        (h as f32).to_bits(),
        dims[0] as u32,
        dims[1] as u32,
        dims[2] as u32,
    ];
    let mut starts = vec![0u32; n_cells + 1];
    for &(c, _) in &binned {
        starts[c as usize + 1] += 1;
    }
    for c in 0..n_cells {
        starts[c + 1] += starts[c];
    }
    out.extend(starts);
    out.extend(binned.iter().map(|&(_, t)| t));
    out.extend(first);
    out
}

/// Appends the wall table's entry for a step at time `t` to `out`: every wall posed by the
/// CPU's code into `posed`, the largest wall-vertex displacement from `reference` (the
/// wall term of `moved_since_rebuild`), then per wall its reference point's position
/// (w: the wall's dilation), velocity and angular velocity, its posed vertices, triangle
/// normals, triangle bounding spheres (`triangle_pairs`' centroid and radius), edge
/// into-vectors and its placement (the rotation's columns, w the translation's
/// components: x = translation + R x₀, for the triangle grid's rest-frame query).
pub(super) fn wall_table_step(
    world: &World,
    t: f64,
    reference: &[Vec<DVec3>],
    posed: &mut [PosedWall],
    out: &mut Bytes,
) {
    // The largest displacement goes first; it is known once every wall is posed.
    let moved_at = out.0.len();
    out.vec4(DVec3::ZERO, 0.0);
    let mut moved = 0.0f64;
    for (w, (wall, p)) in world.walls.iter().zip(posed.iter_mut()).enumerate() {
        // One placement per wall and step: the pose (`Wall::pose_at`), the reference
        // point's motion and the grid's frame.
        let pl = wall.placement(t);
        wall.mesh.pose_into(pl.rotation, pl.translation, p);
        if let Some(r) = reference.get(w) {
            moved = moved.max(max_displacement(r, &p.vertices));
        }
        let motion = pl.motion;
        out.vec4(motion.position, wall.dilation_radius_m);
        out.vec4(motion.velocity, 0.0);
        out.vec4(motion.angular_velocity, 0.0);
        for v in &p.vertices {
            out.vec4(*v, 0.0);
        }
        for n in &p.normals {
            out.vec4(*n, 0.0);
        }
        for tri in wall.mesh.triangles() {
            let [a, b, c] = tri.map(|i| p.vertices[i as usize]);
            let m = (a + b + c) / 3.0;
            let r = (a - m).length().max((b - m).length()).max((c - m).length());
            out.vec4(m, r);
        }
        for into in &p.edge_into {
            out.vec4(into[0], 0.0);
            out.vec4(into[1], 0.0);
        }
        // The placement, for the triangle grid's rest-frame query.
        let r = DMat3::from_quat(pl.rotation);
        for k in 0..3 {
            out.vec4(r.col(k), pl.translation[k]);
        }
    }
    out.0[moved_at..moved_at + 8].copy_from_slice(&moved.to_le_bytes());
}

/// The world's wall-pair list, histories and candidate triangles as the `wpairs`,
/// `whist` and `wtris` arrays of capacities `cap` pairs and `tri_cap` triangles, or the
/// first pair the device cannot hold.
pub(super) fn wall_pair_list(
    world: &World,
    cap: usize,
    tri_cap: usize,
) -> Result<[Vec<u8>; 3], String> {
    let st = &world.state;
    let wp = &st.wall_pairs;
    let mut pw = Bytes(Vec::with_capacity(cap * PAIR_BYTES));
    let mut hw = Bytes(vec![0; cap * MAX_CONTACTS * HIST_BYTES]);
    for (p, &[i, w]) in wp.pairs.iter().enumerate() {
        let h = wp.history(p);
        let [start, len] = st.wall_pair_triangle_ranges[p];
        if h.len() > MAX_CONTACTS || len >= 1 << 24 {
            return Err(format!(
                "wall pair (body {i}, wall {w}) has {} contacts and {len} candidate \
                 triangles; the device keeps at most {MAX_CONTACTS} contacts per pair",
                h.len()
            ));
        }
        for x in [i, w, h.len() as u32 | len << 8, start] {
            pw.u32(x);
        }
        write_hist(&mut hw, p, h);
    }
    pw.pad_to(cap * PAIR_BYTES);
    let mut tw = Bytes::default();
    for &t in &st.wall_pair_triangles {
        tw.u32(t);
    }
    tw.pad_to(4 * tri_cap);
    Ok([pw.0, hw.0, tw.0])
}

/// The wall-pair list (`n` pairs), its histories and candidate triangles read back
/// into the world.
pub(super) fn read_wall_pairs(world: &mut World, bytes: [&[u8]; 3], n: usize) {
    let (rp, rh, rt) = (Reader(bytes[0]), Reader(bytes[1]), Reader(bytes[2]));
    let st = &mut world.state;
    let mut out = PairHistory {
        pairs: Vec::with_capacity(n),
        ranges: Vec::with_capacity(n),
        entries: Vec::new(),
    };
    let mut ranges = Vec::with_capacity(n);
    let mut tris = Vec::new();
    for p in 0..n {
        let at = p * PAIR_BYTES;
        out.pairs.push([rp.u32(at), rp.u32(at + 4)]);
        let (word, start) = (rp.u32(at + 8), rp.u32(at + 12));
        let (len, n_tris) = (word & 0xff, word >> 8);
        out.ranges.push([out.entries.len() as u32, len]);
        read_hist(&rh, p, len as usize, &mut out.entries);
        ranges.push([tris.len() as u32, n_tris]);
        tris.extend((start..start + n_tris).map(|k| rt.u32(4 * k as usize)));
    }
    st.wall_pairs = out;
    st.wall_pair_triangle_ranges = ranges;
    st.wall_pair_triangles = tris;
}

/// `wacc` from the world: per wall its last load and sample sums, then per wall and
/// triangle the force sum, normal-force sum and wear work.
pub(super) fn wall_acc(world: &World) -> Vec<u8> {
    let st = &world.state;
    let mut w = Bytes::default();
    for (load, sum) in st.wall_loads.iter().zip(&st.wall_sample_sum) {
        for v in [load.force_n, load.moment_nm, sum.force_n, sum.moment_nm] {
            for x in v.to_array() {
                w.f64(x);
            }
        }
    }
    for (forces, wear) in st.triangle_force_sum.iter().zip(&st.wall_wear) {
        for (t, f) in forces.iter().enumerate() {
            for x in [f.x, f.y, f.z, wear.normal_force_sum_n[t], wear.work_j[t]] {
                w.f64(x);
            }
        }
    }
    w.0
}

/// `wacc` read back into the world (the inverse of [`wall_acc`]).
pub(super) fn read_wall_acc(world: &mut World, bytes: &[u8]) {
    let r = Reader(bytes);
    let st = &mut world.state;
    let mut at = 0usize;
    let mut next = |len: usize| {
        at += len;
        at - len
    };
    for (load, sum) in st.wall_loads.iter_mut().zip(st.wall_sample_sum.iter_mut()) {
        load.force_n = r.vec3(next(24));
        load.moment_nm = r.vec3(next(24));
        sum.force_n = r.vec3(next(24));
        sum.moment_nm = r.vec3(next(24));
    }
    for (forces, wear) in st
        .triangle_force_sum
        .iter_mut()
        .zip(st.wall_wear.iter_mut())
    {
        for (t, f) in forces.iter_mut().enumerate() {
            *f = r.vec3(next(24));
            wear.normal_force_sum_n[t] = r.f64(next(8));
            wear.work_j[t] = r.f64(next(8));
        }
    }
}
