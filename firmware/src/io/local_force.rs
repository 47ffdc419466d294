//! The board's ADS1220 as the node's force input port ([`crate::node::ForceInput`]):
//! [`LocalForce`] holds the outcome of the latest [`super::Ads1220::poll`] until the node takes
//! it on its next tick, as a `ForceReading` (lambda_meas, status, 4-bit sequence number), the
//! same sample a force sensor on the bus sends (seed Ex. 3 c). Nothing is encoded or sent.
use super::ads1220::{Ads1220ErrorKind, LoadCellReading as AdcReading};
use crate::node::ForceInput;
use crate::protocol::{ForceReading, ForceStatus};

/// Mask of the protocol's 4-bit force sequence counter.
const SEQ_MASK: u32 = 0x0F;

/// The local force sensor's latest sample, waiting for the node.
#[derive(Debug, Clone, Copy, Default)]
pub struct LocalForce {
    pending: Option<ForceReading>,
}

impl LocalForce {
    /// No sample yet.
    pub const fn new() -> Self {
        Self { pending: None }
    }

    /// A sample is waiting for the node.
    pub fn has_pending(&self) -> bool {
        self.pending.is_some()
    }

    /// Keeps the outcome of one [`super::Ads1220::poll`]: a fresh valid reading becomes a
    /// `ForceReading { status: Ok }` (seq = the driver's counter mod 16); an old reading or no
    /// reading keeps nothing (the controller's stale check sees the counter stop); a saturated
    /// or out-of-range sample becomes `Saturated` (the node faults on it), any other error
    /// `Fault` (dropped by the node, so its stale check trips). `error_seq` numbers the error
    /// samples. A newer sample replaces one the node has not taken yet.
    pub fn publish(
        &mut self,
        reading: Result<Option<AdcReading>, Ads1220ErrorKind>,
        error_seq: u8,
    ) {
        let sample = match reading {
            Ok(Some(r)) if r.fresh => ForceReading {
                lambda_meas: r.newtons,
                status: ForceStatus::Ok,
                #[allow(clippy::cast_possible_truncation)] // masked to 4 bits
                seq: (r.seq & SEQ_MASK) as u8,
            },
            Ok(_) => return,
            Err(kind) => ForceReading {
                lambda_meas: 0.0,
                status: match kind {
                    Ads1220ErrorKind::Saturated | Ads1220ErrorKind::OutOfRange => {
                        ForceStatus::Saturated
                    }
                    _ => ForceStatus::Fault,
                },
                seq: error_seq & 0x0F,
            },
        };
        self.pending = Some(sample);
    }
}

impl ForceInput for LocalForce {
    fn poll(&mut self, _now_us: u64) -> Option<ForceReading> {
        self.pending.take()
    }
}
