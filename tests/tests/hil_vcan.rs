//! Hardware-in-the-loop over a real SocketCAN vcan0 (run through `scripts/vcan-run` by
//! `scripts/test.d/70-hil-vcan`; fails, never skips, without vcan):
//! - the `feedback` scenario in lockstep mode over the bus reproduces the in-process run: decay
//!   rates within 1 %, final errors within the hybrid-controller bounds;
//! - `candump vcan0` records the traffic of the run and cantools (an independent decoder) decodes
//!   it with docs/robot.dbc: every message kind of the run is there, and the torques it decodes
//!   are the ones the plant applied;
//! - the RRP arm's gravity hold and self-motion (5) over the bus reproduce the in-process runs
//!   within 0.1 % and cantools decodes their traffic with docs/robot-rrp.dbc;
//! - the payload link identifies its payload on the node, then applies it, over the bus: the
//!   identified payload matches the in-process run within 0.1 % (docs/robot-link.dbc).
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use host_sim::hil::session::{self, HilOptions};
use host_sim::hil::Mode;
use host_sim::scenario::rp_guide::{self, RpGuideConfig, Scenario};
use host_sim::scenario::rrp::{self, RrpConfig, Scenario as RrpScenario};
use serde_json::Value;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn iface() -> String {
    std::env::var("HIL_IFACE").unwrap_or_else(|_| "vcan0".into())
}

/// candump lines `(1700000000.123456) vcan0 125#0102...` (classic) or `... 025##1E803...`
/// (CAN FD: `##`, one hex digit of FD flags, the data) -> JSON lines `{"id", "data"}`.
fn candump_to_json(log: &str) -> (String, usize) {
    let mut out = String::new();
    let mut n = 0;
    for line in log.lines() {
        let Some(frame) = line.split_whitespace().nth(2) else {
            continue;
        };
        let Some((id, data)) = frame.split_once('#') else {
            continue;
        };
        let id = u32::from_str_radix(id, 16).expect("candump id");
        // a CAN FD frame: drop the second '#' and the flags digit (BRS, ESI)
        let data = data
            .strip_prefix('#')
            .map_or(data, |fd| fd.get(1..).unwrap_or(""));
        out.push_str(&format!("{{\"id\": {id}, \"data\": \"{data}\"}}\n"));
        n += 1;
    }
    (out, n)
}

