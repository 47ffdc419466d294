//! A blocking NOR flash (`embedded_storage::nor_flash::NorFlash`: the STM32G4's flash driver,
//! [`super::ram::RamFlash`]) seen through the async traits of `embedded-storage-async`, which
//! `sequential-storage` is written against. Every future completes on its first poll (the
//! operation is done when the blocking call returns), so `embassy_futures::block_on` drives
//! it without an executor or a heap.
use embedded_storage::nor_flash as blocking;
use embedded_storage_async::nor_flash as nb;

/// The blocking flash `F` behind the async NOR flash traits.
#[derive(Debug)]
pub struct Blocking<F>(pub F);

impl<F: blocking::ErrorType> nb::ErrorType for Blocking<F> {
    type Error = F::Error;
}

impl<F: blocking::ReadNorFlash> nb::ReadNorFlash for Blocking<F> {
    const READ_SIZE: usize = F::READ_SIZE;

    async fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        self.0.read(offset, bytes)
    }

    fn capacity(&self) -> usize {
        self.0.capacity()
    }
}

impl<F: blocking::NorFlash> nb::NorFlash for Blocking<F> {
    const WRITE_SIZE: usize = F::WRITE_SIZE;
    const ERASE_SIZE: usize = F::ERASE_SIZE;

    async fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        self.0.erase(from, to)
    }

    async fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        self.0.write(offset, bytes)
    }
}
