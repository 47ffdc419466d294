//! A whole session of the controller node, recorded as a candump log and decoded by cantools
//! with docs/robot.dbc (an independent decoder): configuration (good and refused parameter
//! writes: an unknown id, NaN, |value| > 1e6), a read, the set-point, Run with joint samples
//! and force readings, a 29-bit frame that only looks like a joint state, Stop. Every signal
//! of every frame cantools decodes is checked against what its sender meant: for the host's
//! and the devices' frames the message the test sent, for the node's frames what the node
//! reported it sent (the torque of its tick report, the telemetry its robot computed, its
//! state, fault and counters in the heartbeat, the ParamAck the request calls for). FAILS,
//! never skips, without python3 and cantools (scripts/setup).
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::Command;

use firmware::control::hybrid::HybridConfig;
use firmware::model::rp::RpParams;
use firmware::node::{ControllerNode, ManualClock, MemBus, NodeConfig, Robot, RpRobot};
use firmware::protocol::embedded_can::{ExtendedId, Frame, Id, StandardId};
use firmware::protocol::spec::Encoding;
use firmware::protocol::{
    CanFrame, ForceReading, ForceStatus, JointState, Message, ModeCommand, ModeRequest, Node,
    NodeState, ParamGet, ParamResult, ParamSet, Setpoint, Topology, MESSAGES, PROTOCOL_VERSION,
};
use serde_json::Value;

type TestNode<'c> = ControllerNode<MemBus<256>, &'c ManualClock, RpRobot>;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// (signal, value) pairs a sender meant.
type Signals = Vec<(&'static str, f64)>;
/// (signal, value-table name) pairs a frame must decode to.
type Labels = Vec<(&'static str, &'static str)>;

/// One frame of the log and what its sender meant by it: (signal, value) pairs, and the
/// value-table labels (signal, name) it must decode to.
struct Entry {
    /// `None`: the frame is no message of the DBC (cantools must refuse it).
    meant: Option<Vec<(&'static str, f64)>>,
    labels: Vec<(&'static str, &'static str)>,
}

/// The candump `-L` line of a frame (CAN FD: `##` and the flags digit, 1 = bit-rate switch).
fn candump_line(t_us: u64, f: &CanFrame) -> String {
    let id = match f.id() {
        Id::Standard(s) => format!("{:03X}", s.as_raw()),
        Id::Extended(e) => format!("{:08X}", e.as_raw()),
    };
    let data: String = f.data().iter().map(|b| format!("{b:02X}")).collect();
    format!(
        "({}.{:06}) vcan0 {id}##1{data}\n",
        t_us / 1_000_000,
        t_us % 1_000_000
    )
}

/// candump `-L` lines -> the JSON lines of tests/python/cantools_decode.py (an 8-digit id is
/// a 29-bit one).
fn candump_to_json(log: &str) -> String {
    let mut out = String::new();
    for line in log.lines() {
        let frame = line.split_whitespace().nth(2).expect("candump frame field");
        let (id, data) = frame.split_once("##").expect("a CAN FD frame");
        let extended = id.len() == 8;
        let id = u32::from_str_radix(id, 16).unwrap();
        let data = &data[1..];
        writeln!(
            out,
            "{{\"id\": {id}, \"data\": \"{data}\", \"extended\": {extended}}}"
        )
        .unwrap();
    }
    out
}

fn f<T: Into<f64>>(x: T) -> f64 {
    x.into()
}

/// The signals a host or device message means (written from the message's fields).
fn meant_of(msg: &Message) -> (Signals, Labels) {
    match msg {
        Message::Mode(m) => (
            vec![
                ("version", f(PROTOCOL_VERSION)),
                ("request", f(m.request.code())),
            ],
            vec![("request", name_of(ModeRequest::CHOICES, m.request.code()))],
        ),
        Message::Setpoint(s) => (vec![("u_d", f(s.u_d)), ("lambda_d", f(s.lambda_d))], vec![]),
        Message::ParamSet(p) => (
            vec![("param_id", f(p.param_id)), ("value", f(p.value))],
            vec![],
        ),
        Message::ParamGet(p) => (vec![("param_id", f(p.param_id))], vec![]),
        Message::HostHeartbeat(h) => (
            vec![
                ("version", f(PROTOCOL_VERSION)),
                ("arm_token", f(h.arm_token)),
            ],
            vec![],
        ),
        Message::JointState(j) => (
            vec![("q", f(j.q)), ("qdot", f(j.qdot)), ("seq", f(j.seq))],
            vec![],
        ),
        Message::Force(r) => (
            vec![
                ("lambda_meas", f(r.lambda_meas)),
                ("status", f(r.status.code())),
                ("seq", f(r.seq)),
            ],
            vec![("status", name_of(ForceStatus::CHOICES, r.status.code()))],
        ),
        other => panic!("the test does not send {other:?}"),
    }
}

/// The `warnings` byte of a heartbeat frame, by the protocol crate's decoder.
fn warnings_of(fr: &CanFrame) -> u8 {
    match Topology::DEFAULT.decode(fr) {
        Ok((_, Message::Heartbeat(h))) => h.warnings,
        other => panic!("not a heartbeat: {other:?}"),
    }
}

fn name_of(choices: &'static [(u8, &'static str)], code: u8) -> &'static str {
    choices
        .iter()
        .find(|(c, _)| *c == code)
        .map(|(_, n)| *n)
        .unwrap()
}

