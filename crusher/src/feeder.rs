//! The feeder: mass flow, angular distribution round the feed opening (even, a sector as
//! in the paper's Figure 3 left, or weights per angle), size distribution (mono-size or a
//! PSD table), size segregation with angle, and the rocks themselves (geometry's
//! generator, meshed to the element count).
//!
//! **Schedule.** Rock k is due when the feed has delivered the mass before it plus half
//! its own: t_k = t_start + (Σ_{j<k} m_j + m_k/2) / ṁ; the crusher inserts every due rock
//! at each sample instant (so the fed mass follows ṁ t within one rock and one sample
//! interval). A rock that finds no free place is retried at the next sample and counted
//! as deferred.
//!
//! **Invariant:** rock k's shape, size, mesh and the angles tried for it are pure
//! functions of the scenario's seed and k (each rock has its own ChaCha stream), so a
//! resumed run regenerates exactly the rocks the uninterrupted run fed.

use glam::{DQuat, DVec3};
use krossa_geometry::{
    ConvexPolyhedron, MeshOptions, RockShape, TetMesh, dilate_tet, generate_rock,
    mesh_convex_to_count, polyhedron_mass_properties,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

use crate::error::{Result, bad_key};

/// Shapes tried per rock before its generation fails.
pub const ROCK_TRIES: usize = 8;

/// Where round the feed opening the rocks fall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AngularDistribution {
    /// Uniform round the circumference.
    Even,
    /// Uniform within a sector.
    Sector {
        /// Centre of the sector (degrees from +x, counter-clockwise seen from above).
        center_deg: f64,
        /// Width of the sector (degrees, in (0, 360]).
        width_deg: f64,
    },
    /// Piecewise-constant weights on equal sectors starting at 0° (e.g. 12 weights:
    /// 30° each).
    Weights {
        /// Relative weights (≥ 0, not all 0).
        weights: Vec<f64>,
    },
}

/// The feed size distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FeedSize {
    /// One sieve size.
    Mono {
        /// Sieve size (m).
        size_m: f64,
    },
    /// A cumulative passing table: (sieve size m, passing mass fraction), ascending, the
    /// last at 1; sizes between points are interpolated linearly in the fraction.
    Psd {
        /// (size_m, passing) points.
        points: Vec<[f64; 2]>,
    },
}

fn default_speed() -> f64 {
    1.0
}

/// What the feeder delivers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedSpec {
    /// Mass flow (kg/s).
    pub mass_rate_kg_s: f64,
    /// When the feed starts (s).
    #[serde(default)]
    pub start_s: f64,
    /// When it stops (s; default: never).
    #[serde(default)]
    pub stop_s: Option<f64>,
    /// Angular distribution.
    pub distribution: AngularDistribution,
    /// Size distribution.
    pub size: FeedSize,
    /// Scale every rock to this mass (kg), keeping its shape: the paper's 2.74 kg rocks
    /// (mono-size feeds only).
    #[serde(default)]
    pub rock_mass_kg: Option<f64>,
    /// Size segregation s in [0, 1]: a rock of size quantile u is placed at angle φ with
    /// weight 1 + s (2u − 1) cos(φ − φ_s), coarse rocks towards `segregation_deg`.
    #[serde(default)]
    pub segregation: f64,
    /// Where the coarse rocks collect (degrees).
    #[serde(default)]
    pub segregation_deg: f64,
    /// Downward speed of the rocks when they are inserted (m/s).
    #[serde(default = "default_speed")]
    pub speed_m_s: f64,
}

/// One rock of the feed, centred on its centroid at the origin.
#[derive(Clone, Debug)]
pub struct FeedRock {
    /// Index in the feed.
    pub index: u64,
    /// Hull (rock frame, centroid at the origin).
    pub hull: ConvexPolyhedron,
    /// Its tetrahedral mesh (same frame).
    pub mesh: TetMesh,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Sieve size asked (m).
    pub sieve_size_m: f64,
    /// Size quantile u in [0, 1] (for segregation).
    pub quantile: f64,
    /// Largest vertex distance from the centroid (m).
    pub radius_m: f64,
}

fn stream(seed: u64, k: u64, purpose: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6b72_6f73_7361_0000);
    rng.set_stream(k.wrapping_mul(4).wrapping_add(purpose));
    rng
}

