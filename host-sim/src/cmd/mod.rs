//! Subcommands of the `host-sim` command-line tool, one module each.
pub mod controller;
pub mod gen;
pub mod hil;
pub mod ident;
pub mod model;
pub mod plant;
pub mod run;
