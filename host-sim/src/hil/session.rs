//! One HIL run: the host side configures the node over the bus (`ParamSet`, answered by
//! `ParamAck`), the plant device runs the scenario, and the summary is computed from the
//! plant's rows as in the in-process run, plus the bus figures (round-trip latency, frames per
//! tick, worst-case bus load of the schedule).
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use firmware::config::Described;
use firmware::node::{NodeConfig, NodeStats};
use firmware::protocol::bus_load::{bus_load, schedule};
use firmware::protocol::profile::RP;
use firmware::protocol::{
    CanFrame, HostHeartbeat, Message, ModeCommand, ModeRequest, Node as BusNode, NodeState,
    ParamResult, ParamSet, Setpoint, Topology,
};
use hal_socketcan::CanBus;

use super::device::{DeviceStats, PlantDevice};
use super::{controller, open, percentile, Mode};
use crate::output::Table;
use crate::scenario::rp_guide::{self, RpGuideConfig};
use crate::scenario::Summary;

/// Settings of a HIL run besides the scenario's.
#[derive(Debug, Clone)]
pub struct HilOptions {
    /// CAN interface.
    pub iface: String,
    /// Plant pacing.
    pub mode: Mode,
    /// The controller's node id.
    pub node_id: u8,
    /// Watchdog periods set in the node (default: 3 realtime; 1000 lockstep, where the plant's
    /// compute time, not the bus, sets the pace and the watchdog only guards a dead plant).
    pub watchdog_periods: Option<u32>,
    /// Lockstep: longest wait for one torque answer.
    pub timeout: Duration,
    /// Start the controller node in this process (a thread on its own socket); otherwise an
    /// external `host-sim controller` must be on the bus.
    pub spawn_controller: bool,
}

/// Result of a HIL run.
#[derive(Debug)]
pub struct HilRun {
    /// The plant's rows (columns of the in-process scenario).
    pub table: Table,
    /// The summary (the in-process keys plus the HIL figures).
    pub summary: Summary,
    /// The plant device's counters.
    pub device: DeviceStats,
    /// The node's counters (when it ran in this process).
    pub node: Option<NodeStats>,
}

/// The host's side of the bus: commands to the node, its answers.
struct Host {
    bus: CanBus<CanFrame>,
    topology: Topology,
}

impl Host {
    fn send(&mut self, msg: Message) -> Result<()> {
        let f: CanFrame = self
            .topology
            .encode(BusNode::Controller, &msg)
            .map_err(|e| anyhow::anyhow!("{msg:?}: {e}"))?;
        Ok(self.bus.transmit(&f)?)
    }

    /// The next message from the node within `timeout` that `want` accepts.
    fn expect<T>(
        &mut self,
        timeout: Duration,
        mut want: impl FnMut(&Message) -> Option<T>,
    ) -> Result<Option<T>> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let Some(r) = self.bus.receive_timeout(left)? else {
                return Ok(None);
            };
            if let Ok((BusNode::Controller, m)) = self.topology.decode(&r.frame) {
                if let Some(t) = want(&m) {
                    return Ok(Some(t));
                }
            }
        }
    }

    fn heartbeat(&mut self, timeout: Duration) -> Result<Option<NodeState>> {
        self.expect(timeout, |m| match m {
            Message::Heartbeat(h) => Some(h.state),
            _ => None,
        })
    }

    /// Echoes the arm token of the node's next heartbeat (Run needs it: docs/safety.md).
    fn arm(&mut self) -> Result<()> {
        let token = self
            .expect(Duration::from_secs(5), |m| match m {
                Message::Heartbeat(h) => Some(h.arm_token),
                _ => None,
            })?
            .context("no heartbeat (arm token) from the controller node within 5 s")?;
        self.send(Message::HostHeartbeat(HostHeartbeat { arm_token: token }))
    }

    fn mode(&mut self, request: ModeRequest) -> Result<()> {
        self.send(Message::Mode(ModeCommand { request }))
    }

    /// Writes a parameter and checks the node's answer.
    fn set(&mut self, id: u16, value: f32) -> Result<()> {
        self.send(Message::ParamSet(ParamSet {
            param_id: id,
            value,
        }))?;
        let ack = self.expect(Duration::from_secs(5), |m| match m {
            Message::ParamAck(a) if a.param_id == id => Some(*a),
            _ => None,
        })?;
        match ack {
            Some(a) if a.result == ParamResult::Ok => Ok(()),
            Some(a) => bail!(
                "the node refused parameter {id:#06x} = {value}: {:?}",
                a.result
            ),
            None => bail!("no ParamAck for parameter {id:#06x} within 5 s"),
        }
    }
}

/// The rows of a described configuration as parameter writes (id, wire value).
fn rows<T: Described>(t: &T) -> impl Iterator<Item = (u16, f32)> + '_ {
    T::FIELDS
        .iter()
        .filter_map(move |f| t.get(f.id).map(|v| (f.id, v)))
}

/// The parameter writes that make the node the scenario's: every row of the RP robot's
/// description (the controller's settings and model exactly as the in-process run builds
/// them), then the node's own rows with the watchdog of this run.
fn node_params(cfg: &RpGuideConfig, watchdog: u32) -> Result<Vec<(u16, f32)>> {
    let ctl = cfg.controller()?;
    let node = NodeConfig {
        watchdog_periods: watchdog,
        // the keep-alive answers each 10 Hz heartbeat; 2 s tolerates a loaded (emulated) host
        host_timeout_s: 2.0,
        ..NodeConfig::default()
    };
    Ok(rows(ctl.config())
        .chain(rows(ctl.arm().params()))
        .chain(rows(&node))
        .collect())
}

