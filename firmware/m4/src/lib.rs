//! The firmware on an emulated Cortex-M4F (qemu `mps2-an386`, `thumbv7em-none-eabihf`).
//!
//! Three images share this library (see `docs/m4.md`):
//! - `m4-tests`: runs [`checks::ALL`], the firmware's f32 results against the reference vectors of
//!   [`reference`], and exits non-zero on the first failure; among them [`parity`] replays a
//!   recorded controller trace and compares its output bits with the host build's;
//! - `m4-bench`: instruction counts per call ([`bench`], SysTick under `-icount shift=0`) and the
//!   stack high-water mark of one call ([`stack`]) for every entry of [`benches::run_all`];
//! - `m4-board`: only the control path ([`board::Rig`]), for the flash/RAM budget and the check that
//!   no double-precision routine is linked.
//!
//! On the host the same checks run as a unit test (`cargo test -p firmware-m4`), so a broken check
//! is caught before the cross-build.
#![no_std]

#[cfg(test)]
extern crate std;

pub mod board;
pub mod check;
pub mod checks;
pub mod link_parity;
pub mod parity;
pub mod reference;
pub mod robots;

#[cfg(target_os = "none")]
pub mod bench;
#[cfg(target_os = "none")]
pub mod benches;
#[cfg(target_os = "none")]
pub mod rt;
#[cfg(target_os = "none")]
pub mod stack;
