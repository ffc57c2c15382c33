// The GPU step in f64: the WGSL twin of `cpu/step.rs` and `integrate.rs` (half kick,
// drift, the DLM free rotation, NaN/domain guard, Verlet check) and of the bond part of
// `cpu/forces.rs` (one invocation per face bond; then a per-body gather in face order).
// Prepended at build time: `krossa_fracture::law_wgsl_f64()` (the node-spring law).
// Layouts: `gpu/layout.rs` packs every struct below; the naga test checks the sizes.

struct Params {
    law: SpringLaw,         // the bond law (12 f64)
    gravity: vec4<f64>,     // m/s^2 (xyz)
    domain_min: vec4<f64>,  // m (xyz)
    domain_max: vec4<f64>,  // m (xyz)
    dt: f64,                // s
    half_skin: f64,         // m
    n_bodies: u32,
    n_faces: u32,
    grid_mask: u32,         // cell hash table size - 1 (a power of two minus one)
    _pad0: u32,
    cell_size: f64,         // 2 r_max + skin (m), the CPU's `sphere_pairs` cell
    local_damping: f64,     // Cundall's alpha (0: off)
    contact: ContactLaw,    // the body-body contact law (`contact.wgsl`)
    n_excluded: u32,        // excluded pairs (sorted, in `topo` from excluded_at)
    excluded_at: u32,
    wall: ContactLaw,       // the body-wall contact law (`wall.wgsl`)
    n_walls: u32,
    table_stride: u32,      // vec4s per step of the wall table (`wall.wgsl`)
}

struct Body {
    x: vec4<f64>,           // position (m), w: mass (kg)
    v: vec4<f64>,           // velocity (m/s), w: 1 active, 0 not
    q: vec4<f64>,           // orientation (body -> world), xyzw
    l: vec4<f64>,           // body-frame angular momentum (kg m^2/s), w: bounding radius (m)
    inertia: vec4<f64>,     // principal inertia (kg m^2), w: core radius (m)
    f: vec4<f64>,           // force of the last evaluation (N)
    t: vec4<f64>,           // torque of the last evaluation (N m)
    w: vec4<f64>,           // world angular velocity (rad/s)
    xr: vec4<f64>,          // position at the last rebuild (m), w: dilation radius (m)
    qr: vec4<f64>,          // orientation at the last rebuild
}

struct Face {
    pa: array<vec4<f64>, 3>, // material points in a's body frame (m)
    pb: array<vec4<f64>, 3>, // the same points in b's body frame (m)
    na: vec4<f64>,           // normal a -> b in a's frame, w: node area A_i (m^2)
    nb: vec4<f64>,           // normal a -> b in b's frame
    ab: vec4<u32>,           // elements a, b; retired (1) or not (0); unused
}

struct FaceOut {
    fa: vec4<f64>,          // force on a (N), w: elastic energy (J)
    ta: vec4<f64>,          // torque on a about its centre (N m)
    fb: vec4<f64>,          // force on b (N)
    tb: vec4<f64>,          // torque on b (N m)
    counts: vec4<u32>,      // onsets by tension, shear, energy cap; damage breaks
    broke: vec4<u32>,       // x: 0 intact, k + 1 broke in device step k, BROKE_BEFORE; y: released
}

const BROKE_BEFORE: u32 = 0xffffffffu;
const NONE: u32 = 0xffffffffu;

// control words
const C_STEP: u32 = 0u;         // device steps completed since the upload
const C_LATCH_STEP: u32 = 1u;   // first device step that needs the CPU (NONE: none)
const C_LATCH_WHY: u32 = 2u;    // WHY_* bits of that step
const C_PENDING: u32 = 3u;      // a face broke: the next step must rebuild
const C_BAD_BODY: u32 = 4u;     // first body with a non-finite state
const C_HALTED: u32 = 5u;       // the latched step is over: later steps do nothing
const C_LEFT: u32 = 6u;         // bodies deactivated for leaving the domain
const C_CANDIDATES: u32 = 7u;   // sphere pairs the device broad phase found
const C_NPAIRS: u32 = 8u;       // body pairs in the candidate list
const C_CAP: u32 = 9u;          // pair capacity of the buffers
const C_PENETRATIONS: u32 = 10u; // contacts with interpenetrating cores, since the upload
const C_OVERFLOW_PAIR: u32 = 11u; // first pair with more than MAX_CONTACTS contacts

