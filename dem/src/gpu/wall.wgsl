// Body-wall contacts on the device, in f64: the WGSL twin of `krossa_contact`'s
// `wall_contacts` and `closest_on_triangle` (`contact/src/wall.rs`), of the exact test
// of `triangle_pairs` (`contact/src/broad.rs`), and of the wall part of `cpu/forces.rs`
// (each wall pair through the wall law, the per-body gather in wall-pair order, the
// per-wall loads, sample sums, triangle forces and Archard wear summed in wall-pair and
// contact order). Appended to `contact.wgsl` (its narrow-phase helpers, `Found`, `Hist`).
//
// The walls' poses are not computed here: the host poses every wall at every step of a
// batch with the CPU's own code (`Wall::pose_at`, `Wall::placement`) and uploads them as
// a table (`wall_table`, one entry of `params.table_stride` vec4s per step): the step's
// wall displacement since the last rebuild, then per wall its reference point's motion,
// posed vertices, triangle normals, triangle bounding spheres and edge into-vectors.

// Control words of the walls (after those of `step.wgsl`).
const C_NWPAIRS: u32 = 12u;       // (body, wall) pairs in the wall-pair list
const C_NWTRIS: u32 = 13u;        // candidate triangles of those pairs
const C_TABLE_BASE: u32 = 14u;    // the device step of the table's first entry
const C_NEW_WPAIRS: u32 = 15u;    // the rebuild's wall pairs (counted)
const C_NEW_WTRIS: u32 = 16u;     // the rebuild's candidate triangles (counted)
const C_OVERFLOW_WPAIR: u32 = 17u; // first wall pair with more than MAX_CONTACTS contacts

const WHY_WALL_OVERFLOW: u32 = 64u; // a wall pair has more contacts than the device keeps

// vec4s of `wout` per wall pair: force on the wall, moment on the body, moment on the
// wall, then per contact (force on the wall, F_n) and (F_n |v_slip|, triangle, 0, 0).
const WOUT_STRIDE: u32 = 35u;

// Per wall, a header of 16 words (nv, nt, ne, tris_at, tri_edges_at, edges_at, vfeat_at,
// table_at, acc_at, grid_at), then its triangles (3 vertex ids), triangle edges (3 edge
// ids), edges (v0, v1, first triangle, feature), vertex feature flags and, where grid_at
// is not 0, its rest-frame triangle grid (`layout::triangle_grid`: origin and cell side
// as f32 bits, cells per axis, cell starts, triangles by cell, each triangle's first
// cell).
@group(0) @binding(17) var<storage, read> wall_topo: array<u32>;
@group(0) @binding(18) var<storage, read> wall_table: array<vec4<f64>>;
// The wall-pair list (body, wall, history length | triangle count << 8, first
// triangle), sorted by (body, wall), and the one before the last rebuild.
@group(0) @binding(19) var<storage, read_write> wpairs: array<vec4<u32>>;
@group(0) @binding(20) var<storage, read> wpairs_prev: array<vec4<u32>>;
@group(0) @binding(21) var<storage, read_write> wtris: array<u32>;
@group(0) @binding(22) var<storage, read_write> whist: array<Hist>;
@group(0) @binding(23) var<storage, read> whist_prev: array<Hist>;
@group(0) @binding(24) var<storage, read_write> wout: array<vec4<f64>>;
// Per wall 12 words (its load: force, moment; its sample sums: force, moment), then per
// triangle 5 (force sum xyz, normal-force sum, wear work) from the wall's acc_at.
@group(0) @binding(25) var<storage, read_write> wacc: array<f64>;

struct Wall {
    nv: u32,
    nt: u32,
    ne: u32,
    tris_at: u32,
    tri_edges_at: u32,
    edges_at: u32,
    vfeat_at: u32,
    table_at: u32,
    acc_at: u32,
    grid_at: u32,
}

fn wall_of(w: u32) -> Wall {
    let h = 16u * w;
    return Wall(
        wall_topo[h], wall_topo[h + 1u], wall_topo[h + 2u], wall_topo[h + 3u],
        wall_topo[h + 4u], wall_topo[h + 5u], wall_topo[h + 6u], wall_topo[h + 7u],
        wall_topo[h + 8u], wall_topo[h + 9u],
    );
}

// The first vec4 of the table entry of the step being taken.
fn step_base() -> u32 {
    return (atomicLoad(&control[C_STEP]) - atomicLoad(&control[C_TABLE_BASE]))
        * params.table_stride;
}

