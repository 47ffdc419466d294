//! Host-side simulation for the firmware: independent f64 plants (never the firmware's closed
//! forms), sensor models, scenarios, and the command-line tool's subcommands.
pub mod cmd;
pub mod gen;
pub mod hil;
pub mod ident;
pub mod output;
pub mod params;
pub mod plant;
pub mod scenario;
pub mod sensors;
pub mod tool;
pub mod trace;
pub mod trace_rrp;
