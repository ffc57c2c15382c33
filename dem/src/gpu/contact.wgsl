// Body-body contacts on the device, in f64: posing the cores, the rebuild's pair list
// (counts -> prefix sum -> fill, sorted as the CPU's `sphere_pairs`, less excluded and
// bonded pairs, kept where the narrow phase with both radii grown by half the skin finds
// a contact), the histories carried over by pair, the per-body gather lists, and each
// step's narrow phase + contact law per pair. The WGSL twin of `krossa_contact`'s
// `contacts_in` / `edge_pairs` / `closest_with_planes` (`narrow.rs`, `posed.rs`) and
// `resolve_pair` (`pair.rs`), and of `cpu/broad.rs`'s `rebuild`. Appended to `step.wgsl`
// (its bindings, `Params`, `Body`, control words); `krossa_contact::law_wgsl_f64()`
// (the contact law) is prepended. Layouts: `gpu/layout.rs`.

// Feature contacts a pair may have (more: the step is refused, WHY_OVERFLOW).
const MAX_CONTACTS: u32 = 16u;
// Vertices a core may have on the device (checked at the upload).
const MAX_VERTICES: u32 = 64u;
// `narrow.rs`'s CONE_TOL.
const CONE_TOL: f64 = 1e-9;

// Feature codes: kind in bits 30-31 (1 face, 2 edge, 3 vertex), id below.
const F_FACE: u32 = 0x40000000u;
const F_EDGE: u32 = 0x80000000u;
const F_VERTEX: u32 = 0xc0000000u;
const F_NONE: u32 = 0xffffffffu;

// Scratch regions (words of `scratch`), for n bodies and a pair capacity C
// (`control[C_CAP]`): per-body candidate counts, then their prefix (n + 1); candidate
// pairs (2 C); keep flags, then their prefix (C + 1); per-body counts of the pairs whose
// second body it is, then their prefix (n + 1); fill cursors (n); per body the first
// pair whose first body it is (n + 1); per body, its second-side pairs (C).
fn s_counts() -> u32 { return 0u; }
fn s_cand() -> u32 { return params.n_bodies + 1u; }
fn s_keep() -> u32 { return s_cand() + 2u * atomicLoad(&control[C_CAP]); }
fn s_adjn() -> u32 { return s_keep() + atomicLoad(&control[C_CAP]) + 1u; }
fn s_adjc() -> u32 { return s_adjn() + params.n_bodies + 1u; }
fn s_first() -> u32 { return s_adjc() + params.n_bodies; }
fn s_adj() -> u32 { return s_first() + params.n_bodies + 1u; }

fn sload(k: u32) -> u32 { return atomicLoad(&scratch[k]); }
fn sstore(k: u32, v: u32) { atomicStore(&scratch[k], v); }

// ---- posed cores: the world-frame core of each body, posed every step ----

struct Core {
    nv: u32,
    nf: u32,
    ne: u32,
    ns: u32,
    faces_at: u32,  // words of topo: per face (first side, side count)
    sides_at: u32,  // per side (face across, edge)
    edges_at: u32,  // per edge (v0, v1, f0 | f1 << 16, flip)
    geo_at: u32,    // vec4s of geo: vertices, normals (w offset), side cos, edge (1/len, cos)
    posed_at: u32,  // vec4s of posed: vertices, then normals (w offset)
}

fn core_of(i: u32) -> Core {
    let h = topo[2u * i];
    return Core(
        topo[h], topo[h + 1u], topo[h + 2u], topo[h + 3u],
        topo[h + 4u], topo[h + 5u], topo[h + 6u], topo[h + 7u],
        topo[2u * i + 1u],
    );
}

fn vtx(c: Core, k: u32) -> vec3<f64> { return posed[c.posed_at + k].xyz; }
fn nrm(c: Core, f: u32) -> vec3<f64> { return posed[c.posed_at + c.nv + f].xyz; }
// Signed distance of p to face f's plane (`plane_distances`: n . p - d).
fn plane(c: Core, f: u32, p: vec3<f64>) -> f64 {
    let n = posed[c.posed_at + c.nv + f];
    return dot(n.xyz, p) - n.w;
}
fn face_first(c: Core, f: u32) -> u32 { return topo[c.faces_at + 2u * f]; }
fn face_count(c: Core, f: u32) -> u32 { return topo[c.faces_at + 2u * f + 1u]; }
fn side_across(c: Core, s: u32) -> u32 { return topo[c.sides_at + 2u * s]; }
fn side_edge(c: Core, s: u32) -> u32 { return topo[c.sides_at + 2u * s + 1u]; }
fn side_cos(c: Core, s: u32) -> f64 { return geo[c.geo_at + c.nv + c.nf + s].x; }
fn edge_v(c: Core, e: u32) -> vec2<u32> {
    return vec2<u32>(topo[c.edges_at + 4u * e], topo[c.edges_at + 4u * e + 1u]);
}
fn edge_faces(c: Core, e: u32) -> vec2<u32> {
    let w = topo[c.edges_at + 4u * e + 2u];
    return vec2<u32>(w & 0xffffu, w >> 16u);
}
fn edge_sign(c: Core, e: u32) -> f64 {
    if (topo[c.edges_at + 4u * e + 3u] != 0u) {
        return -1.0;
    }
    return 1.0;
}
fn edge_inv_len(c: Core, e: u32) -> f64 { return geo[c.geo_at + c.nv + c.nf + c.ns + e].x; }