// The largest wall-vertex displacement since the last rebuild (`moved_since_rebuild`).
fn wall_moved() -> f64 {
    return wall_table[step_base()].x;
}

fn wvtx(wl: Wall, sb: u32, v: u32) -> vec3<f64> {
    return wall_table[sb + wl.table_at + 3u + v].xyz;
}
fn wnrm(wl: Wall, sb: u32, t: u32) -> vec3<f64> {
    return wall_table[sb + wl.table_at + 3u + wl.nv + t].xyz;
}
fn wsphere(wl: Wall, sb: u32, t: u32) -> vec4<f64> {
    return wall_table[sb + wl.table_at + 3u + wl.nv + wl.nt + t];
}
fn winto(wl: Wall, sb: u32, e: u32, k: u32) -> vec3<f64> {
    return wall_table[sb + wl.table_at + 3u + wl.nv + 2u * wl.nt + 2u * e + k].xyz;
}
// Column k of the wall's rotation at the step, w the translation's component k.
fn wframe(wl: Wall, sb: u32, k: u32) -> vec4<f64> {
    return wall_table[sb + wl.table_at + 3u + wl.nv + 2u * wl.nt + 2u * wl.ne + k];
}
fn wtri(wl: Wall, t: u32) -> vec3<u32> {
    let a = wl.tris_at + 3u * t;
    return vec3<u32>(wall_topo[a], wall_topo[a + 1u], wall_topo[a + 2u]);
}
fn wtri_edge(wl: Wall, t: u32, k: u32) -> u32 {
    return wall_topo[wl.tri_edges_at + 3u * t + k];
}
fn wedge(wl: Wall, e: u32) -> vec4<u32> {
    let a = wl.edges_at + 4u * e;
    return vec4<u32>(wall_topo[a], wall_topo[a + 1u], wall_topo[a + 2u], wall_topo[a + 3u]);
}
fn wvfeat(wl: Wall, v: u32) -> bool {
    return wall_topo[wl.vfeat_at + v] != 0u;
}

struct TriClosest {
    q: vec3<f64>,
    feat: u32,     // 0 face, 8 + k edge k, 16 + k corner k
}

// `closest_on_triangle` (Ericson 5.1.5), branch for branch.
fn closest_on_triangle(p: vec3<f64>, a: vec3<f64>, b: vec3<f64>, c: vec3<f64>) -> TriClosest {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if (d1 <= 0.0 && d2 <= 0.0) {
        return TriClosest(a, 16u);
    }
    let bp = p - b;
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if (d3 >= 0.0 && d4 <= d3) {
        return TriClosest(b, 17u);
    }
    let vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
        let v = d1 / (d1 - d3);
        return TriClosest(a + ab * v, 8u);
    }
    let cp = p - c;
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if (d6 >= 0.0 && d5 <= d6) {
        return TriClosest(c, 18u);
    }
    let vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
        let w = d2 / (d2 - d6);
        return TriClosest(a + ac * w, 10u);
    }
    let va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return TriClosest(b + (c - b) * w, 9u);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    return TriClosest(a + ab * v + ac * w, 0u);
}

// The smallest feature vertex (edges: feature edge) of the candidate triangles above
// `last` (`first`: any), NONE when none is left: the CPU's sorted, deduplicated id list
// walked in order without an array.
fn next_wall_feature(wl: Wall, t0: u32, nt: u32, edges: bool, first: bool, last: u32) -> u32 {
    var next = NONE;
    for (var k = 0u; k < nt; k += 1u) {
        let t = wtris[t0 + k];
        let tri = wtri(wl, t);
        for (var m = 0u; m < 3u; m += 1u) {
            var id = tri[m];
            var feature = wvfeat(wl, id);
            if (edges) {
                id = wtri_edge(wl, t, m);
                feature = wedge(wl, id).w != 0u;
            }
            if (feature && (first || id > last) && id < next) {
                next = id;
            }
        }
    }
    return next;
}

var<private> found_tri: array<u32, MAX_CONTACTS>;

fn push_wall(key: vec2<u32>, point: vec3<f64>, normal: vec3<f64>, distance: f64,
             overlap: f64, r_star: f64, tri: u32) {
    if (n_found < MAX_CONTACTS) {
        found_tri[n_found] = tri;
    }
    push_contact(key, point, normal, distance, overlap, r_star);
}