const WHY_REBUILD: u32 = 1u;    // a core point may have moved more than half the skin
const WHY_DOMAIN: u32 = 2u;     // a body left the domain (deactivated; a rebuild follows)
const WHY_NONFINITE: u32 = 4u;  // a body's state is not finite
const WHY_PENDING: u32 = 8u;    // a face broke in the step before
const WHY_AMBIGUOUS: u32 = 16u; // the Verlet check within round-off of half the skin
const WHY_OVERFLOW: u32 = 32u;  // a pair has more feature contacts than the device keeps

// The flat index of an invocation of a 64-wide kernel dispatched as rows of workgroups
// (`gpu/mod.rs`'s `dispatch`: more than 65,535 workgroups go in rows of 65,535).
fn flat(g: vec3<u32>, n: vec3<u32>) -> u32 {
    return g.x + g.y * n.x * 64u;
}

@group(0) @binding(0) var<storage, read> params: Params;
@group(0) @binding(1) var<storage, read_write> bodies: array<Body>;
@group(0) @binding(2) var<storage, read> faces: array<Face>;
@group(0) @binding(3) var<storage, read_write> springs: array<SpringState>;
@group(0) @binding(4) var<storage, read_write> face_out: array<FaceOut>;
// Per body, its faces in face order (CSR): words 0..=n the starts (offset by n + 1),
// then `face << 1 | side` (side 0: the body is the face's a).
@group(0) @binding(5) var<storage, read> incidence: array<u32>;
@group(0) @binding(6) var<storage, read_write> control: array<atomic<u32>, 20>;
// The broad phase's cell lists: words 0..=grid_mask the heads of the hash buckets, then
// one `next` word per body (NONE ends a list).
@group(0) @binding(7) var<storage, read_write> grid: array<atomic<u32>>;
// Contacts (`contact.wgsl`): per body (shape header, posed base), the shapes' topology,
// the excluded pairs; the shapes' body-frame geometry; the posed cores; the pair list
// (i, j, history length, 0) and the one before the last rebuild; per-pair forces; the
// histories (MAX_CONTACTS slots per pair) and the ones before the last rebuild; the
// rebuild's and the gather's scratch.
@group(0) @binding(8) var<storage, read> topo: array<u32>;
@group(0) @binding(9) var<storage, read> geo: array<vec4<f64>>;
@group(0) @binding(10) var<storage, read_write> posed: array<vec4<f64>>;
@group(0) @binding(11) var<storage, read_write> pairs: array<vec4<u32>>;
@group(0) @binding(12) var<storage, read> pairs_prev: array<vec4<u32>>;
@group(0) @binding(13) var<storage, read_write> pair_out: array<PairOut>;
@group(0) @binding(14) var<storage, read_write> hist: array<Hist>;
@group(0) @binding(15) var<storage, read> hist_prev: array<Hist>;
@group(0) @binding(16) var<storage, read_write> scratch: array<atomic<u32>>;

// ---- quaternions and the integrator (glam's formulas, `integrate.rs` line for line) ----

fn qrot(q: vec4<f64>, v: vec3<f64>) -> vec3<f64> {
    let w = q.w;
    let b = q.xyz;
    let b2 = dot(b, b);
    return v * (w * w - b2) + b * (dot(v, b) * 2.0) + cross(b, v) * (w * 2.0);
}

fn qconj(q: vec4<f64>) -> vec4<f64> {
    return vec4<f64>(-q.xyz, q.w);
}

fn qmul(a: vec4<f64>, b: vec4<f64>) -> vec4<f64> {
    return vec4<f64>(
        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
    );
}

// (sin x, cos x): the Taylor series of `sin_cos_small` below |x| = 1e-3; above, the
// argument is halved into that range and doubled back (SPIR-V has no 64-bit sin/cos).
fn sin_cos_taylor(x: f64) -> vec2<f64> {
    let x2 = x * x;
    return vec2<f64>(
        x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0)),
        1.0 - 0.5 * x2 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0)),
    );
}

