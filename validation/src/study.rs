//! Calibration of a bond parameter to a target tensile strength, and convergence tables.
//!
//! **Calibration, similar scaling** (the default, [`CalibrationScaling::Similar`] and
//! [`calibrate_proportional`]): σ̄ is varied with C ∝ σ̄ and G_Ic, G_IIc ∝ σ̄², so the
//! cohesive law keeps its shape (δ_f/δ_0 and the energy cap's reach fixed) and σ_t is
//! nearly proportional to σ̄ with no plateau. It is not exactly proportional: compression
//! between elements that share an edge or a vertex (not bonded) is carried by Hertz
//! contacts, which are not linear. Measured on the coarse 576-element disc at 1 m/s
//! (`SWEEP_SCALING=similar cargo run --release -p krossa-validation --example sweep --
//! 4 2 1.0 6 9 9.6 9.65 9.7 9.75 9.8 12`): σ_t/s = 5.06, 5.22, 5.32 and 5.44 MPa at
//! s = 1, 1.5, 1.6 and 2, and smooth in between (8.507, 8.562, 8.620, 8.678, 8.733 MPa
//! for σ̄ = 9.6 to 9.8 MPa in steps of 0.05). The search estimates the ratio σ_t/σ̄ from
//! the runs near the target, which also averages any scatter a finer disc shows.
//!
//! **Calibration, σ̄ alone** ([`calibrate_bracketed`]): the measured strength σ_t(x) of a
//! parameter x is non-decreasing but not smooth (bonds break in
//! discrete events) and saturates where the energy cap governs. So the search first
//! *brackets* the target — from the start x_0, the proportional guess
//! `x_1 = x_0 σ_target / σ_t(x_0)` (its factor clamped to [1/4, 4]) and further
//! proportional steps in the same direction — then closes the bracket by the Illinois
//! variant of regula falsi (a secant step kept inside the bracket; the retained end's
//! value halved when one end is kept twice), until the relative error is at most the
//! tolerance. When a step in the search direction raises σ_t by less than 0.5 % although
//! x grew by 25 % or more, the strength has saturated: the target is out of reach and the
//! error says what bracket was found.
//!
//! **Convergence** ([`convergence_rows`]): the relative error of each run's peak force
//! against the finest run's, `|F − F_finest| / F_finest`.

use serde::Serialize;

use crate::brazilian::{BrazilianConfig, brazilian_stable_time_step_s, run_brazilian};
use crate::error::{Result, ValidationError};

/// One calibration iteration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CalibrationStep {
    /// The parameter value tried.
    pub parameter: f64,
    /// The tensile strength it gave, Pa.
    pub tensile_strength_pa: f64,
    /// (σ_t − target) / target.
    pub relative_error: f64,
}

fn bracket_text(steps: &[CalibrationStep]) -> String {
    steps
        .iter()
        .map(|s| format!("{:.4e} -> {:.4e} Pa", s.parameter, s.tensile_strength_pa))
        .collect::<Vec<_>>()
        .join(", ")
}

impl CalibrationStep {
    fn new(parameter: f64, tensile_strength_pa: f64, target_pa: f64) -> Self {
        Self {
            parameter,
            tensile_strength_pa,
            relative_error: (tensile_strength_pa - target_pa) / target_pa,
        }
    }
}

/// The inputs every calibration search checks: a finite target > 0 and a finite start > 0.
fn check_search(target_pa: f64, start: f64) -> Result<()> {
    if !(target_pa.is_finite() && target_pa > 0.0) {
        return Err(ValidationError::InvalidParameter {
            key: "calibrate_to_pa",
            value: target_pa,
            expected: "a finite tensile strength > 0".into(),
        });
    }
    if !(start.is_finite() && start > 0.0) {
        return Err(ValidationError::InvalidParameter {
            key: "start",
            value: start,
            expected: "a finite parameter value > 0".into(),
        });
    }
    Ok(())
}