// `wall_contacts`: the contacts of core c (dilation r_a) with the candidate triangles
// wtris[t0 .. t0 + nt] of wall wl (dilation r_w), posed at table entry sb.
fn wall_narrow(c: Core, r_a: f64, wl: Wall, sb: u32, t0: u32, nt: u32, r_w: f64) {
    n_found = 0u;
    overflow = false;
    let range = r_a + r_w;
    var centre = vec3<f64>(0.0);
    for (var k = 0u; k < c.nv; k += 1u) {
        centre += vtx(c, k);
    }
    centre = centre / f64(max(c.nv, 1u));
    var radius: f64 = 0.0;
    for (var k = 0u; k < c.nv; k += 1u) {
        radius = max(radius, length(vtx(c, k) - centre));
    }
    // Body vertices: the closest point over all candidate triangles.
    for (var i = 0u; i < c.nv; i += 1u) {
        feat_a[i] = NONE;
        let p = vtx(c, i);
        var have = false;
        var bd: f64 = 0.0;
        var bq = vec3<f64>(0.0);
        var bt = 0u;
        var bf = 0u;
        for (var k = 0u; k < nt; k += 1u) {
            let t = wtris[t0 + k];
            let tri = wtri(wl, t);
            let a = wvtx(wl, sb, tri.x);
            let s = dot(wnrm(wl, sb, t), p - a);
            if (abs(s) >= range) {
                continue;
            }
            let cl = closest_on_triangle(p, a, wvtx(wl, sb, tri.y), wvtx(wl, sb, tri.z));
            let dq = p - cl.q;
            let d2 = dot(dq, dq);
            if (!have || d2 < bd) {
                have = true;
                bd = d2;
                bq = cl.q;
                bt = t;
                bf = cl.feat;
            }
        }
        if (!have) {
            continue;
        }
        let d = sqrt(bd);
        if (d >= range || d <= 0.0) {
            continue;
        }
        if (bf >= 16u) {
            feat_a[i] = wtri(wl, bt)[bf - 16u];
        }
        let normal = (bq - p) / d;
        let overlap = range - d;
        push_wall(feature_key(0u, i, 0u), p + normal * (r_a - 0.5 * overlap), normal, d,
                  overlap, vertex_r_star(r_a, r_w), bt);
        if (overflow) {
            return;
        }
    }
    // Convex wall vertices against the core, in ascending order.
    var first = true;
    var v = NONE;
    loop {
        v = next_wall_feature(wl, t0, nt, false, first, v);
        first = false;
        if (v == NONE) {
            break;
        }
        let p = wvtx(wl, sb, v);
        if (length(p - centre) >= radius + range) {
            continue;
        }
        let cl = closest_on(c, p, range);
        if (!cl.found) {
            continue;
        }
        if ((cl.feature & 0xc0000000u) == F_VERTEX && feat_a[cl.feature & 0x3fffffffu] == v) {
            continue;
        }
        var tri_of = wtris[t0];
        for (var k = 0u; k < nt; k += 1u) {
            let t = wtris[t0 + k];
            if (any(wtri(wl, t) == vec3<u32>(v))) {
                tri_of = t;
                break;
            }
        }
        let overlap = range - cl.distance;
        push_wall(feature_key(1u, v, 0u), cl.point + cl.normal * (r_a - 0.5 * overlap),
                  cl.normal, cl.distance, overlap, vertex_r_star(r_w, r_a), tri_of);
        if (overflow) {
            return;
        }
    }
    // Body edges x convex wall edges (`edge_edge`: interior closest points, both cones).
    if (next_wall_feature(wl, t0, nt, true, true, 0u) == NONE) {
        return;
    }
    for (var ea = 0u; ea < c.ne; ea += 1u) {
        let ev = edge_v(c, ea);
        let p1 = vtx(c, ev.x);
        let q1 = vtx(c, ev.y);
        let lo = min(p1, q1) - vec3<f64>(range);
        let hi = max(p1, q1) + vec3<f64>(range);
        let d1 = q1 - p1;
        let a1 = dot(d1, d1);
        let s = edge_sign(c, ea) * edge_inv_len(c, ea);
        let fa = edge_faces(c, ea);
        let ta0 = cross(nrm(c, fa.x), d1) * s;
        let ta1 = cross(d1, nrm(c, fa.y)) * s;
        var efirst = true;
        var e = NONE;
        loop {
            e = next_wall_feature(wl, t0, nt, true, efirst, e);
            efirst = false;
            if (e == NONE) {
                break;
            }
            let we = wedge(wl, e);
            let p2 = wvtx(wl, sb, we.x);
            let q2 = wvtx(wl, sb, we.y);
            if (any(max(p2, q2) < lo) || any(min(p2, q2) > hi)) {
                continue;
            }
            let d2 = q2 - p2;
            let seg = segment_interior(p1, d1, a1, p2, d2, dot(d2, d2));
            if (!seg.ok) {
                continue;
            }
            let diff = seg.qb - seg.pa;
            let dd = length(diff);
            if (dd >= range || dd <= 0.0) {
                continue;
            }
            let u = diff / dd;
            if (dot(ta0, u) > CONE_TOL || dot(ta1, u) > CONE_TOL
                || dot(winto(wl, sb, e, 0u), -u) > CONE_TOL
                || dot(winto(wl, sb, e, 1u), -u) > CONE_TOL) {
                continue;
            }
            let overlap = range - dd;
            push_wall(feature_key(2u, ea, e), seg.pa + u * (r_a - 0.5 * overlap), u, dd,
                      overlap, 0.25 * (r_a + r_w), we.z);
            if (overflow) {
                return;
            }
        }
    }
}