// glam's `DMat3::from_quat` times a vector (column by column), as `pose_into` does.
fn mat_rot(q: vec4<f64>, v: vec3<f64>) -> vec3<f64> {
    let x2 = q.x + q.x;
    let y2 = q.y + q.y;
    let z2 = q.z + q.z;
    let xx = q.x * x2;
    let xy = q.x * y2;
    let xz = q.x * z2;
    let yy = q.y * y2;
    let yz = q.y * z2;
    let zz = q.z * z2;
    let wx = q.w * x2;
    let wy = q.w * y2;
    let wz = q.w * z2;
    let cx = vec3<f64>(1.0 - (yy + zz), xy + wz, xz - wy);
    let cy = vec3<f64>(xy - wz, 1.0 - (xx + zz), yz + wx);
    let cz = vec3<f64>(xz + wy, yz - wx, 1.0 - (xx + yy));
    return cx * v.x + cy * v.y + cz * v.z;
}

// Body i's core posed at its pose b (`PosedChunk::pose`); called by `kick_drift` right
// after the drift, for every body (active or not), as the step's first use of the cores
// comes after it.
fn pose_body(i: u32, b: Body) {
    let c = core_of(i);
    let x = b.x.xyz;
    for (var k = 0u; k < c.nv; k += 1u) {
        posed[c.posed_at + k] = vec4<f64>(mat_rot(b.q, geo[c.geo_at + k].xyz) + x, 0.0);
    }
    for (var f = 0u; f < c.nf; f += 1u) {
        let body_frame = geo[c.geo_at + c.nv + f];
        let n = mat_rot(b.q, body_frame.xyz);
        posed[c.posed_at + c.nv + f] = vec4<f64>(n, body_frame.w + dot(n, x));
    }
}

// ---- the narrow phase (`contacts_in`): contacts into private arrays ----

struct Found {
    point: vec3<f64>,
    normal: vec3<f64>,
    core_distance: f64,
    overlap: f64,
    r_star: f64,
    key: vec2<u32>,   // the feature key (`feature_key`): low word, high word
}

var<private> found: array<Found, MAX_CONTACTS>;
var<private> n_found: u32;
var<private> overflow: bool;
// The rebuild's near test only asks whether there is a contact.
var<private> stop_at_first: bool;
var<private> beyond_a: array<vec2<u32>, MAX_VERTICES>;
var<private> beyond_b: array<vec2<u32>, MAX_VERTICES>;
var<private> feat_a: array<u32, MAX_VERTICES>;
// The separating face plane `narrow` found (0: none; see `witness_separates`).
var<private> found_witness: u32;

// `feature_key(kind, id_a, id_b)` as (low, high) words.
fn feature_key(kind: u32, id_a: u32, id_b: u32) -> vec2<u32> {
    let a = id_a & 0x7fffffffu;
    return vec2<u32>((id_b & 0x7fffffffu) | ((a & 1u) << 31u), (kind << 30u) | (a >> 1u));
}

fn push_contact(key: vec2<u32>, point: vec3<f64>, normal: vec3<f64>, distance: f64,
                overlap: f64, r_star: f64) {
    if (n_found >= MAX_CONTACTS) {
        overflow = true;
        return;
    }
    found[n_found] = Found(point, normal, distance, overlap, r_star, key);
    n_found += 1u;
}

// `vertex_contact`: on_a the closest-point pair's end on a's core.
fn push_vertex(key: vec2<u32>, on_a: vec3<f64>, normal: vec3<f64>, distance: f64, r_a: f64,
               range: f64, r_star: f64) {
    let overlap = range - distance;
    push_contact(key, on_a + normal * (r_a - 0.5 * overlap), normal, distance, overlap, r_star);
}

fn vertex_r_star(r_vertex: f64, r_other: f64) -> f64 {
    if (r_vertex > 0.0) {
        return r_vertex;
    }
    return r_other;
}

