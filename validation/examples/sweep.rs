//! σ̄ → σ_t sweep of the Brazilian test (the monotonicity study of the README):
//! `cargo run --release -p krossa-validation --example sweep -- [rings layers speed_m_s] [σ̄ MPa ...]`.
//! Prints one line per run: σ̄, σ_t, the peak's approach, onsets by cause, split, time.
//! With `SWEEP_SCALING=similar` in the environment, C, G_Ic and G_IIc scale with σ̄ as in
//! the calibration's `Similar` scaling (from Table 1 at σ̄ = 6 MPa).
//!
//! **The monotonicity check** (the fracture-fidelity issue's σ_t non-decreasing in σ̄;
//! the test `strength_is_monotone_in_the_bond_strength` pins the same six values): the
//! last line says whether σ_t never fell as σ̄ rose (within 1e-9 relative: the runs are
//! deterministic) and whether every run at σ̄ ≥ 12 MPa, above √(2 G_Ic K) = 10.2 MPa,
//! reached onset by the energy cap alone (no tension onsets) while the weaker ones had
//! tension onsets (σ̄ alone only: similar scaling moves the cap with σ̄); the exit status
//! is 1 when either fails. `-- 4 2 1.0 2 4 8 12 20 30` is the check on the coarse disc:
//! 4.11, 4.92, 6.46, 6.53, 6.53 and 6.53 MPa with closed cracks (the disc turned to bear on
//! a facet), the cohesive energy cap, two speeds and β = 3e-6 s (before closed cracks and
//! the turn 3.63, 4.20, 5.70, 5.95 ×3; 3.66, 4.32, 5.99, 6.17 ×3 at Table 1's β with the failure pass at ¼; before the wall-history fix 4.30, 4.96, 5.08, 7.27, 7.27, 7.27; between that fix and
//! the cohesive cap it failed, 4.32 MPa at σ̄ = 4 MPa, 4.20 at 8).

use krossa_validation::{BrazilianConfig, CalibrationScaling, run_brazilian};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse::<f64>())
        .collect::<Result<_, _>>()?;
    let (rings, layers, speed) = match args.as_slice() {
        [r, l, v, ..] => (*r as usize, *l as usize, *v),
        _ => (4, 2, BrazilianConfig::default().platen_speed_m_s),
    };
    let sigmas: Vec<f64> = if args.len() > 3 {
        args[3..].to_vec()
    } else {
        vec![2.0, 4.0, 6.0, 8.0, 12.0, 20.0, 30.0]
    };
    println!(
        "sigma_bar_mpa,sigma_t_mpa,peak_approach_mm,tension,shear,energy_cap,broken_bonds,largest_fractions,split,ke_ratio,steps,wall_s"
    );
    let similar = std::env::var("SWEEP_SCALING").as_deref() == Ok("similar");
    let (mut last, mut monotone, mut regimes) = (0.0f64, true, true);
    for s in sigmas {
        let mut cfg = BrazilianConfig {
            rings,
            layers,
            platen_speed_m_s: speed,
            ..Default::default()
        };
        let cfg = if similar {
            CalibrationScaling::Similar.apply(&cfg, s * 1e6)
        } else {
            cfg.bond.normal_strength_pa = s * 1e6;
            cfg
        };
        let r = run_brazilian(&cfg, |_, _| {})?;
        println!(
            "{s},{:.4},{:.3},{},{},{},{},{:?},{},{:.2e},{},{:.1}",
            r.tensile_strength_pa * 1e-6,
            r.peak_displacement_m * 1e3,
            r.tension_onsets,
            r.shear_onsets,
            r.energy_cap_onsets,
            r.broken_bonds,
            r.largest_fragment_mass_fractions
                .iter()
                .take(3)
                .map(|f| (f * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>(),
            r.split,
            r.kinetic_to_elastic_at_peak,
            r.steps,
            r.wall_time_s
        );
        monotone &= r.tensile_strength_pa >= last * (1.0 - 1e-9);
        last = r.tensile_strength_pa;
        // The regimes hold for σ̄ alone (Table 1's G_Ic kept); similar scaling moves the cap.
        regimes &= similar
            || if s >= 12.0 {
                r.tension_onsets == 0 && r.energy_cap_onsets > 0
            } else {
                r.tension_onsets > 0
            };
    }
    println!("# monotone: {monotone}; onset regimes as expected: {regimes}");
    if !(monotone && regimes) {
        std::process::exit(1);
    }
    Ok(())
}