/// `candump` of the interface into `dir/candump.log` while `f` runs.
fn with_candump<T>(dir: &Path, f: impl FnOnce() -> T) -> T {
    let log = std::fs::File::create(dir.join("candump.log")).unwrap();
    // line-buffered (stdbuf): the log shows the probe at once, and nothing waits in a buffer
    let mut candump = Command::new("stdbuf")
        // a 4 MiB receive buffer: CAN FD frames take 72-byte socket buffers, and under the VM's
        // emulated CPU the default one overflowed (candump missed ~8 % of the frames)
        .args(["-oL", "candump", "-L", "-r", "4194304", &iface()])
        .stdout(Stdio::from(log))
        .spawn()
        .expect("candump (can-utils) and stdbuf (coreutils) must be installed: scripts/setup");
    // candump is listening once it logs a frame: a ParamGet (the node is not up yet; cantools
    // decodes it with every DBC) every 100 ms until one is in the log (a fixed wait missed the
    // configuration frames on a loaded machine)
    let mut probe = host_sim::hil::open(&iface()).expect("open the interface");
    let get: firmware::protocol::CanFrame = firmware::protocol::Topology::DEFAULT
        .encode(
            firmware::protocol::Node::Controller,
            &firmware::protocol::Message::ParamGet(firmware::protocol::ParamGet { param_id: 0 }),
        )
        .unwrap();
    let log_path = dir.join("candump.log");
    let started = std::time::Instant::now();
    while std::fs::metadata(&log_path).map_or(0, |m| m.len()) == 0 {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "candump logs nothing"
        );
        probe.transmit(&get).expect("probe frame");
        std::thread::sleep(Duration::from_millis(100));
    }
    drop(probe);
    let out = f();
    std::thread::sleep(Duration::from_millis(300));
    // SIGINT: candump closes its log and exits (SIGKILL could cut the last line)
    let _ = Command::new("kill")
        .args(["-INT", &candump.id().to_string()])
        .status();
    let stopped = std::time::Instant::now();
    while stopped.elapsed() < Duration::from_secs(5) {
        if let Ok(Some(_)) = candump.try_wait() {
            return out;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    candump.kill().ok();
    candump.wait().ok();
    out
}

/// The frames of `dir/candump.log` decoded by cantools with `dbc` (every one decoded), and the
/// set of message names seen.
fn cantools_decode(dir: &Path, dbc: &str) -> (Vec<Value>, std::collections::BTreeSet<String>) {
    let (jsonl, frames) =
        candump_to_json(&std::fs::read_to_string(dir.join("candump.log")).unwrap());
    let frames_path = dir.join("frames.jsonl");
    std::fs::File::create(&frames_path)
        .unwrap()
        .write_all(jsonl.as_bytes())
        .unwrap();
    let py = std::env::var("HIL_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = Command::new(&py)
        .arg(repo().join("tests/python/cantools_decode.py"))
        .arg(repo().join(dbc))
        .arg(&frames_path)
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "cantools: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let decoded = v["decoded"].as_array().unwrap().clone();
    assert_eq!(decoded.len(), frames);
    let names = decoded
        .iter()
        .map(|d| {
            d["name"]
                .as_str()
                .unwrap_or_else(|| panic!("a frame {dbc} does not describe: {d}"))
                .to_string()
        })
        .collect();
    (decoded, names)
}

fn lockstep() -> HilOptions {
    HilOptions {
        iface: iface(),
        mode: Mode::Lockstep,
        node_id: 1,
        watchdog_periods: None,
        timeout: Duration::from_secs(20),
        spawn_controller: true,
        out: None,
        keep_rows: true,
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hil-vcan-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn get(s: &host_sim::scenario::Summary, k: &str) -> f64 {
    s.get(k).unwrap_or_else(|| panic!("no {k}"))
}

/// The torques of `names` in the decoded `TorqueCommand`s are the plant's columns `cols`,
/// tick by tick.
fn torques_match(decoded: &[Value], table: &host_sim::output::Table, cols: &[(&str, &str)]) {
    let plant: Vec<&[f64]> = cols
        .iter()
        .map(|(c, _)| table.require(c).unwrap())
        .collect();
    let sent: Vec<Vec<f64>> = decoded
        .iter()
        .filter(|d| d["name"] == "TorqueCommand")
        .map(|d| {
            cols.iter()
                .map(|(_, s)| d["signals"][s].as_f64().unwrap())
                .collect()
        })
        .collect();
    let n = plant[0].len();
    assert!(
        sent.len() >= n,
        "{} torque frames for {n} ticks",
        sent.len()
    );
    for (k, wire) in sent.iter().take(n).enumerate() {
        for (col, w) in plant.iter().zip(wire) {
            // the plant holds the f32 the node sent, cantools the decimal of the 1 mN m quantum
            let tol = 1e-5_f64.max(2.0 * f64::from(f32::EPSILON) * w.abs());
            assert!(
                (col[k] - w).abs() <= tol,
                "tick {k}: plant {} vs cantools {w}",
                col[k]
            );
        }
    }
}

#[test]
fn feedback_lockstep_over_vcan_matches_in_process_and_cantools_decodes_the_traffic() {
    let cfg = RpGuideConfig::new(Scenario::Feedback);
    let local = rp_guide::simulate(&cfg).expect("in-process run");
    let dir = scratch("rp");
    let hil = with_candump(&dir, || session::run(&cfg, &lockstep()));
    let hil = hil.expect("HIL run over vcan");
    let local = local.report();
    println!("in-process: {}", local.to_json());
    println!("HIL:        {}", hil.summary.to_json());

    for k in ["rate_u", "rate_lambda"] {
        let (a, b) = (get(&local, k), get(&hil.summary, k));
        assert!(
            ((b - a) / a).abs() <= 0.01,
            "{k}: HIL {b} vs in-process {a}"
        );
    }
    // the bounds of the hybrid-controller acceptance (host-sim/tests/scenario_rp_guide.rs)
    assert!(get(&hil.summary, "final_e_u").abs() < 1e-3);
    assert!(get(&hil.summary, "final_e_lambda").abs() < 1e-2);
    assert!(get(&hil.summary, "max_abs_h") <= 1e-9);
    assert_eq!(get(&hil.summary, "node_steps"), get(&hil.summary, "ticks"));
    assert_eq!(get(&hil.summary, "node_refused_frames"), 0.0);

    // the recorded traffic, decoded by cantools with the DBC
    let (decoded, names) = cantools_decode(&dir, "docs/robot.dbc");
    assert!(
        decoded.len() >= 4 * 2000,
        "candump recorded only {} frames",
        decoded.len()
    );
    for want in [
        "Heartbeat",
        "ModeCommand",
        "Setpoint",
        "ParamSet",
        "ParamAck",
        "TorqueCommand",
        "Telemetry",
        "JointState_1",
        "JointState_2",
        "ForceReading",
    ] {
        assert!(
            names.contains(want),
            "{want} missing from the traffic: {names:?}"
        );
    }
    // the torques cantools decodes are those the plant applied, in order
    torques_match(
        &decoded,
        hil.table.as_ref().expect("rows kept"),
        &[("tau1", "tau_1"), ("tau2", "tau_2")],
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// |b - a| within 0.1 % of |a|, or within `floor` (a figure whose in-process value is at the
/// level of the wire's quantisation: 1 urad, 0.1 mrad/s).
fn within_0_1_percent(what: &str, a: f64, b: f64, floor: f64) {
    assert!(
        (b - a).abs() <= (1e-3 * a.abs()).max(floor),
        "{what}: HIL {b} vs in-process {a}"
    );
}

/// The RRP arm (seed Ex. 1) on the node over vcan: the node is switched to it with its `robot`
/// row, configured with the scenario's rows, held (gravity hold, exact rho_g) or sent into the
/// self-motion (5) by `RrpMotion`; the run matches the in-process one (drift, self-motion
/// endpoint, U, |p - p0|) and cantools decodes the traffic with docs/robot-rrp.dbc, including
/// the node's `RrpProgress`.
#[test]
fn rrp_hold_and_self_motion_over_vcan_match_in_process_and_cantools_decodes_them() {
    for (scenario, duration) in [
        (RrpScenario::GravityHold, 1.0),
        (RrpScenario::SelfMotion, 3.0),
    ] {
        let cfg = RrpConfig {
            duration,
            ..RrpConfig::new(scenario)
        };
        let local = rrp::simulate(&cfg).expect("in-process run").report();
        let dir = scratch(scenario.name());
        let hil = with_candump(&dir, || session::run(&cfg, &lockstep()));
        let hil = hil.expect("RRP HIL run over vcan");
        println!("{} in-process: {}", scenario.name(), local.to_json());
        println!("{} HIL:        {}", scenario.name(), hil.summary.to_json());
        assert_eq!(get(&hil.summary, "node_steps"), get(&hil.summary, "ticks"));
        assert_eq!(get(&hil.summary, "node_refused_frames"), 0.0);
        let vec = |s: &host_sim::scenario::Summary, k: &str| {
            s.get_vector(k).unwrap_or_else(|| panic!("no {k}")).to_vec()
        };
        match scenario {
            RrpScenario::GravityHold => {
                for (i, (a, b)) in vec(&local, "max_drift_q")
                    .iter()
                    .zip(vec(&hil.summary, "max_drift_q"))
                    .enumerate()
                {
                    within_0_1_percent(&format!("max_drift_q{}", i + 1), *a, b, 1e-5);
                }
                for (a, b) in vec(&local, "max_abs_tau")
                    .iter()
                    .zip(vec(&hil.summary, "max_abs_tau"))
                {
                    within_0_1_percent("max_abs_tau", *a, b, 1e-3);
                }
            }
            _ => {
                for (i, (a, b)) in vec(&local, "final_q")
                    .iter()
                    .zip(vec(&hil.summary, "final_q"))
                    .enumerate()
                {
                    within_0_1_percent(&format!("final_q{}", i + 1), *a, b, 1e-5);
                }
                for k in ["U_final", "dist_to_numeric_q_m"] {
                    within_0_1_percent(k, get(&local, k), get(&hil.summary, k), 1e-5);
                }
                within_0_1_percent(
                    "max_p_err",
                    get(&local, "max_p_err"),
                    get(&hil.summary, "max_p_err"),
                    1e-5,
                );
                // U fell on the way to the minimum, p held
                assert!(get(&hil.summary, "U_final") < get(&hil.summary, "U_start"));
            }
        }
        let (decoded, names) = cantools_decode(&dir, "docs/robot-rrp.dbc");
        for want in [
            "Heartbeat",
            "ModeCommand",
            "RrpMotion",
            "ParamSet",
            "ParamAck",
            "TorqueCommand",
            "RrpProgress",
            "JointState_1",
            "JointState_2",
            "JointState_3",
        ] {
            assert!(names.contains(want), "{want} missing: {names:?}");
        }
        torques_match(
            &decoded,
            hil.table.as_ref().expect("rows kept"),
            &[("tau1", "tau_1"), ("tau2", "tau_2"), ("tau3", "tau_3")],
        );
        // the progress the node reports: U of its model at the plant's state (100 Hz)
        let u_plant = hil.table.as_ref().expect("rows kept").require("U").unwrap();
        let u_node: Vec<f64> = decoded
            .iter()
            .filter(|d| d["name"] == "RrpProgress")
            .map(|d| d["signals"]["U"].as_f64().unwrap())
            .collect();
        assert!(
            u_node.len() >= u_plant.len() / 10 - 1,
            "{} RrpProgress frames",
            u_node.len()
        );
        let rows = hil.table.as_ref().expect("rows kept");
        let taus: Vec<&[f64]> = ["tau1", "tau2", "tau3"]
            .iter()
            .map(|c| rows.require(c).unwrap())
            .collect();
        for (k, u) in u_node.iter().enumerate() {
            // the node's k-th report follows step 10 (k + 1): the plant's row 10 k + 9. The node
            // evaluates U at the wire's q (28-bit signals, 1e-6 rad or m: an error of up to
            // 0.5e-6 per joint), so U differs from the plant's by up to |dU/dq| 0.5e-6 =
            // |g(q)| 0.5e-6, g ~ tau in this slow motion (twice that as the bound), plus f32's
            // rounding
            let r = 10 * k + 9;
            let p = u_plant[r];
            let g_sum: f64 = taus.iter().map(|t| t[r].abs()).sum();
            let tol = 1e-4 * p.abs().max(1.0) + 2.0 * 0.5e-6 * g_sum;
            assert!(
                (u - p).abs() <= tol,
                "report {k}: node U {u} vs plant {p} (bound {tol:.3e})"
            );
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}

// ---- the safety cases over the bus (docs/safety.md; issue 14's HIL acceptance) ----

use firmware::config::Described;
use firmware::node::NodeConfig;
use firmware::protocol::{
    CanFrame, FaultCode, ForceStatus, HostHeartbeat, Message, ModeCommand, ModeRequest,
    Node as BusNode, NodeState, ParamResult, ParamSet, TorqueCommand,
};
use hal_socketcan::CanBus;
use host_sim::hil::device::{PlantDevice, RpPlant};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// A frame the host socket heard from the controller node or a joint, decoded with the
/// protocol's table, and when it arrived.
struct Heard {
    at: Instant,
    from: BusNode,
    msg: Message,
}

/// The controller node (a thread on its own socket, as `host-sim hil` runs it), a host socket
/// and a host-heartbeat thread that echoes every node heartbeat's arm token while `beating`
/// (the instant of its last echo in `last_beat`).
struct SafetyRig {
    host: CanBus<CanFrame>,
    topology: firmware::protocol::Topology,
    stop: Arc<AtomicBool>,
    beating: Arc<AtomicBool>,
    last_beat: Arc<Mutex<Option<Instant>>>,
    /// The node's state and counters, every 20 ms.
    observed: Arc<Mutex<Option<host_sim::hil::controller::Observed>>>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl SafetyRig {
    fn start() -> Self {
        let topology = host_sim::hil::controller::topology(1).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let beating = Arc::new(AtomicBool::new(true));
        let last_beat = Arc::new(Mutex::new(None));
        let host = host_sim::hil::open(&iface()).expect("host socket");
        let observed = Arc::new(Mutex::new(None));
        let node = {
            let (stop, seen) = (Arc::clone(&stop), Arc::clone(&observed));
            std::thread::spawn(move || {
                let every = Duration::from_millis(20);
                host_sim::hil::controller::run_observed(&iface(), 1, &stop, every, |o| {
                    *seen.lock().unwrap() = Some(*o);
                })
                .expect("controller node");
            })
        };
        let beat = {
            let (stop, beating, last) = (
                Arc::clone(&stop),
                Arc::clone(&beating),
                Arc::clone(&last_beat),
            );
            let mut bus = host_sim::hil::open(&iface()).expect("heartbeat socket");
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let Ok(Some(r)) = bus.receive_timeout(Duration::from_millis(20)) else {
                        continue;
                    };
                    let Ok((BusNode::Controller, Message::Heartbeat(h))) =
                        topology.decode(&r.frame)
                    else {
                        continue;
                    };
                    if beating.load(Ordering::Relaxed) {
                        let echo = Message::HostHeartbeat(HostHeartbeat {
                            arm_token: h.arm_token,
                        });
                        let f: CanFrame = topology.encode(BusNode::Controller, &echo).unwrap();
                        if bus.transmit(&f).is_ok() {
                            *last.lock().unwrap() = Some(Instant::now());
                        }
                    }
                }
            })
        };
        Self {
            host,
            topology,
            stop,
            beating,
            last_beat,
            observed,
            threads: vec![node, beat],
        }
    }

    fn send(&mut self, msg: Message) {
        let f: CanFrame = self.topology.encode(BusNode::Controller, &msg).unwrap();
        self.host.transmit(&f).expect("host frame");
    }

    /// Frames heard until `done` accepts one or `timeout` passes (`done`'s frame included).
    fn listen(&mut self, timeout: Duration, mut done: impl FnMut(&Heard) -> bool) -> Vec<Heard> {
        let deadline = Instant::now() + timeout;
        let mut heard = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return heard;
            }
            // an error frame is not a message: skip it
            let Ok(Some(r)) = self.host.receive_timeout(left) else {
                continue;
            };
            let at = Instant::now();
            if let Ok((from, msg)) = self.topology.decode(&r.frame) {
                let h = Heard { at, from, msg };
                let end = done(&h);
                heard.push(h);
                if end {
                    return heard;
                }
            }
        }
    }

    /// Drops what the host socket has queued (the frames before a case's cause).
    fn drain(&mut self) {
        while let Ok(Some(_)) = self.host.try_receive() {}
    }

    fn node_heartbeat(&mut self) -> firmware::protocol::Heartbeat {
        let heard = self.listen(Duration::from_secs(10), |h| {
            matches!(h.msg, Message::Heartbeat(_)) && h.from == BusNode::Controller
        });
        match heard.last().map(|h| &h.msg) {
            Some(Message::Heartbeat(hb)) => *hb,
            _ => panic!("no heartbeat from the controller node within 10 s"),
        }
    }

    /// Config, the node rows `rows` (each answered Ok), the RP feedback set-point, the echo of
    /// the session's token, Run.
    fn configure_and_run(&mut self, rows: &[(&str, f32)]) {
        if self.node_heartbeat().state == NodeState::Fault {
            self.send(Message::Mode(ModeCommand {
                request: ModeRequest::ClearFault,
            }));
        }
        self.send(Message::Mode(ModeCommand {
            request: ModeRequest::Config,
        }));
        for &(name, value) in rows {
            let id = NodeConfig::field_named(name).unwrap().id;
            self.send(Message::ParamSet(ParamSet {
                param_id: id,
                value,
            }));
            let heard = self.listen(
                Duration::from_secs(5),
                |h| matches!(&h.msg, Message::ParamAck(a) if a.param_id == id),
            );
            match heard.last().map(|h| &h.msg) {
                Some(Message::ParamAck(a)) => assert_eq!(a.result, ParamResult::Ok, "{name}"),
                _ => panic!("no ParamAck for {name}"),
            }
        }
        let cfg = RpGuideConfig::new(Scenario::Feedback);
        self.send(session_setpoint(&cfg));
        // the heartbeat thread echoes the session's token: Run after two echoes following
        // Config (the first may answer a heartbeat sent before it, with the old token)
        for _ in 0..2 {
            *self.last_beat.lock().unwrap() = None;
            let t = Instant::now();
            while self.last_beat.lock().unwrap().is_none() {
                assert!(t.elapsed() < Duration::from_secs(5), "no token echoed");
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        self.send(Message::Mode(ModeCommand {
            request: ModeRequest::Run,
        }));
    }

    /// The RP plant device of the feedback scenario, run `ticks` periods in lockstep (so the
    /// node is in Run and its control loop closed over the bus).
    fn plant(&mut self, ticks: usize) -> PlantDevice<RpPlant> {
        let cfg = RpGuideConfig::new(Scenario::Feedback);
        let bus = host_sim::hil::open(&iface()).expect("plant socket");
        let mut dev = PlantDevice::new(
            bus,
            self.topology,
            RpPlant::new(&cfg).unwrap(),
            &rp_guide::COLUMNS,
        );
        dev.run(Mode::Lockstep, ticks, Duration::from_secs(20))
            .expect("the node closes the loop over the bus");
        dev
    }
}

impl Drop for SafetyRig {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn session_setpoint(cfg: &RpGuideConfig) -> Message {
    <RpGuideConfig as session::HilScenario>::setpoint(cfg)
}

fn torques(heard: &[Heard]) -> Vec<(Instant, TorqueCommand)> {
    heard
        .iter()
        .filter_map(|h| match (&h.from, &h.msg) {
            (BusNode::Controller, Message::Torque(t)) => Some((h.at, *t)),
            _ => None,
        })
        .collect()
}

/// The first heartbeat heard in `state` with `fault`, if any.
fn fault_heartbeat(heard: &[Heard], fault: FaultCode) -> Option<Instant> {
    heard.iter().find_map(|h| match &h.msg {
        Message::Heartbeat(hb) if hb.state == NodeState::Fault && hb.fault == fault => Some(h.at),
        _ => None,
    })
}

/// The saturated-sensor and host-silent cases of docs/safety.md on the bus, decoded from the
/// wire with the protocol's table:
/// - the plant's force sensor reports `Saturated` (lambda_meas = 0, the ADS1220 case of issue
///   14): the node latches `ForceRange` in the tick that receives it (no torque answers a
///   later sample) and sends zeros with a fresh seq (the last torque's + 1);
/// - the host falls silent (its heartbeats stop) with `host_timeout_s` = 0.5 s and the damped
///   fallback: `HostTimeout` no earlier than 0.5 s after the last host heartbeat, zeros with a
///   fresh seq, then tau_i = -damping qdot_i of each joint sample on the wire (seq the
///   sample's).
#[test]
fn saturated_sensor_and_silent_host_fault_over_vcan_with_zero_torque_and_a_fresh_seq() {
    let mut rig = SafetyRig::start();
    // lockstep on an emulated host: the watchdog guards a dead plant only (as `host-sim hil`)
    rig.configure_and_run(&[("watchdog_periods", 1000.0), ("host_timeout_s", 2.0)]);
    let mut dev = rig.plant(200);
    let period = RpGuideConfig::new(Scenario::Feedback).t_c();

    // 1. the saturated force sensor
    rig.drain();
    dev.set_force_status(ForceStatus::Saturated);
    let cause = Instant::now();
    dev.publish().unwrap();
    let heard = rig.listen(
        Duration::from_secs(2),
        |h| matches!(&h.msg, Message::Heartbeat(hb) if hb.state == NodeState::Fault),
    );
    let at_fault = fault_heartbeat(&heard, FaultCode::ForceRange)
        .unwrap_or_else(|| panic!("no ForceRange heartbeat within 2 s"));
    let sent = torques(&heard);
    // the sample the sensor saturated in is seq 200 mod 16 = 8; the last answered one 7
    let zero = sent
        .iter()
        .position(|(_, t)| t.tau == [0.0; 3])
        .expect("a zero torque after the saturated sample");
    assert!(
        zero <= 1 && sent[..zero].iter().all(|(_, t)| t.seq == 8),
        "torques after the saturated sample before the zeros: {:?}",
        sent.iter().map(|(_, t)| t).collect::<Vec<_>>()
    );
    let before = if zero == 0 { 7 } else { 8 };
    assert_eq!(
        sent[zero].1.seq,
        (before + 1) % 16,
        "the zeros' seq is fresh"
    );
    assert_eq!(sent.len(), zero + 1, "no torque after the zeros");
    let t_zero = sent[zero].0 - cause;
    println!(
        "saturated sensor: ForceRange, zeros (seq {}) {:.2} ms after the sample was sent \
         ({:.1} periods), fault heartbeat at {:.1} ms",
        sent[zero].1.seq,
        t_zero.as_secs_f64() * 1e3,
        t_zero.as_secs_f64() / period,
        (at_fault - cause).as_secs_f64() * 1e3
    );
    drop(dev);

    // 2. the silent host, the damped fallback
    let damp_code = NodeConfig::field_named("host_timeout_action")
        .unwrap()
        .choice_code("damp")
        .unwrap();
    let damping = 2.0;
    rig.configure_and_run(&[
        ("host_timeout_s", 0.5),
        ("host_timeout_action", damp_code),
        ("damping", damping),
    ]);
    let mut dev = rig.plant(100);
    rig.drain();
    rig.beating.store(false, Ordering::Relaxed);
    let silent_from = Instant::now();
    let last_beat = rig.last_beat.lock().unwrap().expect("a host heartbeat");
    // the plant goes on (lockstep, without giving up on a missing answer) while the host is
    // silent; the host socket hears the traffic
    let mut heard = Vec::new();
    while silent_from.elapsed() < Duration::from_secs(3) {
        dev.publish().unwrap();
        let deadline = Instant::now() + Duration::from_millis(50);
        let tau = dev.wait_torque(deadline).unwrap().unwrap_or([0.0; 3]);
        dev.advance(&tau).unwrap();
        while let Ok(Some(r)) = rig.host.try_receive() {
            if let Ok((from, msg)) = rig.topology.decode(&r.frame) {
                heard.push(Heard {
                    at: Instant::now(),
                    from,
                    msg,
                });
            }
        }
        let damped = torques(&heard)
            .iter()
            .skip_while(|(_, t)| t.tau != [0.0; 3])
            .count();
        if fault_heartbeat(&heard, FaultCode::HostTimeout).is_some() && damped > 20 {
            break;
        }
    }
    let at_fault = fault_heartbeat(&heard, FaultCode::HostTimeout)
        .expect("no HostTimeout heartbeat within 3 s of the host's silence");
    let sent = torques(&heard);
    let zero = sent
        .iter()
        .position(|(_, t)| t.tau == [0.0; 3])
        .expect("zeros at the host timeout");
    let (t_zero, z) = sent[zero];
    if zero > 0 {
        assert_eq!(
            z.seq,
            (sent[zero - 1].1.seq + 1) % 16,
            "the zeros' seq is fresh"
        );
    }
    let timeout = t_zero - last_beat;
    println!(
        "silent host: HostTimeout, zeros (seq {}) {:.1} ms after the last host heartbeat \
         (host_timeout_s 500 ms), fault heartbeat at {:.1} ms",
        z.seq,
        timeout.as_secs_f64() * 1e3,
        (at_fault - last_beat).as_secs_f64() * 1e3
    );
    assert!(
        timeout >= Duration::from_millis(500),
        "HostTimeout before host_timeout_s: {timeout:?}"
    );
    // the documented bound is "to the period"; the emulated VM's scheduling adds the rest
    assert!(
        timeout <= Duration::from_millis(600),
        "HostTimeout late: {timeout:?}"
    );
    // the damped hold: each later torque is -damping qdot of the joint sample with its seq
    let mut checked = 0;
    for (at, t) in &sent[zero + 1..] {
        let qdot: Vec<f32> = (0..2)
            .map(|i| {
                heard
                    .iter()
                    .rev()
                    .filter(|h| h.at <= *at && h.from == BusNode::Joint(i))
                    .find_map(|h| match &h.msg {
                        Message::JointState(js) if js.seq == t.seq => Some(js.qdot),
                        _ => None,
                    })
                    .expect("the joint sample a damped torque answers")
            })
            .collect();
        for (tau, qd) in t.tau.iter().zip(&qdot) {
            let want = -damping * qd;
            assert!(
                (tau - want).abs() <= 1.5e-3,
                "damped torque {tau} vs -damping qdot = {want}"
            );
        }
        checked += 1;
    }
    assert!(checked >= 10, "{checked} damped torques");
    println!("silent host: {checked} damped torques = -{damping} qdot of their samples");
    rig.send(Message::Mode(ModeCommand {
        request: ModeRequest::ClearFault,
    }));
}

/// The deaf-node case of issue 14 (docs/safety.md, "Floods"): `cangen` floods the bus at the
/// highest rate it reaches (no gap, random ids, lengths and data: classic frames, then CAN FD
/// with the bit-rate switch), twice; after each the controller node answers a `ParamGet`
/// within 100 ms, and every flood frame was either read by the node or reported lost
/// (hal-socketcan's receive overrun, `NodeStats::rx_overruns` counts the reports).
#[test]
fn after_cangen_floods_the_node_answers_a_param_get_within_100_ms() {
    let mut rig = SafetyRig::start();
    rig.node_heartbeat();
    let frames: u32 = 20_000;
    let id = NodeConfig::field_named("watchdog_periods").unwrap().id;
    let mut flooded = 0;
    for (round, fd) in [(1, &[][..]), (2, &["-f", "-b"][..])] {
        let t = Instant::now();
        let st = Command::new("cangen")
            .arg(iface())
            .args(["-g", "0", "-p", "10", "-I", "r", "-L", "r", "-D", "r"])
            .args(["-n", &frames.to_string()])
            .args(fd)
            .status()
            .expect("cangen (can-utils) must be installed: scripts/setup");
        assert!(st.success(), "cangen: {st}");
        let flood_s = t.elapsed().as_secs_f64();
        flooded += frames;
        // the host socket heard the flood too: forget it, then ask
        rig.drain();
        let asked = Instant::now();
        rig.send(Message::ParamGet(firmware::protocol::ParamGet {
            param_id: id,
        }));
        let heard = rig.listen(
            Duration::from_secs(2),
            |h| matches!(&h.msg, Message::ParamAck(a) if a.param_id == id),
        );
        let answer = heard
            .last()
            .filter(|h| matches!(&h.msg, Message::ParamAck(a) if a.param_id == id))
            .map(|h| h.at - asked)
            .expect("no ParamAck within 2 s after the flood: the node is deaf");
        std::thread::sleep(Duration::from_millis(60));
        let o = rig.observed.lock().unwrap().expect("node counters");
        println!(
            "flood {round}{}: {frames} frames in {flood_s:.2} s ({:.0} frames/s); ParamGet \
             answered in {:.2} ms; node: {} frames read, {} refused, {} overrun reports, {} \
             bus errors, state {:?}",
            if fd.is_empty() {
                " (classic)"
            } else {
                " (CAN FD)"
            },
            f64::from(frames) / flood_s,
            answer.as_secs_f64() * 1e3,
            o.stats.rx_frames,
            o.stats.errors.total(),
            o.stats.rx_overruns,
            o.stats.rx_bus_errors,
            o.state
        );
        assert!(
            answer <= Duration::from_millis(100),
            "ParamGet answered {answer:?} after the flood"
        );
        // every flood frame read, or its loss reported
        assert!(
            o.stats.rx_frames >= flooded || o.stats.rx_overruns > 0,
            "{} frames read of {flooded}, no overrun reported",
            o.stats.rx_frames
        );
    }
}

// ---- the payload link (seed Ex. 2) over the bus: identify on the node, then apply ----

/// The payload link on the node over vcan (issue 15 items 2 and 4): the node is switched to
/// it with its `robot` row, configured with the in-process run's rows, sent into `Identify`
/// (its exciting trajectory, causal qdd, f32 RLS every tick) and, after `identify_s`, `Apply`
/// (the identified payload into its rows and feedforward), against the independent f64 link
/// plant with the in-process run's noise sequence. The identified payload from the wire (the
/// last `LinkIdent`, and the rows m_p, I_p read back) matches the in-process run's within
/// 0.1 %; cantools decodes the traffic with docs/robot-link.dbc: every message kind, the
/// torques the plant applied, the `LinkIdent` estimates, and the heartbeat's `ident_state`
/// going from Identifying to Converged.
#[test]
fn link_identify_then_apply_over_vcan_matches_in_process_and_cantools_decodes_it() {
    use host_sim::hil::link::LinkHil;
    use host_sim::ident::node_run::{self, NodeRunSetup};
    // 4 s of the 20 s default (CI time): converged at a 3 % standard error (the row
    // se_rel_max; I_p's is ~1.9 % at 4 s, the default 1 % needs ~15 s here); the 10-seed
    // accuracy of the defaults is host-sim/tests/link_node_ident.rs'
    let mut setup = NodeRunSetup {
        identify_s: 4.0,
        apply_s: 0.5,
        ..NodeRunSetup::default()
    };
    setup.control.set_named("se_rel_max", 0.03).unwrap();
    let local = node_run::run(&setup).expect("in-process run");
    let local = local.summary(&setup);
    let cfg = LinkHil::new(setup).expect("the link's HIL run");
    let dir = scratch("link");
    let hil = with_candump(&dir, || session::run(&cfg, &lockstep()));
    let hil = hil.expect("link HIL run over vcan");
    println!("link in-process: {}", local.to_json());
    println!("link HIL:        {}", hil.summary.to_json());
    assert_eq!(get(&hil.summary, "node_steps"), get(&hil.summary, "ticks"));
    assert_eq!(get(&hil.summary, "node_refused_frames"), 0.0);
    for k in ["theta_1", "theta_2", "m_p_in_force", "I_p_in_force"] {
        within_0_1_percent(k, get(&local, k), get(&hil.summary, k), 0.0);
    }
    // both converged and applied: the payload in force is the estimate, on the wire too
    for s in [&local, &hil.summary] {
        assert_eq!(s.get_text("state"), Some("Converged"), "{}", s.to_json());
        assert_eq!(get(s, "m_p_in_force"), get(s, "theta_1"));
        assert_eq!(get(s, "I_p_in_force"), get(s, "theta_2"));
        // within the issue's accuracy of the plant's truth
        assert!(get(s, "rel_err_1").abs() < 0.01 && get(s, "rel_err_2").abs() < 0.03);
    }

    let (decoded, names) = cantools_decode(&dir, "docs/robot-link.dbc");
    for want in [
        "Heartbeat",
        "ModeCommand",
        "LinkCommand",
        "ParamSet",
        "ParamAck",
        "TorqueCommand",
        "LinkIdent",
        "JointState_1",
    ] {
        assert!(names.contains(want), "{want} missing: {names:?}");
    }
    torques_match(
        &decoded,
        hil.table.as_ref().expect("rows kept"),
        &[("tau", "tau_1")],
    );
    // the last LinkIdent cantools decodes is the one the host kept
    let last = decoded
        .iter()
        .rev()
        .find(|d| d["name"] == "LinkIdent")
        .expect("a LinkIdent");
    for (sig, key) in [("theta_1", "theta_1"), ("theta_2", "theta_2")] {
        let w = last["signals"][sig].as_f64().unwrap();
        let h = get(&hil.summary, key);
        assert!(
            (w - h).abs() <= 1e-6 * h.abs(),
            "cantools {sig} {w} vs the host's {h}"
        );
    }
    assert_eq!(last["labels"]["state"], "Converged");
    assert_eq!(last["signals"]["applied"].as_f64(), Some(1.0), "{last}");
    // the heartbeat's identification state: Identifying, then Converged (none after Converged
    // says otherwise while the run lasts)
    let states: Vec<String> = decoded
        .iter()
        .filter(|d| d["name"] == "Heartbeat" && d["labels"]["state"] == "Run")
        .map(|d| {
            d["labels"]["ident_state"]
                .as_str()
                .unwrap_or("?")
                .to_string()
        })
        .collect();
    let first_converged = states
        .iter()
        .position(|s| s == "Converged")
        .unwrap_or_else(|| panic!("no heartbeat with ident_state Converged: {states:?}"));
    assert!(
        states[..first_converged].iter().any(|s| s == "Identifying"),
        "{states:?}"
    );
    assert!(
        states[first_converged..].iter().all(|s| s == "Converged"),
        "{states:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The RRP arm's rho_g (seed (4)) identified on the node from static poses it captures
/// itself (`RrpPoseCommand` Goto / Capture / Apply, answered by `RrpPoseReport`): the node's
/// model m2, m3 off by 20 %, four poses, then the hold with the identified rho_g. The rho_g
/// rows read back over the bus match the in-process run of the same schedule within 0.1 %
/// and the plant's truth within 0.5 %; the hold's drift shrinks; the last report carries the
/// estimate. (cantools decodes the two messages in tests/tests/protocol_cantools.rs: no
/// candump of this run, to keep the VM's time.)
#[test]
fn rrp_rho_g_identified_on_the_node_over_vcan_matches_in_process_and_the_plant() {
    use host_sim::hil::rrp_pose::{max_rel_difference, RrpPoseHil};
    let run = RrpPoseHil::default();
    let local = run.in_process().expect("in-process run");
    let t0 = Instant::now();
    let hil = session::run(&run, &lockstep()).expect("RRP rho_g HIL run over vcan");
    println!("rrp rho_g in-process: {}", local.to_json());
    println!(
        "rrp rho_g HIL ({:.1} s): {}",
        t0.elapsed().as_secs_f64(),
        hil.summary.to_json()
    );
    assert_eq!(get(&hil.summary, "node_steps"), get(&hil.summary, "ticks"));
    assert_eq!(get(&hil.summary, "node_refused_frames"), 0.0);
    let diff = max_rel_difference(&local, &hil.summary, "rho_g_hat");
    assert!(diff <= 1e-3, "rho_g_hat HIL vs in-process: {diff:.3e}");
    for s in [&local, &hil.summary] {
        assert_eq!(get(s, "applied"), 1.0, "{}", s.to_json());
        assert_eq!((get(s, "poses"), get(s, "rank")), (4.0, 3.0));
        assert!(get(s, "max_rel_rho_error") < 5e-3, "{}", s.to_json());
        let before = s.get_vector("drift_model_q").unwrap();
        let after = s.get_vector("drift_identified_q").unwrap();
        let worst = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        assert!(
            worst(after) < 0.1 * worst(before),
            "drift {after:?} after vs {before:?} before"
        );
    }
    // the last report (the answer to the final Goto) carries the estimate, as the rows
    let report = hil.summary.get_vector("rho_g_report").unwrap();
    let hat = hil.summary.get_vector("rho_g_hat").unwrap();
    for (i, (w, v)) in report.iter().zip(hat).enumerate() {
        // the report's quantum 1e-5
        assert!(
            (w - v).abs() <= 1e-5,
            "report rho_g_{} {w} vs row {v}",
            i + 1
        );
    }
}
