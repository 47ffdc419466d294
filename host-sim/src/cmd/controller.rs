//! `host-sim controller --can IFACE [--node-id N] [--duration S] [--every S]`: the firmware node
//! (`firmware::node`, RP hybrid controller) on a SocketCAN interface through hal-socketcan.
//! It starts in Init; a host configures and starts it over the bus (`robot-tool`, or `host-sim
//! plant`). It prints one line of live counters every `--every` seconds (state, fault, control
//! steps, frames received and refused by kind, transmit drops, watchdog trips) and the same line
//! at the end; Ctrl-C (SIGINT) or SIGTERM ends it cleanly, as `--duration` does.
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, Result};

use crate::hil::controller::{self, Observed};

/// Arguments of `host-sim controller`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// CAN interface (e.g. vcan0).
    #[arg(long = "can")]
    pub iface: String,
    /// The controller's node id (0..=63; joints 8, 9, 10 and the force sensor 16 are taken).
    #[arg(long, default_value_t = 1)]
    pub node_id: u8,
    /// Stop after this many seconds (default: run until Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Seconds between two lines of live counters.
    #[arg(long, default_value_t = 1.0)]
    pub every: f64,
}

/// One line of counters, `key=value` separated by spaces (stable keys, for scripts).
pub fn counters_line(o: &Observed) -> String {
    let s = &o.stats;
    let e = &s.errors;
    format!(
        "state={:?} fault={:?} steps={} rx={} accepted={} refused_length={} refused_id={} \
         refused_version={} refused_value={} ignored={} refused_requests={} tx_dropped={} \
         samples_missed={} watchdog_trips={}",
        o.state,
        o.fault,
        s.steps,
        s.rx_frames,
        s.accepted,
        e.length,
        e.unknown_id,
        e.version,
        e.value,
        s.ignored,
        s.refused_requests,
        s.tx_dropped,
        s.samples_missed,
        s.watchdog_trips
    )
}

/// Runs `host-sim controller`.
pub fn run(a: &Args) -> Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    if let Some(d) = a.duration {
        let stop = Arc::clone(&stop);
        let d = Duration::try_from_secs_f64(d)?;
        std::thread::spawn(move || {
            std::thread::sleep(d);
            stop.store(true, Ordering::Relaxed);
        });
    }
    let every = Duration::try_from_secs_f64(a.every)
        .map_err(|e| super::usage(anyhow::anyhow!("--every {}: {e}", a.every)))?;
    println!(
        "controller node {} on {}: Init, waiting for a host (Ctrl-C ends)",
        a.node_id, a.iface
    );
    controller::run_observed(&a.iface, a.node_id, &stop, every, |o| {
        println!("{}", counters_line(o));
    })?;
    Ok(())
}
