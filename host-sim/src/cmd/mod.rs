//! Subcommands of the `host-sim` command-line tool, one module each.
pub mod ident;
pub mod model;
pub mod run;