// The mask of the faces among the first 64 of c whose plane p lies at least range beyond
// (`beyond_masks`).
fn beyond_mask(c: Core, p: vec3<f64>, range: f64) -> vec2<u32> {
    var m = vec2<u32>(0u);
    for (var f = 0u; f < min(c.nf, 64u); f += 1u) {
        if (plane(c, f, p) >= range) {
            if (f < 32u) {
                m.x |= 1u << f;
            } else {
                m.y |= 1u << (f - 32u);
            }
        }
    }
    return m;
}

struct Closest {
    found: bool,
    distance: f64,
    point: vec3<f64>,
    normal: vec3<f64>,
    feature: u32,
}

fn no_closest() -> Closest {
    return Closest(false, 0.0, vec3<f64>(0.0), vec3<f64>(0.0), F_NONE);
}

// `point_closest`.
fn point_closest(p: vec3<f64>, q: vec3<f64>, d2: f64, range: f64, feature: u32) -> Closest {
    let d = sqrt(d2);
    if (d >= range || d <= 0.0) {
        return no_closest();
    }
    return Closest(true, d, q, (p - q) / d, feature);
}

// `PosedCore::closest_with_planes`: the closest point of core c to p, when nearer than
// range (the plane distances recomputed where the CPU reads them from its table).
fn closest_on(c: Core, p: vec3<f64>, range: f64) -> Closest {
    var best_f = 0u;
    var best_s: f64 = -1.7976931348623157e308;
    for (var f = 0u; f < c.nf; f += 1u) {
        let s = plane(c, f, p);
        if (s > best_s) {
            best_s = s;
            best_f = f;
        }
    }
    if (best_s >= range) {
        return no_closest();
    }
    if (best_s <= 0.0) {
        let n = nrm(c, best_f);
        return Closest(true, best_s, p - n * best_s, n, F_FACE | best_f);
    }
    for (var f = 0u; f < c.nf; f += 1u) {
        let s = plane(c, f, p);
        if (s <= 0.0 || s >= range) {
            continue;
        }
        var inside = true;
        let first = face_first(c, f);
        for (var k = first; k < first + face_count(c, f); k += 1u) {
            if (!(plane(c, side_across(c, k), p) - s * side_cos(c, k) <= 0.0)) {
                inside = false;
                break;
            }
        }
        if (inside) {
            let n = nrm(c, f);
            return Closest(true, s, p - n * s, n, F_FACE | f);
        }
    }
    var have = false;
    var bd: f64 = 0.0;
    var bq = vec3<f64>(0.0);
    var bfeat = F_NONE;
    for (var f = 0u; f < c.nf; f += 1u) {
        if (plane(c, f, p) <= 0.0) {
            continue;
        }
        let first = face_first(c, f);
        for (var k = first; k < first + face_count(c, f); k += 1u) {
            let g = side_across(c, k);
            if (g < f && plane(c, g, p) > 0.0) {
                continue;
            }
            let e = side_edge(c, k);
            let ev = edge_v(c, e);
            let a = vtx(c, ev.x);
            let b = vtx(c, ev.y);
            let ab = b - a;
            let il = edge_inv_len(c, e);
            let t = clamp(dot(p - a, ab) * il * il, 0.0, 1.0);
            var q = a + ab * t;
            if (t >= 1.0) {
                q = b;
            }
            let dq = p - q;
            let d2 = dot(dq, dq);
            if (!have || d2 < bd) {
                var feature = F_EDGE | e;
                if (t <= 0.0) {
                    feature = F_VERTEX | ev.x;
                } else if (t >= 1.0) {
                    feature = F_VERTEX | ev.y;
                }
                have = true;
                bd = d2;
                bq = q;
                bfeat = feature;
            }
        }
    }
    if (!have) {
        return no_closest();
    }
    return point_closest(p, bq, bd, range, bfeat);
}

struct Segment {
    ok: bool,
    pa: vec3<f64>,
    qb: vec3<f64>,
}

// `segment_interior_from`.
fn segment_interior(p1: vec3<f64>, d1: vec3<f64>, a: f64, p2: vec3<f64>, d2: vec3<f64>,
                    e: f64) -> Segment {
    let none = Segment(false, vec3<f64>(0.0), vec3<f64>(0.0));
    let r = p1 - p2;
    let b = dot(d1, d2);
    let c = dot(d1, r);
    let f = dot(d2, r);
    let denom = a * e - b * b;
    if (denom <= 1e-12 * a * e) {
        return none;
    }
    let s_num = b * f - c * e;
    let t_num = a * f - b * c;
    let eps: f64 = 1e-12;
    let lo = eps * denom;
    let hi = (1.0 - eps) * denom;
    if (s_num <= lo || s_num >= hi || t_num <= lo || t_num >= hi) {
        return none;
    }
    let inv = 1.0 / denom;
    let s = s_num * inv;
    let t = t_num * inv;
    return Segment(true, p1 + d1 * s, p2 + d2 * t);
}

