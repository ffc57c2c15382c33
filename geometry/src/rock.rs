//! Seeded generator of convex rock shapes resembling crushed aggregate, and a feed size
//! distribution sampler.
//!
//! **Definitions** (Zingg's, on the three extents `L ≥ I ≥ S` of the rock along its
//! generation axes, which are its box axes before the random rotation):
//! - sieve size = `I`, the second-largest extent: the side of the smallest square mesh
//!   opening the rock passes (the same definition as fragment sizes in a PSD);
//! - elongation ratio = `I / L` (1 = not elongated);
//! - flatness ratio = `S / I` (1 = not flat).
//!
//! **Shape.** `n` points (seeded, `vertex_count` range) on the unit sphere with radii in
//! `[1 − radial_jitter, 1]` give an angular convex hull, like a crushed stone. The hull is
//! scaled per axis to extents `(L/I, 1, S/I)` and vertices that protrude less than
//! `min_protrusion` from the hull of the others are removed. A sample with a hull edge
//! flatter than `min_crease_deg` (angle between the two face normals) is redrawn, up to
//! 32 times, then faired by removing vertices at flat edges: nearly flat hull edges
//! force flat tetrahedra on any mesh of the hull vertices. The rock is then rotated by a
//! uniformly random rotation, centred on its centroid and scaled so that its sieve size —
//! the second-largest extent along its principal axes of inertia ([`principal_extents`])
//! — is exactly the one asked for.
//!
//! **Invariant:** the same shape parameters and seed give the same rock, bit for bit.

use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{GeometryError, Result};
use crate::hull::convex_hull;
use crate::types::{ConvexPolyhedron, Point, cross, dot, norm, sub};
use std::collections::HashMap;

/// Shape parameters of generated rocks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RockShape {
    /// Sieve size I (second-largest extent), m.
    pub sieve_size_m: f64,
    /// Elongation ratio I / L, in (0, 1].
    pub elongation: f64,
    /// Flatness ratio S / I, in (0, 1].
    pub flatness: f64,
    /// Half-width of the uniform spread of both ratios about their values (clamped to (0, 1]).
    pub ratio_spread: f64,
    /// Inclusive range of hull points (before the hull is taken).
    pub vertex_count: (usize, usize),
    /// Relative radial jitter of the points, in [0, 1).
    pub radial_jitter: f64,
    /// Hull vertices that stick out of the hull of the others by less than this fraction
    /// of the (unit-sphere) size are removed, one at a time, smallest first: such vertices
    /// make nearly flat hull edges, which no tetrahedral mesh of the hull vertices can
    /// cover without flat elements.
    pub min_protrusion: f64,
    /// Smallest angle between the normals of two hull faces that share an edge, degrees:
    /// flatter edges lose one of their two opposite vertices (the less protruding).
    pub min_crease_deg: f64,
}

impl Default for RockShape {
    /// A 100 mm compact crushed-aggregate rock: L : I : S ≈ 1.35 : 1 : 0.8.
    fn default() -> Self {
        RockShape {
            sieve_size_m: 0.1,
            elongation: 0.75,
            flatness: 0.8,
            ratio_spread: 0.05,
            vertex_count: (12, 18),
            radial_jitter: 0.15,
            min_protrusion: 0.15,
            min_crease_deg: 15.0,
        }
    }
}

