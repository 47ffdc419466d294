//! The stored configuration record: the description's (wire id, value) pairs of every row of
//! the node and its robot, under a magic and a format version.
//!
//! ```text
//! bytes 0..4   magic "RCFG" (another value: not a record of this firmware, refused)
//! byte  4      format version (FORMAT_VERSION; another: refused)
//! byte  5      kind: 0 = erased (the defaults), 1 = configuration
//! bytes 6..8   n, number of pairs (u16, little-endian)
//! then n times id (u16 LE) and value (f32 LE): 6 bytes per pair
//! ```
//! The map item around it carries sequential-storage's CRC; a record whose length does not
//! match its count is refused as [`RecordError::Malformed`].
use heapless::Vec;

/// The magic at the start of every record.
pub const MAGIC: [u8; 4] = *b"RCFG";

/// The format version of [`Record`]; bump when the layout changes.
pub const FORMAT_VERSION: u8 = 1;

/// Most pairs one record holds (the node's rows and the largest robot's, with room to grow;
/// a test checks every robot fits).
pub const MAX_VALUES: usize = 64;

/// Header bytes before the pairs.
const HEADER: usize = 8;
/// Bytes per (id, value) pair.
const PAIR: usize = 6;

/// The largest encoded record, bytes.
pub const MAX_RECORD_BYTES: usize = HEADER + PAIR * MAX_VALUES;

/// Why stored bytes are not a record this firmware loads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecordError {
    /// The magic is not "RCFG": the bytes are not a configuration record of this firmware.
    Foreign,
    /// A record of another format version (the version seen).
    Version(u8),
    /// Too short, an unknown kind, or a length that does not match the count.
    Malformed,
    /// More pairs than [`MAX_VALUES`] (the count seen).
    TooMany(u16),
}

impl core::fmt::Display for RecordError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Foreign => write!(f, "not a configuration record (magic)"),
            Self::Version(v) => write!(
                f,
                "configuration record of format version {v}, this firmware reads {FORMAT_VERSION}"
            ),
            Self::Malformed => write!(f, "malformed configuration record"),
            Self::TooMany(n) => write!(
                f,
                "configuration record of {n} values (at most {MAX_VALUES})"
            ),
        }
    }
}

/// A stored configuration: erased, or the (id, value) pairs of the description's rows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Record {
    /// The pairs (wire id, value in SI units); empty and `erased` after `config erase`.
    pub values: Vec<(u16, f32), MAX_VALUES>,
    /// Whether this is the erase marker (the defaults at boot).
    pub erased: bool,
}

impl Record {
    /// The erase marker.
    pub fn erased() -> Self {
        Self {
            values: Vec::new(),
            erased: true,
        }
    }

    /// Writes the record into `buf`; the length used, or `None` if `buf` is too small.
    pub fn encode(&self, buf: &mut [u8]) -> Option<usize> {
        let n = self.values.len();
        let len = HEADER + PAIR * n;
        let out = buf.get_mut(..len)?;
        let (head, pairs) = out.split_at_mut(HEADER);
        let count = u16::try_from(n).ok()?.to_le_bytes();
        head.copy_from_slice(&[
            MAGIC[0],
            MAGIC[1],
            MAGIC[2],
            MAGIC[3],
            FORMAT_VERSION,
            u8::from(!self.erased),
            count[0],
            count[1],
        ]);
        for (chunk, (id, v)) in pairs.chunks_exact_mut(PAIR).zip(&self.values) {
            let (a, b) = chunk.split_at_mut(2);
            a.copy_from_slice(&id.to_le_bytes());
            b.copy_from_slice(&v.to_le_bytes());
        }
        Some(len)
    }

    /// The record in `bytes`, or why they are not one (no value is checked here: the node
    /// checks each through its rows, [`super::boot`]).
    pub fn decode(bytes: &[u8]) -> Result<Self, RecordError> {
        let (head, pairs) = bytes.split_at_checked(HEADER).ok_or(RecordError::Foreign)?;
        let [m0, m1, m2, m3, version, kind, c0, c1] = *head else {
            return Err(RecordError::Malformed);
        };
        if [m0, m1, m2, m3] != MAGIC {
            return Err(RecordError::Foreign);
        }
        if version != FORMAT_VERSION {
            return Err(RecordError::Version(version));
        }
        let erased = match kind {
            0 => true,
            1 => false,
            _ => return Err(RecordError::Malformed),
        };
        let count = u16::from_le_bytes([c0, c1]);
        if usize::from(count) > MAX_VALUES {
            return Err(RecordError::TooMany(count));
        }
        if pairs.len() != PAIR * usize::from(count) || (erased && count != 0) {
            return Err(RecordError::Malformed);
        }
        let mut values = Vec::new();
        for chunk in pairs.chunks_exact(PAIR) {
            let [i0, i1, v0, v1, v2, v3] = *chunk else {
                return Err(RecordError::Malformed);
            };
            let pair = (
                u16::from_le_bytes([i0, i1]),
                f32::from_le_bytes([v0, v1, v2, v3]),
            );
            values.push(pair).map_err(|_| RecordError::TooMany(count))?;
        }
        Ok(Self { values, erased })
    }
}

impl<'a> sequential_storage::map::Value<'a> for Record {
    fn serialize_into(
        &self,
        buffer: &mut [u8],
    ) -> Result<usize, sequential_storage::map::SerializationError> {
        self.encode(buffer)
            .ok_or(sequential_storage::map::SerializationError::BufferTooSmall)
    }

    fn deserialize_from(
        buffer: &'a [u8],
    ) -> Result<(Self, usize), sequential_storage::map::SerializationError> {
        Self::decode(buffer)
            .map(|r| (r, buffer.len()))
            .map_err(|_| sequential_storage::map::SerializationError::InvalidFormat)
    }
}
