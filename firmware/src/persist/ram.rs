//! A NOR flash in RAM with the rules of the STM32G4's flash, for tests and the host: `SIZE`
//! bytes in pages of `PAGE` bytes, written in words of `WORD` bytes (8 on the G4), erased to
//! 0xFF page by page; a word is written once between erases (the G4's ECC refuses a second
//! write: `PROGERR`), writes and erases must be aligned and in bounds.
//!
//! Power loss: [`RamFlash::cut_power_at`] makes the `k`-th mutating operation (write or erase,
//! counted from 0 since the cut was armed) stop half-way and every later operation fail, as
//! after a power cut; the contents stay as the torn operation left them: a torn write has
//! programmed the first half of its words (the G4 programs a 64-bit double word as one unit:
//! a word is programmed or not), a torn erase has erased the first half of its range (the
//! rest keeps its old bytes: the page's start marker is gone, its end marker stays, which is
//! how `sequential-storage` recognises an interrupted erase). A double word left half
//! programmed (bits the G4's ECC flags at the next read) is outside this model.
//! [`RamFlash::power_on`] is the reboot: same bytes, working again.
use embedded_storage::nor_flash::{
    ErrorType, NorFlash, NorFlashError, NorFlashErrorKind, ReadNorFlash,
};

/// Why the RAM flash refused an operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RamFlashError {
    /// Offset or length not a multiple of the word (write) or page (erase).
    NotAligned,
    /// Outside the flash.
    OutOfBounds,
    /// A word written twice without an erase in between (the G4's `PROGERR`).
    WordWrittenTwice,
    /// The power is off (cut during an earlier operation, see [`RamFlash::cut_power_at`]).
    PowerCut,
}

impl NorFlashError for RamFlashError {
    fn kind(&self) -> NorFlashErrorKind {
        match self {
            Self::NotAligned => NorFlashErrorKind::NotAligned,
            Self::OutOfBounds => NorFlashErrorKind::OutOfBounds,
            Self::WordWrittenTwice | Self::PowerCut => NorFlashErrorKind::Other,
        }
    }
}

/// The flash model; see the module docs.
#[derive(Debug, Clone)]
pub struct RamFlash<const SIZE: usize, const PAGE: usize, const WORD: usize> {
    bytes: [u8; SIZE],
    /// Mutating operations since the cut was armed (or since creation).
    ops: u32,
    /// The operation index that loses the power, if armed.
    cut_at: Option<u32>,
    powered: bool,
    /// Erases of the page with the most erases, and in total.
    max_page_erases: u32,
    total_erases: u32,
    erases: [u32; 64],
}

impl<const SIZE: usize, const PAGE: usize, const WORD: usize> Default
    for RamFlash<SIZE, PAGE, WORD>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<const SIZE: usize, const PAGE: usize, const WORD: usize> RamFlash<SIZE, PAGE, WORD> {
    /// An erased flash (all 0xFF), powered. At most 64 pages (the wear counters).
    pub const fn new() -> Self {
        Self {
            bytes: [0xFF; SIZE],
            ops: 0,
            cut_at: None,
            powered: true,
            max_page_erases: 0,
            total_erases: 0,
            erases: [0; 64],
        }
    }

    /// Arms a power cut during the `k`-th mutating operation from now (0 = the next one).
    pub fn cut_power_at(&mut self, k: u32) {
        self.ops = 0;
        self.cut_at = Some(k);
    }

    /// Reboot: power back on, no cut armed, the bytes as they were left.
    pub fn power_on(&mut self) {
        self.powered = true;
        self.cut_at = None;
    }

    /// Whether the power was cut.
    pub fn power_was_cut(&self) -> bool {
        !self.powered
    }

    /// Mutating operations (writes and erases) since creation or the last [`Self::cut_power_at`].
    pub fn ops(&self) -> u32 {
        self.ops
    }

    /// Erases of the most-erased page, and of all pages together.
    pub fn erases(&self) -> (u32, u32) {
        (self.max_page_erases, self.total_erases)
    }

    /// Erases per page (wear), page 0 first.
    pub fn page_erases(&self) -> &[u32] {
        self.erases.get(..SIZE / PAGE).unwrap_or(&self.erases)
    }

    /// The contents.
    pub fn bytes(&self) -> &[u8; SIZE] {
        &self.bytes
    }

    /// The contents, mutably (to corrupt a record in a test).
    pub fn bytes_mut(&mut self) -> &mut [u8; SIZE] {
        &mut self.bytes
    }

    /// Counts one mutating operation: `Err` if the power is off, `Ok(true)` if this one tears.
    fn begin(&mut self) -> Result<bool, RamFlashError> {
        if !self.powered {
            return Err(RamFlashError::PowerCut);
        }
        let torn = self.cut_at == Some(self.ops);
        self.ops = self.ops.saturating_add(1);
        if torn {
            self.powered = false;
        }
        Ok(torn)
    }

    /// The byte range `offset..offset + len` after the checks, or why not.
    fn span(
        offset: u32,
        len: usize,
        align: usize,
    ) -> Result<core::ops::Range<usize>, RamFlashError> {
        let start = usize::try_from(offset).map_err(|_| RamFlashError::OutOfBounds)?;
        let end = start.checked_add(len).ok_or(RamFlashError::OutOfBounds)?;
        if end > SIZE {
            return Err(RamFlashError::OutOfBounds);
        }
        if align == 0 || !start.is_multiple_of(align) || !len.is_multiple_of(align) {
            return Err(RamFlashError::NotAligned);
        }
        Ok(start..end)
    }
}

