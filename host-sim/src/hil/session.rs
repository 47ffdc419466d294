//! One HIL run: the host side configures the node over the bus (`ParamSet`, answered by
//! `ParamAck`), the plant device runs the scenario, and the summary is computed from the
//! plant's rows as in the in-process run, plus the bus figures (round-trip latency, frames per
//! tick, worst-case bus load of the schedule).
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use firmware::config::{Choice, Described};
use firmware::node::select::ROBOT;
use firmware::node::{NodeConfig, NodeStats, RobotKind};
use firmware::protocol::bus_load::{bus_load, schedule};
use firmware::protocol::profile::{Profile, RP, RRP};
use firmware::protocol::{
    CanFrame, HostHeartbeat, Message, ModeCommand, ModeRequest, Node as BusNode, NodeState,
    ParamAck, ParamResult, ParamSet, RrpMotion, RrpMotionCode, Setpoint, Topology,
};
use hal_socketcan::CanBus;

use super::device::{DeviceStats, PlantDevice, RpPlant, RrpPlant, WirePlant};
use super::{controller, open, percentile, Mode};
use crate::output::{PlotSpec, RowSink, RunFiles, Table};
use crate::scenario::rp_guide::{self, RpGuideConfig};
use crate::scenario::rrp::{self, RrpConfig, Scenario as RrpScenario};
use crate::scenario::Summary;

/// A scenario that runs over the bus: the robot the node is set to, the rows that make the
/// node the in-process run's controller, the set-point that starts it, the plant device and
/// the in-process summary of the plant's rows.
pub trait HilScenario {
    /// The plant the device plays.
    type Plant: WirePlant;
    /// The robot the node runs (its `robot` row).
    fn robot(&self) -> RobotKind;
    /// The robot's wire profile (bus-load figure).
    fn profile(&self) -> &'static Profile;
    /// Control periods of the run.
    fn ticks(&self) -> Result<usize>;
    /// The robot's parameter writes: every row of its description, as the in-process run
    /// builds its controller.
    fn robot_params(&self) -> Result<Vec<(u16, f32)>>;
    /// The set-point sent before Run.
    fn setpoint(&self) -> Message;
    /// The plant at the scenario's initial state, and the columns of its rows.
    fn plant(&self) -> Result<(Self::Plant, &'static [&'static str])>;
    /// The online analysis of the plant's rows (the in-process run's summary, row by row).
    type Analysis: RowSink;
    /// A fresh analysis of a run of this scenario.
    fn analysis(&self) -> Result<Self::Analysis>;
    /// The in-process run's summary of the plant's rows, and the plots its `--out` writes.
    fn summarize(
        &self,
        rows: Self::Analysis,
        plant: &Self::Plant,
    ) -> Result<(Summary, Vec<PlotSpec>)>;
    /// Set-points sent during the run: `(k, message)` is sent before the plant publishes
    /// sample k (the payload link's `Apply` after its `Identify`). Default: none.
    fn commands(&self) -> Vec<(usize, Message)> {
        Vec::new()
    }
    /// Whether the host keeps `msg` (from the node) as the run's last watched message
    /// ([`Wire::last`]; the payload link's `LinkIdent`). Default: none kept.
    fn watch(_msg: &Message) -> bool
    where
        Self: Sized,
    {
        false
    }
    /// Parameters the host reads back (`ParamGet`) after the run, before it stops the node
    /// ([`Wire::read`]). Default: none.
    fn read_back(&self) -> Vec<u16> {
        Vec::new()
    }
    /// Adds what the host heard over the bus ([`Wire`]) to the summary. Default: nothing.
    fn wire_summary(&self, _s: &mut Summary, _wire: &Wire) -> Result<()> {
        Ok(())
    }
}

/// What the host heard from the node over the bus (a scenario's figures that only the node
/// has: [`HilScenario::watch`], [`HilScenario::read_back`]).
#[derive(Debug, Clone, Default)]
pub struct Wire {
    /// The node's last message that [`HilScenario::watch`] kept.
    pub last: Option<Message>,
    /// The parameters read back after the run: (id, value).
    pub read: Vec<(u16, f32)>,
}

impl Wire {
    /// The value of parameter `id` read back after the run.
    pub fn value(&self, id: u16) -> Result<f32> {
        self.read
            .iter()
            .find(|r| r.0 == id)
            .map(|r| r.1)
            .with_context(|| format!("parameter {id:#06x} not read back"))
    }
}

impl HilScenario for RpGuideConfig {
    type Plant = RpPlant;

