//! What the node counts: refused frames by kind (exact `u32` totals; the heartbeat carries the
//! saturating `u8` [`ErrorCounters`](crate::protocol::ErrorCounters)), frames that were valid but not for it, refused requests,
//! transmit overflows, control steps and watchdog trips.
use crate::protocol::ErrorCounts;

/// Exact per-kind totals of refused frames (`unknown_id` also counts valid messages the node
/// does not receive); [`ErrorCounts::counters`] is the heartbeat's view.
pub type ErrorTotals = ErrorCounts<u32>;

/// Everything the node counts (all saturating).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NodeStats {
    /// Frames received (valid or not).
    pub rx_frames: u32,
    /// Frames decoded and addressed to this node (acted on, or ignored in this state);
    /// `rx_frames == accepted + errors.total()`.
    pub accepted: u32,
    /// Refused frames by kind (never acted on).
    pub errors: ErrorTotals,
    /// Valid frames ignored in the current state (set-points while faulted, ...).
    pub ignored: u32,
    /// Mode requests refused (transition not allowed from the current state).
    pub refused_requests: u32,
    /// Receive errors reported by the bus driver.
    pub rx_bus_errors: u32,
    /// Frames the bus could not take (transmit buffer full or driver error); dropped.
    pub tx_dropped: u32,
    /// Control steps run (torque frames computed).
    pub steps: u32,
    /// Joint samples lost (gaps in the joint-state sequence numbers).
    pub samples_missed: u32,
    /// Watchdog trips.
    pub watchdog_trips: u32,
    /// Receive overruns reported by the bus driver (frames lost before the node saw them).
    pub rx_overruns: u32,
    /// Host heartbeats with a token other than this session's (stale, replayed).
    pub bad_tokens: u32,
    /// Host (command) timeouts.
    pub host_timeouts: u32,
    /// Frames only this node sends, received under its id (a second controller).
    pub foreign_frames: u32,
}

/// Adds one, saturating.
pub(crate) fn bump(c: &mut u32) {
    *c = c.saturating_add(1);
}
