//! 10^5 random frames at the node (random ids, lengths, payloads, NaN and infinite floats,
//! wrong versions, interleaved with valid traffic that keeps it running, with silent gaps and a
//! robot that now and then returns a NaN torque), one frame per tick, and after every tick the
//! state machine's rules checked against the test's own model:
//! - a mode request moves the state as the documented diagram says (or is refused, counted);
//! - no parameter changes outside Config;
//! - no torque outside Run but the one zero torque on leaving it (with a fresh seq), none
//!   beyond min(robot limit, wire limit) (the limits are lowered so the law hits them);
//! - in Run, no control step for the watchdog time trips it, never earlier;
//! - a set-point only if one was received since the last entry into Config, Stopped or Fault
//!   (none in Fault: Run cannot re-arm on an old one); a NaN torque is a NonFinite fault;
//! - Run needs a HostHeartbeat echoing the session's arm token (received since the last entry
//!   into Config, Stopped or Fault, within the host timeout); in Run the host timeout trips
//!   exactly when no valid HostHeartbeat came for its time (some runs keep the host silent);
//! - a frame only a controller sends (heartbeat, torque, telemetry, parameter answer) under the
//!   controller's id is a SecondController fault (outside Fault);
//! - at the end the counters equal the test's own counts exactly (frames by kind from the
//!   protocol's decode and the node's receive rules, steps, trips by kind, refused requests,
//!   stale tokens, foreign frames).
mod node_support;

use firmware::config::{id_of, Described, Field};
use firmware::control::hybrid::HybridConfig;
use firmware::model::rp::RpParams;
use firmware::node::{
    ControllerNode, ManualClock, MemBus, NodeConfig, ParamWrites, Robot, RobotInput, RobotOutput,
    RpRobot,
};
use firmware::protocol::embedded_can::{ExtendedId, Frame, StandardId};
use firmware::protocol::table::TORQUE_COMMAND;
use firmware::protocol::{
    CanFrame, ErrorKind, FaultCode, Message, ModeRequest, Node as BusNode, NodeState, ParamResult,
    ParamSet, Setpoint, Topology, MAX_JOINTS,
};
use node_support::{on_guide, param, sample, DEPTH, T_US};

/// xorshift64*: a small deterministic generator (the test must be reproducible).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn bytes(&mut self, len: usize) -> Vec<u8> {
        (0..len).map(|_| self.next() as u8).collect()
    }
}

/// The robots' messages (RrpMotion, RrpProgress, LinkCommand, LinkIdent; issue 15): known ids,
/// not drawn as valid frames here (firmware/tests/node_select.rs and host-sim's link_node_ident
/// drive them).
const ROBOT_MESSAGES: [(u8, u8, u8); 6] = [
    (0x0A, 1, 1),
    (0x0B, 12, 1),
    (0x0C, 1, 1),
    (0x0D, 12, 1),
    (0x13, 12, 1),
    (0x14, 12, 1),
];

/// Command -> (DLC, addressed to which node id), from the message table in docs/protocol.md.
/// The node ids are those of the default topology (controller 1, joints 8, 9, 10, force 16).
const LAYOUT: [(u8, u8, u8); 15] = [
    (0x00, 12, 1),
    (0x01, 2, 1),
    (0x02, 8, 1),
    (0x03, 8, 1),
    (0x04, 1, 1),
    (0x05, 12, 1),
    (0x06, 12, 1),
    (0x07, 6, 1),
    (0x08, 2, 1),
    (0x09, 7, 1),
    (0x10, 7, 8),
    (0x11, 4, 16),
    (0x17, 1, 1),
    (0x18, 1, 1),
    (0x0E, 3, 1),
];

fn std_id(node: u8, cmd: u8) -> StandardId {
    StandardId::new(u16::from(node) << 5 | u16::from(cmd)).unwrap()
}

/// Bad frames by construction, per kind.
#[derive(Default, Debug)]
struct Expected {
    length: u32,
    unknown_id: u32,
    version: u32,
    value: u32,
}

const NAN_BITS: [u32; 5] = [
    0x7FC0_0000,
    0xFFC0_0001,
    0x7F80_0000,
    0xFF80_0000,
    0x7FBF_FFFF,
];

