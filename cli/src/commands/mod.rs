//! One module per `krossa` subcommand: each has a clap `Args` struct and a `run` fn.
