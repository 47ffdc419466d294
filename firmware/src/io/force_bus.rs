//! A local force sensor on the CAN node's receive path: [`LocalForceBus`] wraps the node's bus
//! (`embedded_can::nb::Can`) and hands each fresh local reading to the node as a `ForceReading`
//! frame of the topology's force-sensor id, ahead of the bus's own frames. The node then treats
//! the board's ADS1220 exactly like a force sensor on the bus (the same sequence counting, stale
//! check and lambda_meas path, seed Ex. 3 c) and needs no board-specific code.
//!
//! Nothing is transmitted: the local frames exist only between this wrapper and the node.
use embedded_can::nb::Can;
use embedded_can::Frame;

use super::ads1220::{Ads1220ErrorKind, LoadCellReading as AdcReading};
use crate::protocol::{EncodeError, ForceReading, ForceStatus, Message, Node as BusNode, Topology};

/// Mask of the protocol's 4-bit force sequence counter.
const SEQ_MASK: u32 = 0x0F;

/// The node's bus with a local force sensor spliced into its receive stream.
#[derive(Debug)]
pub struct LocalForceBus<B: Can> {
    inner: B,
    topology: Topology,
    pending: Option<B::Frame>,
}

impl<B: Can> LocalForceBus<B> {
    /// Wraps `inner`; local readings are framed with `topology`'s force-sensor id.
    pub fn new(inner: B, topology: Topology) -> Self {
        Self {
            inner,
            topology,
            pending: None,
        }
    }

    /// The wrapped bus.
    pub fn inner(&self) -> &B {
        &self.inner
    }

    /// The wrapped bus, mutably.
    pub fn inner_mut(&mut self) -> &mut B {
        &mut self.inner
    }

    /// A reading is waiting for the node.
    pub fn has_pending(&self) -> bool {
        self.pending.is_some()
    }

    /// Queues the outcome of one [`super::Ads1220::poll`]: a fresh valid reading becomes a
    /// `ForceReading { status: Ok }` frame (seq = the driver's counter mod 16); an old reading
    /// or no reading queues nothing (the node's stale check sees the counter stop); a
    /// saturated or out-of-range sample queues a `Saturated` frame with lambda_meas 0, any other
    /// error a `Fault` frame (both are refused by the node, so its stale check trips).
    /// A newer reading replaces one the node has not taken yet.
    pub fn publish(
        &mut self,
        reading: Result<Option<AdcReading>, Ads1220ErrorKind>,
        error_seq: u8,
    ) -> Result<(), EncodeError> {
        let msg = match reading {
            Ok(Some(r)) if r.fresh => ForceReading {
                lambda_meas: r.newtons,
                status: ForceStatus::Ok,
                #[allow(clippy::cast_possible_truncation)] // masked to 4 bits
                seq: (r.seq & SEQ_MASK) as u8,
            },
            Ok(_) => return Ok(()),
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
        let frame = self
            .topology
            .encode::<B::Frame>(BusNode::ForceSensor, &Message::Force(msg))?;
        self.pending = Some(frame);
        Ok(())
    }
}

impl<B: Can> Can for LocalForceBus<B> {
    type Frame = B::Frame;
    type Error = B::Error;

    fn transmit(&mut self, frame: &Self::Frame) -> nb::Result<Option<Self::Frame>, Self::Error> {
        self.inner.transmit(frame)
    }

    fn receive(&mut self) -> nb::Result<Self::Frame, Self::Error> {
        match self.pending.take() {
            Some(f) if f.is_data_frame() => Ok(f),
            _ => self.inner.receive(),
        }
    }
}