/// The session: the node on an in-memory bus, every frame in and out logged in order.
struct Session<'c> {
    node: TestNode<'c>,
    clock: &'c ManualClock,
    log: String,
    entries: Vec<Entry>,
    heartbeats: u8,
    /// The `ParamAck`s the requests of the current tick call for: (id, value, result).
    acks_due: Vec<(u16, f32, ParamResult)>,
}

impl Session<'_> {
    fn host(&mut self, msg: Message) {
        let fr: CanFrame = Topology::DEFAULT.encode(Node::Controller, &msg).unwrap();
        self.inbound(fr, msg);
    }

    fn device(&mut self, from: Node, msg: Message) {
        let fr: CanFrame = Topology::DEFAULT.encode(from, &msg).unwrap();
        self.inbound(fr, msg);
    }

    fn inbound(&mut self, fr: CanFrame, msg: Message) {
        let (meant, labels) = meant_of(&msg);
        self.raw(fr, Some(meant), labels);
    }

    fn raw(
        &mut self,
        fr: CanFrame,
        meant: Option<Vec<(&'static str, f64)>>,
        labels: Vec<(&'static str, &'static str)>,
    ) {
        self.log.push_str(&candump_line(
            firmware::node::Clock::now_us(self.clock),
            &fr,
        ));
        assert!(self.node.bus_mut().inject(fr));
        self.entries.push(Entry { meant, labels });
    }

    /// Advances the clock by `dt_us`, ticks, and logs what the node sent with what it meant.
    fn tick(&mut self, dt_us: u64) {
        self.clock.advance(dt_us);
        let report = self.node.tick();
        let mut acks = std::mem::take(&mut self.acks_due).into_iter();
        while let Some(fr) = self.node.bus_mut().pop_sent() {
            self.log.push_str(&candump_line(
                firmware::node::Clock::now_us(self.clock),
                &fr,
            ));
            let Id::Standard(id) = fr.id() else {
                panic!("the node sent a 29-bit id")
            };
            let cmd = (id.as_raw() & 0x1F) as u8;
            let spec = MESSAGES.iter().find(|m| m.cmd == cmd).unwrap();
            let (meant, labels) = match spec.name {
                "Heartbeat" => {
                    let e = self.node.stats().errors.counters();
                    let (state, fault) = (self.node.state(), self.node.fault());
                    let ident = self.node.robot().ident_state();
                    let seq = self.heartbeats;
                    self.heartbeats = self.heartbeats.wrapping_add(1);
                    (
                        vec![
                            ("version", f(PROTOCOL_VERSION)),
                            ("state", f(state.code())),
                            ("fault", f(fault.code())),
                            ("err_length", f(e.length)),
                            ("err_unknown_id", f(e.unknown_id)),
                            ("err_version", f(e.version)),
                            ("err_value", f(e.value)),
                            ("seq", f(seq)),
                            ("arm_token", f(self.node.arm_token())),
                            // the warning bits as the node's own decoder reads its frame
                            // (they cover the time since the last heartbeat: no getter)
                            ("warnings", f(warnings_of(&fr))),
                            // the robot's identification state (the RP arm's: Idle)
                            ("ident_state", f(ident.code())),
                        ],
                        vec![
                            ("state", name_of(NodeState::CHOICES, state.code())),
                            (
                                "ident_state",
                                name_of(firmware::protocol::LinkIdentState::CHOICES, ident.code()),
                            ),
                            (
                                "fault",
                                name_of(firmware::protocol::FaultCode::CHOICES, fault.code()),
                            ),
                        ],
                    )
                }
                "ParamAck" => {
                    let (id, value, result) = acks.next().expect("an unrequested ParamAck");
                    (
                        vec![
                            ("param_id", f(id)),
                            ("value", f(value)),
                            ("result", f(result.code())),
                        ],
                        vec![("result", name_of(ParamResult::CHOICES, result.code()))],
                    )
                }
                "TorqueCommand" => {
                    let tau = report
                        .torque
                        .expect("a torque frame without a reported torque");
                    // the seq: the sample's (the zero torque after Stop: the next one)
                    let seq = f64::from(fr.data()[0] & 0x0F);
                    (
                        vec![
                            ("tau_1", f(tau[0])),
                            ("tau_2", f(tau[1])),
                            ("tau_3", f(tau[2])),
                            ("seq", seq),
                        ],
                        vec![],
                    )
                }
                "Telemetry" => {
                    let t = self.node.robot().telemetry().expect("RP telemetry").0;
                    (
                        vec![
                            ("u", f(t[0])),
                            ("e_u", f(t[1])),
                            ("lambda", f(t[2])),
                            ("e_lambda", f(t[3])),
                            ("saturated", 0.0),
                        ],
                        vec![],
                    )
                }
                other => panic!("the node sent {other}"),
            };
            self.entries.push(Entry {
                meant: Some(meant),
                labels,
            });
        }
        assert!(acks.next().is_none(), "a ParamAck the node did not send");
    }
}

