//! Ctrl-C for every `robot-tool` command: the first SIGINT (or SIGTERM) sets a flag that every
//! wait loop polls, so the command tells the node Stop and ends cleanly (exit status 130); a
//! second one ends the process at once.
use std::sync::atomic::{AtomicBool, Ordering};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Installs the handler (once per process; later calls do nothing).
pub fn install() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    });
}

/// Whether Ctrl-C was pressed.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Marks the run interrupted (a Ctrl-C key in the raw-mode terminal of `watch`).
pub fn raise() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// The error a command returns when interrupted (main maps it to exit status 130).
#[derive(Debug)]
pub struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted (Ctrl-C)")
    }
}

impl std::error::Error for Interrupted {}
