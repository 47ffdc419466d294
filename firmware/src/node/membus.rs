//! An in-memory CAN bus implementing `embedded_can::nb::Can` with fixed-size queues
//! (`heapless`, no heap): a test double of the bus (not of the node) for host tests, the
//! emulated-MCU benchmarks and in-process drivers.
use embedded_can::nb::Can;
use heapless::Deque;

use crate::protocol::CanFrame;

/// The bus refused nothing in a way `nb` cannot say; this error never occurs, it only
/// satisfies `embedded_can::nb::Can`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemBusError;

impl embedded_can::Error for MemBusError {
    fn kind(&self) -> embedded_can::ErrorKind {
        embedded_can::ErrorKind::Other
    }
}

/// Two queues of `N` frames: what the node will receive and what it sent.
#[derive(Debug, Default)]
pub struct MemBus<const N: usize> {
    rx: Deque<CanFrame, N>,
    tx: Deque<CanFrame, N>,
    tx_refused: u32,
}

impl<const N: usize> MemBus<N> {
    /// Empty queues.
    pub const fn new() -> Self {
        Self {
            rx: Deque::new(),
            tx: Deque::new(),
            tx_refused: 0,
        }
    }

    /// Queues a frame for the node to receive; `false` if the receive queue is full.
    pub fn inject(&mut self, frame: CanFrame) -> bool {
        self.rx.push_back(frame).is_ok()
    }

    /// The oldest frame the node sent, if any.
    pub fn pop_sent(&mut self) -> Option<CanFrame> {
        self.tx.pop_front()
    }

    /// Frames waiting for the node.
    pub fn pending_rx(&self) -> usize {
        self.rx.len()
    }

    /// Transmissions refused because the sent-queue was full.
    pub fn tx_refused(&self) -> u32 {
        self.tx_refused
    }
}

impl<const N: usize> Can for MemBus<N> {
    type Frame = CanFrame;
    type Error = MemBusError;

    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, MemBusError> {
        self.tx.push_back(*frame).map(|()| None).map_err(|_| {
            self.tx_refused = self.tx_refused.saturating_add(1);
            nb::Error::WouldBlock
        })
    }

    fn receive(&mut self) -> nb::Result<CanFrame, MemBusError> {
        self.rx.pop_front().ok_or(nb::Error::WouldBlock)
    }
}