// Whether edge v of a (side_a) or b has both ends beyond range of one face plane of the
// other core (`edge_pairs`' `far`).
fn edge_far(side_a: bool, v: vec2<u32>) -> bool {
    if (side_a) {
        return any((beyond_a[v.x] & beyond_a[v.y]) != vec2<u32>(0u));
    }
    return any((beyond_b[v.x] & beyond_b[v.y]) != vec2<u32>(0u));
}

// `edge_pairs`: the edge-edge contacts, given the beyond-range masks.
fn edge_pairs(ca: Core, r_a: f64, cb: Core, r_b: f64) {
    let range = r_a + r_b;
    for (var ea = 0u; ea < ca.ne; ea += 1u) {
        let va = edge_v(ca, ea);
        if (edge_far(true, va)) {
            continue;
        }
        let p1 = vtx(ca, va.x);
        let d1 = vtx(ca, va.y) - p1;
        let a1 = dot(d1, d1);
        let il_a = edge_inv_len(ca, ea);
        let unit1 = d1 * il_a;
        let sign_a = edge_sign(ca, ea);
        let fa = edge_faces(ca, ea);
        for (var eb = 0u; eb < cb.ne; eb += 1u) {
            let vb = edge_v(cb, eb);
            if (edge_far(false, vb)) {
                continue;
            }
            let start = vtx(cb, vb.x);
            let dir = vtx(cb, vb.y) - start;
            let len2 = dot(dir, dir);
            let il_b = edge_inv_len(cb, eb);
            let sign_b = edge_sign(cb, eb);
            let fb = edge_faces(cb, eb);
            var gauss: array<f64, 4>;
            gauss[0] = -sign_a * (dot(nrm(ca, fa.x), dir) * il_b);
            gauss[1] = sign_a * (dot(nrm(ca, fa.y), dir) * il_b);
            gauss[2] = -sign_b * dot(nrm(cb, fb.x), unit1);
            gauss[3] = sign_b * dot(nrm(cb, fb.y), unit1);
            var above = false;
            var below = false;
            for (var k = 0u; k < 4u; k += 1u) {
                above = above || gauss[k] > CONE_TOL;
                below = below || gauss[k] < -CONE_TOL;
            }
            if (above && below) {
                continue;
            }
            let seg = segment_interior(p1, d1, a1, start, dir, len2);
            if (!seg.ok) {
                continue;
            }
            let diff = seg.qb - seg.pa;
            let d2 = dot(diff, diff);
            if (d2 >= range * range || d2 <= 0.0) {
                continue;
            }
            let d = sqrt(d2);
            if (d >= range) {
                continue;
            }
            let w = cross(d1, dir);
            let w_len = sqrt(dot(w, w));
            var sigma: f64 = -1.0;
            if (dot(diff, w) >= 0.0) {
                sigma = 1.0;
            }
            let tol = CONE_TOL * w_len * il_a * il_b;
            var outside = w_len <= 0.0;
            for (var k = 0u; k < 4u; k += 1u) {
                outside = outside || sigma * gauss[k] > tol;
            }
            if (outside) {
                continue;
            }
            let u = w * (sigma / w_len);
            let overlap = range - d;
            push_contact(feature_key(2u, ea, eb), seg.pa + u * (r_a - 0.5 * overlap), u, d,
                         overlap, 0.25 * (r_a + r_b));
            if (stop_at_first || overflow) {
                return;
            }
        }
    }
}

// The witness of a separating face plane found in a mask of all vertices beyond range:
// 1 + the face's index, bit 31 set where the face is a's (b's vertices beyond it).
fn witness_of(all: vec2<u32>, face_of_a: bool) -> u32 {
    var f = firstTrailingBit(all.x);
    if (all.x == 0u) {
        f = 32u + firstTrailingBit(all.y);
    }
    return (1u + f) | select(0u, 0x80000000u, face_of_a);
}

// Whether the separating plane of witness w (`witness_of`, nonzero) still has every
// vertex of the other core at least range beyond it: then `narrow` finds no contact (it
// returns at the same test, with the same plane distances), and the pair is skipped
// without the other planes (`contacts_in`'s separating-axis witness, `PairCache`).
fn witness_separates(ca: Core, cb: Core, range: f64, w: u32) -> bool {
    let f = (w & 0x7fffffffu) - 1u;
    if ((w & 0x80000000u) == 0u) {
        return all_beyond(cb, f, ca, range);
    }
    return all_beyond(ca, f, cb, range);
}

