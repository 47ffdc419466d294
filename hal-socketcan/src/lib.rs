//! Linux SocketCAN transport behind the `embedded-can` traits, built on the `socketcan` crate.
//!
//! [`CanBus<F>`] opens a CAN FD-capable raw socket by interface name and hands frames of any
//! `embedded_can::Frame` type `F` (the firmware uses `firmware::protocol::CanFrame`):
//! non-blocking receive with a timeout ([`CanBus::receive_timeout`]), transmit with a bounded
//! retry when the queue is full (ENOBUFS/EAGAIN, counted in [`Stats`]), optional kernel receive
//! timestamps, error frames surfaced as [`Error::Bus`], and `embedded_can::nb::Can` /
//! `embedded_can::blocking::Can` implementations. Data frames go out as CAN FD with bit-rate
//! switch by default ([`TxFormat`]); classic and FD frames are both received. Nothing
//! robot-specific.
//!
//! Tests that need a real `vcan0` are behind the `vcan-tests` feature (they fail without one);
//! `scripts/test.d/60-hal-socketcan-vcan` runs them through `scripts/vcan-run`.

mod bus;
pub mod convert;
mod error;

pub use bus::{write_with_retry, CanBus, Received, Stats, TxRetry};
pub use convert::TxFormat;
pub use error::Error;