/// A point on the guide x + y = L (L = 1 m) at angle q1, at rest.
fn on_guide(q1: f32) -> [f32; 2] {
    [q1, 1.0 / (q1.sin() + q1.cos())]
}

#[test]
fn cantools_decodes_a_recorded_session_as_every_sender_meant_it() {
    let clock = ManualClock::new(0);
    let robot = RpRobot::new(RpParams::default(), HybridConfig::default()).unwrap();
    let node = ControllerNode::new(
        MemBus::new(),
        &clock,
        robot,
        Topology::DEFAULT,
        NodeConfig::default(),
    );
    let mut s = Session {
        node,
        clock: &clock,
        log: String::new(),
        entries: Vec::new(),
        heartbeats: 0,
        acks_due: Vec::new(),
    };
    let id = |name: &str| {
        firmware::config::all_fields()
            .find(|(_, f)| f.name == name)
            .unwrap()
            .1
            .id
    };
    s.tick(1000);
    s.host(Message::Mode(ModeCommand {
        request: ModeRequest::Config,
    }));
    s.tick(1000);
    // parameter writes: good, unknown id, then the two values the decoder refuses (raw)
    s.host(Message::ParamSet(ParamSet {
        param_id: id("k_u"),
        value: 12.0,
    }));
    s.host(Message::ParamSet(ParamSet {
        param_id: 0x0777,
        value: 1.0,
    }));
    s.host(Message::ParamSet(ParamSet {
        param_id: id("telemetry_divider"),
        value: 5.0,
    }));
    s.acks_due = vec![
        (id("k_u"), 12.0, ParamResult::Ok),
        (0x0777, 0.0, ParamResult::UnknownParam),
        (id("telemetry_divider"), 5.0, ParamResult::Ok),
    ];
    s.tick(1000);
    for (bits, result) in [
        (f32::NAN.to_bits(), ParamResult::NotFinite),
        (2.0e6_f32.to_bits(), ParamResult::BeyondWire),
    ] {
        let mut d = [0u8; 6];
        d[..2].copy_from_slice(&id("k_lambda").to_le_bytes());
        d[2..].copy_from_slice(&bits.to_le_bytes());
        let fr = CanFrame::new(StandardId::new(1 << 5 | 0x07).unwrap(), &d).unwrap();
        // cantools reads the value as the f32 it is (NaN, 2e6): checked below apart
        s.raw(fr, Some(vec![("param_id", f(id("k_lambda")))]), vec![]);
        s.acks_due.push((id("k_lambda"), 0.0, result));
        s.tick(1000);
    }
    s.host(Message::ParamGet(ParamGet {
        param_id: id("T_c"),
    }));
    s.acks_due = vec![(id("T_c"), 1.0e-3, ParamResult::Ok)];
    s.tick(1000);
    s.host(Message::Setpoint(Setpoint {
        u_d: 0.1,
        lambda_d: 5.0,
    }));
    // the host heartbeat that echoes the session's arm token: Run needs it
    let arm_token = s.node.arm_token();
    s.host(Message::HostHeartbeat(firmware::protocol::HostHeartbeat {
        arm_token,
    }));
    s.host(Message::Mode(ModeCommand {
        request: ModeRequest::Run,
    }));
    s.tick(1000);
    // Run: 150 samples at rest on the guide, the force sensor reading 4 N
    for k in 0..150u32 {
        let q = on_guide(0.7 + 1e-4 * k as f32);
        let seq = (k & 15) as u8;
        for j in 0..2u8 {
            s.device(
                Node::Joint(j),
                Message::JointState(JointState {
                    q: q[usize::from(j)],
                    qdot: 0.0,
                    seq,
                }),
            );
        }
        s.device(
            Node::ForceSensor,
            Message::Force(ForceReading {
                lambda_meas: 4.0,
                status: ForceStatus::Ok,
                seq,
            }),
        );
        if k == 75 {
            // a 29-bit id with JointState_1's number: refused by the node, no DBC message
            let ext = CanFrame::new(ExtendedId::new(0x110).unwrap(), &[0u8; 7]).unwrap();
            s.raw(ext, None, vec![]);
        }
        s.tick(1000);
    }
    assert_eq!(s.node.state(), NodeState::Run);
    s.host(Message::Mode(ModeCommand {
        request: ModeRequest::Stop,
    }));
    s.tick(1000);
    s.tick(100_000);
    assert_eq!(s.node.state(), NodeState::Stopped);

    // cantools on the recorded log
    let dir = std::env::temp_dir().join(format!("session-cantools-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("candump.log");
    std::fs::write(&log, &s.log).unwrap();
    let frames = dir.join("frames.jsonl");
    std::fs::write(&frames, candump_to_json(&s.log)).unwrap();
    let out = Command::new("python3")
        .arg(repo().join("tests/python/cantools_decode.py"))
        .arg(repo().join("docs/robot.dbc"))
        .arg(&frames)
        .output()
        .unwrap_or_else(|e| panic!("cannot run python3 ({e}): run scripts/setup"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() != Some(3),
        "cantools is missing: run scripts/setup. {stderr}"
    );
    assert!(out.status.success(), "cantools_decode.py: {stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let decoded = v["decoded"].as_array().unwrap();
    assert_eq!(decoded.len(), s.entries.len());
    let mut by_name = std::collections::BTreeMap::<String, usize>::new();
    for (k, (e, got)) in s.entries.iter().zip(decoded).enumerate() {
        let Some(meant) = &e.meant else {
            assert!(got["refused"].is_string(), "frame {k}: {got}");
            continue;
        };
        let name = got["name"]
            .as_str()
            .unwrap_or_else(|| panic!("frame {k} refused: {got}"));
        *by_name.entry(name.to_owned()).or_default() += 1;
        let cmd = MESSAGES.iter().find(|m| name.starts_with(m.name)).unwrap();
        let signals = got["signals"].as_object().unwrap();
        if !(cmd.name == "ParamSet" && meant.len() == 1) {
            assert_eq!(signals.len(), meant.len(), "frame {k} {name}: {got}");
        }
        for (sig, want) in meant {
            let spec = cmd.signals.iter().find(|x| x.name == *sig).unwrap();
            let theirs = signals[*sig].as_f64().unwrap();
            let tol = match spec.encoding {
                Encoding::F32 { .. } => 0.0,
                Encoding::Int { scale, .. } => {
                    0.5 * f64::from(scale) + 2.0 * f64::from(f32::EPSILON) * want.abs() + 1e-12
                }
            };
            let ok = match spec.encoding {
                Encoding::F32 { .. } => theirs as f32 == *want as f32,
                Encoding::Int { .. } => (theirs - want).abs() <= tol,
            };
            assert!(
                ok,
                "frame {k} {name}.{sig}: meant {want}, cantools {theirs}"
            );
        }
        for (sig, label) in &e.labels {
            assert_eq!(got["labels"][*sig], *label, "frame {k} {name}.{sig}");
        }
    }
    // every message of the table but those this RP session does not send (gains, lambda
    // source, the store requests and the RRP arm's and the link's messages have their own tests)
    let elsewhere = [
        "Gains",
        "LambdaSourceSelect",
        "ConfigSave",
        "ConfigErase",
        "RrpMotion",
        "RrpProgress",
        "LinkCommand",
        "LinkIdent",
        "RrpPoseCommand",
        "RrpPoseReport",
    ];
    for spec in MESSAGES.iter().filter(|m| !elsewhere.contains(&m.name)) {
        let want: Vec<String> = if spec.name == "JointState" {
            vec!["JointState_1".into(), "JointState_2".into()]
        } else {
            vec![spec.name.into()]
        };
        for w in want {
            assert!(by_name.contains_key(&w), "{w} missing: {by_name:?}");
        }
    }
    // 150 control steps and the zero torque after Stop
    assert_eq!(by_name["TorqueCommand"], 151, "{by_name:?}");
    println!(
        "cantools agreed on {} frames of the session: {by_name:?}",
        s.entries.len()
    );
}