// Whether every vertex of core cv lies at least range beyond face f (among the first 64)
// of core cp.
fn all_beyond(cp: Core, f: u32, cv: Core, range: f64) -> bool {
    if (f >= min(cp.nf, 64u)) {
        return false;
    }
    for (var i = 0u; i < cv.nv; i += 1u) {
        if (!(plane(cp, f, vtx(cv, i)) >= range)) {
            return false;
        }
    }
    return true;
}

// `contacts_in`: the contacts of dilated cores ca (radius r_a) and cb (r_b), sorted by
// feature key, into `found` / `n_found`; a separating face plane, if it returns at one,
// into `found_witness`.
fn narrow(ca: Core, r_a: f64, cb: Core, r_b: f64) {
    n_found = 0u;
    overflow = false;
    found_witness = 0u;
    let range = r_a + r_b;
    // Separating face planes: all of a beyond one face of b (or the reverse).
    var all_a = vec2<u32>(0xffffffffu);
    for (var i = 0u; i < ca.nv; i += 1u) {
        beyond_a[i] = beyond_mask(cb, vtx(ca, i), range);
        all_a &= beyond_a[i];
        feat_a[i] = F_NONE;
    }
    if (cb.nf > 0u && any(all_a != vec2<u32>(0u))) {
        found_witness = witness_of(all_a, false);
        return;
    }
    var all_b = vec2<u32>(0xffffffffu);
    for (var j = 0u; j < cb.nv; j += 1u) {
        beyond_b[j] = beyond_mask(ca, vtx(cb, j), range);
        all_b &= beyond_b[j];
    }
    if (ca.nf > 0u && any(all_b != vec2<u32>(0u))) {
        found_witness = witness_of(all_b, true);
        return;
    }
    for (var i = 0u; i < ca.nv; i += 1u) {
        if (any(beyond_a[i] != vec2<u32>(0u))) {
            continue;
        }
        let pa = vtx(ca, i);
        let c = closest_on(cb, pa, range);
        if (c.found) {
            feat_a[i] = c.feature;
            push_vertex(feature_key(0u, i, 0u), pa, -c.normal, c.distance, r_a, range,
                        vertex_r_star(r_a, r_b));
            if (stop_at_first || overflow) {
                return;
            }
        }
    }
    for (var j = 0u; j < cb.nv; j += 1u) {
        if (any(beyond_b[j] != vec2<u32>(0u))) {
            continue;
        }
        let c = closest_on(ca, vtx(cb, j), range);
        if (c.found) {
            if ((c.feature & 0xc0000000u) == F_VERTEX
                && feat_a[c.feature & 0x3fffffffu] == (F_VERTEX | j)) {
                continue;
            }
            push_vertex(feature_key(1u, j, 0u), c.point, c.normal, c.distance, r_a, range,
                        vertex_r_star(r_b, r_a));
            if (stop_at_first || overflow) {
                return;
            }
        }
    }
    edge_pairs(ca, r_a, cb, r_b);
}

// `spheres_apart` (`cpu/broad.rs`): the bounding spheres, both grown by extra, apart.
fn spheres_apart(a: Body, b: Body, extra: f64) -> bool {
    let reach = a.l.w + b.inertia.w + b.xr.w + 2.0 * extra;
    let d = b.x.xyz - a.x.xyz;
    return dot(d, d) >= reach * reach;
}

// ---- each step: the narrow phase and the contact law per pair (`resolve_pair`) ----

struct PairOut {
    force_on_b: vec4<f64>,
    moment_on_a: vec4<f64>,
    moment_on_b: vec4<f64>,
}

struct Hist {
    tangential: vec3<f64>,
    key: vec2<u32>,
}

var<private> old_hist: array<Hist, MAX_CONTACTS>;

// `resolve_pair`'s per-pair scales of the found contacts under `law` for reduced mass
// m_eff: the damping per unit stiffness (from the summed normal stiffness), sqrt(kappa).
fn pair_scales(law: ContactLaw, m_eff: f64) -> vec2<f64> {
    var k_pair: f64 = 0.0;
    for (var k = 0u; k < n_found; k += 1u) {
        k_pair += hertz_normal(found[k].overlap, found[k].r_star, law.effective_modulus).y;
    }
    return vec2<f64>(
        damping_coefficient(law.damping_ratio, m_eff, 1.0, k_pair),
        sqrt(law.tangential_ratio),
    );
}

// The tangential spring of feature `key` among the first n_old of `old_hist` (`lookup`:
// zero for a new contact).
fn old_spring(n_old: u32, key: vec2<u32>) -> vec3<f64> {
    var xi = vec3<f64>(0.0);
    for (var m = 0u; m < n_old; m += 1u) {
        if (all(old_hist[m].key == key)) {
            xi = old_hist[m].tangential;
        }
    }
    return xi;
}