// ---- each step: the narrow phase and the wall law per wall pair ----

@compute @workgroup_size(64)
fn wall_contacts(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = flat(gid, nwg);
    if (p >= atomicLoad(&control[C_NWPAIRS]) || latched()) {
        return;
    }
    let pr = wpairs[p];
    let i = pr.x;
    let a = bodies[i];
    let wl = wall_of(pr.y);
    let sb = step_base();
    let n_old = min(pr.z & 0xffu, MAX_CONTACTS);
    let tri_len = pr.z >> 8u;
    for (var k = 0u; k < n_old; k += 1u) {
        old_hist[k] = whist[p * MAX_CONTACTS + k];
    }
    n_found = 0u;
    overflow = false;
    stop_at_first = false;
    let m0 = wall_table[sb + wl.table_at];
    if (a.v.w != 0.0) {
        wall_narrow(core_of(i), a.xr.w, wl, sb, pr.w, tri_len, m0.w);
    }
    if (overflow) {
        atomicMin(&control[C_OVERFLOW_WPAIR], p);
        latch(WHY_WALL_OVERFLOW);
        return;
    }
    let law = params.wall;
    let scales = pair_scales(law, a.x.w);
    let per_k = scales.x;
    let sqrt_kappa = scales.y;
    let w_pos = m0.xyz;
    let w_vel = wall_table[sb + wl.table_at + 1u].xyz;
    let w_omega = wall_table[sb + wl.table_at + 2u].xyz;
    let base = p * WOUT_STRIDE;
    var force = vec3<f64>(0.0);
    var moment_a = vec3<f64>(0.0);
    var moment_w = vec3<f64>(0.0);
    var penetrations = 0u;
    for (var k = 0u; k < n_found; k += 1u) {
        let c = found[k];
        let xi = old_spring(n_old, c.key);
        let rv = velocity_at(w_pos, w_vel, w_omega, c.point)
            - velocity_at(a.x.xyz, a.v.xyz, a.w.xyz, c.point);
        let kin = ContactKinematics(c.overlap, c.r_star, c.normal, rv);
        let r = contact_force_scaled(law, kin, per_k, sqrt_kappa, xi, params.dt);
        whist[p * MAX_CONTACTS + k] = Hist(r.xi, c.key);
        force += r.force;
        moment_a += cross(c.point - a.x.xyz, -r.force);
        moment_w += cross(c.point - w_pos, r.force);
        // Archard: F_n and F_n |v_slip| (the wall surface relative to the body's).
        let f_n = max(dot(r.force, c.normal), 0.0);
        let slip = rv - c.normal * dot(c.normal, rv);
        wout[base + 3u + 2u * k] = vec4<f64>(r.force, f_n);
        wout[base + 4u + 2u * k] = vec4<f64>(f_n * length(slip), f64(found_tri[k]), 0.0, 0.0);
        if (c.core_distance < 0.0) {
            penetrations += 1u;
        }
    }
    wout[base] = vec4<f64>(force, 0.0);
    wout[base + 1u] = vec4<f64>(moment_a, 0.0);
    wout[base + 2u] = vec4<f64>(moment_w, 0.0);
    wpairs[p] = vec4<u32>(i, pr.y, n_found | (tri_len << 8u), pr.w);
    if (penetrations > 0u) {
        atomicAdd(&control[C_PENETRATIONS], penetrations);
    }
}