impl FeedSpec {
    /// Checks every key (`feed.*` in errors).
    ///
    /// # Errors
    /// [`crate::CrusherError::InvalidKey`].
    pub fn validate(&self) -> Result<()> {
        let r = self.mass_rate_kg_s;
        if !(r.is_finite() && r > 0.0 && r <= 1e4) {
            return Err(bad_key(
                "feed.mass_rate_kg_s",
                format!("expected a mass flow in (0, 10000] kg/s, got {r}"),
            ));
        }
        if !(self.start_s.is_finite() && self.start_s >= 0.0) {
            return Err(bad_key("feed.start_s", "expected a finite time ≥ 0 s"));
        }
        if let Some(s) = self.stop_s
            && !(s.is_finite() && s > self.start_s)
        {
            return Err(bad_key(
                "feed.stop_s",
                "expected a finite time after feed.start_s",
            ));
        }
        match &self.distribution {
            AngularDistribution::Even => {}
            AngularDistribution::Sector {
                center_deg,
                width_deg,
            } => {
                if !(center_deg.is_finite() && (0.0..=360.0).contains(center_deg)) {
                    return Err(bad_key(
                        "feed.distribution.center_deg",
                        format!("expected an angle in [0, 360] degrees, got {center_deg}"),
                    ));
                }
                if !(width_deg.is_finite() && *width_deg > 0.0 && *width_deg <= 360.0) {
                    return Err(bad_key(
                        "feed.distribution.width_deg",
                        format!("expected a sector width in (0, 360] degrees, got {width_deg}"),
                    ));
                }
            }
            AngularDistribution::Weights { weights } => {
                if weights.is_empty()
                    || weights.len() > 3600
                    || weights.iter().any(|w| !(w.is_finite() && *w >= 0.0))
                    || weights.iter().sum::<f64>() <= 0.0
                {
                    return Err(bad_key(
                        "feed.distribution.weights",
                        "expected 1 to 3600 finite weights ≥ 0, not all 0",
                    ));
                }
            }
        }
        match &self.size {
            FeedSize::Mono { size_m } => {
                if !(size_m.is_finite() && *size_m >= 0.005 && *size_m <= 2.0) {
                    return Err(bad_key(
                        "feed.size.size_m",
                        format!("expected a sieve size in [0.005, 2] m, got {size_m}"),
                    ));
                }
            }
            FeedSize::Psd { points } => {
                let ok = points.len() >= 2
                    && points.iter().all(|p| {
                        p[0].is_finite()
                            && p[0] >= 0.005
                            && p[0] <= 2.0
                            && (0.0..=1.0).contains(&p[1])
                    })
                    && points
                        .windows(2)
                        .all(|w| w[1][0] > w[0][0] && w[1][1] >= w[0][1])
                    && (points[points.len() - 1][1] - 1.0).abs() < 1e-12;
                if !ok {
                    return Err(bad_key(
                        "feed.size.points",
                        "expected ≥ 2 [size_m, passing] points, sizes ascending in [0.005, 2] m, passing non-decreasing in [0, 1], the last 1",
                    ));
                }
                if self.rock_mass_kg.is_some() {
                    return Err(bad_key(
                        "feed.rock_mass_kg",
                        "a rock mass can only be set for a mono-size feed",
                    ));
                }
            }
        }
        if let Some(m) = self.rock_mass_kg
            && !(m.is_finite() && m > 1e-4 && m < 1e4)
        {
            return Err(bad_key(
                "feed.rock_mass_kg",
                format!("expected a mass in (1e-4, 1e4) kg, got {m}"),
            ));
        }
        if !(self.segregation.is_finite() && (0.0..=1.0).contains(&self.segregation)) {
            return Err(bad_key("feed.segregation", "expected a value in [0, 1]"));
        }
        if !self.segregation_deg.is_finite() {
            return Err(bad_key("feed.segregation_deg", "expected a finite angle"));
        }
        if !(self.speed_m_s.is_finite() && self.speed_m_s >= 0.0 && self.speed_m_s < 50.0) {
            return Err(bad_key("feed.speed_m_s", "expected a speed in [0, 50) m/s"));
        }
        Ok(())
    }

    /// The sieve size at quantile u.
    pub fn size_at(&self, u: f64) -> f64 {
        match &self.size {
            FeedSize::Mono { size_m } => *size_m,
            FeedSize::Psd { points } => {
                if u <= points[0][1] {
                    return points[0][0];
                }
                for w in points.windows(2) {
                    if u <= w[1][1] {
                        let span = w[1][1] - w[0][1];
                        let t = if span > 0.0 {
                            (u - w[0][1]) / span
                        } else {
                            1.0
                        };
                        return w[0][0] + t * (w[1][0] - w[0][0]);
                    }
                }
                points[points.len() - 1][0]
            }
        }
    }

