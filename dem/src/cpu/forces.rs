//! Contact and bond forces of the CPU step: the body-body and body-wall narrow phase and
//! laws in parallel over fixed chunks of pairs, then the deterministic reduction into the
//! world's forces, wall loads, sample sums, wear record and contact histories.

use glam::DVec3;
use krossa_contact::{
    FeatureContact, HistoryEntry, NarrowScratch, PairCache, PairForce, RigidMotion, WallContact,
    WallScratch, resolve_pair,
};
use krossa_fracture::BodyStates;
use rayon::prelude::*;

use super::CpuScratch;
use super::broad::{pair_contacts_cached, pose_cores, wall_pair_contacts};
use crate::{Bodies, DemError, WallLoad, World};

/// Pairs per parallel task: fixed, so results never depend on the thread count.
pub(super) const CHUNK: usize = 128;

/// What one chunk of pairs produces.
#[derive(Clone, Debug, Default)]
pub(super) struct ChunkOut {
    forces: Vec<PairForce>,
    lens: Vec<u32>,
    history: Vec<HistoryEntry>,
    penetrations: u64,
    triangle_forces: Vec<(u32, DVec3)>,
    /// Per wall contact (beside `triangle_forces`): F_n and F_n |v_slip|.
    triangle_wear: Vec<[f64; 2]>,
    /// Per body pair: its narrow-phase cache after this step.
    pair_cache: Vec<PairCache>,
}

impl ChunkOut {
    fn clear(&mut self) {
        self.forces.clear();
        self.lens.clear();
        self.history.clear();
        self.penetrations = 0;
        self.triangle_forces.clear();
        self.triangle_wear.clear();
        self.pair_cache.clear();
    }

    fn with_capacity(pairs: usize) -> Self {
        Self {
            forces: Vec::with_capacity(pairs),
            lens: Vec::with_capacity(pairs),
            pair_cache: Vec::with_capacity(pairs),
            history: Vec::with_capacity(4 * pairs),
            ..Default::default()
        }
    }
}

/// The rigid motion of body i.
#[inline]
fn motion(b: &Bodies, omega: &[DVec3], i: usize) -> RigidMotion {
    RigidMotion {
        position: b.position[i],
        velocity: b.velocity[i],
        angular_velocity: omega[i],
    }
}

/// The per-body pair lists of the force reduction, from the current pair list.
fn build_adjacency(world: &World, s: &mut CpuScratch) {
    let n = world.state.bodies.len();
    let pairs = &world.state.pairs.pairs;
    let (starts, adj) = &mut s.adjacency;
    starts.clear();
    starts.resize(n + 1, 0);
    for &[i, j] in pairs {
        starts[i as usize + 1] += 1;
        starts[j as usize + 1] += 1;
    }
    for k in 0..n {
        starts[k + 1] += starts[k];
    }
    adj.clear();
    adj.resize(starts[n] as usize, 0);
    let mut fill: Vec<u32> = starts[..n].to_vec();
    for (p, &[i, j]) in pairs.iter().enumerate() {
        for (body, side) in [(i, 0), (j, 1)] {
            adj[fill[body as usize] as usize] = (p as u32) << 1 | side;
            fill[body as usize] += 1;
        }
    }
    s.adjacency_stale = false;
}

