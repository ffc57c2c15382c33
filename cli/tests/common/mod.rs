//! What the CLI's integration tests share.

/// Twelve soft icosahedra poured into a box, 0.12 s at dt = 10 µs (12,000 steps):
/// samples every 1 ms, frames every 10 ms, checkpoints every 10 ms.
pub const POURED_ICOSAHEDRA: &str = r#"
duration_s = 0.12
threads = 1
seed = 5
dilation_radius_m = 1.0e-3

[dem]
time_step_s = 1.0e-5
characteristic_speed_m_s = 1.0
domain_min_m = [-0.2, -0.2, -0.2]
domain_max_m = [0.4, 0.4, 0.4]
body_material = { young_modulus_pa = 1.0e8, poisson_ratio = 0.25 }
wall_material = { young_modulus_pa = 1.0e8, poisson_ratio = 0.25 }

[output]
vtk_interval_s = 0.01
sample_rate_hz = 1000.0
checkpoint_interval_s = 0.01

[[walls]]
kind = "box"
name = "box"
min_m = [0.0, 0.0, 0.0]
max_m = [0.08, 0.08, 0.2]
open_top = true

[[feed]]
shape = "icosahedron"
count = 12
size_m = 0.02
region_min_m = [0.002, 0.002, 0.002]
region_max_m = [0.078, 0.078, 0.2]
velocity_m_s = [0.0, 0.0, -0.5]
"#;
