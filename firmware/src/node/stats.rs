//! What the node counts: refused frames by kind (exact `u32` totals; the heartbeat carries the
//! saturating `u8` [`ErrorCounters`]), frames that were valid but not for it, refused requests,
//! transmit overflows, control steps and watchdog trips.
use crate::protocol::{ErrorCounters, ErrorKind};

/// Exact per-kind totals of refused frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ErrorTotals {
    /// Wrong data length.
    pub length: u32,
    /// Unknown or foreign identifier, and valid messages the node does not receive.
    pub unknown_id: u32,
    /// Wrong protocol version.
    pub version: u32,
    /// Non-finite, out-of-range or unknown enumerated value.
    pub value: u32,
}

impl ErrorTotals {
    /// Counts one refused frame of `kind`.
    pub fn record(&mut self, kind: ErrorKind) {
        let c = match kind {
            ErrorKind::Length => &mut self.length,
            ErrorKind::UnknownId => &mut self.unknown_id,
            ErrorKind::Version => &mut self.version,
            ErrorKind::Value => &mut self.value,
        };
        *c = c.saturating_add(1);
    }

    /// Sum over all kinds.
    pub fn total(&self) -> u64 {
        u64::from(self.length)
            + u64::from(self.unknown_id)
            + u64::from(self.version)
            + u64::from(self.value)
    }

    /// The heartbeat's saturating `u8` view.
    pub fn counters(&self) -> ErrorCounters {
        let sat = |x: u32| u8::try_from(x).unwrap_or(u8::MAX);
        ErrorCounters {
            length: sat(self.length),
            unknown_id: sat(self.unknown_id),
            version: sat(self.version),
            value: sat(self.value),
        }
    }
}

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
}

/// Adds one, saturating.
pub(crate) fn bump(c: &mut u32) {
    *c = c.saturating_add(1);
}