fn sin_cos_small(x: f64) -> vec2<f64> {
    if (abs(x) < 1e-3) {
        return sin_cos_taylor(x);
    }
    var y = x;
    var halvings = 0u;
    while (abs(y) >= 1e-3 && halvings < 64u) {
        y = 0.5 * y;
        halvings += 1u;
    }
    var sc = sin_cos_taylor(y);
    for (var k = 0u; k < halvings; k += 1u) {
        sc = vec2<f64>(2.0 * sc.x * sc.y, sc.y * sc.y - sc.x * sc.x);
    }
    return sc;
}

struct Rot {
    q: vec4<f64>,
    l: vec3<f64>,
}

fn rotate_about_axis(r: Rot, k: u32, inertia: vec3<f64>, h: f64) -> Rot {
    var l = r.l;
    let q = r.q;
    let phi = l[k] / inertia[k] * h;
    let shc = sin_cos_small(0.5 * phi);
    let sh = shc.x;
    let ch = shc.y;
    let s = 2.0 * sh * ch;
    let c = 1.0 - 2.0 * sh * sh;
    let i = (k + 1u) % 3u;
    let j = (k + 2u) % 3u;
    let li = l[i];
    let lj = l[j];
    l[i] = c * li + s * lj;
    l[j] = -s * li + c * lj;
    let v = q.xyz;
    var out = vec3<f64>(0.0);
    out[k] = q.w * sh + v[k] * ch;
    out[i] = v[i] * ch + v[j] * sh;
    out[j] = v[j] * ch - v[i] * sh;
    return Rot(vec4<f64>(out, q.w * ch - v[k] * sh), l);
}

fn free_rotation(q: vec4<f64>, l: vec3<f64>, inertia: vec3<f64>, dt: f64) -> Rot {
    var r = Rot(q, l);
    r = rotate_about_axis(r, 0u, inertia, 0.5 * dt);
    r = rotate_about_axis(r, 1u, inertia, 0.5 * dt);
    r = rotate_about_axis(r, 2u, inertia, dt);
    r = rotate_about_axis(r, 1u, inertia, 0.5 * dt);
    r = rotate_about_axis(r, 0u, inertia, 0.5 * dt);
    r.q = r.q * (1.0 / sqrt(dot(r.q, r.q)));
    return r;
}

fn angular_velocity(q: vec4<f64>, l: vec3<f64>, inertia: vec3<f64>) -> vec3<f64> {
    return qrot(q, l / inertia);
}

// acos(c) for c in [0, 1], f64: an f32 seed refined by Newton on cos a = c with the f64
// sin/cos above (the f32 seed is within 1e-3 rad; three steps reach round-off). Near
// c = 1 acos is ill-conditioned in any precision; the Verlet check only needs it where
// the cheap bound passed a quarter skin.
fn half_angle(c_in: f64) -> f64 {
    let c = clamp(c_in, 0.0, 1.0);
    var a = f64(acos(f32(c)));
    for (var k = 0u; k < 3u; k += 1u) {
        let sc = sin_cos_small(a);
        if (sc.x <= 0.0) {
            break;
        }
        a = a + (sc.y - c) / sc.x;
    }
    return a;
}

fn finite(x: f64) -> bool {
    // NaN fails every comparison.
    return abs(x) <= 1.7976931348623157e308;
}

fn finite3(v: vec3<f64>) -> bool {
    return finite(v.x) && finite(v.y) && finite(v.z);
}

fn finite4(v: vec4<f64>) -> bool {
    return finite3(v.xyz) && finite(v.w);
}

fn latched() -> bool {
    return atomicLoad(&control[C_LATCH_STEP]) != NONE;
}

fn halted() -> bool {
    return atomicLoad(&control[C_HALTED]) != 0u;
}

fn latch(why: u32) {
    atomicMin(&control[C_LATCH_STEP], atomicLoad(&control[C_STEP]));
    atomicOr(&control[C_LATCH_WHY], why);
}

// ---- kernels, in step order ----