/// One frame that is bad by construction; records its kind in `exp`.
fn bad_frame(rng: &mut Rng, exp: &mut Expected) -> CanFrame {
    match rng.below(7) {
        0 => {
            // extended id
            exp.unknown_id += 1;
            let id = ExtendedId::new((rng.next() as u32) & 0x1FFF_FFFF).unwrap();
            let len = rng.below(9) as usize;
            CanFrame::new(id, &rng.bytes(len)).unwrap()
        }
        1 => {
            // remote frame under a valid id
            exp.unknown_id += 1;
            let (cmd, _, node) = LAYOUT[rng.below(LAYOUT.len() as u64) as usize];
            CanFrame::new_remote(std_id(node, cmd), rng.below(9) as usize).unwrap()
        }
        2 => {
            // unknown command or a node id nobody has, or a message under the wrong node
            exp.unknown_id += 1;
            let (node, cmd) = loop {
                let node = rng.below(64) as u8;
                let cmd = rng.below(32) as u8;
                let known = LAYOUT.iter().any(|&(c, _, n)| c == cmd && n == node)
                    || (cmd == 0x10 && (node == 9 || node == 10))
                    || ROBOT_MESSAGES
                        .iter()
                        .any(|&(c, _, n)| c == cmd && n == node);
                if !known {
                    break (node, cmd);
                }
            };
            let len = rng.below(9) as usize;
            CanFrame::new(std_id(node, cmd), &rng.bytes(len)).unwrap()
        }
        3 => {
            // right id, wrong length
            exp.length += 1;
            let (cmd, dlc, node) = LAYOUT[rng.below(LAYOUT.len() as u64) as usize];
            let len = loop {
                let l = rng.below(9) as u8;
                if l != dlc {
                    break l;
                }
            };
            CanFrame::new(std_id(node, cmd), &rng.bytes(usize::from(len))).unwrap()
        }
        4 => {
            // mode command of another protocol version
            exp.version += 1;
            let v = loop {
                let v = rng.next() as u8;
                if v != firmware::protocol::PROTOCOL_VERSION {
                    break v;
                }
            };
            CanFrame::new(std_id(1, 0x01), &[v, rng.below(4) as u8]).unwrap()
        }
        5 => {
            // NaN / infinity in an f32 signal: set-point, gains, parameter write
            exp.value += 1;
            let bad = NAN_BITS[rng.below(5) as usize].to_le_bytes();
            let ok = 1.0f32.to_le_bytes();
            match rng.below(3) {
                0 | 1 => {
                    let cmd = if rng.below(2) == 0 { 0x02 } else { 0x03 };
                    let mut d = [0u8; 8];
                    let (a, b) = if rng.below(2) == 0 {
                        (bad, ok)
                    } else {
                        (ok, bad)
                    };
                    d[..4].copy_from_slice(&a);
                    d[4..].copy_from_slice(&b);
                    CanFrame::new(std_id(1, cmd), &d).unwrap()
                }
                _ => {
                    let mut d = [0u8; 6];
                    d[..2].copy_from_slice(&param::K_U.to_le_bytes());
                    d[2..].copy_from_slice(&bad);
                    CanFrame::new(std_id(1, 0x07), &d).unwrap()
                }
            }
        }
        _ => {
            // finite but out of range: |u_d| > 10 m/s, or an unknown mode request code
            exp.value += 1;
            if rng.below(2) == 0 {
                let mut d = [0u8; 8];
                let u =
                    (10.5 + rng.below(1000) as f32) * if rng.below(2) == 0 { 1.0 } else { -1.0 };
                d[..4].copy_from_slice(&u.to_le_bytes());
                CanFrame::new(std_id(1, 0x02), &d).unwrap()
            } else {
                let req = 4 + rng.below(252) as u8;
                CanFrame::new(
                    std_id(1, 0x01),
                    &[firmware::protocol::PROTOCOL_VERSION, req],
                )
                .unwrap()
            }
        }
    }
}

/// A frame with a valid id and length and a random payload (may or may not decode).
/// The controller's own outputs (heartbeat, torque, telemetry, parameter answer) are left out:
/// under its id they are a second controller, thrown in rarely on purpose ([`foreign`]).
fn random_frame(rng: &mut Rng) -> CanFrame {
    let (cmd, dlc, node) = loop {
        let row = LAYOUT[rng.below(LAYOUT.len() as u64) as usize];
        if ![0x00, 0x05, 0x06, 0x09].contains(&row.0) {
            break row;
        }
    };
    let node = if cmd == 0x10 {
        8 + rng.below(3) as u8
    } else {
        node
    };
    CanFrame::new(std_id(node, cmd), &rng.bytes(usize::from(dlc))).unwrap()
}