/// Bracketing + Illinois calibration of `parameter` so that `strength(parameter)` =
/// `target_pa` within `tolerance` (relative), from `start`, at most `max_runs`
/// evaluations. Returns every evaluation; the last one meets the tolerance.
///
/// # Errors
/// [`ValidationError::InvalidParameter`] for a target or start that is not finite and
/// positive; [`ValidationError::OutOfReach`] when the strength saturates below (or stays
/// above) the target, with the bracket found; [`ValidationError::NoResult`] when
/// `max_runs` runs do not reach the tolerance.
pub fn calibrate_bracketed(
    target_pa: f64,
    start: f64,
    tolerance: f64,
    max_runs: usize,
    mut strength: impl FnMut(f64) -> Result<f64>,
) -> Result<Vec<CalibrationStep>> {
    check_search(target_pa, start)?;
    let mut steps: Vec<CalibrationStep> = Vec::new();
    let mut eval = |x: f64, steps: &mut Vec<CalibrationStep>| -> Result<CalibrationStep> {
        let step = CalibrationStep::new(x, strength(x)?, target_pa);
        steps.push(step);
        Ok(step)
    };
    let first = eval(start, &mut steps)?;
    if first.relative_error.abs() <= tolerance {
        return Ok(steps);
    }
    // Bracket: step proportionally towards the target until σ_t crosses it.
    let up = first.tensile_strength_pa < target_pa;
    let mut inner = first; // the last point on the start's side of the target
    let outer = loop {
        if steps.len() >= max_runs {
            return Err(ValidationError::NoResult(format!(
                "calibration to {target_pa:.4e} Pa found no bracket in {max_runs} runs: {}",
                bracket_text(&steps)
            )));
        }
        let factor = if inner.tensile_strength_pa > 0.0 {
            (target_pa / inner.tensile_strength_pa).clamp(0.25, 4.0)
        } else {
            4.0
        };
        // At least a 25 % step, so that saturation shows.
        let factor = if up {
            factor.max(1.25)
        } else {
            factor.min(0.8)
        };
        let next = eval(inner.parameter * factor, &mut steps)?;
        if next.relative_error.abs() <= tolerance {
            return Ok(steps);
        }
        if (next.tensile_strength_pa > target_pa) == up {
            break next;
        }
        let gain = (next.tensile_strength_pa - inner.tensile_strength_pa)
            / inner.tensile_strength_pa.abs().max(f64::MIN_POSITIVE);
        if (up && gain < 0.005) || (!up && gain > -0.005) {
            return Err(ValidationError::OutOfReach {
                target_pa,
                found: format!(
                    "the strength has saturated: {} (parameter bracket [{:.4e}, {:.4e}] reaches \
                     at most {:.4e} Pa)",
                    bracket_text(&steps),
                    steps
                        .iter()
                        .map(|s| s.parameter)
                        .fold(f64::INFINITY, f64::min),
                    steps.iter().map(|s| s.parameter).fold(0.0, f64::max),
                    steps
                        .iter()
                        .map(|s| s.tensile_strength_pa)
                        .fold(0.0, f64::max)
                ),
            });
        }
        inner = next;
    };
    // Illinois on [inner, outer] with f = σ_t − target.
    let (mut a, mut b) = (inner, outer);
    let (mut fa, mut fb) = (
        a.tensile_strength_pa - target_pa,
        b.tensile_strength_pa - target_pa,
    );
    let mut kept: i8 = 0;
    while steps.len() < max_runs {
        let x = (a.parameter * fb - b.parameter * fa) / (fb - fa);
        let c = eval(x, &mut steps)?;
        if c.relative_error.abs() <= tolerance {
            return Ok(steps);
        }
        let fc = c.tensile_strength_pa - target_pa;
        if (fc > 0.0) == (fb > 0.0) {
            // c replaces b; a is kept.
            b = c;
            fb = fc;
            if kept == -1 {
                fa *= 0.5;
            }
            kept = -1;
        } else {
            a = c;
            fa = fc;
            if kept == 1 {
                fb *= 0.5;
            }
            kept = 1;
        }
    }
    Err(ValidationError::NoResult(format!(
        "calibration to {target_pa:.4e} Pa did not reach {tolerance} in {max_runs} runs \
         (bracket [{:.4e}, {:.4e}]): {}",
        a.parameter.min(b.parameter),
        a.parameter.max(b.parameter),
        bracket_text(&steps)
    )))
}

