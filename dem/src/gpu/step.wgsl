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
    _pad0: u32,
    _pad1: u32,
}

struct Body {
    x: vec4<f64>,           // position (m), w: mass (kg)
    v: vec4<f64>,           // velocity (m/s), w: 1 active, 0 not
    q: vec4<f64>,           // orientation (body -> world), xyzw
    l: vec4<f64>,           // body-frame angular momentum (kg m^2/s)
    inertia: vec4<f64>,     // principal inertia (kg m^2), w: core radius (m)
    f: vec4<f64>,           // force of the last evaluation (N)
    t: vec4<f64>,           // torque of the last evaluation (N m)
    w: vec4<f64>,           // world angular velocity (rad/s)
    xr: vec4<f64>,          // position at the last rebuild (m)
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
    broke: vec4<u32>,       // x: 0 intact, k + 1 broke in device step k, BROKE_BEFORE
}

const BROKE_BEFORE: u32 = 0xffffffffu;
const NONE: u32 = 0xffffffffu;

// control words
const C_STEP: u32 = 0u;         // device steps completed since the upload
const C_LATCH_STEP: u32 = 1u;   // first device step that needs the CPU (NONE: none)
const C_LATCH_WHY: u32 = 2u;    // WHY_* bits of that step
const C_PENDING: u32 = 3u;      // a face broke: the next step must rebuild
const C_BAD_BODY: u32 = 4u;     // first body with a non-finite state

const WHY_REBUILD: u32 = 1u;    // a core point may have moved more than half the skin
const WHY_DOMAIN: u32 = 2u;     // a body left the domain
const WHY_NONFINITE: u32 = 4u;  // a body's state is not finite
const WHY_PENDING: u32 = 8u;    // a face broke in the step before

@group(0) @binding(0) var<storage, read> params: Params;
@group(0) @binding(1) var<storage, read_write> bodies: array<Body>;
@group(0) @binding(2) var<storage, read> faces: array<Face>;
@group(0) @binding(3) var<storage, read_write> springs: array<SpringState>;
@group(0) @binding(4) var<storage, read_write> face_out: array<FaceOut>;
// Per body, its faces in face order (CSR): words 0..=n the starts (offset by n + 1),
// then `face << 1 | side` (side 0: the body is the face's a).
@group(0) @binding(5) var<storage, read> incidence: array<u32>;
@group(0) @binding(6) var<storage, read_write> control: array<atomic<u32>, 8>;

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

fn latch(why: u32) {
    atomicMin(&control[C_LATCH_STEP], atomicLoad(&control[C_STEP]));
    atomicOr(&control[C_LATCH_WHY], why);
}

// ---- kernels, in step order ----

// Half kick with the last forces, drift, free rotation, ω; the NaN/domain guard and the
// Verlet check of the new poses (what the CPU would rebuild for latches instead).
@compute @workgroup_size(64)
fn kick_drift(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (latched()) {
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
        latch(WHY_DOMAIN);
    }
    // The cheap bound of `moved_since_rebuild`: |Δx| + π |Δq.xyz| ρ ≥ |Δx| + θ ρ. Where
    // it exceeds half the skin the CPU might rebuild (its exact θ can say no): refuse.
    let dq = qmul(qconj(b.qr), b.q);
    let d = length(x - b.xr.xyz) + 3.141592653589793 * length(dq.xyz) * b.inertia.w;
    if (!(d <= params.half_skin)) {
        latch(WHY_REBUILD);
    }
}

// One face bond: its three node springs through the law, the forces on its two elements
// (world frame, torques about the centres), its energy and events.
@compute @workgroup_size(64)
fn bond_faces(@builtin(global_invocation_id) gid: vec3<u32>) {
    let f = gid.x;
    if (f >= params.n_faces || latched()) {
        return;
    }
    let face = faces[f];
    var out = face_out[f];
    out.fa = vec4<f64>(0.0);
    out.ta = vec4<f64>(0.0);
    out.fb = vec4<f64>(0.0);
    out.tb = vec4<f64>(0.0);
    if (face.ab.z != 0u) {
        face_out[f] = out;
        return;
    }
    let a = bodies[face.ab.x];
    let b = bodies[face.ab.y];
    let na = qrot(a.q, face.na.xyz);
    let sum = na + qrot(b.q, face.nb.xyz);
    // glam's try_normalize: antiparallel normals leave no mean, keep a's.
    let rcp = 1.0 / sqrt(dot(sum, sum));
    var n = na;
    if (finite(rcp) && rcp > 0.0) {
        n = sum * rcp;
    }
    let area = face.na.w;
    var energy = f64(0.0);
    var all_broken = true;
    for (var k = 0u; k < 3u; k += 1u) {
        let ra = qrot(a.q, face.pa[k].xyz);
        let rb = qrot(b.q, face.pb[k].xyz);
        let u = (b.x.xyz + rb) - (a.x.xyz + ra);
        let vrel = (b.v.xyz + cross(b.w.xyz, rb)) - (a.v.xyz + cross(a.w.xyz, ra));
        let u_n = dot(u, n);
        let v_n = dot(vrel, n);
        var st = springs[3u * f + k];
        let resp = node_spring_response(params.law, &st, u_n, u - n * u_n, v_n, vrel - n * v_n);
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
            continue;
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
    face_out[f] = out;
}

// Per body: its bond forces gathered in face order (the CPU's sequential face-order sum,
// no float atomics), the second half kick and ω.
@compute @workgroup_size(64)
fn gather_kick(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n_bodies || latched()) {
        return;
    }
    let n = params.n_bodies;
    var fs = vec3<f64>(0.0);
    var ts = vec3<f64>(0.0);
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

// Closes the step (one invocation).
@compute @workgroup_size(1)
fn finish_step() {
    if (!latched()) {
        atomicAdd(&control[C_STEP], 1u);
    }
}
