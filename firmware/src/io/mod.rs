//! The board's local I/O, written against embedded-hal 1.0 traits (no chip registers), so the
//! same code runs on any MCU and is unit-tested on the host with `embedded-hal-mock`.
//!
//! - [`ads1220`]: the strain-gauge force sensor on an ADS1220-class 24-bit ADC (SPI + DRDY):
//!   configuration, data-ready, 24-bit reads, scaling to newtons, stale-sample check. Its
//!   [`ads1220::LoadCellReading::sample`] is the [`crate::control::hybrid::ForceSample`] that feeds
//!   lambda_meas (seed Ex. 3 c) to the hybrid controller on a board without a CAN force sensor.
//! - [`power_stage`]: the power-stage enable pin: on only when explicitly armed, off on any
//!   fault (latched).
//! - [`local_force`]: the ADS1220's samples as the node's force input port
//!   ([`crate::node::ForceInput`]), so `firmware::node` uses the local sensor like one on the
//!   bus without a CAN frame in between.
pub mod ads1220;
pub mod local_force;
pub mod power_stage;

pub use ads1220::{Ads1220, Ads1220Config, Ads1220Error, Calibration, LoadCellReading};
pub use local_force::LocalForce;
pub use power_stage::{PowerError, PowerFault, PowerStage, PowerState};
