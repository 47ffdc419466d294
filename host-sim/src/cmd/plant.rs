//! `host-sim plant [--robot rp|rrp] --can IFACE [--mode lockstep|realtime] [scenario options]`:
//! the robot's independent `f64` plant as a CAN device against a controller node already on
//! the bus (`host-sim controller --can IFACE`). It also plays the host: sets the node's robot
//! and configures it for the scenario over the bus, starts it, runs, stops it, and prints the
//! scenario's summary. The flags are those of `host-sim hil` (`--robot rrp --help`).
use anyhow::Result;

use super::hil::{run_session, Args as HilArgs};

/// Arguments of `host-sim plant` (those of `host-sim hil`).
pub type Args = HilArgs;

/// Runs `host-sim plant`.
pub fn run(a: &Args) -> Result<()> {
    run_session(&a.session("plant")?, false)
}