/// Runs the scenario `cfg` over the bus.
pub fn run(cfg: &RpGuideConfig, opt: &HilOptions) -> Result<HilRun> {
    let n = cfg.ticks()?;
    let topology = controller::topology(opt.node_id)?;
    let stop = Arc::new(AtomicBool::new(false));
    let mut host = Host {
        bus: open(&opt.iface)?,
        topology,
    };
    let node_thread = if opt.spawn_controller {
        let (iface, id, stop) = (opt.iface.clone(), opt.node_id, Arc::clone(&stop));
        Some(std::thread::spawn(move || {
            controller::run(&iface, id, &stop)
        }))
    } else {
        None
    };
    // the host heartbeat (the node's command timeout) on a socket of its own, echoing the
    // token of every node heartbeat, until the run ends
    let keep_alive = {
        let (mut bus, stop) = (open(&opt.iface)?, Arc::clone(&stop));
        std::thread::spawn(move || keep_alive(&mut bus, topology, &stop))
    };
    let result = drive(cfg, opt, &mut host, topology, n);
    // leave the node stopped, then end it
    let _ = host.mode(ModeRequest::Stop);
    stop.store(true, Ordering::Relaxed);
    let _ = keep_alive.join();
    let node = match node_thread {
        Some(t) => Some(
            t.join()
                .map_err(|_| anyhow::anyhow!("the controller thread panicked"))??,
        ),
        None => None,
    };
    let (table, h_final, device, wall) = result?;
    let summary = summarize(cfg, opt, &table, h_final, &device, node.as_ref(), wall, n)?;
    Ok(HilRun {
        table,
        summary,
        device,
        node,
    })
}

type Driven = (Table, f64, DeviceStats, f64);

/// Answers every heartbeat of the controller node with a host heartbeat echoing its arm token,
/// until `stop`.
fn keep_alive(bus: &mut CanBus<CanFrame>, topology: Topology, stop: &AtomicBool) {
    while !stop.load(Ordering::Relaxed) {
        let Ok(Some(r)) = bus.receive_timeout(Duration::from_millis(50)) else {
            continue;
        };
        if let Ok((BusNode::Controller, Message::Heartbeat(h))) = topology.decode(&r.frame) {
            let echo = Message::HostHeartbeat(HostHeartbeat {
                arm_token: h.arm_token,
            });
            if let Ok(f) = topology.encode::<CanFrame>(BusNode::Controller, &echo) {
                let _ = bus.transmit(&f);
            }
        }
    }
}

fn drive(
    cfg: &RpGuideConfig,
    opt: &HilOptions,
    host: &mut Host,
    topology: Topology,
    n: usize,
) -> Result<Driven> {
    // the node is up once it sends its heartbeat
    let state = host
        .heartbeat(Duration::from_secs(10))?
        .context("no heartbeat from the controller node within 10 s")?;
    if state == NodeState::Fault {
        host.mode(ModeRequest::ClearFault)?;
    }
    if state == NodeState::Run {
        host.mode(ModeRequest::Stop)?;
    }
    host.mode(ModeRequest::Config)?;
    let watchdog = opt.watchdog_periods.unwrap_or(match opt.mode {
        Mode::Lockstep => 1000,
        Mode::Realtime => 3,
    });
    for (id, v) in node_params(cfg, watchdog)? {
        host.set(id, v)?;
    }
    let mut device = PlantDevice::new(open(&opt.iface)?, topology, cfg)?;
    #[allow(clippy::cast_possible_truncation)]
    host.send(Message::Setpoint(Setpoint {
        u_d: cfg.u_d as f32,
        lambda_d: cfg.lambda_d as f32,
    }))?;
    host.arm()?;
    host.mode(ModeRequest::Run)?;
    let t0 = Instant::now();
    device.run(opt.mode, n, opt.timeout)?;
    let wall = t0.elapsed().as_secs_f64();
    let (table, h, stats) = device.finish();
    Ok((table, h, stats, wall))
}

/// The in-process run's summary ([`rp_guide::summarize`], same keys and fit floors) of the
/// plant's rows, then the HIL figures.
#[allow(clippy::too_many_arguments, clippy::cast_precision_loss)]
fn summarize(
    cfg: &RpGuideConfig,
    opt: &HilOptions,
    table: &Table,
    h_final: f64,
    dev: &DeviceStats,
    node: Option<&NodeStats>,
    wall: f64,
    n: usize,
) -> Result<Summary> {
    let mut s = rp_guide::summarize(cfg, table, h_final)?;
    s.text("transport", "socketcan")
        .text("iface", &opt.iface)
        .text("mode", opt.mode.name())
        .text(
            "where",
            &std::env::var("VCAN_RUN_MODE_USED").unwrap_or_else(|_| "native".into()),
        );
    let mut lat = dev.latency_us.clone();
    lat.sort_by(f64::total_cmp);
    s.num("ticks", n as f64)
        .num("wall_s", wall)
        .num("latency_p50_us", percentile(&lat, 50.0))
        .num("latency_p99_us", percentile(&lat, 99.0))
        .num("latency_max_us", lat.last().copied().unwrap_or(f64::NAN))
        .num(
            "frames_per_tick",
            (dev.tx_frames + dev.rx_frames) as f64 / n as f64,
        )
        .num("bus_load_canfd_1khz", bus_load(&schedule(&RP)).into())
        .num("missed_deadlines", dev.missed_deadlines as f64)
        .num("stale_torques", dev.stale_torques as f64);
    if let Some(ns) = node {
        s.num("node_steps", f64::from(ns.steps))
            .num("node_refused_frames", ns.errors.total() as f64)
            .num("node_samples_missed", f64::from(ns.samples_missed))
            .num("node_tx_dropped", f64::from(ns.tx_dropped))
            .num("node_watchdog_trips", f64::from(ns.watchdog_trips));
    }
    Ok(s)
}
