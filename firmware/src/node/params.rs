//! Parameter ids of the node (the protocol leaves them to the node: `ParamSet`/`ParamGet`
//! carry a 16-bit id and an `f32` value in SI units) and the node's own settings.
//!
//! | id | name | range | default |
//! | --- | --- | --- | --- |
//! | 0x0001 | watchdog periods N | integer 2..=10000 | 3 |
//! | 0x0002 | telemetry divider (control steps per telemetry frame, 0 = off) | integer 0..=10000 | 10 |
//! | 0x0003 | heartbeat period (s) | 0.01..=10 | 0.1 |
//! | 0x0010.. | the robot's (see [`super::rp::param`]) | | |
use crate::protocol::ParamResult;

/// Ids of the node-level parameters.
pub mod id {
    /// Watchdog: control periods without a joint sample before the fault.
    pub const WATCHDOG_PERIODS: u16 = 0x0001;
    /// Control steps per telemetry frame (0 = no telemetry).
    pub const TELEMETRY_DIVIDER: u16 = 0x0002;
    /// Heartbeat period, s.
    pub const HEARTBEAT_PERIOD: u16 = 0x0003;
}

/// Settings of the node itself (not of the control law).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeConfig {
    /// Control periods without a fresh joint sample (in Run) before the watchdog fault, >= 2.
    pub watchdog_periods: u32,
    /// Control steps per telemetry frame; 0 disables telemetry.
    pub telemetry_divider: u32,
    /// Heartbeat period, s (0.01..=10).
    pub heartbeat_period_s: f32,
}

impl Default for NodeConfig {
    /// Watchdog 3 periods, telemetry every 10th step (100 Hz at 1 kHz), heartbeat 10 Hz (the
    /// rates of the protocol's bus-load schedule).
    fn default() -> Self {
        Self {
            watchdog_periods: 3,
            telemetry_divider: 10,
            heartbeat_period_s: 0.1,
        }
    }
}

/// An integer-valued parameter: `value` must be a whole number in `min..=max`.
pub(crate) fn integer(value: f32, min: u32, max: u32) -> Result<u32, ParamResult> {
    // The range check bounds the value to <= 10000 before the (then exact) cast.
    #[allow(clippy::cast_precision_loss)]
    let ok = value.is_finite()
        && value == libm::truncf(value)
        && value >= min as f32
        && value <= max as f32;
    if ok {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        Ok(value as u32)
    } else {
        Err(ParamResult::OutOfRange)
    }
}

/// A real parameter in `[min, max]` (finite).
pub(crate) fn real(value: f32, min: f32, max: f32) -> Result<f32, ParamResult> {
    if value.is_finite() && value >= min && value <= max {
        Ok(value)
    } else {
        Err(ParamResult::OutOfRange)
    }
}

impl NodeConfig {
    /// Whether `id` names a node-level parameter.
    pub fn has(id: u16) -> bool {
        matches!(
            id,
            id::WATCHDOG_PERIODS | id::TELEMETRY_DIVIDER | id::HEARTBEAT_PERIOD
        )
    }

    /// The value of a node-level parameter.
    #[allow(clippy::cast_precision_loss)] // integers <= 10000
    pub fn get(&self, param: u16) -> Option<f32> {
        match param {
            id::WATCHDOG_PERIODS => Some(self.watchdog_periods as f32),
            id::TELEMETRY_DIVIDER => Some(self.telemetry_divider as f32),
            id::HEARTBEAT_PERIOD => Some(self.heartbeat_period_s),
            _ => None,
        }
    }

    /// Sets a node-level parameter after validating it (unchanged on error).
    pub fn set(&mut self, param: u16, value: f32) -> Result<(), ParamResult> {
        match param {
            id::WATCHDOG_PERIODS => self.watchdog_periods = integer(value, 2, 10_000)?,
            id::TELEMETRY_DIVIDER => self.telemetry_divider = integer(value, 0, 10_000)?,
            id::HEARTBEAT_PERIOD => self.heartbeat_period_s = real(value, 0.01, 10.0)?,
            _ => return Err(ParamResult::UnknownParam),
        }
        Ok(())
    }
}
