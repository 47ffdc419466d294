//! Persistence: the node's validated configuration in NOR flash, loaded at boot.
//!
//! - [`ConfigStore`] keeps one [`Record`] (the (wire id, value) pairs of every row of the node's
//!   and its robot's configuration description, under a format version) as the single key of a
//!   `sequential-storage` map over a flash range of at least two pages. A save appends a new
//!   item and only then does the old one stop counting, so a save cut by a power loss at any
//!   write leaves the old record or the new one, never a mix (items carry a CRC; torn ones are
//!   skipped, the map repairs itself on the next operation). Pages are erased only when full,
//!   in rotation (wear levelling). `config erase` stores an erase marker the same way: the
//!   G4's flash cannot overwrite a word, so nothing is removed in place.
//! - [`boot`] loads the record into a node in Init: every value goes through the node's normal
//!   set path (its row's range, the robot's combined checks, the watchdog bound), all or none.
//!   A record that is refused (corrupt, foreign, another format version, a value its row
//!   refuses) leaves the defaults in force and latches [`FaultCode::StoredConfig`] (a flash
//!   that cannot be read: [`FaultCode::Storage`]), so the heartbeat says why; `ClearFault`
//!   then `Config` runs on the defaults.
//! - [`service`] carries out a `ConfigSave` / `ConfigErase` the node received (Config only;
//!   refused with `WrongState` elsewhere, by the node) and answers it with a `ParamAck`
//!   (`param_id` 0xFF17 / 0xFF18; value: the number of stored values). Call it after each
//!   tick; it does nothing unless a request is pending. Flash writes stall the CPU (a page
//!   erase on the G4 takes about 22 ms), which is why saving is refused outside Config.
//!
//! `sequential-storage` is async-only; [`flash::Blocking`] puts a blocking flash behind its
//! traits and `embassy_futures::block_on` drives each call to completion (no heap, no
//! executor: the futures complete on their first poll).
pub mod flash;
pub mod ram;
pub mod record;

use core::ops::Range;

use embassy_futures::block_on;
use embedded_can::nb::Can;
use embedded_storage::nor_flash::{NorFlash, NorFlashError, NorFlashErrorKind};
use sequential_storage::cache::{Cache, Uncached};
use sequential_storage::map::{MapConfig, MapStorage};

use crate::node::{Clock, ControllerNode, ForceInput, Robot, StoreRequest};
use crate::protocol::{FaultCode, ParamResult};
use flash::Blocking;
pub use record::{Record, RecordError, FORMAT_VERSION, MAX_VALUES};

/// The map key of the configuration record.
const KEY: u8 = 0;

/// Scratch buffer of the map: key, record, rounded up to the largest flash word (32 B).
const BUF: usize = (1 + record::MAX_RECORD_BYTES).div_ceil(32) * 32;

/// Why the store or a record was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// The flash range is not whole pages, or fewer than two.
    Range,
    /// The flash refused an operation (its error kind).
    Flash(NorFlashErrorKind),
    /// No room for the record even after erasing a page (record larger than a page).
    Full,
    /// The map's bookkeeping in flash is inconsistent (not a power cut: a foreign range).
    Corrupt,
    /// The stored bytes are not a record this firmware reads.
    Record(RecordError),
    /// A stored value refused by the node's set path (the id, and why).
    Refused {
        /// The parameter's wire id.
        id: u16,
        /// Why (`UnknownParam`: another robot's or firmware's row; `OutOfRange`).
        result: ParamResult,
    },
}

impl core::fmt::Display for Error {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Range => write!(
                f,
                "configuration store: the flash range is not >= 2 whole pages"
            ),
            Self::Flash(k) => write!(f, "configuration store: flash error {k:?}"),
            Self::Full => write!(f, "configuration store: the record does not fit a page"),
            Self::Corrupt => write!(f, "configuration store: corrupt map in flash"),
            Self::Record(e) => write!(f, "stored configuration refused: {e}"),
            Self::Refused { id, result } => write!(
                f,
                "stored configuration refused: parameter {id:#06x}: {result:?}"
            ),
        }
    }
}

impl core::error::Error for Error {}

impl Error {
    /// The fault code a node latches when its stored configuration is refused at boot.
    pub fn fault(&self) -> FaultCode {
        match self {
            Self::Range | Self::Flash(_) | Self::Full => FaultCode::Storage,
            Self::Corrupt | Self::Record(_) | Self::Refused { .. } => FaultCode::StoredConfig,
        }
    }
}