impl<const SIZE: usize, const PAGE: usize, const WORD: usize> ErrorType
    for RamFlash<SIZE, PAGE, WORD>
{
    type Error = RamFlashError;
}

impl<const SIZE: usize, const PAGE: usize, const WORD: usize> ReadNorFlash
    for RamFlash<SIZE, PAGE, WORD>
{
    const READ_SIZE: usize = 1;

    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        if !self.powered {
            return Err(RamFlashError::PowerCut);
        }
        let span = Self::span(offset, bytes.len(), 1)?;
        let src = self.bytes.get(span).ok_or(RamFlashError::OutOfBounds)?;
        bytes.copy_from_slice(src);
        Ok(())
    }

    fn capacity(&self) -> usize {
        SIZE
    }
}

impl<const SIZE: usize, const PAGE: usize, const WORD: usize> NorFlash
    for RamFlash<SIZE, PAGE, WORD>
{
    const WRITE_SIZE: usize = WORD;
    const ERASE_SIZE: usize = PAGE;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        let len = to.checked_sub(from).ok_or(RamFlashError::OutOfBounds)?;
        let span = Self::span(from, len as usize, PAGE)?;
        let torn = self.begin()?;
        let end = if torn {
            span.start + (span.end - span.start) / 2
        } else {
            span.end
        };
        for b in self.bytes.get_mut(span.start..end).into_iter().flatten() {
            *b = 0xFF;
        }
        if !torn {
            for page in span.step_by(PAGE) {
                if let Some(n) = self.erases.get_mut(page / PAGE) {
                    *n += 1;
                    self.max_page_erases = self.max_page_erases.max(*n);
                }
                self.total_erases += 1;
            }
        }
        if torn {
            Err(RamFlashError::PowerCut)
        } else {
            Ok(())
        }
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        let span = Self::span(offset, bytes.len(), WORD)?;
        let target = self
            .bytes
            .get(span.clone())
            .ok_or(RamFlashError::OutOfBounds)?;
        // a word that is not erased cannot be written (checked before anything changes)
        if target.iter().any(|&b| b != 0xFF) {
            return Err(RamFlashError::WordWrittenTwice);
        }
        let torn = self.begin()?;
        // a torn write programs the first half of its words (rounded down: a one-word write
        // programs nothing)
        let n = if torn {
            (bytes.len() / WORD / 2) * WORD
        } else {
            bytes.len()
        };
        let dst = self.bytes.get_mut(span).ok_or(RamFlashError::OutOfBounds)?;
        for (d, s) in dst.iter_mut().zip(bytes).take(n) {
            // NOR programming only clears bits
            *d &= *s;
        }
        if torn {
            Err(RamFlashError::PowerCut)
        } else {
            Ok(())
        }
    }
}