impl RockShape {
    fn validate(&self) -> Result<()> {
        let bad = |name, value, expected| {
            Err(GeometryError::InvalidParameter {
                name,
                value,
                expected,
            })
        };
        if !(self.sieve_size_m > 0.0 && self.sieve_size_m.is_finite()) {
            return bad("sieve_size_m", self.sieve_size_m, "a finite size > 0 m");
        }
        if !(self.elongation > 0.0 && self.elongation <= 1.0) {
            return bad("elongation", self.elongation, "a ratio I/L in (0, 1]");
        }
        if !(self.flatness > 0.0 && self.flatness <= 1.0) {
            return bad("flatness", self.flatness, "a ratio S/I in (0, 1]");
        }
        if !(self.ratio_spread >= 0.0 && self.ratio_spread < 1.0) {
            return bad("ratio_spread", self.ratio_spread, "a spread in [0, 1)");
        }
        if !(self.radial_jitter >= 0.0 && self.radial_jitter < 1.0) {
            return bad("radial_jitter", self.radial_jitter, "a jitter in [0, 1)");
        }
        if !(self.min_crease_deg >= 0.0 && self.min_crease_deg < 90.0) {
            return bad(
                "min_crease_deg",
                self.min_crease_deg,
                "an angle in [0, 90) degrees",
            );
        }
        if !(self.min_protrusion >= 0.0 && self.min_protrusion < 1.0) {
            return bad(
                "min_protrusion",
                self.min_protrusion,
                "a fraction in [0, 1)",
            );
        }
        if self.vertex_count.0 < 6 || self.vertex_count.1 < self.vertex_count.0 {
            return bad(
                "vertex_count",
                self.vertex_count.0 as f64,
                "a range min..=max with 6 <= min <= max",
            );
        }
        Ok(())
    }
}

/// Generates one rock for a seed (see the module docs).
pub fn generate_rock(shape: &RockShape, seed: u64) -> Result<ConvexPolyhedron> {
    shape.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let spread = |rng: &mut ChaCha8Rng, x: f64| {
        let s = if shape.ratio_spread > 0.0 {
            rng.random_range(-shape.ratio_spread..=shape.ratio_spread)
        } else {
            0.0
        };
        (x + s).clamp(0.05, 1.0)
    };
    let elongation = spread(&mut rng, shape.elongation);
    let flatness = spread(&mut rng, shape.flatness);
    // Sample, scale to the target box (unit box extents → L, I, S, in sieve-size units)
    // and drop barely protruding vertices; accept the first sample without a hull edge
    // flatter than `min_crease_deg`, else (after 32 tries) fair the last one by removing
    // vertices at flat edges.
    let target = [1.0 / elongation, 1.0, flatness];
    let mut pts: Vec<Point> = Vec::new();
    for attempt in 0..32 {
        let n = rng.random_range(shape.vertex_count.0..=shape.vertex_count.1);
        let mut sample: Vec<Point> = Vec::with_capacity(n);
        while sample.len() < n {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0f64..1.0),
            );
            let r2 = v.norm_squared();
            if !(1e-6..=1.0).contains(&r2) {
                continue;
            }
            let r = 1.0 - shape.radial_jitter * rng.random_range(0.0..1.0);
            let p = v * (r / r2.sqrt());
            sample.push([p.x, p.y, p.z]);
        }
        let hull = convex_hull(&sample, "rock generator")?;
        let mut lo = [f64::MAX; 3];
        let mut hi = [f64::MIN; 3];
        for p in &hull.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let boxed: Vec<Point> = hull
            .vertices
            .iter()
            .map(|p| {
                [0, 1, 2].map(|k| (p[k] - 0.5 * (lo[k] + hi[k])) * target[k] / (hi[k] - lo[k]))
            })
            .collect();
        pts = remove_flat_vertices(boxed, shape.min_protrusion, 0.0)?;
        let flattest =
            flattest_edge(&pts)?.map_or(180.0, |(c, _, _)| c.clamp(-1.0, 1.0).acos().to_degrees());
        if flattest >= shape.min_crease_deg {
            break;
        }
        if attempt == 31 {
            pts = remove_flat_vertices(pts, shape.min_protrusion, shape.min_crease_deg)?;
        }
    }
    let rotation = random_rotation(&mut rng);
    let rotated: Vec<Point> = pts
        .iter()
        .map(|p| {
            let r = rotation * Vector3::from(*p);
            [r.x, r.y, r.z]
        })
        .collect();
    let hull = convex_hull(&rotated, "rock generator")?;
    // Centre on the centroid and scale so the principal-axis sieve size is exact.
    let c = hull.mass_properties()?.centroid_m;
    let sieve = principal_extents(&hull)?[1];
    let f = shape.sieve_size_m / sieve;
    let vertices = hull
        .vertices
        .iter()
        .map(|p| [0, 1, 2].map(|k| (p[k] - c[k]) * f))
        .collect();
    Ok(ConvexPolyhedron {
        vertices,
        faces: hull.faces,
    })
}

