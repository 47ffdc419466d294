//! Subcommands of the `host-sim` command-line tool, one module each.
pub mod controller;
pub mod gen;
pub mod hil;
pub mod ident;
pub mod model;
pub mod plant;
pub mod run;

/// A refused command line (a flag's value out of range, a combination that makes no sense):
/// `host-sim` exits with [`EXIT_USAGE`], as clap does for an unknown flag; every other error is
/// a run-time failure, [`EXIT_FAILURE`].
#[derive(Debug)]
pub struct UsageError(pub anyhow::Error);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#}", self.0)
    }
}

impl std::error::Error for UsageError {}

/// Marks `e` as a [`UsageError`].
pub fn usage(e: anyhow::Error) -> anyhow::Error {
    anyhow::Error::new(UsageError(e))
}

/// Exit status of a run-time failure (I/O, a simulation that fails).
pub const EXIT_FAILURE: u8 = 1;
/// Exit status of a usage error (clap's own code).
pub const EXIT_USAGE: u8 = 2;

/// The exit status of an error: [`EXIT_USAGE`] for a [`UsageError`], else [`EXIT_FAILURE`].
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.downcast_ref::<UsageError>().is_some() {
        EXIT_USAGE
    } else {
        EXIT_FAILURE
    }
}