@compute @workgroup_size(64)
fn contact_pairs(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = flat(gid, nwg);
    if (p >= atomicLoad(&control[C_NPAIRS]) || latched()) {
        return;
    }
    let pr = pairs[p];
    let a = bodies[pr.x];
    let b = bodies[pr.y];
    let n_old = min(pr.z, MAX_CONTACTS);
    for (var k = 0u; k < n_old; k += 1u) {
        old_hist[k] = hist[p * MAX_CONTACTS + k];
    }
    n_found = 0u;
    overflow = false;
    stop_at_first = false;
    // The pair's separating-plane witness from the steps before (`pairs[p].w`).
    var witness = pr.w;
    if (a.v.w != 0.0 && b.v.w != 0.0 && !spheres_apart(a, b, 0.0)) {
        let ca = core_of(pr.x);
        let cb = core_of(pr.y);
        if (witness == 0u || !witness_separates(ca, cb, a.xr.w + b.xr.w, witness)) {
            narrow(ca, a.xr.w, cb, b.xr.w);
            witness = found_witness;
        }
    }
    if (overflow) {
        atomicMin(&control[C_OVERFLOW_PAIR], p);
        latch(WHY_OVERFLOW);
        return;
    }
    var out = PairOut(vec4<f64>(0.0), vec4<f64>(0.0), vec4<f64>(0.0));
    let law = params.contact;
    let scales = pair_scales(law, a.x.w * b.x.w / (a.x.w + b.x.w));
    let per_k = scales.x;
    let sqrt_kappa = scales.y;
    var penetrations = 0u;
    for (var k = 0u; k < n_found; k += 1u) {
        let c = found[k];
        let xi = old_spring(n_old, c.key);
        let rv = velocity_at(b.x.xyz, b.v.xyz, b.w.xyz, c.point)
            - velocity_at(a.x.xyz, a.v.xyz, a.w.xyz, c.point);
        let kin = ContactKinematics(c.overlap, c.r_star, c.normal, rv);
        let r = contact_force_scaled(law, kin, per_k, sqrt_kappa, xi, params.dt);
        hist[p * MAX_CONTACTS + k] = Hist(r.xi, c.key);
        out.force_on_b = vec4<f64>(out.force_on_b.xyz + r.force, 0.0);
        out.moment_on_a = vec4<f64>(out.moment_on_a.xyz + cross(c.point - a.x.xyz, -r.force), 0.0);
        out.moment_on_b = vec4<f64>(out.moment_on_b.xyz + cross(c.point - b.x.xyz, r.force), 0.0);
        if (c.core_distance < 0.0) {
            penetrations += 1u;
        }
    }
    pairs[p] = vec4<u32>(pr.x, pr.y, n_found, witness);
    pair_out[p] = out;
    if (penetrations > 0u) {
        atomicAdd(&control[C_PENETRATIONS], penetrations);
    }
}

// The contact forces on body i in pair order (its pairs as second body, all before its
// pairs as first body in the sorted list), as the CPU's gather: pairs without contacts
// skipped. Called by `gather_kick` before the bond forces.
fn contact_sum(i: u32) -> array<vec3<f64>, 2> {
    var fs = vec3<f64>(0.0);
    var ts = vec3<f64>(0.0);
    let base = s_adj();
    let adjn = s_adjn();
    for (var k = sload(adjn + i); k < sload(adjn + i + 1u); k += 1u) {
        let p = sload(base + k);
        if (pairs[p].z == 0u) {
            continue;
        }
        fs += pair_out[p].force_on_b.xyz;
        ts += pair_out[p].moment_on_b.xyz;
    }
    let first = s_first();
    for (var p = sload(first + i); p < sload(first + i + 1u); p += 1u) {
        if (pairs[p].z == 0u) {
            continue;
        }
        fs -= pair_out[p].force_on_b.xyz;
        ts += pair_out[p].moment_on_a.xyz;
    }
    return array<vec3<f64>, 2>(fs, ts);
}

// ---- the rebuild: candidates, the near test, the carried histories, gather lists ----

