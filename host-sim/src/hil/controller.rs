//! The firmware node on a SocketCAN interface: `hal_socketcan::CanBus` as its bus, the wall
//! clock, the run-time robot choice ([`AnyRobot`], the board's) starting as the RP hybrid
//! controller with the firmware's defaults (the host picks the robot with the `robot` row). It waits for
//! frames with poll(2) and ticks at least every quarter period, so control steps follow the
//! joint samples within microseconds and the watchdog runs on time.
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, Result};
use firmware::node::{AnyRobot, ControllerNode, NodeConfig, NodeStats, RobotKind};
use firmware::protocol::{FaultCode, NodeId, NodeState, Topology};

use super::{open, wait_readable, WallClock};

/// The default topology with the controller at `node_id`.
pub fn topology(node_id: u8) -> Result<Topology> {
    let d = Topology::DEFAULT;
    let id = NodeId::new(node_id).with_context(|| format!("node id {node_id} > 63"))?;
    let joint = |i| {
        d.node_id(firmware::protocol::Node::Joint(i))
            .context("joint id")
    };
    let force = d
        .node_id(firmware::protocol::Node::ForceSensor)
        .context("force id")?;
    Topology::new(id, [joint(0)?, joint(1)?, joint(2)?], force)
        .map_err(|e| anyhow::anyhow!("node id {node_id}: {e}"))
}

/// Runs the node on `iface` until `stop` is set; returns its counters.
pub fn run(iface: &str, node_id: u8, stop: &AtomicBool) -> Result<NodeStats> {
    run_observed(iface, node_id, stop, Duration::MAX, |_| {})
}

/// What [`run_observed`] shows its observer: the node's state, latched fault and counters.
#[derive(Debug, Clone, Copy)]
pub struct Observed {
    /// The node's state.
    pub state: NodeState,
    /// The latched fault.
    pub fault: FaultCode,
    /// The counters.
    pub stats: NodeStats,
}

/// [`run`], calling `observe` every `every` (and once at the end) with the node's state and
/// counters (`host-sim controller` prints them live).
pub fn run_observed(
    iface: &str,
    node_id: u8,
    stop: &AtomicBool,
    every: Duration,
    mut observe: impl FnMut(&Observed),
) -> Result<NodeStats> {
    let bus = open(iface)?;
    let robot = AnyRobot::with_defaults(RobotKind::Rp)
        .map_err(|e| anyhow::anyhow!("default RP robot: {e}"))?;
    let mut node = ControllerNode::new(
        bus,
        WallClock::new(),
        robot,
        topology(node_id)?,
        NodeConfig::default(),
    );
    let seen = |n: &ControllerNode<_, _, AnyRobot>| Observed {
        state: n.state(),
        fault: n.fault(),
        stats: *n.stats(),
    };
    let mut next = std::time::Instant::now().checked_add(every);
    while !stop.load(Ordering::Relaxed) {
        let period = f64::from(firmware::node::Robot::period_s(node.robot()));
        wait_readable(node.bus(), Duration::from_secs_f64(period / 4.0))?;
        node.tick();
        if let Some(t) = next {
            if std::time::Instant::now() >= t {
                observe(&seen(&node));
                next = t.checked_add(every);
            }
        }
    }
    observe(&seen(&node));
    Ok(*node.stats())
}