/// Removes, one at a time, the point that protrudes least from the hull of the others
/// while that protrusion is below `min_protrusion` and more than 8 points remain.
fn protrusion(pts: &[Point], i: usize) -> Result<f64> {
    let others: Vec<Point> = pts
        .iter()
        .enumerate()
        .filter(|&(j, _)| j != i)
        .map(|(_, p)| *p)
        .collect();
    let h = convex_hull(&others, "rock generator")?;
    let p = pts[i];
    Ok(h.faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|k| h.vertices[k as usize]);
            let n = cross(sub(b, a), sub(c, a));
            dot(n, sub(p, a)) / norm(n)
        })
        .fold(f64::MIN, f64::max))
}

/// Removes, one at a time, the point that protrudes least from the hull of the others
/// while that protrusion is below `min_protrusion`; then, while some hull edge has
/// faces whose normals differ by less than `min_crease_deg`, the less protruding of the
/// two vertices opposite that edge. Stops at 8 points.
fn remove_flat_vertices(
    pts: Vec<Point>,
    min_protrusion: f64,
    min_crease_deg: f64,
) -> Result<Vec<Point>> {
    let hull = convex_hull(&pts, "rock generator")?;
    let mut pts = hull.vertices;
    // Lazy greedy: a vertex's protrusion only grows as other vertices go (its hull of the
    // others shrinks), so cached values are lower bounds; only the smallest is refreshed.
    let mut cached: Vec<f64> = (0..pts.len())
        .map(|i| protrusion(&pts, i))
        .collect::<Result<_>>()?;
    let mut fresh = vec![true; pts.len()];
    while pts.len() > 8 {
        let i = (0..pts.len())
            .min_by(|&a, &b| cached[a].total_cmp(&cached[b]))
            .unwrap_or(0);
        if !fresh[i] {
            cached[i] = protrusion(&pts, i)?;
            fresh[i] = true;
            continue;
        }
        if cached[i] >= min_protrusion {
            break;
        }
        pts.swap_remove(i);
        cached.swap_remove(i);
        fresh.swap_remove(i);
        fresh.iter_mut().for_each(|f| *f = false);
    }
    let cos_min = min_crease_deg.to_radians().cos();
    while pts.len() > 8 {
        let hull = convex_hull(&pts, "rock generator")?;
        pts = hull.vertices;
        let Some((c, b, d)) = flattest_edge(&pts)? else {
            break;
        };
        if c <= cos_min {
            break;
        }
        let (pb, pd) = (protrusion(&pts, b as usize)?, protrusion(&pts, d as usize)?);
        pts.swap_remove(if pb <= pd { b } else { d } as usize);
    }
    Ok(pts)
}