    fn robot(&self) -> RobotKind {
        RobotKind::Rp
    }

    fn profile(&self) -> &'static Profile {
        &RP
    }

    fn ticks(&self) -> Result<usize> {
        RpGuideConfig::ticks(self)
    }

    /// The controller's settings and model exactly as the in-process run builds them.
    fn robot_params(&self) -> Result<Vec<(u16, f32)>> {
        let ctl = self.controller()?;
        Ok(rows(ctl.config()).chain(rows(ctl.arm().params())).collect())
    }

    #[allow(clippy::cast_possible_truncation)]
    fn setpoint(&self) -> Message {
        Message::Setpoint(Setpoint {
            u_d: self.u_d as f32,
            lambda_d: self.lambda_d as f32,
        })
    }

    fn plant(&self) -> Result<(RpPlant, &'static [&'static str])> {
        Ok((RpPlant::new(self)?, &rp_guide::COLUMNS))
    }

    type Analysis = rp_guide::RpAnalyzer;

    fn analysis(&self) -> Result<rp_guide::RpAnalyzer> {
        Ok(rp_guide::RpAnalyzer::new(self))
    }

    fn summarize(
        &self,
        rows: rp_guide::RpAnalyzer,
        plant: &RpPlant,
    ) -> Result<(Summary, Vec<PlotSpec>)> {
        Ok((rows.finish(plant.h()).to_summary(), rp_guide::plots(self)))
    }
}

impl HilScenario for RrpConfig {
    type Plant = RrpPlant;

    fn robot(&self) -> RobotKind {
        RobotKind::Rrp
    }

    fn profile(&self) -> &'static Profile {
        &RRP
    }

    fn ticks(&self) -> Result<usize> {
        RrpConfig::ticks(self)
    }

    /// The node's controller settings of this run ([`rrp::node_control`]) and the model.
    fn robot_params(&self) -> Result<Vec<(u16, f32)>> {
        if self.rho_source != rrp::RhoSource::Params {
            bail!("over the bus the RRP node uses the exact rho_g of its configuration (--rho params)");
        }
        let arm = rrp::firmware_arm(&self.params)?;
        Ok(rows(&rrp::node_control(self))
            .chain(rows(arm.params()))
            .collect())
    }

    fn setpoint(&self) -> Message {
        let motion = match self.scenario {
            RrpScenario::SelfMotion => RrpMotionCode::SelfMotion,
            _ => RrpMotionCode::Hold,
        };
        Message::RrpMotion(RrpMotion { motion })
    }

    fn plant(&self) -> Result<(RrpPlant, &'static [&'static str])> {
        if self.scenario == RrpScenario::Analysis {
            bail!("the analysis scenario runs no simulation");
        }
        Ok((RrpPlant::new(self)?, &rrp::COLUMNS))
    }

    type Analysis = rrp::RrpRows;

    fn analysis(&self) -> Result<rrp::RrpRows> {
        rrp::RrpRows::new(self)
    }

    fn summarize(&self, rows: rrp::RrpRows, plant: &RrpPlant) -> Result<(Summary, Vec<PlotSpec>)> {
        let q = plant.q();
        let q_end = nalgebra::Vector3::from_iterator(q.iter().copied());
        let rho = rrp::firmware_arm(&self.params)?.rho_g().map(f64::from);
        let s = rows.finish(self, &q_end, rho)?;
        Ok((s.to_summary(), rrp::plots(self, &s)))
    }
}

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
    /// `--out DIR`: `run.csv` streamed there as the run goes and the plots at its end (the
    /// directory is checked before the run starts).
    pub out: Option<std::path::PathBuf>,
    /// Keep every row of the plant in [`HilRun::table`] (tests comparing whole traces); a run
    /// otherwise holds O(1) rows (the summary is computed online).
    pub keep_rows: bool,
}

/// Result of a HIL run.
#[derive(Debug)]
pub struct HilRun {
    /// The plant's rows (columns of the in-process scenario), with [`HilOptions::keep_rows`].
    pub table: Option<Table>,
    /// The files `--out` wrote.
    pub written: Vec<std::path::PathBuf>,
    /// The summary (the in-process keys plus the HIL figures).
    pub summary: Summary,
    /// The plots of the in-process run (`--out`).
    pub plots: Vec<PlotSpec>,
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

