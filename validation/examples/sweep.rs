//! σ̄ → σ_t sweep of the Brazilian test (the monotonicity study of the README):
//! `cargo run --release -p krossa-validation --example sweep -- [rings layers speed_m_s] [σ̄ MPa ...]`.
//! Prints one line per run: σ̄, σ_t, the peak's approach, onsets by cause, split, time.
//! With `SWEEP_SCALING=similar` in the environment, C, G_Ic and G_IIc scale with σ̄ as in
//! the calibration's `Similar` scaling (from Table 1 at σ̄ = 6 MPa).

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
    for s in sigmas {
        let mut cfg = BrazilianConfig {
            rings,
            layers,
            platen_speed_m_s: speed,
            ..Default::default()
        };
        let cfg = if std::env::var("SWEEP_SCALING").as_deref() == Ok("similar") {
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
    }
    Ok(())
}
