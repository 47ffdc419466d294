//! Typed errors of the CAN protocol, the error kinds the heartbeat counts, and the counters.
use core::fmt;

/// A value that cannot go on the wire or that came off it unusable (both directions use it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ValueError {
    /// The value is NaN or infinite.
    NonFinite {
        /// Message name (table row).
        message: &'static str,
        /// Signal name.
        signal: &'static str,
    },
    /// The value lies outside the signal's documented range `[min, max]`.
    OutOfRange {
        /// Message name (table row).
        message: &'static str,
        /// Signal name.
        signal: &'static str,
        /// The value seen (physical units; for a raw integer, the raw value as `f32`).
        value: f32,
        /// Lowest accepted value.
        min: f32,
        /// Highest accepted value.
        max: f32,
    },
    /// An enumerated signal holds a code that names no variant.
    InvalidChoice {
        /// Message name (table row).
        message: &'static str,
        /// Signal name.
        signal: &'static str,
        /// The raw code seen.
        raw: u32,
    },
}

impl fmt::Display for ValueError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite { message, signal } => {
                write!(f, "{message}.{signal} is not finite")
            }
            Self::OutOfRange {
                message,
                signal,
                value,
                min,
                max,
            } => write!(f, "{message}.{signal} = {value} is outside [{min}, {max}]"),
            Self::InvalidChoice {
                message,
                signal,
                raw,
            } => write!(f, "{message}.{signal} code {raw} names no value"),
        }
    }
}

/// Why a received frame was refused. A refused frame is never acted upon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DecodeError {
    /// The frame has a 29-bit identifier; this protocol uses 11-bit identifiers only.
    ExtendedId {
        /// The raw 29-bit identifier.
        raw: u32,
    },
    /// The frame is a remote (RTR) frame; this protocol has none.
    RemoteFrame {
        /// The 11-bit identifier.
        id: u16,
    },
    /// No message of the table has this command number.
    UnknownCmd {
        /// Node id (upper 6 bits of the identifier).
        node_id: u8,
        /// Command (lower 5 bits).
        cmd: u8,
    },
    /// The node id belongs to no node of the topology, or to a node that does not send or
    /// receive this message (e.g. a joint state under the controller's id).
    UnknownNode {
        /// Node id (upper 6 bits of the identifier).
        node_id: u8,
        /// Command (lower 5 bits).
        cmd: u8,
    },
    /// The data length differs from the message's fixed DLC.
    WrongLength {
        /// Message name.
        message: &'static str,
        /// DLC of the table.
        expected: u8,
        /// Data length seen.
        seen: usize,
    },
    /// The peer speaks another protocol version.
    WrongVersion {
        /// Message name.
        message: &'static str,
        /// [`PROTOCOL_VERSION`](super::PROTOCOL_VERSION).
        expected: u8,
        /// Version byte seen.
        seen: u8,
    },
    /// A signal is non-finite, out of range or an unknown enumeration code.
    Value(ValueError),
}

impl DecodeError {
    /// The counter class of this error (what the heartbeat reports).
    pub const fn kind(&self) -> ErrorKind {
        match self {
            Self::ExtendedId { .. }
            | Self::RemoteFrame { .. }
            | Self::UnknownCmd { .. }
            | Self::UnknownNode { .. } => ErrorKind::UnknownId,
            Self::WrongLength { .. } => ErrorKind::Length,
            Self::WrongVersion { .. } => ErrorKind::Version,
            Self::Value(_) => ErrorKind::Value,
        }
    }
}

