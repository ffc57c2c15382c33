//! Built-in synthetic mantle-load records, so the chain runs with no input.
//!
//! **These are not DEM results.** They are a documented analytic stand-in
//! with the features the paper reports (Figures 9 and 10): for one-sided feed
//! the crushing force exists only while the closed side passes the fed
//! sector, so the load rises from zero to a peak once per eccentric
//! revolution (4.83 Hz at 290 rpm); for even feed the bed is everywhere, so
//! the crushing force follows the closed side round the chamber with an
//! almost constant magnitude. Both carry broadband "rock-crushing noise":
//! Poisson breakage events (exponentially decaying impulses) plus white noise.
//!
//! Geometry of the load: the resultant acts on the mantle at radius
//! `lever_radius_m` from the axis, `lever_depth_m` below the pivot
//! (Hydrocone: pivot above the head), at the closed-side angle
//! φ(t) = 2π n_ecc t / 60. It pushes the mantle inward and down:
//! F = −F_r e_r(φ) − F_a e_z with F_a = `axial_ratio` · F_r. The moment about
//! the pivot is M = r × F, plus a small rolling-resistance torque about the
//! axis.

use krossa_loads::LoadSeries;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::f64::consts::PI;

/// Which feeding condition to imitate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FeedCase {
    /// Fed on one side only (the paper's case 1, 16 kg/s).
    OneSided,
    /// Fed evenly round the circumference (the paper's case 2, 32 kg/s).
    Even,
}

impl FeedCase {
    /// The name used on the command line and in directories.
    pub fn name(self) -> &'static str {
        match self {
            FeedCase::OneSided => "one-sided",
            FeedCase::Even => "even",
        }
    }
}

/// Parameters of the synthetic record (all SI).
#[derive(Debug, Clone, Serialize)]
pub struct SyntheticSpec {
    /// Feeding condition.
    pub case: FeedCase,
    /// Seed of the noise.
    pub seed: u64,
    /// Record length.
    pub duration_s: f64,
    /// Sampling rate.
    pub rate_hz: f64,
    /// Eccentric speed.
    pub eccentric_rpm: f64,
    /// Peak (one-sided) or mean (even) radial crushing force.
    pub radial_force_n: f64,
    /// Axial force as a fraction of the radial force.
    pub axial_ratio: f64,
    /// Radius of the load's point of application.
    pub lever_radius_m: f64,
    /// Depth of the point of application below the pivot.
    pub lever_depth_m: f64,
    /// Half-width of the fed sector (one-sided case).
    pub feed_half_width_rad: f64,
    /// Mean rate of breakage events at full load.
    pub breakage_rate_hz: f64,
    /// Mean breakage impulse peak as a fraction of the radial force.
    pub breakage_amplitude: f64,
    /// Decay time of a breakage impulse.
    pub breakage_decay_s: f64,
    /// White-noise standard deviation as a fraction of the radial force (scaled by the material present).
    pub white_noise: f64,
    /// Rolling-resistance torque coefficient (torque = coefficient · F_r · radius).
    pub rolling_resistance: f64,
}

impl SyntheticSpec {
    /// The defaults for a case: 12 s at 500 Hz, 290 rpm; one-sided 300 kN
    /// peak radial force, even 200 kN mean.
    pub fn new(case: FeedCase, seed: u64) -> Self {
        Self {
            case,
            seed,
            duration_s: 12.0,
            rate_hz: 500.0,
            eccentric_rpm: 290.0,
            radial_force_n: match case {
                FeedCase::OneSided => 300e3,
                FeedCase::Even => 200e3,
            },
            axial_ratio: 0.7,
            lever_radius_m: 0.55,
            lever_depth_m: 0.9,
            feed_half_width_rad: PI / 2.0,
            breakage_rate_hz: 150.0,
            breakage_amplitude: 0.12,
            breakage_decay_s: 0.008,
            white_noise: 0.02,
            rolling_resistance: 0.05,
        }
    }
}

/// Exponential variate with mean 1.
fn exp1(rng: &mut ChaCha8Rng) -> f64 {
    -(1.0 - rng.random::<f64>()).ln()
}