/// The RP robot, but every `NAN_EVERY`-th step returns a NaN torque and every `BIG_EVERY`-th
/// one a torque 1000 times its own (beyond its limits and the wire's): a law gone wrong.
struct Flaky {
    inner: RpRobot,
    steps: u32,
    nans: u32,
}

const NAN_EVERY: u32 = 997;
const BIG_EVERY: u32 = 101;

impl Robot for Flaky {
    const JOINTS: usize = RpRobot::JOINTS;
    const FIELDS: &'static [&'static [Field]] = RpRobot::FIELDS;
    type Setpoint = Setpoint;
    const NO_SETPOINT: Setpoint = RpRobot::NO_SETPOINT;
    type Telemetry = <RpRobot as Robot>::Telemetry;
    fn setpoint_of(msg: &Message) -> Option<Setpoint> {
        RpRobot::setpoint_of(msg)
    }
    fn param_writes(msg: &Message) -> Option<ParamWrites> {
        RpRobot::param_writes(msg)
    }
    fn period_s(&self) -> f32 {
        self.inner.period_s()
    }
    fn param(&self, id: u16) -> Option<f32> {
        self.inner.param(id)
    }
    fn set_params(&mut self, items: &[(u16, f32)]) -> Result<(), (u16, ParamResult)> {
        self.inner.set_params(items)
    }
    fn start(&mut self) {
        self.inner.start();
    }
    fn step(&mut self, input: &RobotInput<Setpoint>) -> RobotOutput {
        let mut out = self.inner.step(input);
        self.steps += 1;
        if self.steps.is_multiple_of(NAN_EVERY) && out.fault.is_none() {
            self.nans += 1;
            out.tau[1] = f32::NAN;
        } else if self.steps.is_multiple_of(BIG_EVERY) {
            out.tau = out.tau.map(|t| 1.0e3 * t);
        }
        out
    }
    fn telemetry(&self) -> Option<Self::Telemetry> {
        self.inner.telemetry()
    }
    fn slew(&self, current: &Setpoint, target: &Setpoint, periods: u32) -> (Setpoint, bool) {
        self.inner.slew(current, target, periods)
    }
    fn tau_max(&self) -> [f32; MAX_JOINTS] {
        self.inner.tau_max()
    }
}

type FuzzNode<'c> = ControllerNode<MemBus<DEPTH>, &'c ManualClock, Flaky>;

/// What the node should make of `f`: accepted, or refused with its kind. The protocol's decode
/// decides validity; which valid messages a controller node of a 2-joint robot receives is the
/// rule of docs/protocol.md, written out here.
fn classify(f: &CanFrame) -> Result<(BusNode, Message), ErrorKind> {
    let (node, msg) = Topology::DEFAULT.decode(f).map_err(|e| e.kind())?;
    let receives = match (node, &msg) {
        (BusNode::Joint(i), Message::JointState(_)) => i < 2,
        (BusNode::ForceSensor, Message::Force(_)) => true,
        (
            BusNode::Controller,
            Message::Mode(_)
            | Message::Setpoint(_)
            | Message::Gains(_)
            | Message::LambdaSource(_)
            | Message::ParamSet(_)
            | Message::ParamGet(_)
            | Message::ConfigSave(_)
            | Message::ConfigErase(_)
            | Message::HostHeartbeat(_),
        ) => true,
        _ => false,
    };
    if receives {
        Ok((node, msg))
    } else {
        Err(ErrorKind::UnknownId)
    }
}

/// Whether `f` is a valid message only a controller sends, under the controller's id.
fn foreign(f: &CanFrame) -> bool {
    matches!(
        Topology::DEFAULT.decode(f),
        Ok((
            BusNode::Controller,
            Message::Heartbeat(_)
                | Message::Torque(_)
                | Message::Telemetry(_)
                | Message::ParamAck(_)
        ))
    )
}

