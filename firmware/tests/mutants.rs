//! The test binary of the mutation testing (scripts/mutants, .cargo/mutants.toml; docs/safety.md
//! "Mutation testing"): the node's and the controllers' test files, each as a module of ONE
//! binary, so a mutant costs one compile and one link of the tests instead of one per file
//! (~1.2 s each on the 2-core dev VM). `test = false` in firmware/Cargo.toml: a plain `cargo
//! test` runs each file once as its own binary and skips this one; `cargo test --test mutants`
//! (what scripts/mutants passes) runs it. A file added here is a file the mutants must also face.
// Each file's `mod node_support;` loads the shared rig again, as in its own binary.
#![allow(dead_code, unused_imports, clippy::duplicate_mod)]

#[path = "control_hybrid.rs"]
mod control_hybrid;
#[path = "control_rrp.rs"]
mod control_rrp;
#[path = "ident_link.rs"]
mod ident_link;
#[path = "io_local_force.rs"]
mod io_local_force;
#[path = "node_config.rs"]
mod node_config;
#[path = "node_faults.rs"]
mod node_faults;
#[path = "node_fuzz.rs"]
mod node_fuzz;
#[path = "node_link.rs"]
mod node_link;
#[path = "node_param_ack.rs"]
mod node_param_ack;
#[path = "node_rrp.rs"]
mod node_rrp;
#[path = "node_sample.rs"]
mod node_sample;
#[path = "node_select.rs"]
mod node_select;
#[path = "node_state.rs"]
mod node_state;
#[path = "node_watchdog.rs"]
mod node_watchdog;
#[path = "persist_node.rs"]
mod persist_node;
