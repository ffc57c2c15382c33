//! `krossa example`: built-in inputs so every chain runs with no files.

use crate::example::{FeedCase, SyntheticSpec, synthetic, to_csv};
use crate::output::write_atomic;
use anyhow::Result;
use std::path::PathBuf;

/// What to write.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum ExampleKind {
    /// A synthetic 12 s, 500 Hz mantle-load record (clearly labelled synthetic).
    Loads {
        /// Feeding condition to imitate.
        #[arg(long, value_enum, default_value = "one-sided")]
        case: FeedCase,
        /// Seed of the breakage noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output CSV file.
        #[arg(long)]
        out: PathBuf,
    },
    /// The default Hydrocone shaft model as TOML, to edit.
    Shaft {
        /// Output TOML file.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Arguments of `krossa example`.
#[derive(Debug, Clone, clap::Args)]
pub struct ExampleArgs {
    /// What to write.
    #[command(subcommand)]
    pub kind: ExampleKind,
}

/// Runs `krossa example`.
pub fn run(args: &ExampleArgs) -> Result<()> {
    match &args.kind {
        ExampleKind::Loads { case, seed, out } => {
            let spec = SyntheticSpec::new(*case, *seed);
            let record = synthetic(&spec);
            write_atomic(out, to_csv(&spec, &record).as_bytes())?;
            println!(
                "wrote {} ({} samples, SYNTHETIC {} record, not DEM output)",
                out.display(),
                record.time_s.len(),
                case.name()
            );
        }
        ExampleKind::Shaft { out } => {
            let shaft = krossa_loads::ShaftModel::default_hydrocone();
            let body = toml::to_string_pretty(&shaft)?;
            let text = format!(
                "# krossa main-shaft model (SI units: metres). Default: a generic Hydrocone-type shaft.\n# z is measured up the crusher axis; the pivot is the reference point of the mantle moments.\n{body}"
            );
            write_atomic(out, text.as_bytes())?;
            println!("wrote {}", out.display());
        }
    }
    Ok(())
}