/// The flattest hull edge of `pts` (whose hull vertices they must be): the cosine of the
/// angle between its two faces' normals and the two vertices opposite it.
fn flattest_edge(pts: &[Point]) -> Result<Option<(f64, u32, u32)>> {
    let hull = convex_hull(pts, "rock generator")?;
    let normal = |f: &[u32; 3]| {
        let [a, b, c] = f.map(|k| hull.vertices[k as usize]);
        let n = cross(sub(b, a), sub(c, a));
        let l = norm(n);
        [n[0] / l, n[1] / l, n[2] / l]
    };
    // Map the opposite vertices back to indices of `pts` (the hull may reorder them).
    let index_of = |v: u32| -> u32 {
        let p = hull.vertices[v as usize];
        pts.iter().position(|q| *q == p).unwrap_or(0) as u32
    };
    let mut edges: HashMap<(u32, u32), (usize, u32)> = HashMap::new();
    for (fi, f) in hull.faces.iter().enumerate() {
        for k in 0..3 {
            edges.insert((f[k], f[(k + 1) % 3]), (fi, f[(k + 2) % 3]));
        }
    }
    let mut keys: Vec<&(u32, u32)> = edges.keys().collect();
    keys.sort_unstable();
    let mut flattest: Option<(f64, u32, u32)> = None;
    for &&(a, b) in &keys {
        if a > b {
            continue;
        }
        let (fi, opp) = edges[&(a, b)];
        if let Some(&(fj, opp2)) = edges.get(&(b, a)) {
            let c = dot(normal(&hull.faces[fi]), normal(&hull.faces[fj]));
            if flattest.is_none_or(|(best, _, _)| c > best) {
                flattest = Some((c, index_of(opp), index_of(opp2)));
            }
        }
    }
    Ok(flattest)
}

/// Fairs a convex polyhedron for meshing: removes hull vertices that protrude less than
/// `min_protrusion_m` from the hull of the others, then vertices opposite hull edges
/// whose faces' normals differ by less than `min_crease_deg` (see [`RockShape`]); such
/// vertices make nearly flat hull edges, under which no tetrahedral mesh of the hull
/// vertices avoids flat elements. Keeps at least 8 vertices. The result is the hull of
/// the remaining vertices (an inner approximation of the input).
pub fn fair_hull(
    hull: &ConvexPolyhedron,
    min_protrusion_m: f64,
    min_crease_deg: f64,
) -> Result<ConvexPolyhedron> {
    let pts = remove_flat_vertices(hull.vertices.clone(), min_protrusion_m, min_crease_deg)?;
    convex_hull(&pts, "fair_hull")
}

/// Extents `[L, I, S]` (descending) of a polyhedron along its principal axes of inertia:
/// the box of those axes stands in for the oriented bounding box, so `I` is the sieve
/// size used here.
pub fn principal_extents(poly: &ConvexPolyhedron) -> Result<[f64; 3]> {
    let axes = poly.mass_properties()?.principal().axes;
    let mut ext: [f64; 3] = [0, 1, 2].map(|k| {
        let dir = axes.matrix().column(k);
        let (lo, hi) = poly
            .vertices
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), p| {
                let x = dir.dot(&Vector3::from(*p));
                (lo.min(x), hi.max(x))
            });
        hi - lo
    });
    ext.sort_by(|a, b| b.total_cmp(a));
    Ok(ext)
}

/// Uniform random rotation (Shoemake's quaternion method).
fn random_rotation(rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let q = nalgebra::Quaternion::new(
        (1.0 - u1).sqrt() * (tau * u2).sin(),
        (1.0 - u1).sqrt() * (tau * u2).cos(),
        u1.sqrt() * (tau * u3).sin(),
        u1.sqrt() * (tau * u3).cos(),
    );
    UnitQuaternion::from_quaternion(q)
}

/// A feed size distribution by mass.
#[derive(Debug, Clone, PartialEq)]
pub enum SizeDistribution {
    /// Every rock has this sieve size, m.
    Mono(f64),
    /// Cumulative mass fraction passing: `(sieve size m, fraction passing in [0, 1])`,
    /// sizes strictly increasing, fractions non-decreasing, the last fraction 1.
    Passing(Vec<(f64, f64)>),
}