// The wall forces on body i in wall-pair order (added by `gather_kick` after its body
// contacts, before its bonds: the CPU's order).
fn wall_sum(i: u32, f: vec3<f64>, t: vec3<f64>) -> array<vec3<f64>, 2> {
    var fs = f;
    var ts = t;
    let n = atomicLoad(&control[C_NWPAIRS]);
    for (var p = first_pair_of(true, n, i); p < n && wpairs[p].x == i; p += 1u) {
        if ((wpairs[p].z & 0xffu) == 0u) {
            continue;
        }
        fs -= wout[p * WOUT_STRIDE].xyz;
        ts += wout[p * WOUT_STRIDE + 1u].xyz;
    }
    return array<vec3<f64>, 2>(fs, ts);
}

// The per-wall loads in two levels, so that no invocation walks the whole list: the
// wall-pair list cut into W_CHUNKS chunks of ceil(n / W_CHUNKS) consecutive pairs; per
// (chunk, wall) the sum of the chunk's pairs of that wall in list order (`wall_partial`),
// then per wall the sum of its chunk sums in chunk order (`wall_reduce`). Deterministic;
// the CPU sums the same terms in list order (the two agree to round-off). W_CHUNKS is
// prepended by `step_shader_source` from `gpu/mod.rs`'s constant, which sizes the dispatch.

// f64 words of `wacc` before the chunk sums (per wall 12, per triangle 5).
fn wacc_parts() -> u32 {
    let last = wall_of(params.n_walls - 1u);
    return last.acc_at + 5u * last.nt;
}

// The global index of triangle 0 of wall `wl` (triangles numbered wall after wall).
fn first_tri(wl: Wall) -> u32 {
    return (wl.acc_at - 12u * params.n_walls) / 5u;
}

// The step's dispatch after the forces, one index space: per body its gather and second
// kick (`gather_kick`), per (chunk, wall) the load's chunk sums (`wall_partial`), per
// triangle its sums (`wall_tri_sums`), and one invocation that closes the step
// (`finish_step`). None of them latches, and none reads what another writes (the bodies;
// the chunk sums; the triangle sums; the control words), so one dispatch does all four
// (four dispatches before: launches are what a small chamber's step costs). The first
// three do nothing in a latched step; the index ranges are checked here only.
@compute @workgroup_size(64)
fn gather_sums(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let g = flat(gid, nwg);
    let n = params.n_bodies;
    let parts = W_CHUNKS * params.n_walls;
    let tris = n_tris();
    if (g == n + parts + tris) {
        finish_step();
    } else if (g > n + parts + tris || latched()) {
        return;
    } else if (g < n) {
        gather_kick(g);
    } else if (g < n + parts) {
        wall_partial(g - n);
    } else {
        wall_tri_sums(g - n - parts);
    }
}

// Per (chunk, wall) g < W_CHUNKS n_walls: the force on the wall and the moment on it over
// the chunk's pairs.
fn wall_partial(g: u32) {
    let c = g / params.n_walls;
    let w = g % params.n_walls;
    let n = atomicLoad(&control[C_NWPAIRS]);
    let per = (n + W_CHUNKS - 1u) / W_CHUNKS;
    let lo = min(c * per, n);
    let hi = min(lo + per, n);
    var force = vec3<f64>(0.0);
    var moment = vec3<f64>(0.0);
    for (var p = lo; p < hi; p += 1u) {
        let pr = wpairs[p];
        if (pr.y != w || (pr.z & 0xffu) == 0u) {
            continue;
        }
        let base = p * WOUT_STRIDE;
        force += wout[base].xyz;
        moment += wout[base + 2u].xyz;
    }
    let at = wacc_parts() + 6u * g;
    for (var k = 0u; k < 3u; k += 1u) {
        wacc[at + k] = force[k];
        wacc[at + 3u + k] = moment[k];
    }
}

// Per triangle (global index): its force, normal-force and wear-work sums, over the wall
// pairs that can put a contact on it (`tri_refs`, in list order) and their contacts in
// order: exactly the CPU's sums (the same terms added in the same order). g < n_tris().
fn wall_tri_sums(g: u32) {
    let lo = sload(s_tref_n() + g);
    let hi = sload(s_tref_n() + g + 1u);
    if (lo == hi) {
        return;
    }
    let at = 12u * params.n_walls + 5u * g;
    var f = vec3<f64>(wacc[at], wacc[at + 1u], wacc[at + 2u]);
    var f_n = wacc[at + 3u];
    var work = wacc[at + 4u];
    var last = NONE;
    for (var r = lo; r < hi; r += 1u) {
        let p = sload(s_tref() + r);
        if (p == last) {
            continue;
        }
        last = p;
        let pr = wpairs[p];
        let len = pr.z & 0xffu;
        let t = g - first_tri(wall_of(pr.y));
        let base = p * WOUT_STRIDE;
        for (var k = 0u; k < len; k += 1u) {
            let c1 = wout[base + 4u + 2u * k];
            if (u32(c1.y) != t) {
                continue;
            }
            let c0 = wout[base + 3u + 2u * k];
            f += c0.xyz;
            f_n += c0.w;
            work += c1.x * params.dt;
        }
    }
    wacc[at] = f.x;
    wacc[at + 1u] = f.y;
    wacc[at + 2u] = f.z;
    wacc[at + 3u] = f_n;
    wacc[at + 4u] = work;
}

