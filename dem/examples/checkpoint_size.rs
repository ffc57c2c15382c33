//! Prints the size of a scenario's checkpoint after a number of steps: in the binary
//! format, and in the JSON of the state with one copy of each body's full core (the
//! checkpoint format before format 1), so the two can be compared.
//! `cargo run --release -p krossa-dem --example checkpoint_size SCENARIO.toml [steps]`

use krossa_dem::{Backend, CpuBackend, Scenario, build_world};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: checkpoint_size SCENARIO.toml [steps]")?;
    let steps: u64 = match std::env::args().nth(2) {
        Some(s) => s.parse()?,
        None => 1000,
    };
    let scenario = Scenario::from_toml(&std::fs::read_to_string(&path)?)?;
    let mut world = build_world(&scenario)?;
    CpuBackend::new(scenario.threads)?.advance(&mut world, steps)?;
    let binary = world.checkpoint_bytes()?.len();
    // The earlier format: the whole state as JSON, shapes and core radii included.
    let json = serde_json::to_vec(world.state())?.len()
        + serde_json::to_vec(&world.bodies().shapes)?.len()
        + serde_json::to_vec(&world.bodies().core_radius_m)?.len();
    let (pairs, wall_pairs) = (
        world.state().pairs.pairs.len(),
        world.state().wall_pairs.pairs.len(),
    );
    println!(
        "{path}: {} bodies at t = {} s ({pairs} body pairs, {wall_pairs} wall pairs): \
         checkpoint {binary} B; JSON with per-body cores {json} B ({:.1}x)",
        world.bodies().len(),
        world.time_s(),
        json as f64 / binary as f64
    );
    Ok(())
}