// Half kick with the last forces, drift, free rotation, ω, the core posed in the world
// frame; the NaN/domain guard and the Verlet check of the new poses (what the CPU would
// rebuild for latches instead).
@compute @workgroup_size(64)
fn kick_drift(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat(gid, nwg);
    // Not `latched()`: a latch of this very step must not stop the other bodies' drift
    // (the host may rebuild and finish the step).
    if (halted()) {
        return;
    }
    if (i == 0u && atomicLoad(&control[C_PENDING]) != 0u) {
        latch(WHY_PENDING);
    }
    if (i >= params.n_bodies) {
        return;
    }
    var b = bodies[i];
    let dt = params.dt;
    let inertia = b.inertia.xyz;
    let is_active = b.v.w != 0.0;
    if (is_active) {
        let h = 0.5 * dt;
        let v = b.v.xyz + (b.f.xyz / b.x.w + params.gravity.xyz) * h;
        let l = b.l.xyz + qrot(qconj(b.q), b.t.xyz) * h;
        let x = b.x.xyz + v * dt;
        let r = free_rotation(b.q, l, inertia, dt);
        b.x = vec4<f64>(x, b.x.w);
        b.v = vec4<f64>(v, b.v.w);
        b.q = r.q;
        b.l = vec4<f64>(r.l, b.l.w);
    }
    b.w = vec4<f64>(angular_velocity(b.q, b.l.xyz, inertia), 0.0);
    bodies[i] = b;
    // The pose is final here (the guards below change no position or orientation).
    pose_body(i, b);
    if (!is_active) {
        return;
    }
    if (!(finite3(b.x.xyz) && finite3(b.v.xyz) && finite3(b.l.xyz) && finite4(b.q))) {
        atomicMin(&control[C_BAD_BODY], i);
        latch(WHY_NONFINITE);
        return;
    }
    let x = b.x.xyz;
    if (any(x < params.domain_min.xyz) || any(x > params.domain_max.xyz)) {
        // `check_bodies` and `deactivate`: out of the run, counted, and a rebuild now.
        b.v = vec4<f64>(0.0);
        b.l = vec4<f64>(0.0, 0.0, 0.0, b.l.w);
        b.f = vec4<f64>(0.0);
        b.t = vec4<f64>(0.0);
        b.w = vec4<f64>(0.0);
        bodies[i] = b;
        atomicAdd(&control[C_LEFT], 1u);
        latch(WHY_DOMAIN);
        return;
    }
    // `moved_since_rebuild`: the cheap bound |Δx| + π |Δq.xyz| ρ, and above a quarter
    // skin the exact |Δx| + θ ρ, θ = 2 acos |q_ref · q| (Newton in f64, see `half_angle`).
    // A body within 1e-12 of half the skin, where the two acos may round apart, is
    // refused rather than guessed.
    let dq = qmul(qconj(b.qr), b.q);
    let rho = b.inertia.w;
    let dx = length(x - b.xr.xyz);
    var d = dx + 3.141592653589793 * length(dq.xyz) * rho;
    if (d > 0.5 * params.half_skin) {
        d = dx + 2.0 * half_angle(abs(dot(b.qr, b.q))) * rho;
    }
    // The CPU compares the largest body bound plus the largest wall-vertex displacement
    // (posed on the host, `wall.wgsl`); max_i(d_i) + w > h iff some d_i + w > h, since
    // rounding is monotone.
    if (params.n_walls > 0u) {
        d = d + wall_moved();
    }
    if (!(d <= params.half_skin * (1.0 + 1e-12))) {
        latch(WHY_REBUILD);
    } else if (d > params.half_skin * (1.0 - 1e-12)) {
        latch(WHY_AMBIGUOUS);
    }
}