// Per wall (one invocation each): its load (force, moment about its reference point) as
// the sum of its chunk sums, and its sample sums.
@compute @workgroup_size(64)
fn wall_reduce(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let w = flat(gid, nwg);
    if (w >= params.n_walls || latched()) {
        return;
    }
    var force = vec3<f64>(0.0);
    var moment = vec3<f64>(0.0);
    let parts = wacc_parts();
    for (var c = 0u; c < W_CHUNKS; c += 1u) {
        let at = parts + 6u * (c * params.n_walls + w);
        force += vec3<f64>(wacc[at], wacc[at + 1u], wacc[at + 2u]);
        moment += vec3<f64>(wacc[at + 3u], wacc[at + 4u], wacc[at + 5u]);
    }
    let l = 12u * w;
    for (var k = 0u; k < 3u; k += 1u) {
        wacc[l + k] = force[k];
        wacc[l + 3u + k] = moment[k];
        wacc[l + 6u + k] += force[k];
        wacc[l + 9u + k] += moment[k];
    }
}

// ---- the rebuild: the wall pairs and their candidate triangles ----

fn s_wall_t() -> u32 { return s_adj() + atomicLoad(&control[C_CAP]); }
fn s_wall_p() -> u32 { return s_wall_t() + params.n_bodies + 1u; }
// Per triangle (global index) the first of its references (n_tris() + 1: the scan), the
// fill cursors, then the references: per triangle the wall pairs that can put a contact
// on it, sorted (a pair may appear twice in a row: counted once). Built after the wall
// pairs (`tref_*`) and kept until the next rebuild.
fn s_tref_n() -> u32 { return s_wall_p() + params.n_bodies + 1u; }
fn s_tref_c() -> u32 { return s_tref_n() + n_tris() + 1u; }
fn s_tref() -> u32 { return s_tref_c() + n_tris(); }

// Triangles of all walls.
fn n_tris() -> u32 {
    if (params.n_walls == 0u) {
        return 0u;
    }
    let last = wall_of(params.n_walls - 1u);
    return first_tri(last) + last.nt;
}

// `triangle_pairs`' exact test of triangle t for a body centred at x: |x - m_t| < reach +
// r_t and the triangle within reach.
fn tri_within(wl: Wall, sb: u32, t: u32, x: vec3<f64>, reach: f64) -> bool {
    let sp = wsphere(wl, sb, t);
    if (!(length(x - sp.xyz) < reach + sp.w)) {
        return false;
    }
    let tri = wtri(wl, t);
    let cl = closest_on_triangle(x, wvtx(wl, sb, tri.x), wvtx(wl, sb, tri.y),
                                 wvtx(wl, sb, tri.z));
    return length(cl.q - x) < reach;
}

