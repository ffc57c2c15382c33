//! Posing and the broad phase of the CPU step: walls and cores in the world frame, the
//! Verlet check, the rebuild of the candidate lists (into the world's checkpointed pair
//! histories), and the overlap check of newly added bodies.

use krossa_contact::{
    FeatureContact, NarrowScratch, PairCache, PosedCores, PosedWall, WallContact, WallScratch,
    matching_pairs, max_displacement, posed_contacts, posed_contacts_cached, sphere_pairs,
    triangle_pairs, wall_contacts,
};
use rayon::prelude::*;

use super::CpuScratch;
use super::forces::CHUNK;
use crate::{Bodies, DemError, World};

/// Whether the bounding spheres of bodies i and j (dilated by `extra_m` more) are apart:
/// the cheap reject before the narrow phase.
#[inline]
fn spheres_apart(b: &Bodies, i: usize, j: usize, extra_m: f64) -> bool {
    let reach =
        b.core_radius_m[i] + b.dilation_m[i] + b.core_radius_m[j] + b.dilation_m[j] + 2.0 * extra_m;
    (b.position[j] - b.position[i]).length_squared() >= reach * reach
}

/// Contacts of pair (i, j) with both dilation radii inflated by `extra_m`.
#[inline]
fn pair_contacts_within(
    b: &Bodies,
    cores: &PosedCores,
    (i, j): (usize, usize),
    extra_m: f64,
    scratch: &mut NarrowScratch,
    out: &mut Vec<FeatureContact>,
) {
    if spheres_apart(b, i, j, extra_m) {
        return;
    }
    posed_contacts(
        &cores.core(i),
        b.dilation_m[i] + extra_m,
        &cores.core(j),
        b.dilation_m[j] + extra_m,
        scratch,
        out,
    );
}

/// The contacts of pair (i, j) with the pair's narrow-phase cache.
#[inline]
pub(super) fn pair_contacts_cached(
    b: &Bodies,
    cores: &PosedCores,
    (i, j): (usize, usize),
    cache: &mut PairCache,
    scratch: &mut NarrowScratch,
    out: &mut Vec<FeatureContact>,
) {
    if spheres_apart(b, i, j, 0.0) {
        return;
    }
    posed_contacts_cached(
        &cores.core(i),
        b.dilation_m[i],
        &cores.core(j),
        b.dilation_m[j],
        cache,
        scratch,
        out,
    );
}

/// The contacts of wall pair `p` (body i, wall w) over its candidate triangles.
#[inline]
pub(super) fn wall_pair_contacts(
    world: &World,
    s: &CpuScratch,
    p: usize,
    (i, w): (usize, usize),
    scratch: &mut WallScratch,
    out: &mut Vec<WallContact>,
) {
    let st = &world.state;
    let [start, len] = st.wall_pair_triangle_ranges[p];
    let tris = &st.wall_pair_triangles[start as usize..(start + len) as usize];
    wall_contacts(
        &s.cores.core(i),
        st.bodies.dilation_m[i],
        &world.walls[w].mesh,
        &s.posed[w],
        world.walls[w].dilation_radius_m,
        tris,
        scratch,
        out,
    );
}

/// Poses every body's core in the world frame (after the bodies moved or changed),
/// chunk by chunk in parallel.
pub(super) fn pose_cores(b: &Bodies, s: &mut CpuScratch, pool: Option<&rayon::ThreadPool>) {
    if !s.cores.matches(&b.shape) {
        s.cores.layout(&b.shapes, &b.shape);
    }
    let chunks = s.cores.chunks_mut();
    let pose = |c: &mut krossa_contact::PosedChunk| c.pose(&b.shapes, &b.position, &b.rotation);
    match pool {
        Some(pool) => pool.install(|| chunks.par_iter_mut().for_each(pose)),
        None => chunks.iter_mut().for_each(pose),
    }
    s.cores_stale = false;
}

