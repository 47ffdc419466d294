//! Closed-loop scenarios: the firmware's `f32` controllers against the independent `f64` plants.
//!
//! The generic pieces live here and in two small modules:
//! - [`ClosedLoop`] and [`run`]: the loop "plant state -> sensors -> firmware controller ->
//!   torque -> plant", one control period per tick, each tick's row handed to [`RowSink`]s (the
//!   online analysis, a streamed CSV file, a bounded plot buffer, or a whole in-memory
//!   [`Table`]);
//! - [`ticks`]: the one rule turning a duration and a rate into a number of control periods;
//! - [`stats`]: running statistics (max |x|, drift, tail mean, online decay fit) from which the
//!   typed summaries are computed without holding the run;
//! - [`summary`]: the rendering of a typed summary as a human table (values with units) or as
//!   one JSON object (schema version, results, and the run-dependent timing apart).
//!
//! One module per robot scenario family: [`rp_guide`] (seed Ex. 3), [`rrp`] (seed Ex. 1).
use anyhow::{bail, Result};

use crate::output::RowSink;
pub use crate::output::Table;

pub mod rp_guide;
pub mod rrp;
pub mod stats;
pub mod summary;

pub use stats::{fit_decay, DecayFit};
pub use summary::{Summary, Timing, SCHEMA};

/// One closed loop, split into the stages of a control tick.
pub trait ClosedLoop {
    /// What the sensors deliver to the controller.
    type Sample;
    /// What the controller commands (torques and diagnostics).
    type Command;

    /// Names of the columns [`Self::actuate`] fills (the first is `t`).
    fn columns(&self) -> Vec<&'static str>;
    /// Plant state -> sensors, at the current time.
    fn sense(&mut self) -> Result<Self::Sample>;
    /// Sensors -> firmware controller -> command.
    fn control(&mut self, sample: &Self::Sample) -> Result<Self::Command>;
    /// Command -> plant: applies the torque and records the row of this tick into `row`
    /// (cleared by the caller), then advances the plant by one control period.
    fn actuate(&mut self, command: &Self::Command, row: &mut Vec<f64>) -> Result<()>;
}

/// Runs `ticks` control periods of `lp`, handing each tick's row to the scenario's online
/// `analysis` and then to every other sink in turn.
pub fn run<L: ClosedLoop>(
    lp: &mut L,
    ticks: usize,
    analysis: &mut dyn RowSink,
    sinks: &mut [&mut dyn RowSink],
) -> Result<()> {
    let mut row = Vec::with_capacity(lp.columns().len());
    for _ in 0..ticks {
        let sample = lp.sense()?;
        let command = lp.control(&sample)?;
        row.clear();
        lp.actuate(&command, &mut row)?;
        analysis.push(&row)?;
        for sink in sinks.iter_mut() {
            sink.push(&row)?;
        }
    }
    Ok(())
}

/// Largest number of control periods of one run (1e8: 28 h at 1 kHz).
pub const MAX_TICKS: f64 = 1e8;

/// Control periods in `duration` s at `rate` Hz: round(duration * rate), at least 1 and at most
/// [`MAX_TICKS`]; both must be finite and > 0. The one rule of every scenario (in process and
/// HIL).
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
pub fn ticks(rate: f64, duration: f64) -> Result<usize> {
    if !(rate.is_finite() && rate > 0.0) {
        bail!("rate = {rate} Hz (flag --rate): must be finite and > 0");
    }
    if !(duration.is_finite() && duration > 0.0) {
        bail!("duration = {duration} s (flag --duration): must be finite and > 0");
    }
    let n = (duration * rate).round();
    if n < 1.0 {
        bail!(
            "duration = {duration} s at {rate} Hz gives zero control periods (flag --duration): \
             it must be at least half a period, {} s",
            0.5 / rate
        );
    }
    if n > MAX_TICKS {
        bail!("duration = {duration} s at {rate} Hz gives {n} control periods, more than {MAX_TICKS:e}");
    }
    Ok(n as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_round_and_refuse_zero_or_bad_values() {
        assert_eq!(ticks(1000.0, 2.0).unwrap(), 2000);
        assert_eq!(ticks(1000.0, 0.0006).unwrap(), 1);
        for (rate, duration) in [
            (1000.0, 0.0004),
            (1000.0, 0.0),
            (1000.0, -1.0),
            (0.0, 1.0),
            (f64::NAN, 1.0),
            (1000.0, f64::INFINITY),
            (1e9, 1e3),
        ] {
            let e = ticks(rate, duration).unwrap_err().to_string();
            assert!(e.contains("flag --") || e.contains("more than"), "{e}");
        }
        assert!(ticks(1000.0, 0.0004)
            .unwrap_err()
            .to_string()
            .contains("zero control periods"));
    }
}
