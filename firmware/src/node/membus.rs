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

/// A fixed-capacity FIFO of `N` frames (a ring of `Copy` frames: a push or pop is one frame
/// copy, no `memcpy` call).
#[derive(Debug, Clone, Copy)]
struct Queue<const N: usize> {
    buf: [CanFrame; N],
    head: usize,
    len: usize,
}

impl<const N: usize> Queue<N> {
    const EMPTY_FRAME: CanFrame = CanFrame::EMPTY;

    const fn new() -> Self {
        Self {
            buf: [Self::EMPTY_FRAME; N],
            head: 0,
            len: 0,
        }
    }

    /// Index of the `k`-th slot after `head` (k < N).
    #[inline]
    fn slot(&self, k: usize) -> usize {
        let i = self.head + k;
        if i >= N {
            i - N
        } else {
            i
        }
    }

    #[inline]
    fn push(&mut self, frame: CanFrame) -> bool {
        if self.len >= N {
            return false;
        }
        let i = self.slot(self.len);
        match self.buf.get_mut(i) {
            Some(s) => {
                *s = frame;
                self.len += 1;
                true
            }
            None => false,
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<CanFrame> {
        if self.len == 0 {
            return None;
        }
        let frame = *self.buf.get(self.head)?;
        self.head = self.slot(1);
        self.len -= 1;
        Some(frame)
    }
}

impl<const N: usize> Default for Queue<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// Two queues of `N` frames: what the node will receive and what it sent.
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

    /// Frames waiting for the node.
    pub fn pending_rx(&self) -> usize {
        self.rx.len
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