fn map_err<E: NorFlashError>(e: sequential_storage::Error<E>) -> Error {
    use sequential_storage::Error as S;
    match e {
        S::Storage { value, .. } => Error::Flash(value.kind()),
        S::FullStorage | S::ItemTooBig | S::BufferTooSmall(_) | S::BufferTooBig => Error::Full,
        S::SerializationError(_) => Error::Record(RecordError::Malformed),
        // (`Corrupted`, `LogicBug` and future variants: not a state to build on)
        _ => Error::Corrupt,
    }
}

/// The configuration record in a range of NOR flash `F`; see the module docs.
pub struct ConfigStore<F: NorFlash> {
    map: MapStorage<u8, Blocking<F>, Cache<Uncached, Uncached, Uncached, u8>>,
    buf: [u8; BUF],
}

impl<F: NorFlash> core::fmt::Debug for ConfigStore<F> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ConfigStore").finish_non_exhaustive()
    }
}

impl<F: NorFlash> ConfigStore<F> {
    /// The store on `range` of `flash` (offsets of the flash driver; whole pages, at least two).
    pub fn new(flash: F, range: Range<u32>) -> Result<Self, Error> {
        let config = MapConfig::try_new(range).map_err(|_| Error::Range)?;
        Ok(Self {
            map: MapStorage::new(Blocking(flash), config, Cache::new_uncached()),
            buf: [0; BUF],
        })
    }

    /// The stored record: `None` if nothing was ever saved or the last operation was an erase.
    pub fn load(&mut self) -> Result<Option<Record>, Error> {
        let bytes = block_on(self.map.fetch_item::<&[u8]>(&mut self.buf, &KEY)).map_err(map_err)?;
        match bytes {
            None => Ok(None),
            Some(b) => match Record::decode(b).map_err(Error::Record)? {
                r if r.erased => Ok(None),
                r => Ok(Some(r)),
            },
        }
    }

    /// Stores `record` (replacing the previous one once it is complete in flash).
    pub fn save(&mut self, record: &Record) -> Result<(), Error> {
        block_on(self.map.store_item(&mut self.buf, &KEY, record)).map_err(map_err)
    }

    /// Stores the erase marker: the next [`Self::load`] finds nothing.
    pub fn erase(&mut self) -> Result<(), Error> {
        self.save(&Record::erased())
    }

    /// The flash back.
    pub fn release(self) -> F {
        self.map.destroy().0 .0
    }
}

/// What [`boot`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Loaded {
    /// Nothing stored (or erased): the defaults are in force.
    Defaults,
    /// The stored configuration is in force (this many values).
    Stored(usize),
}

/// Loads the stored configuration into `node` (in Init) and attaches the store; see the module
/// docs. On `Err` the node keeps its defaults and has latched [`Error::fault`].
pub fn boot<B, C, R, I, F>(
    node: &mut ControllerNode<B, C, R, I>,
    store: &mut ConfigStore<F>,
) -> Result<Loaded, Error>
where
    B: Can,
    C: Clock,
    R: Robot,
    I: ForceInput,
    F: NorFlash,
{
    node.attach_store();
    let loaded = store.load().and_then(|r| match r {
        None => Ok(Loaded::Defaults),
        Some(r) => node
            .load_values(&r.values)
            .map(|()| Loaded::Stored(r.values.len()))
            .map_err(|(id, result)| Error::Refused { id, result }),
    });
    if let Err(e) = loaded {
        node.refuse_stored(e.fault());
    }
    loaded
}

/// The node's configuration as a record (every row of the node and its robot).
pub fn record_of<B, C, R, I>(node: &ControllerNode<B, C, R, I>) -> Result<Record, Error>
where
    B: Can,
    C: Clock,
    R: Robot,
    I: ForceInput,
{
    let mut record = Record::default();
    let mut fits = true;
    node.for_each_value(|id, v| fits &= record.values.push((id, v)).is_ok());
    if fits {
        Ok(record)
    } else {
        Err(Error::Record(RecordError::TooMany(u16::MAX)))
    }
}

/// Carries out the `ConfigSave` / `ConfigErase` the node received, if any, and answers it
/// (`ParamAck`: `Ok` with the number of values stored, or `StoreFailed`). Returns what was
/// done (`None`: nothing pending).
pub fn service<B, C, R, I, F>(
    node: &mut ControllerNode<B, C, R, I>,
    store: &mut ConfigStore<F>,
) -> Option<(StoreRequest, Result<usize, Error>)>
where
    B: Can,
    C: Clock,
    R: Robot,
    I: ForceInput,
    F: NorFlash,
{
    let request = node.take_store_request()?;
    let result = match request {
        StoreRequest::Save => record_of(node).and_then(|r| store.save(&r).map(|()| r.values.len())),
        StoreRequest::Erase => store.erase().map(|()| 0),
    };
    node.store_done(request, result.map_err(|_| ParamResult::StoreFailed));
    Some((request, result))
}