// The triangles of wall wl within reach of x (`tri_within`) found through its rest-frame
// grid: x taken into the rest frame, the cells of its reach box (padded so that the
// transform's round-off loses nothing), each triangle tested in the first cell it shares
// with that box only (so once); counted, or written from wtris[at] on and sorted there
// (`write`), so the list is the brute force's, in triangle order.
fn grid_candidates(wl: Wall, sb: u32, x: vec3<f64>, reach: f64, write: bool, at: u32) -> u32 {
    let g = wl.grid_at;
    let origin = vec3<f64>(f64(bitcast<f32>(wall_topo[g])), f64(bitcast<f32>(wall_topo[g + 1u])),
                           f64(bitcast<f32>(wall_topo[g + 2u])));
    let h = f64(bitcast<f32>(wall_topo[g + 3u]));
    let dims = vec3<i32>(i32(wall_topo[g + 4u]), i32(wall_topo[g + 5u]), i32(wall_topo[g + 6u]));
    let starts = g + 7u;
    let n_cells = u32(dims.x * dims.y * dims.z);
    let cell_tris = starts + n_cells + 1u;
    let firsts = cell_tris + wall_topo[starts + n_cells];
    let f0 = wframe(wl, sb, 0u);
    let f1 = wframe(wl, sb, 1u);
    let f2 = wframe(wl, sb, 2u);
    let d = x - vec3<f64>(f0.w, f1.w, f2.w);
    let rest = vec3<f64>(dot(f0.xyz, d), dot(f1.xyz, d), dot(f2.xyz, d));
    let scale = max(max(abs(x.x), abs(x.y)), abs(x.z)) + max(max(abs(f0.w), abs(f1.w)), abs(f2.w))
        + h * f64(max(max(dims.x, dims.y), dims.z));
    let grow = reach * (1.0 + 1e-9) + 1e-12 * scale;
    let top = dims - vec3<i32>(1);
    // Cells as f64 before the conversion, clamped, so that a far body cannot overflow.
    let lo_f = floor((rest - vec3<f64>(grow) - origin) / h);
    let hi_f = floor((rest + vec3<f64>(grow) - origin) / h);
    if (hi_f.x < 0.0 || hi_f.y < 0.0 || hi_f.z < 0.0 || lo_f.x > f64(top.x)
        || lo_f.y > f64(top.y) || lo_f.z > f64(top.z)) {
        return 0u;
    }
    let lo = clamp(vec3<i32>(max(lo_f, vec3<f64>(0.0))), vec3<i32>(0), top);
    let hi = clamp(vec3<i32>(min(hi_f, vec3<f64>(top))), vec3<i32>(0), top);
    var n = 0u;
    for (var cz = lo.z; cz <= hi.z; cz += 1) {
        for (var cy = lo.y; cy <= hi.y; cy += 1) {
            for (var cx = lo.x; cx <= hi.x; cx += 1) {
                let c = u32((cz * dims.y + cy) * dims.x + cx);
                for (var k = wall_topo[starts + c]; k < wall_topo[starts + c + 1u]; k += 1u) {
                    let t = wall_topo[cell_tris + k];
                    let fw = wall_topo[firsts + t];
                    let tf = vec3<i32>(i32(fw & 1023u), i32((fw >> 10u) & 1023u), i32(fw >> 20u));
                    if (any(max(tf, lo) != vec3<i32>(cx, cy, cz))) {
                        continue;
                    }
                    if (tri_within(wl, sb, t, x, reach)) {
                        if (write) {
                            wtris[at + n] = t;
                        }
                        n += 1u;
                    }
                }
            }
        }
    }
    if (write) {
        // Ascending, as the brute force finds them (insertion sort: the lists are short).
        for (var k = 1u; k < n; k += 1u) {
            let v = wtris[at + k];
            var m = k;
            while (m > 0u && wtris[at + m - 1u] > v) {
                wtris[at + m] = wtris[at + m - 1u];
                m -= 1u;
            }
            wtris[at + m] = v;
        }
    }
    return n;
}

// The candidate triangles of body i, wall by wall (`triangle_pairs`' exact test:
// |c - m_t| < reach + r_t and the triangle within reach, reach = r_i + skin + r_w), and
// its wall pairs: counted, or written at the body's prefixes (`write`) with the
// histories of the same pairs in the list before.
fn wall_candidates(i: u32, write: bool) -> vec2<u32> {
    let b = bodies[i];
    let x = b.x.xyz;
    let sb = step_base();
    var at_t = 0u;
    var at_p = 0u;
    if (write) {
        at_t = sload(s_wall_t() + i);
        at_p = sload(s_wall_p() + i);
    }
    var n_t = 0u;
    var n_p = 0u;
    let n_old = atomicLoad(&control[C_NWPAIRS]);
    for (var w = 0u; w < params.n_walls; w += 1u) {
        let wl = wall_of(w);
        let reach = b.l.w + (2.0 * params.half_skin + wall_table[sb + wl.table_at].w);
        let start = n_t;
        if (wl.grid_at == 0u) {
            for (var t = 0u; t < wl.nt; t += 1u) {
                if (tri_within(wl, sb, t, x, reach)) {
                    if (write) {
                        wtris[at_t + n_t] = t;
                    }
                    n_t += 1u;
                }
            }
        } else {
            n_t += grid_candidates(wl, sb, x, reach, write, at_t + n_t);
        }
        if (n_t == start) {
            continue;
        }
        if (write) {
            let lo = prev_lower_bound(true, n_old, i, w);
            var h = 0u;
            let slot = at_p + n_p;
            if (lo < n_old && wpairs_prev[lo].x == i && wpairs_prev[lo].y == w) {
                h = min(wpairs_prev[lo].z & 0xffu, MAX_CONTACTS);
                for (var k = 0u; k < h; k += 1u) {
                    whist[slot * MAX_CONTACTS + k] = whist_prev[lo * MAX_CONTACTS + k];
                }
            }
            wpairs[slot] = vec4<u32>(i, w, h | ((n_t - start) << 8u), at_t + start);
        }
        n_p += 1u;
    }
    return vec2<u32>(n_t, n_p);
}