/// What a calibration varies besides σ̄.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationScaling {
    /// The material's strengths and energies scaled together, at its brittleness: with
    /// s = σ̄/σ̄₀, the cohesion C scales by s and the fracture energies G_Ic, G_IIc by s²
    /// (E_b, the friction angle, η and ρ are kept). Every spring's onset and final
    /// openings then scale by s, so the energy cap governs the same springs as in the
    /// configured material, and the quasi-static response scales by s (exactly for a
    /// linear elastic disc; the Hertz contacts make it approximate). So that the test
    /// stays the same test, its loading scales too: the platen speed and the load-cell
    /// window by s, so every displacement scales by s over the same time history, and
    /// inertial, viscous and spring forces all by s: the scaled test is the configured
    /// one in other units, as dynamic as it. (With the speed kept, a weaker material is
    /// loaded faster relative to its failure displacement: a calibration to 4 MPa
    /// failed in 8 runs, σ_t/σ̄ scattering by 14.5 % between runs 0.5 % apart in σ̄,
    /// measured before the wall-history fix.) σ_t(σ̄) is therefore
    /// nearly proportional and any target is reachable. The largest platen approach is
    /// scaled by max(1, s), since the peak's approach scales by s.
    #[default]
    Similar,
    /// σ̄ alone (Table 1's C, G_Ic, G_IIc kept): σ_t saturates once the energy cap governs
    /// (√(2 G_Ic K / ρ), 10.2 MPa for Table 1), see the README's sweep.
    NormalStrength,
}

impl CalibrationScaling {
    /// `cfg` with its bond normal strength set to `x` and the rest scaled as `self` says.
    pub fn apply(self, cfg: &BrazilianConfig, x: f64) -> BrazilianConfig {
        let mut c = cfg.clone();
        let s = x / cfg.bond.normal_strength_pa;
        c.bond.normal_strength_pa = x;
        if self == Self::Similar {
            c.bond.cohesion_pa = cfg.bond.cohesion_pa * s;
            c.bond.g_ic_j_m2 = cfg.bond.g_ic_j_m2 * s * s;
            c.bond.g_iic_j_m2 = cfg.bond.g_iic_j_m2 * s * s;
            c.max_approach_m = cfg.max_approach_m * s.max(1.0);
            c.platen_speed_m_s = cfg.platen_speed_m_s * s;
            c.load_window_m = cfg.load_window_m * s;
        }
        c
    }
}

/// Calibrates the bond normal strength σ̄ of `cfg` (with what `scaling` varies along) to a
/// target tensile strength within `tolerance` (relative), in at most `max_runs` Brazilian
/// runs. `first_pa`, when given, is the strength already measured at the configured σ̄
/// (that run is then not repeated, but it counts towards `max_runs`). `on_run(k, σ̄, None)`
/// is called before run k and `on_run(k, σ̄, Some(σ_t))` after it (for progress). The
/// configuration of the last step is
/// `scaling.apply(cfg, steps.last().parameter)`.
pub fn calibrate_normal_strength(
    cfg: &BrazilianConfig,
    target_pa: f64,
    tolerance: f64,
    max_runs: usize,
    first_pa: Option<f64>,
    scaling: CalibrationScaling,
    mut on_run: impl FnMut(usize, f64, Option<f64>),
) -> Result<Vec<CalibrationStep>> {
    let mut k = 0;
    let start = cfg.bond.normal_strength_pa;
    let strength = |x: f64| {
        on_run(k, x, None);
        let sigma = match first_pa {
            Some(s) if k == 0 => s,
            _ => run_brazilian(&scaling.apply(cfg, x), |_, _| {})?.tensile_strength_pa,
        };
        on_run(k, x, Some(sigma));
        k += 1;
        Ok(sigma)
    };
    match scaling {
        CalibrationScaling::Similar => {
            calibrate_proportional(target_pa, start, tolerance, max_runs, strength)
        }
        CalibrationScaling::NormalStrength => {
            calibrate_bracketed(target_pa, start, tolerance, max_runs, strength)
        }
    }
}

/// Largest factor between the configured parameter and any a proportional calibration
/// tries (a target 16× the configured strength needs a disc loaded 16× further).
pub const PROPORTIONAL_RANGE: f64 = 16.0;

