//! One module per `krossa` subcommand: each has a clap `Args` struct and a `run` fn.

pub mod bench;
pub mod brazilian;
pub mod chain;
pub mod crusher;
pub mod crusher_compare;
pub mod example;
pub mod fatigue;
pub mod mesh;
pub mod run;
pub mod shaft;
pub mod spectrum;