impl From<ValueError> for DecodeError {
    fn from(e: ValueError) -> Self {
        Self::Value(e)
    }
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ExtendedId { raw } => write!(f, "extended id {raw:#010x} (only 11-bit ids)"),
            Self::RemoteFrame { id } => write!(f, "remote frame on id {id:#05x}"),
            Self::UnknownCmd { node_id, cmd } => {
                write!(f, "unknown command {cmd:#04x} (node {node_id})")
            }
            Self::UnknownNode { node_id, cmd } => {
                write!(f, "node {node_id} has no message with command {cmd:#04x}")
            }
            Self::WrongLength {
                message,
                expected,
                seen,
            } => write!(f, "{message}: data length {seen}, expected {expected}"),
            Self::WrongVersion {
                message,
                expected,
                seen,
            } => write!(f, "{message}: protocol version {seen}, expected {expected}"),
            Self::Value(e) => e.fmt(f),
        }
    }
}

impl core::error::Error for DecodeError {}

/// Why a message could not be encoded (nothing is sent then).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EncodeError {
    /// A field is non-finite or outside its signal's range.
    Value(ValueError),
    /// The node does not send or receive this message (e.g. a torque command for a joint).
    WrongNode {
        /// Message name.
        message: &'static str,
    },
    /// The joint index has no node id in the topology.
    NoSuchJoint {
        /// The joint index asked for.
        joint: u8,
    },
    /// The frame type refused the identifier or data (`embedded_can::Frame::new` gave `None`).
    Frame,
}

impl From<ValueError> for EncodeError {
    fn from(e: ValueError) -> Self {
        Self::Value(e)
    }
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Value(e) => e.fmt(f),
            Self::WrongNode { message } => write!(f, "{message} is not sent under that node id"),
            Self::NoSuchJoint { joint } => write!(f, "joint {joint} has no node id"),
            Self::Frame => f.write_str("the frame type refused the id or data"),
        }
    }
}

impl core::error::Error for EncodeError {}

/// The classes of refused frames, one counter each in the heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// Wrong data length (DLC).
    Length,
    /// Unknown or foreign identifier: extended id, remote frame, unknown command or node.
    UnknownId,
    /// Wrong protocol version.
    Version,
    /// Non-finite, out-of-range or unknown enumerated value.
    Value,
}

/// Per-kind counts of refused frames, saturating: `u8` in the heartbeat ([`ErrorCounters`]),
/// exact `u32` totals in a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ErrorCounts<T> {
    /// Frames refused for their length.
    pub length: T,
    /// Frames refused for their identifier.
    pub unknown_id: T,
    /// Frames refused for their protocol version.
    pub version: T,
    /// Frames refused for a value.
    pub value: T,
}

/// The heartbeat's saturating per-kind counters of refused frames (0..=255 each).
pub type ErrorCounters = ErrorCounts<u8>;

/// A counter of [`ErrorCounts`]: adds one, saturating at its maximum.
pub trait Count: Copy + Into<u64> {
    /// Adds one, saturating.
    fn bump(&mut self);
}

impl Count for u8 {
    #[inline]
    fn bump(&mut self) {
        *self = self.saturating_add(1);
    }
}

impl Count for u32 {
    #[inline]
    fn bump(&mut self) {
        *self = self.saturating_add(1);
    }
}

impl<T: Count> ErrorCounts<T> {
    /// Counts one refused frame of this kind (saturating).
    pub fn record(&mut self, kind: ErrorKind) {
        match kind {
            ErrorKind::Length => &mut self.length,
            ErrorKind::UnknownId => &mut self.unknown_id,
            ErrorKind::Version => &mut self.version,
            ErrorKind::Value => &mut self.value,
        }
        .bump();
    }

    /// The counter of one kind.
    pub const fn get(&self, kind: ErrorKind) -> T {
        match kind {
            ErrorKind::Length => self.length,
            ErrorKind::UnknownId => self.unknown_id,
            ErrorKind::Version => self.version,
            ErrorKind::Value => self.value,
        }
    }

    /// Sum over all kinds.
    pub fn total(&self) -> u64 {
        self.length.into() + self.unknown_id.into() + self.version.into() + self.value.into()
    }
}

impl ErrorCounts<u32> {
    /// The heartbeat's saturating `u8` view of exact totals.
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
