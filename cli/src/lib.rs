//! The `krossa` command line: subcommands, run directories, plots.
//!
//! Only this crate knows about clap, terminals and the run-directory layout;
//! the library crates take and return values.
//!
//! **Invariant:** a command writes its files through [`output::OutDir`], so an
//! output directory never holds a half-written file, and a failed command leaves
//! it as it was. The one exception is the live, resumable directory of `krossa run`
//! (see [`commands::run`]): whole files there are written atomically, the sample file
//! is append-only in whole rows.

pub mod commands;
pub mod example;
pub mod interrupt;
pub mod output;
pub mod pipeline;
pub mod plot;
pub mod progress;
pub mod table;