// One face bond: its three node springs through the law, the forces on its two elements
// (world frame, torques about the centres), its energy and events.
@compute @workgroup_size(64)
fn bond_faces(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let f = flat(gid, nwg);
    if (f >= params.n_faces || latched()) {
        return;
    }
    let face = faces[f];
    var out = face_out[f];
    out.fa = vec4<f64>(0.0);
    out.ta = vec4<f64>(0.0);
    out.fb = vec4<f64>(0.0);
    out.tb = vec4<f64>(0.0);
    // Retired faces, and faces released to the contact law (broke.y), are not evaluated.
    if (face.ab.z != 0u || out.broke.y != 0u) {
        face_out[f] = out;
        return;
    }
    let a = bodies[face.ab.x];
    let b = bodies[face.ab.y];
    let na = qrot(a.q, face.na.xyz);
    let nb = qrot(b.q, face.nb.xyz);
    let sum = na + nb;
    // glam's try_normalize: antiparallel normals leave no mean, keep a's.
    let rcp = 1.0 / sqrt(dot(sum, sum));
    var n = na;
    if (finite(rcp) && rcp > 0.0) {
        n = sum * rcp;
    }
    let area = face.na.w;
    var energy = f64(0.0);
    var all_broken = true;
    var open = true;
    // bonds.rs RELEASE_TILT_COS (30°) and half a node patch.
    var moved = dot(na, nb) < 0.8660254037844386;
    for (var k = 0u; k < 3u; k += 1u) {
        let ra = qrot(a.q, face.pa[k].xyz);
        let rb = qrot(b.q, face.pb[k].xyz);
        let u = (b.x.xyz + rb) - (a.x.xyz + ra);
        let vrel = (b.v.xyz + cross(b.w.xyz, rb)) - (a.v.xyz + cross(a.w.xyz, ra));
        let u_n = dot(u, n);
        let v_n = dot(vrel, n);
        var st = springs[3u * f + k];
        let u_s = u - n * u_n;
        open = open && u_n >= -1e-12; // bonds.rs OPEN_TOLERANCE_M
        moved = moved || dot(u, u) > 0.25 * area;
        let resp = node_spring_response(params.law, &st, u_n, u_s, v_n, vrel - n * v_n);
        springs[3u * f + k] = st;
        if (st.phase != PHASE_BROKEN) {
            all_broken = false;
        }
        if (resp.onset == ONSET_TENSION) {
            out.counts.x += 1u;
        } else if (resp.onset == ONSET_SHEAR) {
            out.counts.y += 1u;
        } else if (resp.onset == ONSET_ENERGY_CAP) {
            out.counts.z += 1u;
        }
        if (resp.event == EVENT_BROKEN) {
            out.counts.w += 1u;
        }
        let force = (n * resp.t_n + resp.t_s) * area;
        out.fa = vec4<f64>(out.fa.xyz + force, out.fa.w);
        out.ta = vec4<f64>(out.ta.xyz + cross(ra, force), 0.0);
        out.fb = vec4<f64>(out.fb.xyz - force, 0.0);
        out.tb = vec4<f64>(out.tb.xyz - cross(rb, force), 0.0);
        energy += resp.energy * area;
    }
    out.fa.w = energy;
    if (out.broke.x == 0u && all_broken) {
        out.broke.x = atomicLoad(&control[C_STEP]) + 1u;
        atomicStore(&control[C_PENDING], 1u);
    }
    // Released to the contact law (BondSet's *Release*): broken, and open or moved.
    if (out.broke.x != 0u && (open || moved || params.law.closed_cracks == 0.0)) {
        out.broke.y = 1u;
        atomicStore(&control[C_PENDING], 1u);
    }
    face_out[f] = out;
}

// Per body: its contact forces in pair order, its wall forces in wall-pair order, then
// its bond forces added in face order
// (the CPU's sequential sums, no float atomics), the second half kick and ω. Part of the
// `gather_sums` dispatch (`wall.wgsl`), which checks i < n_bodies and the latch.
fn gather_kick(i: u32) {
    let n = params.n_bodies;
    let body_contacts = contact_sum(i);
    let contact = wall_sum(i, body_contacts[0], body_contacts[1]);
    var fs = contact[0];
    var ts = contact[1];
    for (var k = incidence[i]; k < incidence[i + 1u]; k += 1u) {
        let code = incidence[n + 1u + k];
        let o = face_out[code >> 1u];
        if ((code & 1u) == 0u) {
            fs += o.fa.xyz;
            ts += o.ta.xyz;
        } else {
            fs += o.fb.xyz;
            ts += o.tb.xyz;
        }
    }
    var b = bodies[i];
    let alpha = params.local_damping;
    if (alpha > 0.0 && b.v.w != 0.0) {
        // `local_damping` of `cpu/step.rs`: each component of F + m g (and of the torque)
        // reduced by alpha times its magnitude against the velocity's sign.
        fs = fs - alpha * abs(fs + b.x.w * params.gravity.xyz) * sign(b.v.xyz);
        ts = ts - alpha * abs(ts) * sign(b.w.xyz);
    }
    b.f = vec4<f64>(fs, 0.0);
    b.t = vec4<f64>(ts, 0.0);
    let inertia = b.inertia.xyz;
    if (b.v.w != 0.0) {
        let h = 0.5 * params.dt;
        b.v = vec4<f64>(b.v.xyz + (fs / b.x.w + params.gravity.xyz) * h, b.v.w);
        b.l = vec4<f64>(b.l.xyz + qrot(qconj(b.q), ts) * h, b.l.w);
    }
    b.w = vec4<f64>(angular_velocity(b.q, b.l.xyz, inertia), 0.0);
    bodies[i] = b;
}

