//! `host-sim plant [--robot rp|rrp|link] --can IFACE [--mode lockstep|realtime] [scenario options]`:
//! the robot's independent `f64` plant as a CAN device against a controller node already on
//! the bus (`host-sim controller --can IFACE`). It also plays the host: sets the node's robot
//! and configures it for the scenario over the bus, starts it, runs, stops it, and prints the
//! scenario's summary. The flags are those of `host-sim hil` (`--robot rrp --help`); with
//! `--device-only` it plays the joints and the force sensor only (no host role), for a host tool
//! (`robot-tool`, docs/operating.md) to configure and run the node.
use anyhow::Result;

use super::hil::{run_session, Args as HilArgs, Session};

/// Arguments of `host-sim plant` (those of `host-sim hil`, and `--device-only`).
pub type Args = HilArgs;

/// Runs `host-sim plant`: the plant devices with a host role (configure, run, stop), or with
/// `--device-only` the devices alone at wall-clock rate, so a host tool (`robot-tool`)
/// configures and runs the node.
pub fn run(a: &Args) -> Result<()> {
    let session = a.session("plant")?;
    match &session {
        Session::Rp(s) if s.bus.device_only => {
            crate::hil::device::run_device_only(&s.scenario.config()?, &s.bus.iface, s.bus.node_id)
        }
        Session::Rrp(s) if s.bus.device_only => {
            crate::hil::device::run_device_only(&s.scenario.config()?, &s.bus.iface, s.bus.node_id)
        }
        Session::Link(s) if s.bus.device_only => {
            crate::hil::device::run_device_only(&s.scenario.config()?, &s.bus.iface, s.bus.node_id)
        }
        _ => run_session(&session, false),
    }
}
