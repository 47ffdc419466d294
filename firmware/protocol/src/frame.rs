//! The protocol's own CAN FD frame (array based, `Copy`, at most [`MAX_DLC`] = 12 data bytes)
//! and the identifier layout `id = node_id << 5 | cmd` (as ODrive's CANSimple).
use core::num::NonZeroU32;

use embedded_can::{ExtendedId, Frame, Id, StandardId};

/// Bits of the command field in an 11-bit identifier.
pub const CMD_BITS: u32 = 5;
/// Largest node id (6 bits).
pub const NODE_ID_MAX: u8 = 63;
/// Largest command number (5 bits).
pub const CMD_MAX: u8 = 31;
/// Largest payload of this protocol, bytes: the 12-byte CAN FD frames (torque command,
/// telemetry); every other message fits a classic 8-byte frame. Checked against the table.
pub const MAX_DLC: usize = 12;

/// Data lengths a CAN FD frame can have up to [`MAX_DLC`]: 0..=8 and 12 (the DLC codes 0..=9).
pub const fn is_fd_length(n: usize) -> bool {
    n <= 8 || n == 12
}

/// A node address on the bus, 0..=63 (the upper 6 bits of the 11-bit identifier).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(u8);

impl NodeId {
    /// Accepts 0..=63, otherwise `None`.
    pub const fn new(id: u8) -> Option<Self> {
        if id <= NODE_ID_MAX {
            Some(Self(id))
        } else {
            None
        }
    }

    /// The low 6 bits of `id` as a node id (never fails).
    pub const fn masked(id: u8) -> Self {
        Self(id & NODE_ID_MAX)
    }

    /// The number, 0..=63.
    pub const fn get(self) -> u8 {
        self.0
    }
}

/// Builds the 11-bit identifier `node_id << 5 | cmd`; `None` if `cmd > 31`.
pub fn compose_id(node: NodeId, cmd: u8) -> Option<StandardId> {
    if cmd > CMD_MAX {
        return None;
    }
    // A node id is at most 63 (the mask changes nothing; it shows the compiler the id fits).
    StandardId::new((u16::from(node.get() & NODE_ID_MAX) << CMD_BITS) | u16::from(cmd))
}

/// Splits an 11-bit identifier into `(node_id, cmd)`.
pub fn split_id(id: StandardId) -> (NodeId, u8) {
    let raw = id.as_raw();
    // raw <= 0x7FF, so raw >> 5 <= 63 and the mask keeps 5 bits: both casts are lossless.
    let node = NodeId((raw >> CMD_BITS) as u8 & NODE_ID_MAX);
    let cmd = (raw & u16::from(CMD_MAX)) as u8;
    (node, cmd)
}

/// A CAN FD frame held in a fixed array: 11- or 29-bit id, data or remote, 0..=8 or 12 bytes.
/// Whether it travels as an FD frame (with bit-rate switch) or, up to 8 bytes, as a classic
/// one is the transport's business (`hal-socketcan`, the board's FDCAN: FD with BRS, see
/// `docs/protocol.md`); the protocol accepts either.
///
/// 20 bytes (the id packed in one word with the extended flag; no padding): an
/// `embedded_can::Id` field would make it 24.
///
/// `repr(C)`, the id and the length byte in the first two words, then the payload on a word
/// boundary: a copy is five aligned word moves. The id word is never zero (bit 30 is always set), so it
/// is the niche: an `Option<CanFrame>` is still 20 bytes, tested by one word compare. The data
/// length and the remote flag share one word ([`REMOTE`]): a data frame's length word is its
/// length, so "a data frame of 7 bytes" is one compare on the per-tick decode path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(C)]
pub struct CanFrame {
    /// Raw id | [`VALID`]; bit 31 set for a 29-bit (extended) id.
    id: NonZeroU32,
    /// The DLC (data length, 0..=12), | [`REMOTE`] for a remote frame. A whole word (no
    /// padding anywhere), so a copy is five whole words and the length test one `cmp`.
    len: u32,
    data: Payload,
}

/// Bit of [`CanFrame`]'s length word that marks a remote frame (its data is then empty).
const REMOTE: u32 = 0x80;

/// The payload bytes, word-aligned (so the compiler copies a frame as whole aligned words).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(C, align(4))]
struct Payload([u8; MAX_DLC]);

/// Bit of [`CanFrame`]'s packed id that marks an extended id.
const EXTENDED: u32 = 1 << 31;