// Closes the step (one invocation, the last of the `gather_sums` dispatch: no kernel
// after the force evaluation latches): counts it, or halts after a latched one.
fn finish_step() {
    if (halted()) {
        return;
    }
    if (latched()) {
        atomicStore(&control[C_HALTED], 1u);
    } else {
        atomicAdd(&control[C_STEP], 1u);
    }
}

// ---- the broad phase of a rebuild: cell lists by hash, then the sphere pairs ----
// The host runs these when a step latched for a rebuild (and nothing else), then the
// pair-list kernels of `contact.wgsl` (`pair_count` onwards): the candidates are the CPU's
// `sphere_pairs` (|c_i - c_j| < r_i + r_j + skin, i < j, both active, cells of
// 2 r_max + skin) less the excluded and bonded pairs.

fn cell_of(x: vec3<f64>) -> vec3<i32> {
    return vec3<i32>(floor(x / params.cell_size));
}

fn bucket(c: vec3<i32>) -> u32 {
    let h = (u32(c.x) * 73856093u) ^ (u32(c.y) * 19349663u) ^ (u32(c.z) * 83492791u);
    return h & params.grid_mask;
}

// Whether body i is in the grid: an index of the world, active, at a finite position.
fn in_grid(i: u32) -> bool {
    return i < params.n_bodies && bodies[i].v.w != 0.0 && finite3(bodies[i].x.xyz);
}

@compute @workgroup_size(64)
fn grid_clear(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat(gid, nwg);
    if (k <= params.grid_mask) {
        atomicStore(&grid[k], NONE);
    }
    if (k == 0u) {
        atomicStore(&control[C_CANDIDATES], 0u);
    }
}

@compute @workgroup_size(64)
fn grid_insert(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat(gid, nwg);
    if (!in_grid(i)) {
        return;
    }
    let b = bodies[i];
    let old = atomicExchange(&grid[bucket(cell_of(b.x.xyz))], i);
    atomicStore(&grid[params.grid_mask + 1u + i], old);
}

// Whether elements i and j share a face bond not released (`BondSet::is_bonded`).
fn bonded(i: u32, j: u32) -> bool {
    let n = params.n_bodies;
    for (var k = incidence[i]; k < incidence[i + 1u]; k += 1u) {
        let code = incidence[n + 1u + k];
        let f = code >> 1u;
        var other = faces[f].ab.x;
        if ((code & 1u) == 0u) {
            other = faces[f].ab.y;
        }
        if (other == j && face_out[f].broke.y == 0u) {
            return true;
        }
    }
    return false;
}

// The end of a rebuild: the new Verlet reference; the latch, halt and pending rebuild
// cleared, so the host can finish the step.
@compute @workgroup_size(64)
fn rebuild_finish(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat(gid, nwg);
    if (i == 0u) {
        atomicStore(&control[C_LATCH_STEP], NONE);
        atomicStore(&control[C_LATCH_WHY], 0u);
        atomicStore(&control[C_PENDING], 0u);
        atomicStore(&control[C_HALTED], 0u);
    }
    if (i >= params.n_bodies) {
        return;
    }
    var b = bodies[i];
    b.xr = vec4<f64>(b.x.xyz, b.xr.w);
    b.qr = b.q;
    bodies[i] = b;
}
