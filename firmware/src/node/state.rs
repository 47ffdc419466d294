//! The node's state machine Init -> Config -> Run <-> Fault (plus Stopped), as one pure
//! function of the current state and a mode request.
//!
//! ```text
//!   Init --Config--> Config --Run--> Run --Stop--> Stopped --Config--> Config
//!                                    |  ^                   --Run----> Run
//!                          (fault)   v  |  (Run from Stopped)
//!                                   Fault --ClearFault--> Stopped
//! ```
//! Faults are latched: only `ClearFault` leaves Fault (a `Stop` there changes nothing: the
//! torque is already zero). Parameters are writable only in Config.
use crate::protocol::{ModeRequest, NodeState};

/// The state after `request` in `state`, or `None` when the transition is not allowed.
/// (Entering Run has one more condition the node checks: a set-point must be in force.)
pub const fn transition(state: NodeState, request: ModeRequest) -> Option<NodeState> {
    use NodeState as S;
    match (request, state) {
        (ModeRequest::Config, S::Init | S::Config | S::Stopped) => Some(S::Config),
        (ModeRequest::Run, S::Config | S::Stopped) => Some(S::Run),
        (ModeRequest::Stop, S::Init | S::Config | S::Run | S::Stopped) => Some(S::Stopped),
        (ModeRequest::ClearFault, S::Fault) => Some(S::Stopped),
        _ => None,
    }
}