    /// The relative weight of angle φ (rad) in the base distribution (0 outside a sector).
    pub fn angular_weight(&self, phi: f64) -> f64 {
        let phi = phi.rem_euclid(TAU);
        match &self.distribution {
            AngularDistribution::Even => 1.0,
            AngularDistribution::Sector {
                center_deg,
                width_deg,
            } => {
                let d = (phi - center_deg.to_radians()).rem_euclid(TAU);
                let d = d.min(TAU - d);
                if d <= 0.5 * width_deg.to_radians() + 1e-12 {
                    1.0
                } else {
                    0.0
                }
            }
            AngularDistribution::Weights { weights } => {
                let k = ((phi / TAU) * weights.len() as f64).floor() as usize;
                weights[k.min(weights.len() - 1)]
            }
        }
    }

    /// An angle (rad) for a rock of quantile `u`, attempt `attempt`: drawn from the base
    /// distribution, reweighted by the segregation (rejection sampling).
    pub fn angle(&self, seed: u64, k: u64, attempt: u32, u: f64) -> f64 {
        let mut rng = stream(seed, k, 1);
        rng.set_word_pos(u128::from(attempt) * 4096);
        let max_w = match &self.distribution {
            AngularDistribution::Weights { weights } => weights.iter().copied().fold(0.0, f64::max),
            _ => 1.0,
        };
        let seg = self.segregation * (2.0 * u - 1.0);
        for _ in 0..10_000 {
            let phi = match &self.distribution {
                AngularDistribution::Sector {
                    center_deg,
                    width_deg,
                } => center_deg.to_radians() + (rng.random::<f64>() - 0.5) * width_deg.to_radians(),
                _ => rng.random::<f64>() * TAU,
            };
            let w = self.angular_weight(phi) / max_w
                * (1.0 + seg * (phi - self.segregation_deg.to_radians()).cos())
                / (1.0 + seg.abs());
            if rng.random::<f64>() < w {
                return phi.rem_euclid(TAU);
            }
        }
        0.0
    }

    /// Rock k: shape from geometry's generator at the sieve size of its quantile, scaled
    /// to `rock_mass_kg` when set, meshed to `elements` elements (inradius above r_d).
    ///
    /// # Errors
    /// Generation or meshing failures ([`crate::CrusherError::Geometry`]).
    pub fn rock(
        &self,
        seed: u64,
        k: u64,
        elements: usize,
        dilation_radius_m: f64,
        density_kg_m3: f64,
    ) -> Result<FeedRock> {
        let mut rng = stream(seed, k, 0);
        let u: f64 = rng.random();
        let size = self.size_at(u);
        let shape = RockShape {
            sieve_size_m: size,
            ..RockShape::default()
        };
        // A shape whose mesh has an element too thin for the dilation is redrawn (a few
        // tries, each from the rock's own stream).
        let mut last_err = None;
        for _ in 0..ROCK_TRIES {
            let shape_seed: u64 = rng.random();
            let mesh_seed: u64 = rng.random();
            match self.try_rock(
                &shape,
                shape_seed,
                mesh_seed,
                elements,
                dilation_radius_m,
                density_kg_m3,
            ) {
                Ok((hull, mesh, mass, scale)) => {
                    let radius_m = hull
                        .vertices
                        .iter()
                        .map(|v| DVec3::from_array(*v).length())
                        .fold(0.0, f64::max);
                    return Ok(FeedRock {
                        index: k,
                        hull,
                        mesh,
                        mass_kg: mass,
                        sieve_size_m: size * scale,
                        quantile: u,
                        radius_m,
                    });
                }
                Err(e) => last_err = Some(e),
            }
        }
        Err(last_err.unwrap_or_else(|| bad_key("feed", "no rock could be generated")))
    }