/// Poses the walls at the world's time.
pub(super) fn pose_walls(world: &World, posed: &mut [PosedWall]) {
    let t = world.state.time_s;
    for (wall, out) in world.walls.iter().zip(posed) {
        wall.pose_at(t, out);
    }
}

/// The largest distance a core point or a wall vertex moved since the last rebuild,
/// bounded from above (bodies: |Δx| + θ ρ), summed over bodies and walls.
pub(super) fn moved_since_rebuild(world: &World, s: &CpuScratch, pool: &rayon::ThreadPool) -> f64 {
    let st = &world.state;
    let b = &st.bodies;
    let skin_m = world.skin_m;
    // A core point moves by at most |Δx| + θ ρ (θ the rotation angle since the
    // rebuild, ρ the core radius).
    let body = pool.install(|| {
        (0..b.len())
            .into_par_iter()
            .with_min_len(1024)
            .filter(|&i| b.active[i])
            .map(|i| {
                // θ = 2 asin |v| for the relative rotation's vector part v, and
                // 2 asin x <= π x: the cheap bound, exact θ only where it matters.
                let dq = st.verlet_reference_rotation[i].conjugate() * b.rotation[i];
                let dx = (b.position[i] - st.verlet_reference[i]).length();
                let rho = b.core_radius_m[i];
                let mut d = dx + std::f64::consts::PI * dq.xyz().length() * rho;
                if d > 0.25 * skin_m {
                    d = dx + b.rotation[i].angle_between(st.verlet_reference_rotation[i]) * rho;
                }
                if d.is_finite() { d } else { f64::INFINITY }
            })
            // The maximum is exact, so any reduction order gives the same value.
            .reduce(|| 0.0, f64::max)
    });
    let wall = s
        .posed
        .iter()
        .zip(&st.wall_reference)
        .map(|(p, r)| max_displacement(r, &p.vertices))
        .fold(0.0, f64::max);
    body + wall
}

/// Rebuilds the candidate lists: sphere pairs from the cell grid, then kept only where
/// the dilated cores are closer than the skin (the narrow phase with both radii grown
/// by half the skin), so the per-step list holds near pairs only. It stays valid until
/// some core point has moved more than half the skin (translation plus rotation).
pub(super) fn rebuild(world: &mut World, s: &mut CpuScratch, pool: Option<&rayon::ThreadPool>) {
    if s.cores_stale {
        pose_cores(&world.state.bodies, s, pool);
    }
    let skin_m = world.skin_m;
    let st = &mut world.state;
    let b = &st.bodies;
    let radii: Vec<f64> = (0..b.len())
        .map(|i| b.core_radius_m[i] + b.dilation_m[i])
        .collect();
    let mut pairs = Vec::new();
    sphere_pairs(&b.position, &radii, &b.active, skin_m, &mut pairs);
    if !st.excluded.is_empty() {
        pairs.retain(|p| st.excluded.binary_search(p).is_err());
    }
    if let Some(bonds) = &st.bonds {
        pairs.retain(|p| !bonds.is_bonded(p[0], p[1]));
    }
    let half_skin = 0.5 * skin_m;
    let cores = &s.cores;
    let near = |chunk: &[[u32; 2]], sc: &mut (NarrowScratch, Vec<FeatureContact>)| {
        chunk
            .iter()
            .filter(|&&[i, j]| {
                sc.1.clear();
                pair_contacts_within(
                    b,
                    cores,
                    (i as usize, j as usize),
                    half_skin,
                    &mut sc.0,
                    &mut sc.1,
                );
                !sc.1.is_empty()
            })
            .copied()
            .collect::<Vec<_>>()
    };
    let kept: Vec<Vec<[u32; 2]>> = match pool {
        Some(pool) => pool.install(|| {
            pairs
                .par_chunks(4 * CHUNK)
                .map_init(Default::default, |sc, c| near(c, sc))
                .collect()
        }),
        None => {
            let mut sc = Default::default();
            pairs.chunks(4 * CHUNK).map(|c| near(c, &mut sc)).collect()
        }
    };
    let pairs: Vec<[u32; 2]> = kept.into_iter().flatten().collect();
    // The narrow-phase caches of pairs in both lists carry over (each use re-checks a
    // cache, so any cache is safe; a kept one saves the searches of a fresh pair).
    let carried: Vec<PairCache> = matching_pairs(&s.cache_pairs, &pairs)
        .map(|k| {
            k.and_then(|k| s.pair_cache.get(k).copied())
                .unwrap_or_default()
        })
        .collect();
    s.cache_pairs.clone_from(&pairs);
    st.pairs.rebuild(pairs);
    s.adjacency_stale = true;
    s.pair_cache = carried;
    let mut triples: Vec<(u32, u32, u32)> = Vec::new();
    let mut tmp = Vec::new();
    for (w, wall) in world.walls.iter().enumerate() {
        tmp.clear();
        triangle_pairs(
            &b.position,
            &radii,
            &b.active,
            &wall.mesh,
            &s.posed[w],
            skin_m + wall.dilation_radius_m,
            &mut tmp,
        );
        triples.extend(tmp.iter().map(|&[i, t]| (i, w as u32, t)));
    }
    triples.sort_unstable();
    let mut wall_pairs: Vec<[u32; 2]> = Vec::new();
    let mut ranges: Vec<[u32; 2]> = Vec::new();
    let mut tris: Vec<u32> = Vec::with_capacity(triples.len());
    for &(i, w, t) in &triples {
        if wall_pairs.last() != Some(&[i, w]) {
            wall_pairs.push([i, w]);
            ranges.push([tris.len() as u32, 0]);
        }
        tris.push(t);
        if let Some(r) = ranges.last_mut() {
            r[1] += 1;
        }
    }
    st.wall_pairs.rebuild(wall_pairs);
    st.wall_pair_triangle_ranges = ranges;
    st.wall_pair_triangles = tris;
    st.verlet_reference = st.bodies.position.clone();
    st.verlet_reference_rotation = st.bodies.rotation.clone();
    st.wall_reference = s.posed.iter().map(|p| p.vertices.clone()).collect();
    st.rebuild_pending = false;
    st.events.rebuilds += 1;
}

