//! Hardware-in-the-loop over SocketCAN: the firmware's controller node (`firmware::node`, the
//! same code as on the MCU) and the independent `f64` plant as two CAN devices on one bus.
//!
//! ```text
//!  plant device (f64, host_sim::plant) <-> vcan0 <-> hal-socketcan <-> firmware::node (f32)
//!                                           ^
//!                          host: mode, set-point, parameters (ParamSet/ParamAck), heartbeat
//! ```
//! - [`controller`]: runs a [`firmware::node::ControllerNode`] with the RP hybrid controller on an
//!   interface (`host-sim controller --can IFACE`);
//! - [`device`]: the RP plant as a CAN device (`host-sim plant --can IFACE`): publishes the two
//!   joint states and the force reading, applies the torque it receives; `lockstep` advances one
//!   control period per torque command answering the current sample (deterministic),
//!   `realtime` runs at wall-clock rate and counts missed deadlines;
//! - [`link`]: the payload link's identification run (seed Ex. 2) as a HIL scenario;
//! - [`rrp_pose`]: the RRP arm's rho_g identified on the node from static poses (seed (4));
//! - [`session`]: the one-command run (`host-sim hil`): both sides on their own sockets on one
//!   interface, configured over the bus, the scenario's summary at the end.
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use firmware::node::Clock;
use firmware::protocol::CanFrame;
use hal_socketcan::CanBus;

pub mod controller;
pub mod device;
pub mod link;
pub mod rrp_pose;
pub mod session;

/// How the plant paces itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// One control period per torque command that answers the current sample (deterministic).
    Lockstep,
    /// Wall-clock rate: publish every period, hold the last torque, count missed deadlines.
    Realtime,
}

impl Mode {
    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Lockstep => "lockstep",
            Self::Realtime => "realtime",
        }
    }
}

/// The node's clock on the host: microseconds since the clock was made.
#[derive(Debug, Clone, Copy)]
pub struct WallClock(Instant);

impl WallClock {
    /// A clock starting at 0 now.
    pub fn new() -> Self {
        Self(Instant::now())
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now_us(&self) -> u64 {
        u64::try_from(self.0.elapsed().as_micros()).unwrap_or(u64::MAX)
    }
}

/// Opens `iface` with the protocol's frame type. The error names the interface and, when it
/// does not exist, says how to get one (hal-socketcan's `Error::Open`): no context added here,
/// so the message says it once.
pub fn open(iface: &str) -> Result<CanBus<CanFrame>> {
    Ok(CanBus::open(iface)?)
}

/// Waits until `bus` has a frame to read or `timeout` has passed (without reading it).
pub fn wait_readable(bus: &CanBus<CanFrame>, timeout: Duration) -> Result<()> {
    use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
    use std::os::fd::AsFd;
    let ms = u16::try_from(timeout.as_micros().div_ceil(1000)).unwrap_or(u16::MAX);
    let mut fds = [PollFd::new(bus.socket().as_fd(), PollFlags::POLLIN)];
    match poll(&mut fds, PollTimeout::from(ms)) {
        Ok(_) | Err(nix::errno::Errno::EINTR) => Ok(()),
        Err(e) => Err(std::io::Error::from(e)).context("poll on the CAN socket"),
    }
}

/// Percentile `p` (0..=100) of `sorted` (nearest rank), NaN when empty.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss
    )]
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}
