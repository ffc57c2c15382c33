//! Energy audit of a Brazilian run, sample by sample (a diagnostic: where does the energy
//! go, and does any appear from nowhere?):
//!
//! ```text
//! cargo run --release -p krossa-validation --example energy_audit -- CONFIG.toml [FROM_MS [TO_MS]]
//! ```
//!
//! Prints a CSV line per curve sample from `FROM_MS` to `TO_MS` of simulated time (both
//! passes of a two-speed run; a restart shows as time going back): the elements' kinetic
//! energy, the bonds' elastic energy, the nominal fracture energy (G_c A_i of every broken
//! spring), the broken springs, and the fastest element (speed, index) with the largest
//! angular speed. The run's own energy guard (`ValidationError::EnergyCreated`) still
//! applies; its error ends the audit with the message.

use krossa_fracture::SpringPhase;
use krossa_validation::{BrazilianConfig, run_brazilian};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        return Err("usage: energy_audit CONFIG.toml [FROM_MS [TO_MS]]".into());
    };
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let cfg: BrazilianConfig = toml::from_str(&text).map_err(|e| format!("{path}: {e}"))?;
    cfg.validate()?;
    let time = |k: usize, default: f64| -> Result<f64, String> {
        match args.get(k) {
            None => Ok(default),
            Some(s) => s
                .parse::<f64>()
                .ok()
                .filter(|x| !x.is_nan())
                .ok_or_else(|| format!("argument {k}: expected a time in ms, got {s:?}")),
        }
    };
    let (from_ms, to_ms) = (time(1, 0.0)?, time(2, f64::INFINITY)?);
    println!(
        "t_ms,kinetic_j,bond_elastic_j,fracture_nominal_j,broken_springs,max_speed_m_s,fastest,max_omega_rad_s"
    );
    let result = run_brazilian(&cfg, |w, _| {
        let t = w.time_s() * 1e3;
        if !(from_ms..=to_ms).contains(&t) {
            return;
        }
        let (mut fracture, mut broken) = (0.0, 0u64);
        if let Some(bonds) = w.bonds() {
            for (face, springs) in bonds.faces().iter().zip(bonds.spring_states()) {
                for s in springs.iter().filter(|s| s.phase == SpringPhase::Broken) {
                    fracture += s.g_c_j_m2 * face.node_area_m2;
                    broken += 1;
                }
            }
        }
        let b = w.bodies();
        let (fastest, v_max) = b
            .velocity
            .iter()
            .map(|v| v.length())
            .enumerate()
            .fold((0, 0.0), |a, (i, v)| if v > a.1 { (i, v) } else { a });
        let w_max = (0..b.len())
            .map(|i| (b.angular_momentum_body[i] / b.inertia_kg_m2[i]).length())
            .fold(0.0, f64::max);
        println!(
            "{t:.5},{:.5e},{:.5e},{fracture:.5e},{broken},{v_max:.3e},{fastest},{w_max:.3e}",
            w.kinetic_energy(),
            w.state().bond_energy_j
        );
    });
    match result {
        Ok(r) => {
            eprintln!(
                "peak {:.1} N, {} fragments, split {}",
                r.peak_force_n, r.fragments, r.split
            );
            Ok(())
        }
        Err(e) => Err(e.into()),
    }
}