/// The overlap check of bodies added from index `first_new` on (against every body and
/// wall in the fresh candidate lists), beyond [`World::initial_overlap_tolerance`].
///
/// # Errors
/// [`DemError::InitialOverlap`] for the first pair found overlapping beyond it.
pub(super) fn check_overlaps(
    world: &World,
    s: &CpuScratch,
    first_new: usize,
) -> Result<(), DemError> {
    let tol = world.initial_overlap_tolerance();
    let b = &world.state.bodies;
    let mut scratch = NarrowScratch::default();
    let mut buf: Vec<FeatureContact> = Vec::new();
    for &[i, j] in &world.state.pairs.pairs {
        let (i, j) = (i as usize, j as usize);
        if j < first_new {
            continue;
        }
        buf.clear();
        pair_contacts_within(b, &s.cores, (i, j), 0.0, &mut scratch, &mut buf);
        if let Some(c) = buf.iter().max_by(|x, y| x.overlap.total_cmp(&y.overlap))
            && c.overlap > tol
        {
            return Err(DemError::InitialOverlap {
                a: i,
                b: Some(j),
                overlap_m: c.overlap,
                tolerance_m: tol,
            });
        }
    }
    let mut ws = WallScratch::default();
    let mut wbuf: Vec<WallContact> = Vec::new();
    for (p, &[i, w]) in world.state.wall_pairs.pairs.iter().enumerate() {
        if (i as usize) < first_new {
            continue;
        }
        wbuf.clear();
        wall_pair_contacts(world, s, p, (i as usize, w as usize), &mut ws, &mut wbuf);
        if let Some(c) = wbuf.iter().map(|c| c.contact.overlap).reduce(f64::max)
            && c > tol
        {
            return Err(DemError::InitialOverlap {
                a: i as usize,
                b: None,
                overlap_m: c,
                tolerance_m: tol,
            });
        }
    }
    Ok(())
}