/// Standard normal variate (Box-Muller).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// Generates the record. Deterministic for a given spec; valid (see
/// [`LoadSeries::validate`]) when `duration_s · rate_hz` rounds to 2 or more.
pub fn synthetic(spec: &SyntheticSpec) -> LoadSeries {
    let n = (spec.duration_s * spec.rate_hz).round() as usize;
    let dt = 1.0 / spec.rate_hz;
    let omega = 2.0 * PI * spec.eccentric_rpm / 60.0;
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut record = LoadSeries {
        time_s: Vec::with_capacity(n),
        force_n: Vec::with_capacity(n),
        moment_nm: Vec::with_capacity(n),
    };
    let decay = (-dt / spec.breakage_decay_s).exp();
    let mut breakage = 0.0_f64;
    for i in 0..n {
        let t = i as f64 * dt;
        let phi = omega * t;
        // Material present at the closed side, 0..1.
        let presence = match spec.case {
            FeedCase::OneSided => {
                let c = phi.cos();
                if c > 0.0 {
                    let w = spec.feed_half_width_rad;
                    // Sector of half-width w centred at φ = 0 (smooth edges).
                    let d = phi.sin().atan2(c).abs();
                    if d < w {
                        (PI * d / (2.0 * w)).cos().powf(1.5)
                    } else {
                        0.0
                    }
                } else {
                    0.0
                }
            }
            FeedCase::Even => 1.0 + 0.05 * (2.0 * PI * 0.37 * t).sin(),
        };
        // Breakage events: Poisson arrivals, rate proportional to presence.
        breakage *= decay;
        let expected = spec.breakage_rate_hz * presence * dt;
        if rng.random::<f64>() < expected {
            breakage += spec.breakage_amplitude * exp1(&mut rng);
        }
        let noise = spec.white_noise * normal(&mut rng);
        let radial = spec.radial_force_n * (presence * (1.0 + breakage + noise)).max(0.0);
        let axial = spec.axial_ratio * radial;
        let (s, c) = phi.sin_cos();
        let force = [-radial * c, -radial * s, -axial];
        let r = [
            spec.lever_radius_m * c,
            spec.lever_radius_m * s,
            -spec.lever_depth_m,
        ];
        let torque = spec.rolling_resistance * radial * spec.lever_radius_m;
        let moment = [
            r[1] * force[2] - r[2] * force[1],
            r[2] * force[0] - r[0] * force[2],
            r[0] * force[1] - r[1] * force[0] + torque,
        ];
        record.time_s.push(t);
        record.force_n.push(force);
        record.moment_nm.push(moment);
    }
    record
}

/// The record as a load record ([`krossa_loads::record`]) with `#` comments
/// that label it synthetic.
pub fn to_csv(spec: &SyntheticSpec, record: &LoadSeries) -> String {
    let origin = format!(
        "SYNTHETIC mantle-load record from `krossa example loads` (not a DEM result): case {}, seed {}, {} s at {} Hz, eccentric {} rpm",
        spec.case.name(),
        spec.seed,
        spec.duration_s,
        spec.rate_hz,
        spec.eccentric_rpm
    );
    record.to_csv_string(&[
        &origin,
        "force on the mantle (N) and moment about the pivot (N m), world frame, z up the crusher axis",
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_sided_load_returns_to_zero_each_revolution() {
        let spec = SyntheticSpec::new(FeedCase::OneSided, 7);
        let r = synthetic(&spec);
        assert_eq!(r.time_s.len(), 6000);
        let radial: Vec<f64> = r.force_n.iter().map(|f| f[0].hypot(f[1])).collect();
        let peak = radial.iter().copied().fold(0.0, f64::max);
        assert!(peak > spec.radial_force_n, "{peak}");
        // On the far side of the chamber (φ near π) there is no feed.
        let far: Vec<f64> = (0..6000)
            .filter(|&i| {
                let phi = 2.0 * PI * 290.0 / 60.0 * r.time_s[i];
                phi.cos() < -0.5
            })
            .map(|i| radial[i])
            .collect();
        assert!(far.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn moment_is_lever_cross_force_and_reproducible() {
        let spec = SyntheticSpec::new(FeedCase::Even, 3);
        let a = synthetic(&spec);
        let b = synthetic(&spec);
        assert_eq!(a.moment_nm, b.moment_nm);
        for i in (0..6000).step_by(97) {
            let f = a.force_n[i];
            let m = a.moment_nm[i];
            // r · M_bending = 0 ⇒ check M·F = r×F·F = 0 for the x, y part
            let dot = m[0] * f[0]
                + m[1] * f[1]
                + (m[2] - spec.rolling_resistance * f[0].hypot(f[1]) * spec.lever_radius_m) * f[2];
            assert!(
                dot.abs() <= 1e-6 * f[0].hypot(f[1]).powi(2).max(1.0),
                "{dot}"
            );
        }
    }
}