    /// Forgets what the socket queued (the run's traffic; an overrun of its queue is
    /// expected), so that the next answer is read at once.
    fn drain(&mut self) -> Result<()> {
        loop {
            match self.bus.try_receive() {
                Ok(Some(_)) | Err(hal_socketcan::Error::RxOverrun { .. }) => {}
                Ok(None) => return Ok(()),
                Err(e) => return Err(e.into()),
            }
        }
    }

    /// The node's `ParamAck` for `id` within 5 s.
    fn ack(&mut self, id: u16) -> Result<ParamAck> {
        self.expect(Duration::from_secs(5), |m| match m {
            Message::ParamAck(a) if a.param_id == id => Some(*a),
            _ => None,
        })?
        .with_context(|| format!("no ParamAck for parameter {id:#06x} within 5 s"))
    }

    /// Reads a parameter (`ParamGet`, answered `Ok` by `ParamAck`).
    fn get(&mut self, id: u16) -> Result<f32> {
        self.send(Message::ParamGet(firmware::protocol::ParamGet {
            param_id: id,
        }))?;
        let a = self.ack(id)?;
        if a.result != ParamResult::Ok {
            bail!(
                "the node refused to read parameter {id:#06x}: {:?}",
                a.result
            );
        }
        Ok(a.value)
    }

    /// Writes a parameter and checks the node's answer.
    fn set(&mut self, id: u16, value: f32) -> Result<()> {
        self.send(Message::ParamSet(ParamSet {
            param_id: id,
            value,
        }))?;
        let a = self.ack(id)?;
        if a.result != ParamResult::Ok {
            bail!(
                "the node refused parameter {id:#06x} = {value}: {:?}",
                a.result
            );
        }
        Ok(())
    }
}

/// The rows of a described configuration as parameter writes (id, wire value).
pub(crate) fn rows<T: Described>(t: &T) -> impl Iterator<Item = (u16, f32)> + '_ {
    T::FIELDS
        .iter()
        .filter_map(move |f| t.get(f.id).map(|v| (f.id, v)))
}

/// The parameter writes that make the node the scenario's: the robot choice (first: it
/// replaces the robot by the chosen one's defaults), every row of the robot's description,
/// then the node's own rows with the watchdog of this run.
fn node_params<S: HilScenario>(cfg: &S, watchdog: u32) -> Result<Vec<(u16, f32)>> {
    let node = NodeConfig {
        watchdog_periods: watchdog,
        // the keep-alive answers each 10 Hz heartbeat; 2 s tolerates a loaded (emulated) host
        host_timeout_s: 2.0,
        ..NodeConfig::default()
    };
    let choice = (ROBOT, f32::from(cfg.robot().code()));
    Ok(core::iter::once(choice)
        .chain(cfg.robot_params()?)
        .chain(rows(&node))
        .collect())
}

/// Runs the scenario `cfg` over the bus.
pub fn run<S: HilScenario>(cfg: &S, opt: &HilOptions) -> Result<HilRun> {
    let n = cfg.ticks()?;
    // the plant and where its rows go, before anything is sent (a bad --out fails now)
    let (plant, columns) = cfg.plant()?;
    let rows = HilRows {
        analysis: cfg.analysis()?,
        kept: opt.keep_rows.then(|| Table::new(columns)),
        files: match &opt.out {
            Some(dir) => Some(RunFiles::start(dir, columns)?),
            None => None,
        },
    };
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
    let watched = Arc::new(Mutex::new(None));
    let keep_alive = {
        let (mut bus, stop, last) = (open(&opt.iface)?, Arc::clone(&stop), Arc::clone(&watched));
        let watch: fn(&Message) -> bool = S::watch;
        std::thread::spawn(move || keep_alive(&mut bus, topology, &stop, watch, &last))
    };
    let result = drive(cfg, opt, &mut host, topology, n, plant, rows);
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
    let (rows, plant, device, wall, read) = result?;
    let HilRows {
        analysis,
        kept,
        files,
    } = rows;
    let wire = Wire {
        last: *watched
            .lock()
            .map_err(|_| anyhow::anyhow!("the keep-alive thread panicked"))?,
        read,
    };
    let (summary, plots) = summarize(
        cfg,
        opt,
        analysis,
        &plant,
        &wire,
        &device,
        node.as_ref(),
        wall,
        n,
    )?;
    let written = match files {
        Some(f) => f.finish(&plots)?,
        None => Vec::new(),
    };
    Ok(HilRun {
        table: kept,
        written,
        summary,
        plots,
        device,
        node,
    })
}

type Driven<S> = (
    HilRows<<S as HilScenario>::Analysis>,
    <S as HilScenario>::Plant,
    DeviceStats,
    f64,
    Vec<(u16, f32)>,
);

