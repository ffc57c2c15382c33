//! The `krossa` binary: see `krossa --help`.

use clap::{Parser, Subcommand};
use krossa_cli::commands;

/// krossa: cone-crusher feeding condition → mantle loads → main-shaft stress → fatigue life.
#[derive(Debug, Parser)]
#[command(name = "krossa", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The whole chain (loads → stress → spectra → rainflow → EN 1993-1-9 life), by default on built-in synthetic records.
    Chain(commands::chain::ChainArgs),
    /// Mantle loads → main-shaft stress, PSD and scalogram.
    Shaft(commands::shaft::ShaftArgs),
    /// Rainflow counting and EN 1993-1-9 damage and life of a stress signal.
    Fatigue(commands::fatigue::FatigueArgs),
    /// Welch PSD of columns of a CSV.
    Spectrum(commands::spectrum::SpectrumArgs),
    /// Write built-in example inputs.
    Example(commands::example::ExampleArgs),
    /// Rock scan or generated rock → convex hull → bonded tetrahedral elements (MSH, VTU, quality).
    Mesh(commands::mesh::MeshArgs),
    /// Brazilian disc test: tensile strength, calibration to a target, time-step and mesh convergence.
    Brazilian(commands::brazilian::BrazilianArgs),
    /// The cone crusher end to end: `info`, `run`, `demo` (feed -> DEM -> mantle loads -> shaft life).
    Crusher(commands::crusher::CrusherArgs),
    /// Run a DEM scenario (TOML): frames, wall-force series, checkpoints.
    Run(commands::run::RunArgs),
    /// DEM throughput benchmark: element-steps/s of either backend on loose-element,
    /// rigid-hull, bonded-pair and chamber-sized rock beds.
    Bench(commands::bench::BenchArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Chain(a) => commands::chain::run(a),
        Command::Shaft(a) => commands::shaft::run(a),
        Command::Fatigue(a) => commands::fatigue::run(a),
        Command::Spectrum(a) => commands::spectrum::run(a),
        Command::Example(a) => commands::example::run(a),
        Command::Mesh(a) => commands::mesh::run(a),
        Command::Brazilian(a) => commands::brazilian::run(a),
        Command::Run(a) => commands::run::run(a),
        Command::Crusher(a) => commands::crusher::run(a),
        Command::Bench(a) => commands::bench::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if e.is::<krossa_cli::interrupt::Interrupted>() => {
            eprintln!("{e}");
            std::process::ExitCode::from(krossa_cli::interrupt::EXIT_INTERRUPTED)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
