//! The `krossa` binary.
fn main() {}
