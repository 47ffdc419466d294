//! An in-memory CAN bus implementing `embedded_can::nb::Can` with fixed-size queues
//! (ring buffers of `Copy` frames, no heap): a test double of the bus (not of the node) for host tests, the
//! emulated-MCU benchmarks and in-process drivers.
use embedded_can::nb::Can;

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

/// A fixed-capacity FIFO of `N` frames, `N` a power of two (checked at compile time): a ring
/// of `Copy` frames with free-running read and write counts, so a push or pop is one frame copy
/// and a masked index (no `memcpy` call, no bounds check).
#[derive(Debug, Clone, Copy)]
struct Queue<const N: usize> {
    buf: [CanFrame; N],
    /// Frames ever pushed and popped (wrapping); `write - read` is the length.
    write: usize,
    read: usize,
}

impl<const N: usize> Queue<N> {
    const EMPTY_FRAME: CanFrame = CanFrame::EMPTY;
    const MASK: usize = {
        assert!(N.is_power_of_two(), "MemBus depth must be a power of two");
        N - 1
    };

    const fn new() -> Self {
        Self {
            buf: [Self::EMPTY_FRAME; N],
            write: 0,
            read: 0,
        }
    }

    #[inline(always)]
    fn len(&self) -> usize {
        self.write.wrapping_sub(self.read)
    }

    #[inline]
    fn push(&mut self, frame: CanFrame) -> bool {
        if self.len() >= N {
            return false;
        }
        match self.buf.get_mut(self.write & Self::MASK) {
            Some(s) => {
                *s = frame;
                self.write = self.write.wrapping_add(1);
                true
            }
            None => false,
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<CanFrame> {
        if self.read == self.write {
            return None;
        }
        let frame = *self.buf.get(self.read & Self::MASK)?;
        self.read = self.read.wrapping_add(1);
        Some(frame)
    }
}

impl<const N: usize> Default for Queue<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// Two queues of `N` frames (`N` a power of two): what the node will receive and what it sent.
#[derive(Debug, Default)]
pub struct MemBus<const N: usize> {
    rx: Queue<N>,
    tx: Queue<N>,
    tx_refused: u32,
}

impl<const N: usize> MemBus<N> {
    /// Empty queues.
    pub const fn new() -> Self {
        Self {
            rx: Queue::new(),
            tx: Queue::new(),
            tx_refused: 0,
        }
    }

    /// Queues a frame for the node to receive; `false` if the receive queue is full.
    #[inline]
    pub fn inject(&mut self, frame: CanFrame) -> bool {
        self.rx.push(frame)
    }

    /// The oldest frame the node sent, if any.
    #[inline]
    pub fn pop_sent(&mut self) -> Option<CanFrame> {
        self.tx.pop()
    }

    /// Drops every frame the node sent (O(1); for drivers that do not read them).
    #[inline]
    pub fn clear_sent(&mut self) {
        self.tx.read = self.tx.write;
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

    #[inline]
    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, MemBusError> {
        if self.tx.push(*frame) {
            Ok(None)
        } else {
            self.tx_refused = self.tx_refused.saturating_add(1);
            Err(nb::Error::WouldBlock)
        }
    }

    #[inline]
    fn receive(&mut self) -> nb::Result<CanFrame, MemBusError> {
        self.rx.pop().ok_or(nb::Error::WouldBlock)
    }
}
