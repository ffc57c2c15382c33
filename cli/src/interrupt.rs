//! Ctrl-C for long commands: a process-wide flag set by a `ctrlc` handler, polled by the
//! command between steps of its work (for `krossa run`, by the run driver after every
//! sample interval), and the [`Interrupted`] error that makes `main` exit with code 130.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();

/// Installs the Ctrl-C (SIGINT, SIGTERM) handler once per process; later calls return
/// the first call's result.
///
/// # Errors
/// The handler could not be installed (e.g. another one is already set).
pub fn install() -> anyhow::Result<()> {
    INSTALLED
        .get_or_init(|| {
            ctrlc::set_handler(|| REQUESTED.store(true, Ordering::SeqCst))
                .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))
        })
        .clone()
        .map_err(anyhow::Error::msg)
}

/// Whether Ctrl-C was pressed since the handler was installed.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// A command stopped on Ctrl-C after saving what it needs to continue; the message says
/// how. `main` prints it and exits with code 130 (128 + SIGINT, as shells do).
#[derive(Debug)]
pub struct Interrupted(pub String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

/// The exit code of an interrupted command.
pub const EXIT_INTERRUPTED: u8 = 130;