/// Evaluates all contact forces at the current state (parallel over fixed chunks of
/// pairs, reduced in pair order: bit-identical for any thread count). `closes_step`:
/// the evaluation ends a step, so its wear power counts for dt in the wear work
/// (evaluations after adding bodies do not: they repeat an instant).
///
/// # Errors
/// The bond law's errors.
pub(super) fn compute_forces(
    world: &mut World,
    s: &mut CpuScratch,
    pool: Option<&rayon::ThreadPool>,
    closes_step: bool,
) -> Result<(), DemError> {
    if s.cores_stale {
        pose_cores(&world.state.bodies, s, pool);
    }
    let dt = world.config.time_step_s;
    let n_pairs = world.state.pairs.pairs.len();
    let n_wp = world.state.wall_pairs.pairs.len();
    // The chunk outputs are reused from step to step (no allocation in the loop).
    let mut chunks = std::mem::take(&mut s.body_out);
    let (t0, t1, t2, wchunks);
    {
        let (w, sc): (&World, &CpuScratch) = (world, s);
        let st = &w.state;
        let body_chunk =
            |c: usize, out: &mut ChunkOut, scratch: &mut (NarrowScratch, Vec<FeatureContact>)| {
                let b = &st.bodies;
                out.clear();
                for p in c * CHUNK..((c + 1) * CHUNK).min(n_pairs) {
                    let [i, j] = st.pairs.pairs[p];
                    let (i, j) = (i as usize, j as usize);
                    let (scr, buf) = scratch;
                    buf.clear();
                    let mut cache = sc.pair_cache.get(p).copied().unwrap_or_default();
                    if b.active[i] && b.active[j] {
                        pair_contacts_cached(b, &sc.cores, (i, j), &mut cache, scr, buf);
                    }
                    out.pair_cache.push(cache);
                    if buf.is_empty() {
                        out.lens.push(0);
                        out.forces.push(PairForce::default());
                        continue;
                    }
                    let start = out.history.len();
                    let m_eff = b.mass_kg[i] * b.mass_kg[j] / (b.mass_kg[i] + b.mass_kg[j]);
                    let f = resolve_pair(
                        &w.body_law,
                        buf,
                        &motion(b, &sc.omega, i),
                        &motion(b, &sc.omega, j),
                        m_eff,
                        st.pairs.history(p),
                        dt,
                        &mut out.history,
                        None,
                    );
                    out.penetrations += buf.iter().filter(|c| c.core_distance < 0.0).count() as u64;
                    out.lens.push((out.history.len() - start) as u32);
                    out.forces.push(f);
                }
            };
        t0 = std::time::Instant::now();
        let n_chunks = n_pairs.div_ceil(CHUNK);
        chunks.resize_with(n_chunks, || ChunkOut::with_capacity(CHUNK));
        match pool {
            Some(pool) => pool.install(|| {
                chunks
                    .par_iter_mut()
                    .enumerate()
                    .for_each_init(Default::default, |s, (c, out)| body_chunk(c, out, s))
            }),
            None => {
                let mut s = Default::default();
                chunks
                    .iter_mut()
                    .enumerate()
                    .for_each(|(c, out)| body_chunk(c, out, &mut s));
            }
        }

        let placements: Vec<RigidMotion> = w
            .walls
            .iter()
            .map(|wall| wall.placement(st.time_s).motion)
            .collect();
        let wall_chunk = |c: usize,
                          scratch: &mut (
            WallScratch,
            Vec<WallContact>,
            Vec<FeatureContact>,
            Vec<DVec3>,
        )| {
            let b = &st.bodies;
            let mut out = ChunkOut::default();
            for p in c * CHUNK..((c + 1) * CHUNK).min(n_wp) {
                let [i, wi] = st.wall_pairs.pairs[p];
                let (i, wi) = (i as usize, wi as usize);
                let (scr, wbuf, buf, fbuf) = scratch;
                wbuf.clear();
                if b.active[i] {
                    wall_pair_contacts(w, sc, p, (i, wi), scr, wbuf);
                }
                if wbuf.is_empty() {
                    out.lens.push(0);
                    out.forces.push(PairForce::default());
                    continue;
                }
                buf.clear();
                buf.extend(wbuf.iter().map(|c| c.contact));
                fbuf.clear();
                let start = out.history.len();
                let body = motion(b, &sc.omega, i);
                let f = resolve_pair(
                    &w.wall_law,
                    buf,
                    &body,
                    &placements[wi],
                    b.mass_kg[i],
                    st.wall_pairs.history(p),
                    dt,
                    &mut out.history,
                    Some(fbuf),
                );
                out.triangle_forces
                    .extend(wbuf.iter().zip(fbuf.iter()).map(|(c, f)| (c.triangle, *f)));
                // Archard wear power F_n |v_slip| (slip: wall surface relative to the body
                // surface at the contact point, tangential part).
                out.triangle_wear
                    .extend(wbuf.iter().zip(fbuf.iter()).map(|(c, f)| {
                        let (p, n) = (c.contact.point, c.contact.normal);
                        let f_n = f.dot(n).max(0.0);
                        let v = placements[wi].velocity_at(p) - body.velocity_at(p);
                        [f_n, f_n * (v - n * n.dot(v)).length()]
                    }));
                out.penetrations += buf.iter().filter(|c| c.core_distance < 0.0).count() as u64;
                out.lens.push((out.history.len() - start) as u32);
                out.forces.push(f);
            }
            out
        };
        t1 = std::time::Instant::now();
        let n_wchunks = n_wp.div_ceil(CHUNK);
        wchunks = match pool {
            Some(pool) => pool.install(|| {
                (0..n_wchunks)
                    .into_par_iter()
                    .map_init(Default::default, |s, c| wall_chunk(c, s))
                    .collect::<Vec<ChunkOut>>()
            }),
            None => {
                let mut s = Default::default();
                (0..n_wchunks)
                    .map(|c| wall_chunk(c, &mut s))
                    .collect::<Vec<ChunkOut>>()
            }
        };
        t2 = std::time::Instant::now();
    }

    // Deterministic reduction: each body sums its pairs' forces in pair order (the
    // per-body adjacency lists are in pair order), in parallel over bodies; the same
    // sums, in the same order, for any thread count.
    if s.adjacency_stale {
        build_adjacency(world, s);
    }
    let st = &mut world.state;
    {
        let (starts, adj) = (&s.adjacency.0, &s.adjacency.1);
        let chunks = &chunks;
        let gather = |(i, (f, t)): (usize, (&mut DVec3, &mut DVec3))| {
            let (mut fs, mut ts) = (DVec3::ZERO, DVec3::ZERO);
            for &code in &adj[starts[i] as usize..starts[i + 1] as usize] {
                let p = (code >> 1) as usize;
                let ch = &chunks[p / CHUNK];
                if ch.lens[p % CHUNK] == 0 {
                    continue;
                }
                let pf = &ch.forces[p % CHUNK];
                if code & 1 == 0 {
                    fs -= pf.force_on_b;
                    ts += pf.moment_on_a;
                } else {
                    fs += pf.force_on_b;
                    ts += pf.moment_on_b;
                }
            }
            *f = fs;
            *t = ts;
        };
        let b = &mut st.bodies;
        match pool {
            Some(pool) => pool.install(|| {
                b.force
                    .par_iter_mut()
                    .zip(b.torque.par_iter_mut())
                    .enumerate()
                    .with_min_len(1024)
                    .for_each(gather)
            }),
            None => b
                .force
                .iter_mut()
                .zip(b.torque.iter_mut())
                .enumerate()
                .for_each(gather),
        }
    }
    s.pair_cache.clear();
    for ch in &chunks {
        s.pair_cache.extend_from_slice(&ch.pair_cache);
    }
    // The new histories and ranges, chunk by chunk into disjoint slices of the reused
    // buffers (resized, not cleared: only a length change writes).
    let mut ranges = std::mem::take(&mut s.spare.0);
    ranges.resize(n_pairs, [0, 0]);
    let mut entries = std::mem::take(&mut s.spare.1);
    let total: usize = chunks.iter().map(|c| c.history.len()).sum();
    entries.resize(
        total,
        HistoryEntry {
            key: 0,
            tangential: DVec3::ZERO,
        },
    );
    {
        let mut jobs = Vec::with_capacity(chunks.len());
        let (mut e_rest, mut r_rest) = (&mut entries[..], &mut ranges[..]);
        let mut base = 0u32;
        for ch in &chunks {
            let (e, er) = e_rest.split_at_mut(ch.history.len());
            let (r, rr) = r_rest.split_at_mut(ch.lens.len());
            jobs.push((ch, e, r, base));
            base += ch.history.len() as u32;
            (e_rest, r_rest) = (er, rr);
            st.events.core_penetrations += ch.penetrations;
        }
        let fill = |(ch, e, r, base): (&ChunkOut, &mut [HistoryEntry], &mut [[u32; 2]], u32)| {
            e.copy_from_slice(&ch.history);
            let mut start = base;
            for (slot, len) in r.iter_mut().zip(&ch.lens) {
                *slot = [start, *len];
                start += len;
            }
        };
        match pool {
            Some(pool) => pool.install(|| jobs.into_par_iter().for_each(fill)),
            None => jobs.into_iter().for_each(fill),
        }
    }
    s.body_out = chunks;
    s.spare = (
        std::mem::replace(&mut st.pairs.ranges, ranges),
        std::mem::replace(&mut st.pairs.entries, entries),
    );

    for l in st.wall_loads.iter_mut() {
        *l = WallLoad::default();
    }
    let mut ranges = Vec::with_capacity(n_wp);
    let mut entries = Vec::with_capacity(st.wall_pairs.entries.len());
    let mut p = 0usize;
    let wear_dt = if closes_step { dt } else { 0.0 };
    for ch in wchunks {
        let mut tf = ch.triangle_forces.iter().zip(&ch.triangle_wear);
        // Each pair's histories start where the pair before it in the chunk ended.
        let mut start = entries.len() as u32;
        for (f, len) in ch.forces.iter().zip(&ch.lens) {
            let [i, w] = st.wall_pairs.pairs[p];
            if *len > 0 {
                st.bodies.force[i as usize] -= f.force_on_b;
                st.bodies.torque[i as usize] += f.moment_on_a;
                let load = &mut st.wall_loads[w as usize];
                load.force_n += f.force_on_b;
                load.moment_nm += f.moment_on_b;
                let sums = &mut st.triangle_force_sum[w as usize];
                let wear = &mut st.wall_wear[w as usize];
                for _ in 0..*len {
                    if let Some((&(t, fc), &[f_n, power])) = tf.next() {
                        let t = t as usize;
                        sums[t] += fc;
                        wear.normal_force_sum_n[t] += f_n;
                        wear.work_j[t] += power * wear_dt;
                    }
                }
            }
            ranges.push([start, *len]);
            start += len;
            p += 1;
        }
        entries.extend_from_slice(&ch.history);
        st.events.core_penetrations += ch.penetrations;
    }
    st.wall_pairs.ranges = ranges;
    st.wall_pairs.entries = entries;
    for (sum, load) in st.wall_sample_sum.iter_mut().zip(&st.wall_loads) {
        sum.force_n += load.force_n;
        sum.moment_nm += load.moment_nm;
    }
    st.wall_sample_steps += 1;
    st.triangle_steps += 1;
    s.times.body_contacts_s += (t1 - t0).as_secs_f64();
    s.times.wall_contacts_s += (t2 - t1).as_secs_f64();
    s.times.reduce_s += t2.elapsed().as_secs_f64();
    if let Some(bonds) = st.bonds.as_mut() {
        let b = &mut st.bodies;
        let states = BodyStates {
            positions_m: &b.position,
            orientations: &b.rotation,
            velocities_m_s: &b.velocity,
            angular_velocities_rad_s: &s.omega,
        };
        let mut run = || bonds.accumulate(&states, &mut b.force, &mut b.torque);
        let report = match pool {
            Some(pool) => pool.install(run),
            None => run(),
        }?;
        st.bond_energy_j = report.elastic_energy_j;
        if !report.broken_faces.is_empty() {
            st.rebuild_pending = true;
            st.broken_faces.extend_from_slice(&report.broken_faces);
        }
        // A released face's pair joins the contact list at the next rebuild.
        if !report.released_faces.is_empty() {
            st.rebuild_pending = true;
        }
    }
    Ok(())
}