impl SizeDistribution {
    /// Checks the table.
    pub fn validate(&self) -> Result<()> {
        let bad = |value, expected| {
            Err(GeometryError::InvalidParameter {
                name: "size_distribution",
                value,
                expected,
            })
        };
        match self {
            SizeDistribution::Mono(s) => {
                if !(*s > 0.0 && s.is_finite()) {
                    return bad(*s, "a mono size > 0 m");
                }
            }
            SizeDistribution::Passing(t) => {
                if t.len() < 2 {
                    return bad(t.len() as f64, "at least 2 (size, passing) rows");
                }
                for w in t.windows(2) {
                    if !(w[1].0 > w[0].0 && w[0].0 > 0.0) {
                        return bad(w[1].0, "strictly increasing sizes > 0 m");
                    }
                    if !(w[1].1 >= w[0].1 && w[0].1 >= 0.0) {
                        return bad(w[1].1, "non-decreasing passing fractions >= 0");
                    }
                }
                let last = t[t.len() - 1].1;
                if (last - 1.0).abs() > 1e-12 {
                    return bad(last, "a last passing fraction of 1");
                }
            }
        }
        Ok(())
    }

    /// Draws one rock's sieve size so that a long sequence of draws matches the mass
    /// distribution: the size class between rows k−1 and k is chosen with probability ∝
    /// its mass fraction / its mean size³ (mass → number), then a size log-uniform within it.
    pub fn sample(&self, rng: &mut impl Rng) -> Result<f64> {
        self.validate()?;
        match self {
            SizeDistribution::Mono(s) => Ok(*s),
            SizeDistribution::Passing(t) => {
                let weights: Vec<f64> = t
                    .windows(2)
                    .map(|w| {
                        let mean = (w[0].0 * w[1].0).sqrt();
                        (w[1].1 - w[0].1) / mean.powi(3)
                    })
                    .collect();
                let total: f64 = weights.iter().sum();
                let mut x = rng.random_range(0.0..1.0) * total;
                let mut k = weights.len() - 1;
                for (j, w) in weights.iter().enumerate() {
                    if x < *w {
                        k = j;
                        break;
                    }
                    x -= w;
                }
                let (lo, hi) = (t[k].0, t[k + 1].0);
                Ok(lo * (hi / lo).powf(rng.random_range(0.0..1.0)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Same seed → identical rock; different seed → different rock; the sieve size (the
    /// second-largest principal extent) is the one asked for, to round-off (1e-12).
    #[test]
    fn reproducible_and_sized() {
        let shape = RockShape::default();
        let a = generate_rock(&shape, 42).unwrap();
        let b = generate_rock(&shape, 42).unwrap();
        let c = generate_rock(&shape, 43).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        let m = a.mass_properties().unwrap();
        assert!(m.centroid_m.norm() < 1e-15);
        let ext = principal_extents(&a).unwrap();
        assert!((ext[1] / 0.1 - 1.0).abs() < 1e-12, "{ext:?}");
        assert!(ext[0] >= ext[1] && ext[1] >= ext[2]);
        assert!(
            generate_rock(
                &RockShape {
                    elongation: 1.5,
                    ..shape
                },
                1
            )
            .is_err()
        );
    }

    /// Mass-weighted sampling: two classes of equal mass, sizes 10 and 20 mm apart by 2×,
    /// so the small class has ~8× the count. 20,000 draws: ratio 8 within 10 % (binomial
    /// noise ~2 %, plus the log-uniform spread within classes of width 1.1×).
    #[test]
    fn size_distribution_sampling() {
        let d =
            SizeDistribution::Passing(vec![(0.010, 0.0), (0.011, 0.5), (0.020, 0.5), (0.022, 1.0)]);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut small, mut large) = (0usize, 0usize);
        for _ in 0..20_000 {
            let s = d.sample(&mut rng).unwrap();
            if s < 0.011 {
                small += 1;
            } else {
                assert!((0.020..=0.022).contains(&s));
                large += 1;
            }
        }
        let ratio = small as f64 / large as f64;
        assert!((ratio / 8.0 - 1.0).abs() < 0.1, "{ratio}");
        assert_eq!(SizeDistribution::Mono(0.1).sample(&mut rng).unwrap(), 0.1);
        assert!(
            SizeDistribution::Passing(vec![(0.1, 0.0), (0.05, 1.0)])
                .sample(&mut rng)
                .is_err()
        );
    }
}
