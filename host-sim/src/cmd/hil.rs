//! `host-sim hil --can IFACE [--mode lockstep|realtime] [--scenario ... and every option of
//! run rp-guide] [--json] [--out DIR] [--bench]`: the one-command hardware-in-the-loop run.
//! The controller node runs in a thread on its own socket, the plant device on another, both
//! on IFACE; the summary is the in-process run's plus the bus figures.
use std::time::Duration;

use anyhow::{bail, Result};

use super::run::RpGuideArgs;
use crate::hil::session::{self, HilOptions};
use crate::hil::Mode;
use crate::output;
use crate::scenario::rp_guide;

/// Bus, pacing and scenario options shared by `hil` and `plant`.
#[derive(Debug, clap::Args)]
pub struct SessionArgs {
    /// CAN interface.
    #[arg(long = "can", default_value = "vcan0")]
    pub iface: String,
    /// Plant pacing.
    #[arg(long, value_enum, default_value = "lockstep")]
    pub mode: Mode,
    /// The controller's node id.
    #[arg(long, default_value_t = 1)]
    pub node_id: u8,
    /// Watchdog periods to set in the node (default 3 in realtime, 1000 in lockstep).
    #[arg(long)]
    pub watchdog_periods: Option<u32>,
    /// Lockstep: longest wait for one torque answer (s).
    #[arg(long, default_value_t = 5.0)]
    pub timeout: f64,
    /// The scenario (as `run rp-guide`).
    #[command(flatten)]
    pub scenario: RpGuideArgs,
}

/// Arguments of `host-sim hil`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Bus, pacing and scenario options.
    #[command(flatten)]
    pub session: SessionArgs,
    /// Print the bus figures only (latency p50/p99/max, frames per tick, bus load).
    #[arg(long)]
    pub bench: bool,
}

/// Runs `host-sim hil`.
pub fn run(a: &Args) -> Result<()> {
    if a.session.scenario.sweep {
        bail!("--sweep runs in-process only (host-sim run rp-guide --sweep)");
    }
    if a.bench {
        return bench(&a.session);
    }
    run_session(&a.session, true)
}

fn options(s: &SessionArgs, spawn_controller: bool) -> Result<HilOptions> {
    Ok(HilOptions {
        iface: s.iface.clone(),
        mode: s.mode,
        node_id: s.node_id,
        watchdog_periods: s.watchdog_periods,
        timeout: Duration::try_from_secs_f64(s.timeout)?,
        spawn_controller,
    })
}

/// One run, printed like `run rp-guide` (table or `--json`, `--out DIR` for CSV and plots).
pub fn run_session(s: &SessionArgs, spawn_controller: bool) -> Result<()> {
    let cfg = s.scenario.config()?;
    let r = session::run(&cfg, &options(s, spawn_controller)?)?;
    if s.scenario.json {
        println!("{}", r.summary.to_json());
    } else {
        print!("{}", r.summary.to_table());
    }
    if let Some(dir) = &s.scenario.out {
        let files = output::write_run(&r.table, &rp_guide::plots(&cfg), dir)?;
        if !s.scenario.json {
            for f in files {
                println!("wrote {}", f.display());
            }
        }
    }
    Ok(())
}

fn bench(s: &SessionArgs) -> Result<()> {
    let cfg = s.scenario.config()?;
    let r = session::run(&cfg, &options(s, true)?)?;
    let g = |k: &str| r.summary.get(k).unwrap_or(f64::NAN);
    let place = r.summary.get_text("where").unwrap_or("native");
    println!(
        "HIL bench over {} ({place}, {} mode, {} ticks at {} Hz, {:.2} s wall)",
        s.iface,
        s.mode.name(),
        g("ticks"),
        cfg.rate,
        g("wall_s")
    );
    println!(
        "round-trip state -> torque: p50 {:.1} us, p99 {:.1} us, max {:.1} us",
        g("latency_p50_us"),
        g("latency_p99_us"),
        g("latency_max_us")
    );
    println!("frames per control tick: {:.3}", g("frames_per_tick"));
    println!(
        "worst-case bus load of the RP schedule on CAN FD 1/5 Mbit/s at 1 kHz: {:.2} %",
        100.0 * g("bus_load_canfd_1khz")
    );
    println!("missed deadlines: {}", g("missed_deadlines"));
    Ok(())
}
