//! `host-sim plant --can IFACE [--robot rp] [--mode lockstep|realtime] [scenario options]`:
//! the RP plant as a CAN device against a controller node already on the bus
//! (`host-sim controller --can IFACE`). It also plays the host: configures the node for the
//! scenario over the bus, starts it, runs, stops it, and prints the scenario's summary.
use anyhow::{bail, Result};

use super::hil::{run_session, SessionArgs};

/// The robots the plant device can play.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RobotKind {
    /// RP arm on the guide x + y = L (seed Ex. 3).
    Rp,
}

/// Arguments of `host-sim plant`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Which robot.
    #[arg(long, value_enum, default_value = "rp")]
    pub robot: RobotKind,
    /// Bus, pacing and scenario options.
    #[command(flatten)]
    pub session: SessionArgs,
    /// Only the devices (joints, force sensor) at wall-clock rate for the scenario's duration:
    /// no host role, so a host tool (`robot-tool`) configures and runs the node.
    #[arg(long)]
    pub device_only: bool,
}

/// Runs `host-sim plant`.
pub fn run(a: &Args) -> Result<()> {
    if a.session.scenario.sweep {
        bail!("--sweep runs in-process only (host-sim run rp-guide --sweep)");
    }
    if a.device_only {
        return crate::hil::device::run_device_only(&a.session);
    }
    match a.robot {
        RobotKind::Rp => run_session(&a.session, false),
    }
}
