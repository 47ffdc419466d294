//! The configuration store on the STM32G431CB's own flash: the last pages (build.rs keeps them
//! out of the program's memory region) through embassy-stm32's blocking flash driver, as the
//! `firmware::persist` store. Writes and erases stall the CPU (one page erase about 22 ms,
//! datasheet tERASE), so the IWDG is petted before each operation; saving is refused outside
//! Config by the node, so no control step waits on it.
use core::cell::RefCell;

use embassy_stm32::flash::{Blocking, Error, Flash};
use embassy_stm32::peripherals::IWDG;
use embassy_stm32::wdg::IndependentWatchdog;
use embedded_storage::nor_flash::{ErrorType, NorFlash, ReadNorFlash};

include!(concat!(env!("OUT_DIR"), "/store.rs"));

// The range build.rs reserved is whole pages of this chip's flash, at its end.
const _: () = assert!(
    FLASH_PAGE as usize == embassy_stm32::flash::MAX_ERASE_SIZE
        && CONFIG_STORE.end as usize == embassy_stm32::flash::FLASH_SIZE
        && CONFIG_STORE.start % FLASH_PAGE == 0
        && CONFIG_STORE.end - CONFIG_STORE.start >= 2 * FLASH_PAGE
);

/// The watchdog, shared by the main loop and the flash (single-threaded: never both at once).
pub type Watchdog = RefCell<IndependentWatchdog<'static, IWDG>>;

/// The blocking flash driver with the IWDG petted before every write and erase.
pub struct WatchedFlash<'w> {
    flash: Flash<'static, Blocking>,
    iwdg: &'w Watchdog,
}

impl<'w> WatchedFlash<'w> {
    /// The flash driver `flash`, petting `iwdg`.
    pub fn new(flash: Flash<'static, Blocking>, iwdg: &'w Watchdog) -> Self {
        Self { flash, iwdg }
    }

    fn pet(&self) {
        if let Ok(mut w) = self.iwdg.try_borrow_mut() {
            w.pet();
        }
    }
}

impl ErrorType for WatchedFlash<'_> {
    type Error = Error;
}

impl ReadNorFlash for WatchedFlash<'_> {
    const READ_SIZE: usize = <Flash<'static, Blocking> as ReadNorFlash>::READ_SIZE;

    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Error> {
        self.flash.read(offset, bytes)
    }

    fn capacity(&self) -> usize {
        self.flash.capacity()
    }
}

impl NorFlash for WatchedFlash<'_> {
    const WRITE_SIZE: usize = <Flash<'static, Blocking> as NorFlash>::WRITE_SIZE;
    const ERASE_SIZE: usize = <Flash<'static, Blocking> as NorFlash>::ERASE_SIZE;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), Error> {
        // one page at a time, the watchdog petted before each
        let mut page = from;
        while page < to {
            self.pet();
            let next = page.saturating_add(FLASH_PAGE).min(to);
            self.flash.erase(page, next)?;
            page = next;
        }
        Ok(())
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Error> {
        self.pet();
        self.flash.write(offset, bytes)
    }
}
