//! Errors of the SocketCAN transport.
use std::fmt;
use std::io;

/// What went wrong opening, reading or writing a CAN socket.
#[derive(Debug)]
pub enum Error {
    /// The interface could not be opened (missing, down, no permission).
    Open {
        /// Interface name asked for.
        iface: String,
        /// The OS error.
        source: io::Error,
    },
    /// A socket read, write or option failed.
    Io(io::Error),
    /// The kernel delivered a CAN error frame (bus-off, error passive, protocol error, ...).
    Bus(socketcan::CanError),
    /// The transmit queue stayed full (ENOBUFS / EAGAIN) through every retry; the frame was
    /// not sent.
    TxQueueFull {
        /// Write attempts made.
        attempts: u32,
    },
    /// A frame has a data length no frame of the transmit format has (classic: more than 8
    /// bytes; CAN FD: more than 64 or between the FD lengths).
    Oversize {
        /// Its data length.
        len: usize,
    },
    /// The caller's frame type refused a received identifier or data length.
    Unconvertible,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Open { iface, source } => {
                write!(f, "cannot open CAN interface {iface}: {source}")
            }
            Self::Io(e) => write!(f, "CAN socket: {e}"),
            Self::Bus(e) => write!(f, "CAN error frame: {e}"),
            Self::TxQueueFull { attempts } => {
                write!(f, "CAN transmit queue full after {attempts} attempts")
            }
            Self::Oversize { len } => write!(f, "{len} data bytes fit no frame of the transmit format (classic: 0..=8; CAN FD: 0..=8, 12, 16, 20, 24, 32, 48, 64)"),
            Self::Unconvertible => f.write_str("the frame type refused a received frame"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Open { source, .. } => Some(source),
            Self::Io(e) => Some(e),
            Self::Bus(e) => Some(e),
            _ => None,
        }
    }
}

impl From<io::Error> for Error {
    fn from(e: io::Error) -> Self {
        Self::Io(e)
    }
}

impl embedded_can::Error for Error {
    fn kind(&self) -> embedded_can::ErrorKind {
        use embedded_can::ErrorKind;
        match self {
            Self::Bus(e) => embedded_can::Error::kind(e),
            Self::TxQueueFull { .. } => ErrorKind::Overrun,
            _ => ErrorKind::Other,
        }
    }
}
