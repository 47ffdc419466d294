//! Controllers: plain structs with a `step(&mut self, input) -> output`, no I/O, no heap.
//!
//! - [`hybrid`]: hybrid force/velocity control of the RP arm on the guide (seed Ex. 3):
//!   nominal torque (19), static torque (23), feedback law (24) with the algebraic loop broken
//!   by a one-step delay (model-based or force-sensor lambda), torque limits and anti-windup.
//! - [`gravity`]: gravity compensation of the RRP arm with Y_g rho_g (4), and rho_g from static poses.
//! - [`self_motion`]: the null-space self-motion command (5) and the joint loop that follows it.
//! - [`limits`]: per-joint torque limits shared by all controllers.
pub mod gravity;
pub mod hybrid;
pub mod limits;
pub mod self_motion;
