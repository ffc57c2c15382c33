//! The `krossa` command line: subcommands, run directories, plots.
//!
//! Only this crate knows about clap, terminals and the run-directory layout;
//! the library crates take and return values.
//!
//! **Invariant:** a run writes its files through [`output::OutDir`], so an
//! output directory never holds a half-written file, and a failed run leaves
//! it as it was.

pub mod commands;
pub mod example;
pub mod output;
pub mod pipeline;
pub mod plot;
pub mod table;