/// Calibration of a parameter x whose strength is nearly proportional to it (the
/// [`CalibrationScaling::Similar`] family). Until the target is bracketed, x_{k+1} =
/// σ_target / r with r = σ_t/x of the run so far nearest the target (a local proportional
/// model; its factor on x_k clamped to [1/4, 4]; for σ_t ∝ x^p a step shrinks the error by
/// about |1 − p|; p ≈ 1.1 on the coarse disc, 0.9 on the default disc between σ̄ = 6 and
/// 15 MPa). Once runs lie on both sides, a secant
/// step inside the tightest bracket, kept 10 % of its width off the ends: σ_t(x) is
/// non-decreasing but can rise in steps (on the default disc 7.56 → 8.20 MPa between
/// σ̄ = 9.68 and 9.92 MPa), which this closes in on. A proposal that repeats a tried x is
/// moved by 0.5 %. Returns every evaluation; the last meets the tolerance.
///
/// # Errors
/// As [`calibrate_bracketed`]; [`ValidationError::OutOfReach`] when the target needs a
/// parameter more than [`PROPORTIONAL_RANGE`] times from `start`;
/// [`ValidationError::NoResult`] after `max_runs` runs, with every run and the scatter of
/// σ_t/x about its mean.
pub fn calibrate_proportional(
    target_pa: f64,
    start: f64,
    tolerance: f64,
    max_runs: usize,
    mut strength: impl FnMut(f64) -> Result<f64>,
) -> Result<Vec<CalibrationStep>> {
    check_search(target_pa, start)?;
    let mut steps: Vec<CalibrationStep> = Vec::new();
    let mut x = start;
    while steps.len() < max_runs {
        let step = CalibrationStep::new(x, strength(x)?, target_pa);
        let sigma = step.tensile_strength_pa;
        steps.push(step);
        if step.relative_error.abs() <= tolerance {
            return Ok(steps);
        }
        if sigma.is_nan() || sigma <= 0.0 {
            return Err(ValidationError::NoResult(format!(
                "calibration to {target_pa:.4e} Pa: no strength measured at {x:.4e}"
            )));
        }
        // Once runs lie on both sides of the target: a secant step inside the tightest
        // bracket (σ_t is non-decreasing in x), kept 10 % of the bracket off its ends so
        // that a steep step in σ_t(x) is closed in. Before: the local proportional model
        // σ_t = r x of the run nearest the target.
        let below = steps
            .iter()
            .filter(|s| s.relative_error < 0.0)
            .max_by(|a, b| a.parameter.total_cmp(&b.parameter));
        let above = steps
            .iter()
            .filter(|s| s.relative_error > 0.0)
            .min_by(|a, b| a.parameter.total_cmp(&b.parameter));
        let mut next = match (below, above) {
            (Some(a), Some(b)) if a.parameter < b.parameter => {
                let (fa, fb) = (
                    a.tensile_strength_pa - target_pa,
                    b.tensile_strength_pa - target_pa,
                );
                let secant = a.parameter - fa * (b.parameter - a.parameter) / (fb - fa);
                let margin = 0.1 * (b.parameter - a.parameter);
                secant.clamp(a.parameter + margin, b.parameter - margin)
            }
            _ => {
                let nearest = steps
                    .iter()
                    .min_by(|a, b| a.relative_error.abs().total_cmp(&b.relative_error.abs()))
                    .unwrap_or(&step);
                let ratio = nearest.tensile_strength_pa / nearest.parameter;
                x * (target_pa / ratio / x).clamp(0.25, 4.0)
            }
        };
        if !(start / PROPORTIONAL_RANGE..=start * PROPORTIONAL_RANGE).contains(&next) {
            return Err(ValidationError::OutOfReach {
                target_pa,
                found: format!(
                    "it needs a parameter near {next:.4e}, beyond {PROPORTIONAL_RANGE}x the \
                     configured {start:.4e} (runs: {})",
                    bracket_text(&steps)
                ),
            });
        }
        let mut nudge = 0;
        while steps
            .iter()
            .any(|s| (s.parameter - next).abs() <= 1e-4 * next)
        {
            nudge += 1;
            next *= if nudge % 2 == 1 { 1.005 } else { 0.995 };
        }
        x = next;
    }
    let ratios: Vec<f64> = steps
        .iter()
        .map(|s| s.tensile_strength_pa / s.parameter)
        .collect();
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    let spread = ratios
        .iter()
        .map(|r| (r / mean - 1.0).abs())
        .fold(0.0, f64::max);
    Err(ValidationError::NoResult(format!(
        "calibration to {target_pa:.4e} Pa did not reach {tolerance} in {max_runs} runs; \
         sigma_t/parameter scatters by up to {:.1} % about its mean: {}",
        100.0 * spread,
        bracket_text(&steps)
    )))
}