/// The state diagram of docs/hil.md / node::state: the state after `req`, or `None` (refused).
/// `may_run`: a fresh set-point and a valid, recent arm token.
fn model(state: NodeState, req: ModeRequest, may_run: bool) -> Option<NodeState> {
    use NodeState::*;
    match (req, state) {
        (ModeRequest::Config, Init | Config | Stopped) => Some(Config),
        (ModeRequest::Run, Config | Stopped) if may_run => Some(Run),
        (ModeRequest::Stop, Init | Config | Run | Stopped) => Some(Stopped),
        (ModeRequest::ClearFault, Fault) => Some(Stopped),
        _ => None,
    }
}

/// Every parameter's value (node and robot rows).
fn params(n: &FuzzNode<'_>) -> Vec<Option<f32>> {
    let node_rows = NodeConfig::FIELDS.iter().map(|f| n.config().get(f.id));
    let robot_rows = RpRobot::FIELDS
        .iter()
        .flat_map(|s| s.iter())
        .map(|f| n.robot().param(f.id));
    node_rows.chain(robot_rows).collect()
}

fn host(msg: Message) -> CanFrame {
    Topology::DEFAULT.encode(BusNode::Controller, &msg).unwrap()
}

#[derive(Default, Debug, PartialEq, Eq)]
struct Counts {
    length: u32,
    unknown_id: u32,
    version: u32,
    value: u32,
}

impl Counts {
    fn add(&mut self, k: ErrorKind) {
        *match k {
            ErrorKind::Length => &mut self.length,
            ErrorKind::UnknownId => &mut self.unknown_id,
            ErrorKind::Version => &mut self.version,
            ErrorKind::Value => &mut self.value,
        } += 1;
    }
}

/// The largest |value| of torque signal `i` on the wire.
fn wire_max(i: usize) -> f32 {
    let (lo, hi) = TORQUE_COMMAND.signals[i].encoding.range();
    hi.min(-lo)
}

