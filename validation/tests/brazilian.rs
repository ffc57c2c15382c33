//! Brazilian disc runs.

use krossa_validation::{BrazilianConfig, run_brazilian};

#[test]
fn coarse_disc() {
    let cfg = BrazilianConfig { rings: 4, layers: 2, ..Default::default() };
    let r = run_brazilian(&cfg, |_, _| {}).unwrap();
    eprintln!("{:#?}", BrazilianResultSummary(&r));
}

struct BrazilianResultSummary<'a>(&'a krossa_validation::BrazilianResult);
impl std::fmt::Debug for BrazilianResultSummary<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = self.0;
        write!(f, "F {} N at {} m, σ_t {} Pa, broken {}, snap {}, dmg {}, frags {} large {}, KE/E {}, el {}, dt {:e} (stable {:e}), steps {}, {} s, {:.3e} el-steps/s, samples {}",
            r.peak_force_n, r.peak_displacement_m, r.tensile_strength_pa, r.broken_bonds, r.snap_back_springs, r.damage_broken_springs, r.fragments, r.large_fragments, r.kinetic_to_elastic_at_peak, r.elements, r.time_step_s, r.stable_time_step_s, r.steps, r.wall_time_s, r.element_steps_per_s(), r.curve.len())
    }
}