/// Where the plant's rows go: the online analysis, the rows kept (tests), `--out`'s files.
struct HilRows<A> {
    analysis: A,
    kept: Option<Table>,
    files: Option<RunFiles>,
}

impl<A: RowSink> RowSink for HilRows<A> {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        self.analysis.push(row)?;
        if let Some(t) = &mut self.kept {
            t.push(row)?;
        }
        if let Some(f) = &mut self.files {
            f.csv.push(row)?;
            f.plots.push(row)?;
        }
        Ok(())
    }
}

/// Answers every heartbeat of the controller node with a host heartbeat echoing its arm token,
/// until `stop`; keeps the node's last message that `watch` accepts in `last`.
fn keep_alive(
    bus: &mut CanBus<CanFrame>,
    topology: Topology,
    stop: &AtomicBool,
    watch: fn(&Message) -> bool,
    last: &Mutex<Option<Message>>,
) {
    while !stop.load(Ordering::Relaxed) {
        let Ok(Some(r)) = bus.receive_timeout(Duration::from_millis(50)) else {
            continue;
        };
        match topology.decode(&r.frame) {
            Ok((BusNode::Controller, Message::Heartbeat(h))) => {
                let echo = Message::HostHeartbeat(HostHeartbeat {
                    arm_token: h.arm_token,
                });
                if let Ok(f) = topology.encode::<CanFrame>(BusNode::Controller, &echo) {
                    let _ = bus.transmit(&f);
                }
            }
            Ok((BusNode::Controller, m)) if watch(&m) => {
                if let Ok(mut l) = last.lock() {
                    *l = Some(m);
                }
            }
            _ => {}
        }
    }
}

fn drive<S: HilScenario>(
    cfg: &S,
    opt: &HilOptions,
    host: &mut Host,
    topology: Topology,
    n: usize,
    plant: S::Plant,
    rows: HilRows<S::Analysis>,
) -> Result<Driven<S>> {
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
    let mut device = PlantDevice::with_rows(open(&opt.iface)?, topology, plant, rows);
    host.send(cfg.setpoint())?;
    host.arm()?;
    host.mode(ModeRequest::Run)?;
    let t0 = Instant::now();
    let mut commands = cfg.commands();
    commands.sort_by_key(|c| c.0);
    let mut done = 0;
    for (k, msg) in commands {
        let k = k.min(n);
        device.run(opt.mode, k - done, opt.timeout)?;
        done = k;
        host.send(msg)?;
        if opt.mode == Mode::Lockstep {
            // the node takes it before the next sample (another socket: no order across them)
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    device.run(opt.mode, n - done, opt.timeout)?;
    let wall = t0.elapsed().as_secs_f64();
    let ids = cfg.read_back();
    if !ids.is_empty() {
        host.drain()?;
    }
    let read = ids
        .into_iter()
        .map(|id| Ok((id, host.get(id)?)))
        .collect::<Result<Vec<_>>>()?;
    Ok(device.finish()).map(|(rows, plant, stats)| (rows, plant, stats, wall, read))
}

/// The in-process run's summary ([`rp_guide::summarize`], same keys and fit floors) of the
/// plant's rows and what the host heard ([`HilScenario::wire_summary`]), then the HIL figures.
#[allow(clippy::too_many_arguments, clippy::cast_precision_loss)]
fn summarize<S: HilScenario>(
    cfg: &S,
    opt: &HilOptions,
    rows: S::Analysis,
    plant: &S::Plant,
    wire: &Wire,
    dev: &DeviceStats,
    node: Option<&NodeStats>,
    wall: f64,
    n: usize,
) -> Result<(Summary, Vec<PlotSpec>)> {
    let (mut s, plots) = cfg.summarize(rows, plant)?;
    cfg.wire_summary(&mut s, wire)?;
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
        .num(
            "bus_load_canfd_1khz",
            bus_load(&schedule(cfg.profile())).into(),
        )
        .num("missed_deadlines", dev.missed_deadlines as f64)
        .num("stale_torques", dev.stale_torques as f64);
    if let Some(ns) = node {
        s.num("node_steps", f64::from(ns.steps))
            .num("node_refused_frames", ns.errors.total() as f64)
            .num("node_samples_missed", f64::from(ns.samples_missed))
            .num("node_tx_dropped", f64::from(ns.tx_dropped))
            .num("node_watchdog_trips", f64::from(ns.watchdog_trips));
    }
    Ok((s, plots))
}
