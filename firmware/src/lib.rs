//! Firmware core for the seed's three robots (see `../shared/seed`, "Robotics 2, June 12, 2026").
//!
//! `#![no_std]`, no heap, `f32`. Every public item cites the seed equation it implements.
//! Data flow of one control tick: [`node`] (state machine, watchdog) -> [`control`] (hybrid law
//! (19)/(24), self-motion (5), gravity compensation) -> [`model`] (pure closed forms).
//!
//! No panics on the control path: outside tests, `unwrap`, `expect`, `panic!` and unchecked
//! slice indexing are compile errors (clippy, below); every fallible step returns a typed error.
#![no_std]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]

pub mod config;
pub mod control;
pub mod error;
pub mod ident;
pub mod io;
pub mod math;
pub mod model;
pub mod node;
pub mod persist;

/// The CAN message set (the `robot-protocol` crate), under its old path `firmware::protocol`.
pub use robot_protocol as protocol;

pub use error::ModelError;

/// Scalar type of the firmware (single precision, the Cortex-M4F FPU's native width).
pub type Real = f32;