// Whether (i, j) is in the world's sorted excluded list (binary search, as the CPU).
fn excluded(i: u32, j: u32) -> bool {
    var lo = 0u;
    var hi = params.n_excluded;
    while (lo < hi) {
        let mid = (lo + hi) / 2u;
        let e = vec2<u32>(topo[params.excluded_at + 2u * mid], topo[params.excluded_at + 2u * mid + 1u]);
        if (e.x < i || (e.x == i && e.y < j)) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return lo < params.n_excluded && topo[params.excluded_at + 2u * lo] == i
        && topo[params.excluded_at + 2u * lo + 1u] == j;
}

// The candidates (i, j > i) of body i: the CPU's sphere pairs (cells of 2 r_max + skin,
// |c_i - c_j| < r_i + r_j + skin), less excluded and bonded pairs; counted, or written
// from `at` on (`write`).
fn candidates_of(i: u32, write: bool, at: u32) -> u32 {
    let b = bodies[i];
    let ci = cell_of(b.x.xyz);
    let skin = 2.0 * params.half_skin;
    var found_n = 0u;
    for (var dx = -1; dx <= 1; dx += 1) {
        for (var dy = -1; dy <= 1; dy += 1) {
            for (var dz = -1; dz <= 1; dz += 1) {
                let key = ci + vec3<i32>(dx, dy, dz);
                var j = atomicLoad(&grid[bucket(key)]);
                while (j != NONE) {
                    let o = bodies[j];
                    // A bucket holds every cell hashed to it: take j only in its own cell.
                    if (j > i && all(cell_of(o.x.xyz) == key)) {
                        let reach = b.l.w + o.l.w + skin;
                        let d = b.x.xyz - o.x.xyz;
                        if (dot(d, d) < reach * reach && !excluded(i, j) && !bonded(i, j)) {
                            if (write) {
                                sstore(s_cand() + 2u * (at + found_n), i);
                                sstore(s_cand() + 2u * (at + found_n) + 1u, j);
                            }
                            found_n += 1u;
                        }
                    }
                    j = atomicLoad(&grid[params.grid_mask + 1u + j]);
                }
            }
        }
    }
    return found_n;
}

@compute @workgroup_size(64)
fn pair_count(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat(gid, nwg);
    if (i >= params.n_bodies) {
        return;
    }
    var n = 0u;
    if (in_grid(i)) {
        n = candidates_of(i, false, 0u);
    }
    sstore(s_counts() + i, n);
}

// An exclusive prefix sum of the `len` words of scratch from `base` on, in place, the
// total written after them (one workgroup of 256: integer sums, so exact in any order).
var<workgroup> scan_part: array<u32, 256>;

fn scan_region(base: u32, len: u32, t: u32) {
    let per = (len + 255u) / 256u;
    let lo = min(t * per, len);
    let hi = min(lo + per, len);
    var s = 0u;
    for (var k = lo; k < hi; k += 1u) {
        s += sload(base + k);
    }
    scan_part[t] = s;
    workgroupBarrier();
    if (t == 0u) {
        var run = 0u;
        for (var k = 0u; k < 256u; k += 1u) {
            let v = scan_part[k];
            scan_part[k] = run;
            run += v;
        }
        sstore(base + len, run);
    }
    workgroupBarrier();
    var run = scan_part[t];
    for (var k = lo; k < hi; k += 1u) {
        let v = sload(base + k);
        sstore(base + k, run);
        run += v;
    }
}

@compute @workgroup_size(256)
fn scan_counts(@builtin(local_invocation_index) t: u32) {
    scan_region(s_counts(), params.n_bodies, t);
    // Thread 0 wrote the total itself.
    if (t == 0u) {
        atomicStore(&control[C_CANDIDATES], sload(s_counts() + params.n_bodies));
    }
}

// Per body: its candidates written at its prefix, sorted by j (`sphere_pairs`' order).
@compute @workgroup_size(64)
fn pair_fill(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat(gid, nwg);
    if (i >= params.n_bodies || !in_grid(i)) {
        return;
    }
    let at = sload(s_counts() + i);
    let n = candidates_of(i, true, at);
    let base = s_cand() + 2u * at + 1u;
    for (var k = 1u; k < n; k += 1u) {
        let v = sload(base + 2u * k);
        var m = k;
        while (m > 0u && sload(base + 2u * (m - 1u)) > v) {
            sstore(base + 2u * m, sload(base + 2u * (m - 1u)));
            m -= 1u;
        }
        sstore(base + 2u * m, v);
    }
}

// Per candidate: kept where the cores, both radii grown by half the skin, have a contact
// (`rebuild`'s `near`).
@compute @workgroup_size(64)
fn pair_near(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let c = flat(gid, nwg);
    if (c >= atomicLoad(&control[C_CANDIDATES])) {
        return;
    }
    let i = sload(s_cand() + 2u * c);
    let j = sload(s_cand() + 2u * c + 1u);
    let a = bodies[i];
    let b = bodies[j];
    let hs = params.half_skin;
    stop_at_first = true;
    n_found = 0u;
    overflow = false;
    if (!spheres_apart(a, b, hs)) {
        narrow(core_of(i), a.xr.w + hs, core_of(j), b.xr.w + hs);
    }
    sstore(s_keep() + c, u32(n_found > 0u));
}

@compute @workgroup_size(256)
fn scan_keep(@builtin(local_invocation_index) t: u32) {
    scan_region(s_keep(), atomicLoad(&control[C_CANDIDATES]), t);
}

// Per kept candidate: the new pair at its prefix, with the history of the same pair in
// the old list (binary search: both lists are sorted), as `PairHistory::rebuild`.
@compute @workgroup_size(64)
fn pair_compact(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let c = flat(gid, nwg);
    if (c >= atomicLoad(&control[C_CANDIDATES])) {
        return;
    }
    let at = sload(s_keep() + c);
    if (sload(s_keep() + c + 1u) == at) {
        return;
    }
    let i = sload(s_cand() + 2u * c);
    let j = sload(s_cand() + 2u * c + 1u);
    let n_old = atomicLoad(&control[C_NPAIRS]);
    let lo = prev_lower_bound(false, n_old, i, j);
    var n = 0u;
    var witness = 0u;
    if (lo < n_old && pairs_prev[lo].x == i && pairs_prev[lo].y == j) {
        n = min(pairs_prev[lo].z, MAX_CONTACTS);
        witness = pairs_prev[lo].w;
        for (var k = 0u; k < n; k += 1u) {
            hist[at * MAX_CONTACTS + k] = hist_prev[lo * MAX_CONTACTS + k];
        }
    }
    pairs[at] = vec4<u32>(i, j, n, witness);
}

// Pair k of the list before the last rebuild: the body pairs, or the wall pairs (`wall`).
fn prev_pair(wall: bool, k: u32) -> vec4<u32> {
    if (wall) {
        return wpairs_prev[k];
    }
    return pairs_prev[k];
}

// The first of the n (sorted) pairs before the last rebuild not below (i, j).
fn prev_lower_bound(wall: bool, n: u32, i: u32, j: u32) -> u32 {
    var lo = 0u;
    var hi = n;
    while (lo < hi) {
        let mid = (lo + hi) / 2u;
        let q = prev_pair(wall, mid);
        if (q.x < i || (q.x == i && q.y < j)) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return lo;
}

@compute @workgroup_size(1)
fn pairs_commit() {
    let total = sload(s_keep() + atomicLoad(&control[C_CANDIDATES]));
    atomicStore(&control[C_NPAIRS], total);
}

// The gather lists of the current pair list (at the upload and after each rebuild).
@compute @workgroup_size(64)
fn adj_clear(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat(gid, nwg);
    if (i <= params.n_bodies) {
        sstore(s_adjn() + i, 0u);
    }
    if (i < params.n_bodies) {
        sstore(s_adjc() + i, 0u);
    }
}

@compute @workgroup_size(64)
fn adj_count(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = flat(gid, nwg);
    if (p < atomicLoad(&control[C_NPAIRS])) {
        atomicAdd(&scratch[s_adjn() + pairs[p].y], 1u);
    }
}

@compute @workgroup_size(256)
fn scan_adj(@builtin(local_invocation_index) t: u32) {
    scan_region(s_adjn(), params.n_bodies, t);
}

@compute @workgroup_size(64)
fn adj_fill(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = flat(gid, nwg);
    if (p < atomicLoad(&control[C_NPAIRS])) {
        let j = pairs[p].y;
        let k = atomicAdd(&scratch[s_adjc() + j], 1u);
        sstore(s_adj() + sload(s_adjn() + j) + k, p);
    }
}

// Per body: its second-side pairs sorted (pair order), and the first of its first-side
// pairs (lower bound in the sorted list).
@compute @workgroup_size(64)
fn adj_sort(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat(gid, nwg);
    let n_pairs = atomicLoad(&control[C_NPAIRS]);
    if (i == 0u) {
        sstore(s_first() + params.n_bodies, n_pairs);
    }
    if (i >= params.n_bodies) {
        return;
    }
    sort_scratch(s_adj() + sload(s_adjn() + i), sload(s_adjn() + i + 1u) - sload(s_adjn() + i));
    sstore(s_first() + i, first_pair_of(false, n_pairs, i));
}

// Sorts the n scratch words from base, ascending (insertion sort: the lists are short).
fn sort_scratch(base: u32, n: u32) {
    for (var k = 1u; k < n; k += 1u) {
        let v = sload(base + k);
        var m = k;
        while (m > 0u && sload(base + m - 1u) > v) {
            sstore(base + m, sload(base + m - 1u));
            m -= 1u;
        }
        sstore(base + m, v);
    }
}

// The first of the n (sorted) current pairs whose first body is not below i: the body
// pairs, or the wall pairs (`wall`).
fn first_pair_of(wall: bool, n: u32, i: u32) -> u32 {
    var lo = 0u;
    var hi = n;
    while (lo < hi) {
        let mid = (lo + hi) / 2u;
        var first = pairs[mid].x;
        if (wall) {
            first = wpairs[mid].x;
        }
        if (first < i) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return lo;
}
