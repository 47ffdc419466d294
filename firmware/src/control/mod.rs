//! Controllers: no I/O, no heap, each a validated configuration plus a state behind one step
//! trait, [`Controller`].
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

/// One control step, with the immutable configuration apart from the mutable state (quartiq
/// idsp's split: `Self` is the validated configuration, built once by the controller's `new`;
/// [`Controller::State`] is what one step changes).
///
/// Implemented by [`hybrid::Hybrid`] (seed (19), (23), (24); state: integral, history, fault),
/// [`gravity::GravityHoldOn`] (Y_g rho_g (4) plus PD; no state) and
/// [`self_motion::SelfMotionLoop`] (command (5) and the joint loop; state: the reference).
/// The convenience types ([`hybrid::HybridController`], ...) keep a configuration and a state
/// together and call this.
pub trait Controller {
    /// What one step changes (integrators, references, history, latched faults).
    type State;
    /// One sample of the inputs (measured state, set-points).
    type Input;
    /// What one step gives: the torque and its flags, or a typed error.
    type Output;

    /// One step: reads `input`, updates `state`, returns the output.
    fn step(&self, state: &mut Self::State, input: &Self::Input) -> Self::Output;
}
