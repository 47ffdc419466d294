//! The node's input port for a force sensor wired to the board (not on the bus): the node
//! polls it once per tick and takes the sample like a `ForceReading` from the bus's force
//! sensor (the same sequence counting, plausibility checks and lambda_meas path, seed Ex. 3 c),
//! without a CAN frame in between. A remote sensor still reaches the node as `ForceReading`
//! frames; a board without a local sensor uses [`NoForceInput`].
use crate::protocol::ForceReading;

/// A local force sensor as the node sees it.
pub trait ForceInput {
    /// The sample taken since the last call, if any (`now_us`: the node's clock). A sample
    /// the sensor flags (`ForceStatus::Saturated`, `Fault`) is returned as such: the node
    /// decides what it means.
    fn poll(&mut self, now_us: u64) -> Option<ForceReading>;
}

/// No local force sensor: [`ForceInput::poll`] never has a sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoForceInput;

impl ForceInput for NoForceInput {
    #[inline(always)]
    fn poll(&mut self, _now_us: u64) -> Option<ForceReading> {
        None
    }
}