@compute @workgroup_size(64)
fn wall_count(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat(gid, nwg);
    if (i >= params.n_bodies) {
        return;
    }
    var n = vec2<u32>(0u);
    if (in_grid(i)) {
        n = wall_candidates(i, false);
    }
    sstore(s_wall_t() + i, n.x);
    sstore(s_wall_p() + i, n.y);
}

@compute @workgroup_size(256)
fn wall_scan(@builtin(local_invocation_index) t: u32) {
    scan_region(s_wall_t(), params.n_bodies, t);
    workgroupBarrier();
    scan_region(s_wall_p(), params.n_bodies, t);
    // Thread 0 wrote both totals itself.
    if (t == 0u) {
        atomicStore(&control[C_NEW_WTRIS], sload(s_wall_t() + params.n_bodies));
        atomicStore(&control[C_NEW_WPAIRS], sload(s_wall_p() + params.n_bodies));
    }
}

@compute @workgroup_size(64)
fn wall_fill(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat(gid, nwg);
    if (i < params.n_bodies && in_grid(i)) {
        _ = wall_candidates(i, true);
    }
}

@compute @workgroup_size(1)
fn wall_commit() {
    atomicStore(&control[C_NWPAIRS], atomicLoad(&control[C_NEW_WPAIRS]));
    atomicStore(&control[C_NWTRIS], atomicLoad(&control[C_NEW_WTRIS]));
}

// ---- the triangle references of the wall pairs (after each rebuild and the upload) ----

// The triangles wall pair p can put a contact on: its candidates (body vertices, wall
// vertices), and the first triangle of each convex edge of a candidate (edge-edge
// contacts, `wall_contacts`' attribution); counted per triangle, or written.
fn tref_visit(p: u32, write: bool) {
    let pr = wpairs[p];
    let wl = wall_of(pr.y);
    let g0 = first_tri(wl);
    let n_t = pr.z >> 8u;
    for (var s = 0u; s < n_t; s += 1u) {
        let t = wtris[pr.w + s];
        tref_add(g0 + t, p, write);
        for (var k = 0u; k < 3u; k += 1u) {
            let e = wedge(wl, wtri_edge(wl, t, k));
            if (e.w != 0u && e.z != t) {
                tref_add(g0 + e.z, p, write);
            }
        }
    }
}

fn tref_add(g: u32, p: u32, write: bool) {
    if (write) {
        let k = atomicAdd(&scratch[s_tref_c() + g], 1u);
        sstore(s_tref() + sload(s_tref_n() + g) + k, p);
    } else {
        atomicAdd(&scratch[s_tref_n() + g], 1u);
    }
}

@compute @workgroup_size(64)
fn tref_clear(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let g = flat(gid, nwg);
    if (g <= n_tris()) {
        sstore(s_tref_n() + g, 0u);
    }
    if (g < n_tris()) {
        sstore(s_tref_c() + g, 0u);
    }
}

@compute @workgroup_size(64)
fn tref_count(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat(gid, nwg);
    if (k < atomicLoad(&control[C_NWPAIRS])) {
        tref_visit(k, false);
    }
}

@compute @workgroup_size(256)
fn tref_scan(@builtin(local_invocation_index) t: u32) {
    scan_region(s_tref_n(), n_tris(), t);
}

@compute @workgroup_size(64)
fn tref_fill(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat(gid, nwg);
    if (k < atomicLoad(&control[C_NWPAIRS])) {
        tref_visit(k, true);
    }
}

// Per triangle: its references sorted (list order), so the sums run in the CPU's order.
@compute @workgroup_size(64)
fn tref_sort(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let g = flat(gid, nwg);
    if (g >= n_tris()) {
        return;
    }
    let lo = sload(s_tref_n() + g);
    sort_scratch(s_tref() + lo, sload(s_tref_n() + g + 1u) - lo);
}
