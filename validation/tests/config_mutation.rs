//! Seeded mutation test of the Brazilian configuration TOML (`krossa brazilian
//! --config`): 2,000 mutated files (bytes flipped, lines deleted or duplicated, numbers
//! replaced by NaN, inf, -1 or huge values, keys deleted, values of the wrong type,
//! unknown keys). None may panic in parsing or in `BrazilianConfig::validate` (which
//! builds the disc mesh, so a huge `rings` or `layers` must be refused first); every
//! error names a line of the file or the key.

#[path = "../../geometry/tests/mutation/mod.rs"]
mod mutation;

use krossa_validation::{BrazilianConfig, MAX_DISC_ELEMENTS};
use mutation::{Style, run_cases, toml_keys, toml_located};

const BASE: &str = "# A coarse disc, every key given.
diameter_m = 0.05
thickness_m = 0.025
rings = 4
layers = 2
dilation_radius_m = 0.5e-3
density_kg_m3 = 2700.0
rock_young_modulus_pa = 76e9
platen_speed_m_s = 2.0
platen_gap_m = 1e-5
time_step_fraction = 0.8
sample_every_steps = 20
stop_fraction = 0.3
failure_speed_fraction = 0.25
slow_from_fraction = 0.85
max_approach_m = 8e-3
local_damping = 0.0
threads = 2

[bond]
normal_strength_pa = 6.0e6
cohesion_pa = 30.0e6
internal_friction = 0.3
g_ic_j_m2 = 200.0
g_iic_j_m2 = 865.0
bk_eta = 2.0
damping_beta_s = 1.0e-5
bond_modulus_pa = 0.26e9
shear_stiffness_ratio = 1.0
d_break = 0.99
";

#[test]
fn brazilian_config_toml_mutations() {
    let keys = toml_keys(BASE);
    let tally = run_cases(
        "Brazilian config TOML",
        BASE.as_bytes(),
        Style::Toml,
        2000,
        |input| {
            let Ok(text) = std::str::from_utf8(input) else {
                // The command reads the file as UTF-8 text: the error is the reader's.
                return Ok(false);
            };
            let cfg: BrazilianConfig = match toml::from_str(text) {
                Ok(c) => c,
                Err(e) => return toml_located(&e.to_string(), input, &keys),
            };
            match cfg.validate() {
                Ok(()) => Ok(true),
                Err(e) => toml_located(&e.to_string(), input, &keys),
            }
        },
    );
    assert!(tally.accepted > 0, "{tally:?}");
}

/// A disc too large to build is refused before its mesh is made, naming the key.
#[test]
fn huge_disc_is_refused_before_meshing() {
    for (key, text) in [
        (
            "rings",
            BASE.replacen("rings = 4", "rings = 18446744073709551615", 1),
        ),
        ("layers", BASE.replacen("layers = 2", "layers = 1000000", 1)),
    ] {
        let cfg: BrazilianConfig = toml::from_str(&text).unwrap();
        let e = cfg.validate().unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{key} = ")) && e.contains(&MAX_DISC_ELEMENTS.to_string()),
            "{e}"
        );
    }
}
