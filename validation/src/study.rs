//! Calibration of a bond parameter to a target tensile strength, and convergence tables.
//!
//! **Calibration** ([`calibrate_secant`]): the measured strength σ_t(x) of a parameter x
//! (by default the bond normal strength σ̄) is close to proportional, so the second point
//! is the proportional guess `x_1 = x_0 σ_target / σ_t(x_0)`, then secant steps
//! `x_{k+1} = x_k − (σ_t(x_k) − σ_target)(x_k − x_{k−1}) / (σ_t(x_k) − σ_t(x_{k−1}))`, kept
//! positive (a step to x ≤ 0 is replaced by x_k / 2), until the relative error is at most
//! the tolerance.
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

/// Secant calibration of `parameter` so that `strength(parameter)` = `target_pa` within
/// `tolerance` (relative), from `start`, at most `max_iterations` evaluations. Returns
/// every iteration; the last one meets the tolerance.
pub fn calibrate_secant(
    target_pa: f64,
    start: f64,
    tolerance: f64,
    max_iterations: usize,
    mut strength: impl FnMut(f64) -> Result<f64>,
) -> Result<Vec<CalibrationStep>> {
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
    let mut steps: Vec<CalibrationStep> = Vec::new();
    let mut x = start;
    for _ in 0..max_iterations {
        let s = strength(x)?;
        let step = CalibrationStep {
            parameter: x,
            tensile_strength_pa: s,
            relative_error: (s - target_pa) / target_pa,
        };
        steps.push(step);
        if step.relative_error.abs() <= tolerance {
            return Ok(steps);
        }
        x = match steps.as_slice() {
            [.., prev, last] if last.tensile_strength_pa != prev.tensile_strength_pa => {
                let slope = (last.tensile_strength_pa - prev.tensile_strength_pa)
                    / (last.parameter - prev.parameter);
                last.parameter - (last.tensile_strength_pa - target_pa) / slope
            }
            [.., last] if last.tensile_strength_pa > 0.0 => {
                last.parameter * target_pa / last.tensile_strength_pa
            }
            _ => 2.0 * x,
        };
        if !(x.is_finite() && x > 0.0) {
            x = steps[steps.len() - 1].parameter / 2.0;
        }
    }
    Err(ValidationError::NoResult(format!(
        "calibration to {target_pa} Pa did not reach {tolerance} in {max_iterations} runs: {steps:?}"
    )))
}

/// Calibrates the bond normal strength σ̄ of `cfg` to a target tensile strength (2%
/// tolerance target: iterations stop at 1%).
pub fn calibrate_normal_strength(
    cfg: &BrazilianConfig,
    target_pa: f64,
    max_iterations: usize,
) -> Result<Vec<CalibrationStep>> {
    calibrate_secant(
        target_pa,
        cfg.bond.normal_strength_pa,
        0.01,
        max_iterations,
        |x| {
            let mut c = cfg.clone();
            c.bond.normal_strength_pa = x;
            Ok(run_brazilian(&c, |_, _| {})?.tensile_strength_pa)
        },
    )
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
    /// Three meshes: (rings, layers) = (4, 2), (5, 2), (7, 3).
    Mesh,
}

/// Runs the Brazilian test at each refinement level (coarsest first) and tabulates the
/// peak force against the finest run.
pub fn run_convergence(
    cfg: &BrazilianConfig,
    refinement: Refinement,
) -> Result<Vec<ConvergenceRow>> {
    let mut runs = Vec::new();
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
                let r = run_brazilian(&c, |_, _| {})?;
                runs.push((r.time_step_s, r.peak_force_n));
            }
        }
        Refinement::Mesh => {
            for (rings, layers) in [(4, 2), (5, 2), (7, 3)] {
                let c = BrazilianConfig {
                    rings,
                    layers,
                    ..cfg.clone()
                };
                let r = run_brazilian(&c, |_, _| {})?;
                runs.push((r.elements as f64, r.peak_force_n));
            }
        }
    }
    Ok(convergence_rows(&runs))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strength law σ_t = 0.8 x + 1e5 x²/σ̄ (mildly non-linear): the secant reaches a
    /// 1% tolerance from Table 1's σ̄ within 5 evaluations, every step is reported.
    #[test]
    fn secant_calibrates_a_smooth_law() {
        let law = |x: f64| Ok(0.8 * x + 1e5 * (x / 6e6).powi(2) * 6.0);
        let steps = calibrate_secant(9e6, 6e6, 0.01, 8, law).unwrap();
        let last = steps.last().unwrap();
        assert!(last.relative_error.abs() <= 0.01, "{steps:?}");
        assert!(steps.len() <= 5 && steps.len() >= 2, "{steps:?}");
        assert!(calibrate_secant(-1.0, 6e6, 0.01, 8, law).is_err());
        // A law that cannot reach the target reports failure, not a silent best guess.
        assert!(calibrate_secant(9e6, 6e6, 0.01, 6, |_| Ok(1e6)).is_err());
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