/// One row of a convergence table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConvergenceRow {
    /// The refined quantity (time step in s, or element count).
    pub parameter: f64,
    /// Peak force, N.
    pub peak_force_n: f64,
    /// |F − F_finest| / F_finest (0 for the finest run itself).
    pub relative_error: f64,
}

/// Rows from `(parameter, peak force)` pairs, coarsest first; the last is the finest.
pub fn convergence_rows(runs: &[(f64, f64)]) -> Vec<ConvergenceRow> {
    let finest = runs.last().map_or(f64::NAN, |r| r.1);
    runs.iter()
        .map(|&(parameter, f)| ConvergenceRow {
            parameter,
            peak_force_n: f,
            relative_error: (f - finest).abs() / finest,
        })
        .collect()
}

/// Which refinement a convergence study varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refinement {
    /// dt ∈ {4, 2, 1, 0.5} × the reference step: the configured `time_step_s`, else a
    /// quarter of the stable estimate (levels 1, ½, ¼, ⅛ × dt_c).
    TimeStep,
    /// The meshes of [`MESH_LEVELS`], coarsest first.
    Mesh,
    /// Platen speed 1, ½, ¼ × the configured speed (the ramp time scaled with it, so the
    /// ramp covers the same approach); the finest is the slowest.
    Speed,
}

/// (rings, layers) of the mesh study, coarsest first: 576, 900, 1944 and 2646 elements
/// (the default disc), element volume 4.6× apart from coarsest to finest, aspect
/// (t/layers)/(R/rings) 2, 2.5, 2 and 2.3. Finer discs of this family do not fit the
/// default r_d = 0.5 mm: (8, 4) has a smallest inradius of 0.48 mm, and a smaller r_d
/// would change the bond stiffness E_b/(2 r_d), i.e. the material.
pub const MESH_LEVELS: [(usize, usize); 4] = [(4, 2), (5, 2), (6, 3), (7, 3)];

