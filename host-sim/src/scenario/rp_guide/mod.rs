//! Closed-loop scenarios of the RP arm on the guide x + y = L (seed Ex. 3): the firmware's
//! `f32` [`HybridController`](firmware::control::hybrid::HybridController) against the
//! independent `f64` plant ([`crate::plant`]: rigid-body chain, guide through the KKT system,
//! RK4 sub-steps, projection |h| <= 1e-9 m).
//!
//! Scenarios ([`Scenario`]):
//! - `nominal`: consistent initial state (20)-(22), feedforward torque tau_d of (19): u stays at
//!   u_d, lambda at 0;
//! - `static`: at rest, tau_0 of (23) with lambda_0 = lambda_d: the arm stays put, lambda = lambda_0;
//! - `feedback`: initial errors on u and lambda, law (24): both errors decay, at rates compared
//!   with k_u, k_lambda and the discrete-time factor (1 - k T_c) per step;
//! - `mismatch`: the plant's I1, m2 off by +f and I2, d by -f (default f = 20 %): with the force
//!   sensor lambda still reaches lambda_d (integral action); with the model-based lambda a bias
//!   remains.
//!
//! One job per module: [`config`] (settings, defaults, validation), [`plant`] (the plant's
//! set-up and one period, shared with the HIL device), [`closed_loop`] (plant, force sensor,
//! controller), [`analysis`] (row layout, typed summary computed online, the sweep), [`plots`].
//! The CLI is `cmd/run.rs`.
//!
//! Quantities computed on the plant side never use the firmware's closed forms: the tangent
//! velocity is u = (xdot - ydot) / 2 (which equals D(q) qdot of (14)) from the plant's tool
//! Jacobian, lambda and h(q) are the plant's own.
use std::time::Instant;

use anyhow::Result;

use crate::output::{RowSink, Table};
use crate::scenario::{run, Summary, Timing};

pub mod analysis;
mod closed_loop;
pub mod config;
mod plant;
mod plots;

pub use crate::scenario::summary::real_time_text;
pub use analysis::{
    analyse, summarize, sweep, DecayFigures, RpAnalyzer, RpGuideSummary, RpRow, ScenarioFigures,
    StaticFigures, SweepRow, COLUMNS, COLUMN_DOCS, SWEEP_KT,
};
pub use config::{RpGuideConfig, Scenario, Source};
pub(crate) use plant::{initial_plant, step_plant};
pub use plots::plots;

/// One run kept whole in memory: the table of every tick, its summary and timing.
#[derive(Debug, Clone)]
pub struct RpGuideRun {
    /// Every tick (columns [`COLUMNS`]).
    pub table: Table,
    /// The results.
    pub summary: RpGuideSummary,
    /// Wall time and real-time factor.
    pub timing: Timing,
    /// |h(q)| after the last plant step (m) (the table holds h at the start of each tick).
    pub h_final: f64,
}

impl RpGuideRun {
    /// The rendered summary with the timing.
    pub fn report(&self) -> Summary {
        let mut s = self.summary.to_summary();
        s.timing(self.timing);
        s
    }
}

/// Runs one scenario and keeps every tick (for tests, the parity trace, short runs); the CLI
/// streams instead ([`simulate_to`]).
pub fn simulate(cfg: &RpGuideConfig) -> Result<RpGuideRun> {
    let mut table = Table::new(&COLUMNS);
    let (summary, timing, h_final) = simulate_with(cfg, &mut [&mut table])?;
    Ok(RpGuideRun {
        table,
        summary,
        timing,
        h_final,
    })
}

/// Runs one scenario, handing each tick's row (columns [`COLUMNS`]) to `sinks` (a CSV stream, a
/// plot buffer, ...), and returns the summary (computed online, [`RpAnalyzer`]) with the
/// timing of the closed loop (set-up and ticks). Checks `cfg` first ([`RpGuideConfig::check`]).
pub fn simulate_to(
    cfg: &RpGuideConfig,
    sinks: &mut [&mut dyn RowSink],
) -> Result<(RpGuideSummary, Timing)> {
    let (s, t, _) = simulate_with(cfg, sinks)?;
    Ok((s, t))
}

fn simulate_with(
    cfg: &RpGuideConfig,
    sinks: &mut [&mut dyn RowSink],
) -> Result<(RpGuideSummary, Timing, f64)> {
    cfg.check()?;
    let n = cfg.ticks()?;
    let start = Instant::now();
    let mut lp = closed_loop::RpLoop::new(cfg)?;
    let mut analyzer = RpAnalyzer::new(cfg);
    run(&mut lp, n, &mut analyzer, sinks)?;
    let timing = Timing::new(cfg.duration, start.elapsed().as_secs_f64());
    let h_final = lp.plant.h().unwrap_or(f64::NAN).abs();
    Ok((analyzer.finish(h_final), timing, h_final))
}
