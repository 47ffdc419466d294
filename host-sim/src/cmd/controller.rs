//! `host-sim controller --can IFACE [--node-id N] [--duration S]`: the firmware node
//! (`firmware::node`, RP hybrid controller) on a SocketCAN interface through hal-socketcan.
//! It starts in Init; a host configures and starts it over the bus (`host-sim plant` does).
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::Result;

use crate::hil::controller;

/// Arguments of `host-sim controller`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// CAN interface (e.g. vcan0).
    #[arg(long = "can")]
    pub iface: String,
    /// The controller's node id (0..=63; joints 8, 9, 10 and the force sensor 16 are taken).
    #[arg(long, default_value_t = 1)]
    pub node_id: u8,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    pub duration: Option<f64>,
}

/// Runs `host-sim controller`.
pub fn run(a: &Args) -> Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    if let Some(d) = a.duration {
        let stop = Arc::clone(&stop);
        let d = Duration::try_from_secs_f64(d)?;
        std::thread::spawn(move || {
            std::thread::sleep(d);
            stop.store(true, Ordering::Relaxed);
        });
    }
    let stats = controller::run(&a.iface, a.node_id, &stop)?;
    println!("{stats:?}");
    Ok(())
}
