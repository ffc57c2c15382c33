//! Seeded mutation test of the scenario reader: 2,000 mutated scenario TOMLs (bytes
//! flipped, lines deleted or duplicated, numbers replaced by NaN, inf, -1 or huge
//! values, keys deleted, values of the wrong type, unknown keys). None may panic; every
//! error names a line of the file or a key; a scenario that parses goes on to
//! `build_world` (what `krossa run` does next), which must not panic and must name the
//! key of what it refuses, in bounded time (a huge rock count is refused by validation).

#[path = "../../geometry/tests/mutation/mod.rs"]
mod mutation;

use krossa_dem::{MAX_SCENARIO_BODIES, Scenario, build_world};
use mutation::{Style, run_cases, toml_keys, toml_located};

const BASE: &str = r#"# A small scene with every kind of wall and rock.
duration_s = 0.01
threads = 1
seed = 11
density_kg_m3 = 2700.0
dilation_radius_m = 1.0e-3

[dem]
time_step_s = 2.0e-7
gravity_m_s2 = [0.0, 0.0, -9.81]
characteristic_speed_m_s = 3.0
domain_min_m = [-0.5, -0.5, -0.5]
domain_max_m = [2.0, 0.7, 1.0]
body_material = { young_modulus_pa = 76.0e9, poisson_ratio = 0.25 }
wall_material = { young_modulus_pa = 210.0e9, poisson_ratio = 0.3 }
body_contact = { restitution = 0.5, friction = 0.3 }
wall_contact = { restitution = 0.5, friction = 0.3 }

[output]
vtk_interval_s = 0.005
sample_rate_hz = 500.0
checkpoint_interval_s = 0.005

[[walls]]
kind = "box"
name = "box"
min_m = [0.0, 0.0, 0.0]
max_m = [0.2, 0.2, 0.4]
open_top = true
wear_coefficient_per_pa = 1.0e-12

[[walls]]
kind = "drum"
name = "drum"
center_m = [1.5, 0.0, 0.0]
axis = [0.0, 1.0, 0.0]
radius_m = 0.2
length_m = 0.1
segments = 24
motion = { kind = "rotation", axis_point_m = [1.5, 0.0, 0.0], axis = [0.0, 1.0, 0.0], rate_rad_s = 3.0 }

[[walls]]
kind = "plane"
name = "floor"
center_m = [0.1, 0.1, -0.3]
normal = [0.0, 0.0, 1.0]
half_size_m = 0.2
motion = { kind = "translation", velocity_m_s = [0.0, 0.0, 0.1] }

[[feed]]
shape = "icosahedron"
count = 6
size_m = 0.03
stretch_max = 1.4
region_min_m = [0.01, 0.01, 0.05]
region_max_m = [0.19, 0.19, 0.2]
velocity_m_s = [0.0, 0.0, -0.5]

[[feed]]
shape = "tetrahedron"
count = 3
size_m = 0.03
region_min_m = [0.01, 0.01, 0.21]
region_max_m = [0.19, 0.19, 0.3]

[[feed]]
shape = "generated"
count = 2
size_m = 0.03
region_min_m = [0.01, 0.01, 0.31]
region_max_m = [0.19, 0.19, 0.39]
"#;

#[test]
fn scenario_toml_mutations() {
    let keys = toml_keys(BASE);
    build_world(&Scenario::from_toml(BASE).unwrap()).unwrap();
    let tally = run_cases(
        "scenario TOML",
        BASE.as_bytes(),
        Style::Toml,
        2000,
        |input| {
            let Ok(text) = std::str::from_utf8(input) else {
                // `krossa run` reads the file as UTF-8 text: the error is the reader's.
                return Ok(false);
            };
            let scenario = match Scenario::from_toml(text) {
                Ok(s) => s,
                Err(e) => return toml_located(&e.to_string(), input, &keys),
            };
            let rocks: usize = scenario.feed.iter().map(|f| f.count).sum();
            assert!(
                rocks <= MAX_SCENARIO_BODIES,
                "validation let {rocks} rocks through"
            );
            match build_world(&scenario) {
                Ok(_) => Ok(true),
                Err(e) => {
                    let msg = e.to_string();
                    if msg.contains("key `") {
                        Ok(false)
                    } else {
                        Err(format!("build_world: no key: {msg}"))
                    }
                }
            }
        },
    );
    assert!(tally.accepted > 0, "{tally:?}");
}

/// A huge rock count is refused by validation, naming the key, before anything is
/// built.
#[test]
fn huge_rock_count_is_refused_by_validation() {
    let text = BASE.replacen("count = 6", "count = 18446744073709551615", 1);
    let e = Scenario::from_toml(&text).unwrap_err().to_string();
    assert!(e.contains("feed[0].count") && e.contains("at most"), "{e}");
    let text = BASE.replacen("segments = 24", "segments = 4000000000", 1);
    let e = Scenario::from_toml(&text).unwrap_err().to_string();
    assert!(e.contains("walls[1].segments"), "{e}");
    let text = BASE.replacen("stretch_max = 1.4", "stretch_max = inf", 1);
    let e = Scenario::from_toml(&text).unwrap_err().to_string();
    assert!(e.contains("feed[0].stretch_max"), "{e}");
}