    #[allow(clippy::type_complexity)]
    fn try_rock(
        &self,
        shape: &RockShape,
        shape_seed: u64,
        mesh_seed: u64,
        elements: usize,
        dilation_radius_m: f64,
        density_kg_m3: f64,
    ) -> Result<(ConvexPolyhedron, TetMesh, f64, f64)> {
        let mut hull = generate_rock(shape, shape_seed)?;
        let mut props = polyhedron_mass_properties(&hull.vertices, &hull.faces)?;
        let mut scale = 1.0;
        if let Some(m) = self.rock_mass_kg {
            scale = (m / props.mass_kg(density_kg_m3)).cbrt();
        }
        let c = props.centroid_m;
        for v in &mut hull.vertices {
            for a in 0..3 {
                v[a] = (v[a] - c[a]) * scale;
            }
        }
        props = polyhedron_mass_properties(&hull.vertices, &hull.faces)?;
        let counted = mesh_convex_to_count(
            &hull,
            elements,
            &MeshOptions {
                seed: mesh_seed,
                min_inradius_m: dilation_radius_m,
                ..MeshOptions::default()
            },
        )?;
        for t in 0..counted.mesh.tets.len() {
            dilate_tet(&counted.mesh.tet_points(t), dilation_radius_m, t)?;
        }
        Ok((hull, counted.mesh, props.mass_kg(density_kg_m3), scale))
    }

    /// A random orientation for rock k (uniform, Shoemake).
    pub fn orientation(&self, seed: u64, k: u64) -> DQuat {
        krossa_dem::random_rotation(&mut stream(seed, k, 2))
    }

    /// A radial position in [0, 1] of the insertion annulus for attempt `attempt`.
    pub fn radial(&self, seed: u64, k: u64, attempt: u32) -> f64 {
        let mut rng = stream(seed, k, 3);
        rng.set_word_pos(u128::from(attempt) * 16);
        rng.random::<f64>().sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(distribution: AngularDistribution) -> FeedSpec {
        FeedSpec {
            mass_rate_kg_s: 16.0,
            start_s: 0.0,
            stop_s: None,
            distribution,
            size: FeedSize::Mono { size_m: 0.1 },
            rock_mass_kg: None,
            segregation: 0.0,
            segregation_deg: 0.0,
            speed_m_s: 1.0,
        }
    }

    /// A 90° sector centred at 90° gets every rock, and they spread over it evenly
    /// (each half within 4 standard deviations of 50 %).
    #[test]
    fn sector_angles_stay_in_the_sector() {
        let s = spec(AngularDistribution::Sector {
            center_deg: 90.0,
            width_deg: 90.0,
        });
        let n = 2000;
        let mut left = 0;
        for k in 0..n {
            let a = s.angle(7, k, 0, 0.5).to_degrees();
            assert!((45.0 - 1e-9..=135.0 + 1e-9).contains(&a), "{a}");
            if a < 90.0 {
                left += 1;
            }
        }
        let sd = (n as f64 * 0.25).sqrt();
        assert!((left as f64 - 0.5 * n as f64).abs() < 4.0 * sd, "{left}");
    }

    /// Segregation puts the coarse rocks towards its angle: the mean cosine to it is
    /// positive for u = 1 and negative for u = 0.
    #[test]
    fn segregation_moves_coarse_rocks() {
        let mut s = spec(AngularDistribution::Even);
        s.segregation = 1.0;
        s.segregation_deg = 0.0;
        let mean_cos = |u: f64| (0..2000).map(|k| s.angle(3, k, 0, u).cos()).sum::<f64>() / 2000.0;
        assert!(mean_cos(1.0) > 0.3, "{}", mean_cos(1.0));
        assert!(mean_cos(0.0) < -0.3, "{}", mean_cos(0.0));
    }

    #[test]
    fn bad_keys_are_named() {
        let mut s = spec(AngularDistribution::Sector {
            center_deg: 400.0,
            width_deg: 90.0,
        });
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("feed.distribution.center_deg"), "{e}");
        s.distribution = AngularDistribution::Even;
        s.mass_rate_kg_s = -1.0;
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("feed.mass_rate_kg_s")
        );
    }

    /// Rocks scaled to the paper's 2.74 kg and meshed to 123 elements within ±10 %.
    #[test]
    fn paper_rock() {
        let mut s = spec(AngularDistribution::Even);
        s.rock_mass_kg = Some(2.743);
        let r = s.rock(1, 0, 123, 5e-4, 2700.0).unwrap();
        assert!(
            (r.mass_kg - 2.743).abs() < 1e-9 * 2.743 + 1e-9,
            "{}",
            r.mass_kg
        );
        let n = r.mesh.tets.len() as f64;
        assert!((n - 123.0).abs() <= 12.3, "{n}");
        // Deterministic per index.
        let again = s.rock(1, 0, 123, 5e-4, 2700.0).unwrap();
        assert_eq!(again.mesh, r.mesh);
    }
}
