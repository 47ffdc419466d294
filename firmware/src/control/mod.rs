//! Controllers: plain structs with a `step(&mut self, input) -> output`, no I/O, no heap.
//!
//! - [`hybrid`]: hybrid force/velocity control of the RP arm on the guide (seed Ex. 3):
//!   nominal torque (19), static torque (23), feedback law (24) with the algebraic loop broken
//!   by a one-step delay (model-based or force-sensor lambda), torque limits and anti-windup.
pub mod hybrid;
