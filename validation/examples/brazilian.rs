//! The default Brazilian disc test (D = 50 mm, t = 25 mm, Table 1 bonds, 2646 elements),
//! printing the summary and the speed: `cargo run --release -p krossa-validation
//! --example brazilian`.

use krossa_validation::{BrazilianConfig, run_brazilian};

fn main() -> Result<(), krossa_validation::ValidationError> {
    let cfg = BrazilianConfig::default();
    let r = run_brazilian(&cfg, |_, _| {})?;
    println!(
        "elements {}, dt {:.3e} s (stable {:.3e} s), steps {}, wall {:.1} s, {:.3e} element-steps/s ({} threads)",
        r.elements,
        r.time_step_s,
        r.stable_time_step_s,
        r.steps,
        r.wall_time_s,
        r.element_steps_per_s(),
        cfg.threads
    );
    println!(
        "peak force {:.1} N at {:.3e} m, sigma_t {:.3} MPa, broken bonds {}, energy-cap onsets {}, fragments {} (largest {:?}), KE/elastic at peak {:.3e}",
        r.peak_force_n,
        r.peak_displacement_m,
        r.tensile_strength_pa / 1e6,
        r.broken_bonds,
        r.energy_cap_onsets,
        r.fragments,
        r.largest_fragment_mass_fractions,
        r.kinetic_to_elastic_at_peak
    );
    Ok(())
}