/// Bit of [`CanFrame`]'s packed id that is always set (no raw id reaches it).
const VALID: u32 = 1 << 30;

/// Packs an id into one non-zero word (bit 31: extended, bit 30: always set).
#[inline]
const fn pack_raw(raw: u32) -> NonZeroU32 {
    match NonZeroU32::new(raw | VALID) {
        Some(x) => x,
        None => NonZeroU32::MAX,
    }
}

/// Packs an id into one word.
#[inline]
fn pack_id(id: Id) -> NonZeroU32 {
    match id {
        Id::Standard(s) => pack_raw(u32::from(s.as_raw())),
        Id::Extended(e) => pack_raw(e.as_raw() | EXTENDED),
    }
}

impl CanFrame {
    /// A data frame with an 11-bit id; `None` if `data` has no CAN FD length up to 12 bytes.
    pub fn standard(id: StandardId, data: &[u8]) -> Option<Self> {
        Self::new(id, data)
    }

    /// The empty data frame with standard id 0 (a placeholder for fixed-size storage).
    pub const EMPTY: Self = Self {
        id: pack_raw(0),
        len: 0,
        data: Payload([0; MAX_DLC]),
    };
}

/// `data` (a CAN FD length, at most 12 bytes) left-aligned in a zeroed 12-byte array; `None`
/// otherwise. For 4..=8 bytes two overlapping 4-byte copies, for 12 three (no variable-length
/// `memcpy` call).
#[inline]
fn payload(data: &[u8]) -> Option<[u8; MAX_DLC]> {
    let mut buf = [0u8; MAX_DLC];
    let n = data.len();
    if !is_fd_length(n) {
        return None;
    }
    if n >= 4 {
        let head = data.get(..4)?;
        let tail = data.get(n - 4..)?;
        buf.get_mut(..4)?.copy_from_slice(head);
        if n > 8 {
            buf.get_mut(4..8)?.copy_from_slice(data.get(4..8)?);
        }
        buf.get_mut(n - 4..n)?.copy_from_slice(tail);
    } else {
        for (b, &d) in buf.iter_mut().zip(data) {
            *b = d;
        }
    }
    Some(buf)
}

impl Frame for CanFrame {
    #[inline]
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        let buf = payload(data)?;
        Some(Self {
            id: pack_id(id.into()),
            // a CAN FD length (`payload` checked it): at most 12
            len: u32::try_from(data.len()).ok()?,
            data: Payload(buf),
        })
    }

    fn new_remote(id: impl Into<Id>, dlc: usize) -> Option<Self> {
        // CAN FD has no remote frames: a classic one, 0..=8.
        if dlc > 8 {
            return None;
        }
        Some(Self {
            id: pack_id(id.into()),
            len: u32::try_from(dlc).ok()? | REMOTE,
            data: Payload([0; MAX_DLC]),
        })
    }

    #[inline]
    fn is_extended(&self) -> bool {
        self.id.get() & EXTENDED != 0
    }

    #[inline]
    fn is_remote_frame(&self) -> bool {
        self.len & REMOTE != 0
    }

    #[inline]
    fn id(&self) -> Id {
        // The packed raw value came from a valid id, so the masks change nothing and neither
        // constructor refuses it (with the masks the compiler sees that too: no range checks
        // on the per-tick decode path).
        if self.is_extended() {
            ExtendedId::new(self.id.get() & ExtendedId::MAX.as_raw())
                .map_or(Id::Standard(StandardId::ZERO), Id::Extended)
        } else {
            StandardId::new((self.id.get() & u32::from(StandardId::MAX.as_raw())) as u16)
                .map_or(Id::Standard(StandardId::ZERO), Id::Standard)
        }
    }

    #[inline]
    fn dlc(&self) -> usize {
        (self.len & !REMOTE) as usize
    }

    #[inline]
    fn data(&self) -> &[u8] {
        // a remote frame's length is at least 0x80, beyond the array: no data
        self.data.0.get(..self.len as usize).unwrap_or(&[])
    }
}

/// The raw 29-bit value of an extended id (for error reports).
pub(crate) fn extended_raw(id: ExtendedId) -> u32 {
    id.as_raw()
}

const _: () = assert!(core::mem::size_of::<CanFrame>() == 20);
const _: () = assert!(core::mem::size_of::<Option<CanFrame>>() == 20);
