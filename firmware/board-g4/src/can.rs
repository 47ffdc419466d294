//! The board-specific CAN glue: embassy-stm32's buffered FDCAN in CAN FD mode (FD frames with
//! bit-rate switch, the protocol's 12-byte torque and telemetry frames) behind the
//! non-blocking `embedded_can::nb::Can` trait that `firmware::node` is generic over.
use embassy_stm32::can::enums::BusError;
use embassy_stm32::can::frame::FdFrame;
use embassy_stm32::can::{BufferedFdCanReceiver, BufferedFdCanSender};
use embassy_sync::channel::{TryReceiveError, TrySendError};

/// A bus error reported by the FDCAN (protocol exception, error counters).
#[derive(Debug, defmt::Format)]
pub struct CanError(pub BusError);

impl embedded_can::Error for CanError {
    fn kind(&self) -> embedded_can::ErrorKind {
        use embedded_can::ErrorKind as K;
        match self.0 {
            BusError::Stuff => K::Stuff,
            BusError::Form => K::Form,
            BusError::Acknowledge => K::Acknowledge,
            BusError::BitRecessive | BusError::BitDominant => K::Bit,
            BusError::Crc => K::Crc,
            _ => K::Other,
        }
    }
}

/// FDCAN1 in CAN FD mode as an `embedded_can::nb::Can`: transmit and receive through the
/// driver's interrupt-fed queues, never waiting. Frames are `FdFrame`s; the ones the node
/// builds (`embedded_can::Frame::new`) are FD frames with bit-rate switch.
pub struct FdCanBus {
    tx: BufferedFdCanSender,
    rx: BufferedFdCanReceiver,
}

impl FdCanBus {
    /// Wraps the queues of a running `BufferedCan` (which must outlive this value).
    pub fn new(tx: BufferedFdCanSender, rx: BufferedFdCanReceiver) -> Self {
        Self { tx, rx }
    }
}

impl embedded_can::nb::Can for FdCanBus {
    type Frame = FdFrame;
    type Error = CanError;

    fn transmit(&mut self, frame: &FdFrame) -> nb::Result<Option<FdFrame>, CanError> {
        match self.tx.try_write(*frame) {
            Ok(()) => Ok(None),
            Err(TrySendError::Full(_)) => Err(nb::Error::WouldBlock),
        }
    }

    fn receive(&mut self) -> nb::Result<FdFrame, CanError> {
        match self.rx.try_receive() {
            Ok(Ok(envelope)) => Ok(envelope.frame),
            Ok(Err(e)) => Err(nb::Error::Other(CanError(e))),
            Err(TryReceiveError::Empty) => Err(nb::Error::WouldBlock),
        }
    }
}