/// Runs the Brazilian test at each refinement level (coarsest first) and tabulates the
/// peak force against the finest run. `on_run(k, config)` is called before run k.
pub fn run_convergence(
    cfg: &BrazilianConfig,
    refinement: Refinement,
    mut on_run: impl FnMut(usize, &BrazilianConfig),
) -> Result<Vec<ConvergenceRow>> {
    let mut runs = Vec::new();
    if refinement == Refinement::Mesh {
        // Every level is checked before the first runs, so a level the disc cannot take
        // fails the study at once, not after the coarser runs.
        for (rings, layers) in MESH_LEVELS {
            BrazilianConfig {
                rings,
                layers,
                ..cfg.clone()
            }
            .validate()?;
        }
    }
    match refinement {
        Refinement::TimeStep => {
            // The reference is a quarter of the stable estimate (unless a step is given),
            // so that the coarsest level, 4 × the reference, is the stable step itself.
            let reference = match cfg.time_step_s {
                Some(dt) => dt,
                None => 0.25 * brazilian_stable_time_step_s(cfg)?,
            };
            for factor in [4.0, 2.0, 1.0, 0.5] {
                let c = BrazilianConfig {
                    time_step_s: Some(factor * reference),
                    ..cfg.clone()
                };
                on_run(runs.len(), &c);
                let r = run_brazilian(&c, |_, _| {})?;
                runs.push((r.time_step_s, r.peak_force_n));
            }
        }
        Refinement::Mesh => {
            for (rings, layers) in MESH_LEVELS {
                let c = BrazilianConfig {
                    rings,
                    layers,
                    ..cfg.clone()
                };
                on_run(runs.len(), &c);
                let r = run_brazilian(&c, |_, _| {})?;
                runs.push((r.elements as f64, r.peak_force_n));
            }
        }
        Refinement::Speed => {
            for factor in [1.0, 0.5, 0.25] {
                let c = BrazilianConfig {
                    platen_speed_m_s: factor * cfg.platen_speed_m_s,
                    platen_ramp_s: cfg.platen_ramp_s / factor,
                    ..cfg.clone()
                };
                on_run(runs.len(), &c);
                let r = run_brazilian(&c, |_, _| {})?;
                runs.push((c.platen_speed_m_s, r.peak_force_n));
            }
        }
    }
    Ok(convergence_rows(&runs))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strength law σ_t = 0.8 x + 1e5 x²/σ̄ (mildly non-linear): the calibration reaches
    /// a 1% tolerance from Table 1's σ̄ within 5 evaluations, up and down; every step is
    /// reported.
    #[test]
    fn calibrates_a_smooth_law_both_ways() {
        let law = |x: f64| Ok(0.8 * x + 1e5 * (x / 6e6).powi(2) * 6.0);
        for target in [9e6, 2e6] {
            let steps = calibrate_bracketed(target, 6e6, 0.01, 8, law).unwrap();
            let last = steps.last().unwrap();
            assert!(last.relative_error.abs() <= 0.01, "{steps:?}");
            assert!(steps.len() <= 5 && steps.len() >= 2, "{steps:?}");
        }
        assert!(calibrate_bracketed(-1.0, 6e6, 0.01, 8, law).is_err());
    }

    /// A staircase that saturates (the shape the energy cap gives σ_t(σ̄): rising, flat
    /// steps, a plateau at 10 MPa): targets on the rise are met in ≤ 8 runs; a target above
    /// the plateau is `OutOfReach`, and the message gives the bracket and the plateau.
    #[test]
    fn brackets_a_saturating_staircase() {
        let law = |x: f64| Ok((0.9 * x).min(10e6) - (x % 0.3e6) * 0.05);
        for target in [4e6, 8e6, 9.5e6] {
            let steps = calibrate_bracketed(target, 6e6, 0.015, 8, law).unwrap();
            assert!(
                steps.last().unwrap().relative_error.abs() <= 0.015,
                "{steps:?}"
            );
        }
        let err = calibrate_bracketed(12e6, 6e6, 0.015, 8, law).unwrap_err();
        assert!(matches!(err, ValidationError::OutOfReach { .. }), "{err}");
        let text = err.to_string();
        assert!(
            text.contains("saturated") && text.contains("1.2000e7"),
            "{text}"
        );
    }

    /// A proportional law with a deterministic ±4 % scatter that changes within 1 % of x
    /// (the shape measured for σ_t under similar scaling): targets 4, 8 and 12 MPa are
    /// met within 2 % in at most 8 runs from σ̄ = 6 MPa; a tolerance below the scatter
    /// fails with an error that reports it.
    #[test]
    fn proportional_search_averages_the_scatter() {
        let law = |x: f64| Ok(0.85 * x * (1.0 + 0.04 * (x * 1.7e-5).sin()));
        for target in [4e6, 8e6, 12e6] {
            let steps = calibrate_proportional(target, 6e6, 0.02, 8, law).unwrap();
            assert!(
                steps.last().unwrap().relative_error.abs() <= 0.02,
                "{steps:?}"
            );
            assert!(steps.len() <= 8, "{steps:?}");
        }
        // A steep step in σ_t (as on the default disc): closed in by the bracket.
        let step = |x: f64| Ok(0.8 * x + if x > 9.7e6 { 0.3e6 } else { 0.0 });
        let steps = calibrate_proportional(8e6, 6e6, 0.015, 8, step).unwrap();
        assert!(steps.len() <= 8, "{steps:?}");
        let err = calibrate_proportional(1e9, 6e6, 0.02, 8, law).unwrap_err();
        assert!(
            matches!(err, ValidationError::OutOfReach { .. }) && err.to_string().contains("16x"),
            "{err}"
        );
        let err = calibrate_proportional(8e6, 6e6, 0.001, 3, law).unwrap_err();
        assert!(err.to_string().contains("scatters"), "{err}");
        assert!(calibrate_proportional(f64::NAN, 6e6, 0.01, 8, law).is_err());
    }

    /// Relative errors against the last (finest) run.
    #[test]
    fn convergence_rows_against_finest() {
        let rows = convergence_rows(&[(4.0, 110.0), (2.0, 104.0), (1.0, 100.0)]);
        assert_eq!(
            rows.iter().map(|r| r.relative_error).collect::<Vec<_>>(),
            vec![0.1, 0.04, 0.0]
        );
    }
}