#[test]
fn hundred_thousand_random_frames_against_the_state_machine() {
    const FRAMES: u32 = 100_000;
    let clock = ManualClock::new(0);
    let robot = Flaky {
        inner: RpRobot::new(RpParams::default(), HybridConfig::default()).unwrap(),
        steps: 0,
        nans: 0,
    };
    let mut n: FuzzNode<'_> = ControllerNode::new(
        MemBus::new(),
        &clock,
        robot,
        Topology::DEFAULT,
        NodeConfig::default(),
    );
    let tau_wire = [0, 1, 2].map(wire_max);
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    // the test's own counts
    let mut exp = Expected::default();
    let mut bad_seen = Counts::default();
    let mut refused = Counts::default();
    let (mut total, mut accepted) = (0u32, 0u32);
    let (mut run_steps, mut refused_requests, mut watchdog_trips) = (0u32, 0u32, 0u32);
    let (mut nonfinite_trips, mut clamped, mut runs, mut leaves) = (0u32, 0u32, 0u32, 0u32);
    // watchdog reference (entry into Run or the last step) and time, us
    let (mut last_ref, mut watchdog_us) = (0u64, 0u64);
    let mut last_seq: Option<u8> = None;
    // a set-point received since the last entry into Config, Stopped or Fault (the test's own
    // account: Run needs one)
    let mut fresh_setpoint = false;
    // armed: a HostHeartbeat with the session's token since the last Config, Stopped or Fault
    // entry; the last valid one's time; the host timeout in force (us; set in Config, every
    // 4th run short and the host silent in Run)
    let (mut armed, mut host_seen, mut host_timeout_us) = (false, 0u64, 500_000u64);
    let (mut host_timeouts, mut bad_tokens, mut foreign_frames) = (0u32, 0u32, 0u32);
    let host_timeout_id = id_of(NodeConfig::FIELDS, "host_timeout_s");
    let mut q1 = 0.75f32;
    // the latest valid joint frame of each joint (q, qdot) since the last entry into Run: Run
    // needs them inside the limits by the hysteresis (random joint frames reach +-134)
    let mut latest: [Option<(f32, f32)>; 2] = [None, None];
    let mut k = 0u8;
    let mut burst = 0u32;
    let mut thrown = 0u32;
    // the torque limits, set in Config: every other run lowered below what the law asks for
    // (the robot's limit binds), else the defaults 50 N m / 200 N (above the wire's 32.767:
    // the wire's binds)
    let limits = |t1: f32, t2: f32| {
        [("tau_max_1", t1), ("tau_max_2", t2)].map(|(name, value)| {
            host(Message::ParamSet(ParamSet {
                param_id: id_of(HybridConfig::FIELDS, name),
                value,
            }))
        })
    };
    let d = HybridConfig::default();
    let (low, high) = (limits(0.05, 0.5), limits(d.tau_max_1, d.tau_max_2));
    while thrown < FRAMES {
        burst += 1;
        let mut frames: Vec<(CanFrame, bool)> = Vec::new();
        // valid traffic: keep the node configured and running on a plausible state
        match n.state() {
            NodeState::Run => {}
            NodeState::Fault => frames.push((mode(ModeRequest::ClearFault), false)),
            NodeState::Init | NodeState::Stopped => frames.push((mode(ModeRequest::Config), false)),
            NodeState::Config => {
                let l = if runs % 2 == 0 { low } else { high };
                frames.extend(l.iter().map(|f| (*f, false)));
                let timeout = if runs % 4 == 3 { 0.005 } else { 0.5 };
                frames.push((
                    host(Message::ParamSet(ParamSet {
                        param_id: host_timeout_id,
                        value: timeout,
                    })),
                    false,
                ));
                frames.push((setpoint_frame(0.1, 5.0), false));
                frames.push((node_support::arm(&n), false));
                frames.push((mode(ModeRequest::Run), false));
            }
        }
        // the host's heartbeat in Run, but not in the runs with the short timeout
        if n.state() == NodeState::Run && n.config().host_timeout_s > 0.1 {
            frames.push((node_support::arm(&n), false));
        }
        // a silent gap of 4 periods now and then: the watchdog must trip
        if burst % 200 >= 4 {
            // a smooth walk along the guide (no joint jumps)
            q1 = (q1 + (rng.below(21) as f32 - 10.0) * 1e-4).clamp(0.5, 1.0);
            let (q, qd) = on_guide(q1, 0.1);
            frames.extend(sample(q, qd, k, 5.0).map(|f| (f, false)));
            k = k.wrapping_add(1);
        }
        // a random mode request now and then (the state model must follow it)
        if rng.below(8) == 0 {
            let req = [
                ModeRequest::Config,
                ModeRequest::Run,
                ModeRequest::Stop,
                ModeRequest::ClearFault,
            ][rng.below(4) as usize];
            frames.push((mode(req), false));
        }
        // now and then a frame of a second controller (a heartbeat under the controller's id)
        if rng.below(400) == 0 {
            frames.push((
                host(Message::Heartbeat(firmware::protocol::Heartbeat {
                    state: NodeState::Run,
                    fault: FaultCode::None,
                    errors: Default::default(),
                    seq: 0,
                    arm_token: rng.next() as u16,
                    warnings: 0,
                    ident_state: firmware::protocol::LinkIdentState::Idle,
                })),
                false,
            ));
        }
        // then a burst of random frames
        for _ in 0..20 {
            let f = match rng.below(4) {
                0 => (random_frame(&mut rng), false),
                _ => (bad_frame(&mut rng, &mut exp), true),
            };
            frames.push(f);
            thrown += 1;
        }
        clock.advance(T_US);
        let now = firmware::node::Clock::now_us(&&clock);
        for (f, bad) in frames {
            total += 1;
            let class = classify(&f);
            match &class {
                Ok(_) => {
                    assert!(!bad, "a bad-by-construction frame decoded: {f:?}");
                    accepted += 1;
                }
                Err(kind) => {
                    refused.add(*kind);
                    if bad {
                        bad_seen.add(*kind);
                    }
                }
            }
            let before = n.state();
            let token_before = n.arm_token();
            let params_before = params(&n);
            let steps_before = n.stats().steps;
            let nans_before = n.robot().nans;
            assert!(n.bus_mut().inject(f));
            let r = n.tick();
            let after = n.state();
            let stepped = n.stats().steps - steps_before;
            // the mode request moves the state as the diagram says
            let mut expected = before;
            if let Ok((_, Message::HostHeartbeat(h))) = &class {
                if h.arm_token == token_before && before != NodeState::Fault {
                    armed = true;
                    host_seen = now;
                } else {
                    bad_tokens += 1;
                }
            }
            if let Ok((_, Message::Mode(m))) = &class {
                // the timeout in force now (written in Config)
                let timeout = (f64::from(n.config().host_timeout_s) * 1e6).round() as u64;
                let c = n.config();
                let (lo, hi, vmax) = c.joint_limits();
                let h = c.limit_hysteresis;
                let in_band = match latest {
                    [Some(a), Some(b)] => [a, b].iter().enumerate().all(|(i, &(q, qd))| {
                        q >= lo[i] + h && q <= hi[i] - h && qd.abs() <= vmax[i] - h
                    }),
                    _ => true,
                };
                let may_run = fresh_setpoint
                    && armed
                    && in_band
                    && (timeout == 0 || now - host_seen < timeout);
                match model(before, m.request, may_run) {
                    Some(s) => {
                        expected = s;
                        if matches!(s, NodeState::Config | NodeState::Stopped) {
                            fresh_setpoint = false;
                            armed = false;
                        }
                        if s == NodeState::Run && before != NodeState::Run {
                            host_timeout_us =
                                (f64::from(n.config().host_timeout_s) * 1e6).round() as u64;
                        }
                    }
                    None => refused_requests += 1,
                }
            }
            if let Ok((BusNode::Joint(i), Message::JointState(js))) = &class {
                latest[usize::from(*i)] = Some((js.q, js.qdot));
            }
            if foreign(&f) {
                foreign_frames += 1;
                if before != NodeState::Fault {
                    expected = NodeState::Fault;
                }
            }
            if let Ok((_, Message::Setpoint(_))) = &class {
                // ignored while faulted
                fresh_setpoint |= before != NodeState::Fault;
            }
            if after == NodeState::Fault {
                fresh_setpoint = false;
                armed = false;
            }
            if expected == NodeState::Fault && before != NodeState::Fault {
                assert_eq!(n.fault(), FaultCode::SecondController);
            }
            assert_eq!(
                n.setpoint().is_some(),
                fresh_setpoint,
                "set-point in {after:?}"
            );
            if expected == NodeState::Run && after == NodeState::Fault {
                // a fault in the same tick (watchdog, an implausible force, a NaN torque)
                assert_ne!(n.fault(), FaultCode::None);
            } else if let Ok((_, Message::Force(_))) = &class {
                // a force frame may trip (ForceRange) in Run, nothing else
                assert!(
                    after == expected
                        || (before == NodeState::Run && n.fault() == FaultCode::ForceRange),
                    "{before:?} -> {after:?} on {class:?}"
                );
            } else {
                assert!(
                    after == expected || (before == NodeState::Run && after == NodeState::Fault),
                    "{before:?} -> {after:?}, expected {expected:?} on {class:?}"
                );
            }
            if before != NodeState::Run && after == NodeState::Run {
                runs += 1;
                latest = [None, None];
                last_ref = now;
                let t_c = n.robot().period_s();
                watchdog_us =
                    (f64::from(t_c) * 1e6).round() as u64 * u64::from(n.config().watchdog_periods);
            }
            // parameters change in Config only
            if before != NodeState::Config {
                assert_eq!(
                    params(&n),
                    params_before,
                    "a parameter changed in {before:?}"
                );
            }
            // torques: only in Run, within the limits; the one zero torque on leaving Run
            let mut sent_torques = Vec::new();
            while let Some(out) = n.bus_mut().pop_sent() {
                let (who, msg) = Topology::DEFAULT.decode(&out).expect("undecodable frame");
                assert_eq!(who, BusNode::Controller);
                if let Message::Torque(t) = msg {
                    sent_torques.push(t);
                }
            }
            let lim = n.robot().tau_max();
            let nan_now = n.robot().nans - nans_before;
            if before == NodeState::Run && after != NodeState::Run {
                leaves += 1;
                assert_eq!(
                    sent_torques.len(),
                    1,
                    "one zero torque on leaving Run ({:?})",
                    n.stats()
                );
                let z = sent_torques[0];
                assert_eq!(z.tau, [0.0; 3], "leaving Run");
                assert_ne!(
                    Some(z.seq),
                    last_seq,
                    "zero torque with the last torque's seq"
                );
                last_seq = Some(z.seq);
                if nan_now > 0 {
                    assert_eq!(n.fault(), FaultCode::NonFinite);
                }
                match n.fault() {
                    FaultCode::Watchdog => {
                        watchdog_trips += 1;
                        assert!(now - last_ref >= watchdog_us, "watchdog early");
                    }
                    FaultCode::NonFinite => {
                        assert!(
                            nan_now > 0,
                            "NonFinite without a NaN: {class:?} q {:?}",
                            latest
                        );
                        nonfinite_trips += 1
                    }
                    FaultCode::HostTimeout => {
                        host_timeouts += 1;
                        assert!(now - host_seen >= host_timeout_us, "host timeout early");
                    }
                    _ => {}
                }
            } else if before == NodeState::Run && after == NodeState::Run {
                assert_eq!(sent_torques.len() as u32, stepped);
                assert_eq!(nan_now, 0, "a NaN torque left the node in Run");
                for t in &sent_torques {
                    for i in 0..3 {
                        let m = lim[i].min(tau_wire[i]);
                        // within the limit up to the wire's quantisation (1 mN m)
                        let q = 0.5e-3 + 2.0 * f32::EPSILON * m;
                        assert!(t.tau[i].abs() <= m + q, "torque {:?} vs limit {m}", t.tau);
                        if i < 2 && t.tau[i].abs() >= m - q {
                            clamped += 1;
                        }
                    }
                    last_seq = Some(t.seq);
                }
                run_steps += stepped;
                if stepped > 0 {
                    last_ref = now;
                }
                // the watchdog: no step for its time in Run is a trip
                assert!(
                    now - last_ref < watchdog_us,
                    "still in Run {} us after the last step",
                    now - last_ref
                );
                // the host timeout likewise
                assert!(
                    now - host_seen < host_timeout_us,
                    "still in Run {} us after the last host heartbeat",
                    now - host_seen
                );
            } else {
                assert!(
                    sent_torques.is_empty(),
                    "torque {sent_torques:?} in {before:?}"
                );
                assert_eq!(stepped, 0);
            }
            assert_eq!(r.torque.is_some(), !sent_torques.is_empty());
        }
    }
    let s = *n.stats();
    // exact counts
    assert_eq!(s.rx_frames, total);
    assert_eq!(s.accepted, accepted);
    assert_eq!(
        (
            s.errors.length,
            s.errors.unknown_id,
            s.errors.version,
            s.errors.value
        ),
        (
            refused.length,
            refused.unknown_id,
            refused.version,
            refused.value
        )
    );
    assert_eq!(
        (
            bad_seen.length,
            bad_seen.unknown_id,
            bad_seen.version,
            bad_seen.value
        ),
        (exp.length, exp.unknown_id, exp.version, exp.value),
        "a bad frame refused under another kind"
    );
    assert_eq!(s.steps, run_steps);
    assert_eq!(s.watchdog_trips, watchdog_trips);
    assert_eq!(s.refused_requests, refused_requests);
    assert_eq!(s.tx_dropped, 0);
    assert_eq!(nonfinite_trips, n.robot().nans);
    assert_eq!(s.host_timeouts, host_timeouts);
    assert_eq!(s.bad_tokens, bad_tokens);
    assert_eq!(s.foreign_frames, foreign_frames);
    // and the run exercised what it checks
    eprintln!(
        "{run_steps} steps, {runs} runs, {leaves} leaves, {watchdog_trips} watchdog, \
         {nonfinite_trips} NaN and {host_timeouts} host-timeout trips, {clamped} clamped \
         torques, {refused_requests} refused requests, {bad_tokens} stale tokens, \
         {foreign_frames} foreign frames, {exp:?}"
    );
    assert!(
        exp.length > 1000 && exp.value > 1000 && exp.version > 1000,
        "{exp:?}"
    );
    assert!(
        run_steps > 1000 && runs > 10 && leaves > 10,
        "{run_steps} steps, {runs} runs"
    );
    assert!(
        watchdog_trips >= 10 && nonfinite_trips >= 1 && refused_requests > 100,
        "{watchdog_trips} {nonfinite_trips}"
    );
    assert!(host_timeouts >= 10, "{host_timeouts} host timeouts");
    assert!(foreign_frames >= 10, "{foreign_frames} foreign frames");
    assert!(clamped > 1000, "the clamp acted {clamped} times");
    assert_eq!(
        s.errors.counters().length,
        255,
        "heartbeat counters saturate"
    );
}

fn mode(r: ModeRequest) -> CanFrame {
    host(Message::Mode(firmware::protocol::ModeCommand {
        request: r,
    }))
}

fn setpoint_frame(u_d: f32, lambda_d: f32) -> CanFrame {
    host(Message::Setpoint(Setpoint { u_d, lambda_d }))
}
