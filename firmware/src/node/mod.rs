//! The controller node: the glue between the CAN bus and a robot's control law, the same code
//! on the MCU and behind `hal-socketcan` on the host (`no_std`, no heap).
//!
//! [`ControllerNode`] is generic over the bus (`embedded_can::nb::Can`: non-blocking transmit and
//! receive, any frame type), a [`Clock`] (monotonic microseconds), a [`Robot`] (parameters
//! and control law; [`RpRobot`] drives the RP hybrid controller of seed Ex. 3) and a local
//! force input port ([`ForceInput`], polled each tick; [`NoForceInput`] by default).
//!
//! - **State machine** ([`state::transition`]): Init -> Config -> Run <-> Fault, plus Stopped.
//!   Faults are latched until `ClearFault` (moteus/ODrive style); the torque is zero outside Run.
//! - **Tick** ([`ControllerNode::tick`]), called at least once per control period: drains up to
//!   [`MAX_RX_PER_TICK`] received frames; in Run, runs one control step per complete, fresh
//!   joint sample set and sends one `TorqueCommand` (seq = the joint samples' sequence number,
//!   so a drive can match the answer to its sample); telemetry every `telemetry_divider` steps,
//!   the heartbeat (state, fault, refused-frame counters) every `heartbeat_period_s`. A set
//!   with a joint frame received longer ago than the watchdog time (`watchdog_periods`
//!   periods, at most [`MAX_WATCHDOG_MS`]) is not used; the frames received before entering
//!   Run are forgotten on entry.
//! - **Watchdog**: in Run, no fresh joint sample set for `watchdog_periods` control periods
//!   (default 3) latches [`FaultCode::Watchdog`], sends zero torque at once, and drops the
//!   set-point: set-points that arrive while faulted are ignored (counted), and Run needs a new
//!   one after `ClearFault`. The watchdog time T_c * `watchdog_periods` is at most
//!   [`MAX_WATCHDOG_MS`]: a `watchdog_periods` beyond it is refused, and so is Run when T_c
//!   was raised beyond it.
//! - **Set-point**: entering Config or Stopped drops it too, so Run always needs a set-point
//!   received after the last Config, Stop or fault (a bare Run frame cannot re-arm).
//! - **Force samples** (from the bus's force sensor or the local [`ForceInput`] port): a
//!   `Saturated`, non-finite or out-of-range (beyond the wire's range) sample latches
//!   [`FaultCode::ForceRange`] in Run and is never used as a value; a law that finds its force
//!   samples too old reports [`FaultCode::ForceStale`] (not the joint watchdog's code).
//! - **Zero torque** after a fault or a stop: one `TorqueCommand` of zeros with a fresh seq
//!   (the last torque's seq + 1), so a drive that drops repeated seqs takes it.
//! - **Parameters** (the rows of [`NodeConfig`] and of the robot's description,
//!   [`Robot::FIELDS`]; docs/parameters.md), gains and lambda source are writable
//!   in Config only and validated (all or none); every write or read is answered with a
//!   `ParamAck` (`WrongState`, `OutOfRange`, `UnknownParam` on refusal; value 0 then), a
//!   write whose value the decoder refuses too (`NotFinite`, `BeyondWire`: counted as a refused
//!   frame and answered).
//! - **Bad frames**: anything [`Topology::decode`] refuses (wrong length, unknown id, wrong
//!   version, non-finite or out-of-range values, extended or remote frames, frames for other
//!   nodes) and valid messages the node does not receive (its own outputs, a joint the robot
//!   lacks) are counted by kind ([`NodeStats::errors`], heartbeat) and never acted on.
//!
//! Cost: the tick does no allocation and no formatting; one control step is one
//! [`Robot::step`] plus two or three frame encodings.
pub mod clock;
pub mod force;
pub mod membus;
pub mod params;
pub mod robot;
pub mod rp;
pub mod sample;
pub mod state;
pub mod stats;
pub mod store;

pub use clock::{Clock, ManualClock};
pub use force::{ForceInput, NoForceInput};
pub use membus::MemBus;
pub use params::NodeConfig;
pub use robot::{ParamWrites, Robot, RobotInput, RobotOutput, TelemetryFrame};
pub use rp::RpRobot;
pub use stats::{ErrorTotals, NodeStats};
pub use store::StoreRequest;

use embedded_can::nb::Can;

use crate::config::Described;
use crate::math::clamp_abs;

use crate::protocol::table::{FORCE_READING, TORQUE_COMMAND};
use crate::protocol::{
    EncodeError, ErrorKind, FaultCode, ForceReading, Heartbeat, Message, MessageSpec, ModeRequest,
    Node as BusNode, NodeState, ParamAck, ParamResult, Topology, TorqueCommand, MAX_JOINTS,
};
use sample::{ForceVerdict, Sample, Sampler};
use stats::bump;

/// Most frames [`ControllerNode::tick`] reads from the bus in one call (bounds the tick's time).
pub const MAX_RX_PER_TICK: usize = 32;

/// Upper bound of the watchdog time T_c * `watchdog_periods`, ms (1 s: the lock-step HIL run's
/// 1000 periods of 1 ms; a longer silence in Run is a fault whatever T_c and N).
pub const MAX_WATCHDOG_MS: u64 = 1000;

/// T_c in us, rounded (T_c in [1e-4, 1] s by its description: exact enough).
fn period_us(t_c: f32) -> u64 {
    // a negative or NaN T_c (refused by the description) gives 0
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let us = libm::roundf(t_c * 1.0e6) as u64;
    us
}

/// The watchdog time T_c * `periods`, us.
fn watchdog_us(t_c: f32, periods: u32) -> u64 {
    period_us(t_c).saturating_mul(u64::from(periods))
}

/// The largest |value| the wire carries for signal `i` of `spec` (0 if there is none).
pub(crate) fn wire_max(spec: &MessageSpec, i: usize) -> f32 {
    spec.signals.get(i).map_or(0.0, |s| {
        let (lo, hi) = s.encoding.range();
        hi.min(-lo)
    })
}

/// What one [`ControllerNode::tick`] did (for drivers and tests).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickReport {
    /// Frames read from the bus.
    pub received: u32,
    /// The torque sent this tick, if any (zero torque after a fault or stop included).
    pub torque: Option<[f32; MAX_JOINTS]>,
    /// A fault latched this tick.
    pub tripped: Option<FaultCode>,
}

/// The controller node; see the module docs.
#[derive(Debug)]
pub struct ControllerNode<B, C, R: Robot, F = NoForceInput> {
    bus: B,
    clock: C,
    robot: R,
    force_input: F,
    topology: Topology,
    cfg: NodeConfig,
    state: NodeState,
    fault: FaultCode,
    setpoint: Option<R::Setpoint>,
    sampler: Sampler,
    /// The robot's input, filled by the sampler (q, qdot) and the control step.
    input: RobotInput<R::Setpoint>,
    stats: NodeStats,
    /// Watchdog reference: entry into Run or the last control step (us).
    last_sample_us: u64,
    /// Watchdog time and joint-frame age bound (us), set on entering Run (T_c and
    /// `watchdog_periods` change only in Config).
    watchdog_us: u64,
    sample_age_us: u32,
    /// The largest |lambda_meas| the wire carries (N): the plausibility bound of a force sample.
    force_wire: f32,
    /// When the next heartbeat is due (us); 0 at start: at once.
    next_heartbeat_us: u64,
    heartbeat_seq: u8,
    /// Control steps left until the next telemetry frame (reloaded from `telemetry_divider`).
    telemetry_left: u32,
    /// A zero-torque frame is owed (after a fault or a stop) and not yet sent.
    zero_pending: bool,
    torque_seq: u8,
    /// Wire limits of the torque signals.
    tau_wire: [f32; MAX_JOINTS],
    /// Per joint, max(min(robot limit, wire limit), 0): the torque clamp, set on entering Run
    /// (the robot's limits change only in Config).
    tau_limit: [f32; MAX_JOINTS],
    report: TickReport,
    /// The configuration store's pending request (`store.rs`, `crate::persist`).
    store: store::StoreLink,
}

impl<B, C, R> ControllerNode<B, C, R>
where
    B: Can,
    C: Clock,
    R: Robot,
{
    /// A node in Init on `bus`, addressed by `topology`, running `robot`, without a local
    /// force sensor (force samples, if any, come from the bus).
    pub fn new(bus: B, clock: C, robot: R, topology: Topology, cfg: NodeConfig) -> Self {
        Self::with_force_input(bus, clock, robot, NoForceInput, topology, cfg)
    }
}

impl<B, C, R, F> ControllerNode<B, C, R, F>
where
    B: Can,
    C: Clock,
    R: Robot,
    F: ForceInput,
{
    /// A node in Init as [`ControllerNode::new`], with the local force sensor `force_input`
    /// (polled each tick, ahead of the bus's frames).
    pub fn with_force_input(
        bus: B,
        clock: C,
        robot: R,
        force_input: F,
        topology: Topology,
        cfg: NodeConfig,
    ) -> Self {
        Self {
            bus,
            clock,
            robot,
            force_input,
            topology,
            cfg,
            state: NodeState::Init,
            fault: FaultCode::None,
            setpoint: None,
            sampler: Sampler::new(),
            input: RobotInput {
                q: [0.0; MAX_JOINTS],
                qd: [0.0; MAX_JOINTS],
                sample: 0,
                setpoint: R::NO_SETPOINT,
                force: None,
            },
            stats: NodeStats::default(),
            last_sample_us: 0,
            watchdog_us: 0,
            sample_age_us: 0,
            force_wire: wire_max(&FORCE_READING, 0),
            next_heartbeat_us: 0,
            heartbeat_seq: 0,
            telemetry_left: 0,
            zero_pending: false,
            torque_seq: 0,
            tau_wire: [0, 1, 2].map(|i| wire_max(&TORQUE_COMMAND, i)),
            tau_limit: [0.0; MAX_JOINTS],
            report: TickReport::default(),
            store: store::StoreLink::default(),
        }
    }

    /// The state.
    pub fn state(&self) -> NodeState {
        self.state
    }

    /// The latched fault (`None` when not faulted).
    pub fn fault(&self) -> FaultCode {
        self.fault
    }

    /// The counters.
    pub fn stats(&self) -> &NodeStats {
        &self.stats
    }

    /// The node settings.
    pub fn config(&self) -> &NodeConfig {
        &self.cfg
    }

    /// The robot.
    pub fn robot(&self) -> &R {
        &self.robot
    }

    /// The set-point in force, if any.
    pub fn setpoint(&self) -> Option<R::Setpoint> {
        self.setpoint
    }

    /// The bus (for a driver that waits on it between ticks).
    pub fn bus(&self) -> &B {
        &self.bus
    }

    /// The bus, mutably.
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// The local force input port.
    pub fn force_input(&self) -> &F {
        &self.force_input
    }

    /// The local force input port, mutably (for a driver that fills it between ticks).
    pub fn force_input_mut(&mut self) -> &mut F {
        &mut self.force_input
    }

    /// Takes the node apart into its bus, clock and robot.
    pub fn release(self) -> (B, C, R) {
        (self.bus, self.clock, self.robot)
    }

    /// One service pass; call it at least once per control period (more often is harmless:
    /// control steps follow the joint samples, the watchdog and the heartbeat the clock).
    ///
    /// Not inlined: the node is reached through `self` (small field offsets) wherever it lives.
    #[inline(never)]
    pub fn tick(&mut self) -> TickReport {
        // (`received` is set below)
        self.report.torque = None;
        self.report.tripped = None;
        let now = self.clock.now_us();
        if let Some(f) = self.force_input.poll(now) {
            self.on_force(&f);
        }
        // frames received and accepted this tick, added to the counters once
        let (mut received, mut accepted) = (0_u32, 0_u32);
        for _ in 0..MAX_RX_PER_TICK {
            match self.bus.receive() {
                Ok(frame) => {
                    received += 1;
                    accepted += u32::from(self.on_frame(&frame, now));
                }
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(_)) => {
                    bump(&mut self.stats.rx_bus_errors);
                    break;
                }
            }
        }
        self.report.received = received;
        self.stats.rx_frames = self.stats.rx_frames.saturating_add(received);
        self.stats.accepted = self.stats.accepted.saturating_add(accepted);
        if self.state == NodeState::Run {
            match self.sampler.take(
                R::JOINTS,
                &mut self.input.q,
                &mut self.input.qd,
                now,
                self.sample_age_us,
            ) {
                Some(s) => self.control(&s, now),
                None => {
                    if now.saturating_sub(self.last_sample_us) >= self.watchdog_us {
                        bump(&mut self.stats.watchdog_trips);
                        self.trip(FaultCode::Watchdog);
                    }
                }
            }
        }
        if self.zero_pending {
            // a fresh seq for every zero-torque frame (a drive may drop a repeated one); the
            // wire's seq is the joint samples' 4-bit one
            self.torque_seq = self.torque_seq.wrapping_add(1) & 0x0F;
            if self.send_torque([0.0; MAX_JOINTS]) {
                self.zero_pending = false;
            }
        }
        self.heartbeat(now);
        self.report
    }

    /// A force sample from the bus or the local port: kept if plausible; an implausible one
    /// latches [`FaultCode::ForceRange`] in Run.
    fn on_force(&mut self, f: &ForceReading) {
        let verdict = self.sampler.force(f, self.force_wire);
        if verdict == ForceVerdict::Implausible && self.state == NodeState::Run {
            self.trip(FaultCode::ForceRange);
        }
    }

    fn heartbeat(&mut self, now: u64) {
        if now < self.next_heartbeat_us {
            return;
        }
        // heartbeat_period_s in [0.01, 10]: exact enough in us.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let period = libm::roundf(self.cfg.heartbeat_period_s * 1.0e6) as u64;
        self.next_heartbeat_us = now.saturating_add(period.max(1));
        let hb = Heartbeat {
            state: self.state,
            fault: self.fault,
            errors: self.stats.errors.counters(),
            seq: self.heartbeat_seq,
        };
        self.heartbeat_seq = self.heartbeat_seq.wrapping_add(1);
        self.send(&Message::Heartbeat(hb));
    }

    /// Acts on one received frame; `true` if it was accepted (addressed to this node and
    /// valid), `false` if it was refused (counted in `stats.errors`).
    #[inline]
    fn on_frame(&mut self, frame: &B::Frame, now: u64) -> bool {
        // The per-tick frames first: a joint state costs a few dozen instructions this way
        // (`Topology::decode_joint_state`, same result as `decode`), everything else takes the
        // generic table-driven decode.
        if let Some((i, js)) = self.topology.decode_joint_state(frame) {
            if self.sampler.joint(usize::from(i), &js, R::JOINTS, now) {
                return true;
            }
            self.stats.errors.record(ErrorKind::UnknownId);
            return false;
        }
        self.on_other_frame(frame, now)
    }

    /// Every frame but a valid joint state: the generic decode and the dispatch.
    #[inline(never)]
    fn on_other_frame(&mut self, frame: &B::Frame, now: u64) -> bool {
        let (node, msg) = match self.topology.decode(frame) {
            Ok(x) => x,
            Err(e) => {
                self.stats.errors.record(e.kind());
                // a parameter write refused for its value is still answered, with the reason
                if let Some((id, why)) = self.topology.refused_param_set(frame, &e) {
                    self.ack(id, 0.0, why);
                }
                return false;
            }
        };
        let ours = match (node, msg) {
            (BusNode::Joint(i), Message::JointState(_)) => usize::from(i) < R::JOINTS,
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
                | Message::ConfigErase(_),
            ) => true,
            _ => false,
        };
        if !ours {
            // Valid, but not a message this node receives (its own outputs under its id from
            // someone else, a joint the robot lacks): never acted on.
            self.stats.errors.record(ErrorKind::UnknownId);
            return false;
        }
        match (node, msg) {
            (BusNode::Joint(i), Message::JointState(js)) => {
                self.sampler.joint(usize::from(i), &js, R::JOINTS, now);
            }
            (BusNode::ForceSensor, Message::Force(f)) => self.on_force(&f),
            (BusNode::Controller, Message::Mode(m)) => self.on_mode(m.request, now),
            (BusNode::Controller, Message::Setpoint(_)) => match R::setpoint_of(&msg) {
                Some(sp) if self.state != NodeState::Fault => self.setpoint = Some(sp),
                // faulted (or not this robot's set-point): ignored, counted
                _ => bump(&mut self.stats.ignored),
            },
            (BusNode::Controller, Message::Gains(_) | Message::LambdaSource(_)) => {
                match R::param_writes(&msg) {
                    Some(items) => self.set_params(&items),
                    None => self.ack(0, 0.0, ParamResult::UnknownParam),
                }
            }
            (BusNode::Controller, Message::ParamSet(p)) => {
                self.set_params(&[(p.param_id, p.value)])
            }
            (BusNode::Controller, Message::ParamGet(p)) => match self.param(p.param_id) {
                Some(v) => self.ack(p.param_id, v, ParamResult::Ok),
                None => self.ack(p.param_id, 0.0, ParamResult::UnknownParam),
            },
            (BusNode::Controller, Message::ConfigSave(_) | Message::ConfigErase(_)) => {
                self.on_store_message(&msg);
            }
            _ => {}
        }
        true
    }

    fn param(&self, id: u16) -> Option<f32> {
        self.cfg.get(id).or_else(|| self.robot.param(id))
    }

    /// Sets node or robot parameters (Config only; node items one by one, the robot's all or
    /// none) and answers each with a `ParamAck`.
    fn set_params(&mut self, items: &[(u16, f32)]) {
        let result = if self.state != NodeState::Config {
            Err(ParamResult::WrongState)
        } else if let [(id, v)] = items {
            if NodeConfig::field(*id).is_some() {
                let mut cfg = self.cfg;
                cfg.set(*id, *v).map_err(ParamResult::from).and_then(|()| {
                    // the watchdog time stays within its bound
                    if watchdog_us(self.robot.period_s(), cfg.watchdog_periods)
                        > MAX_WATCHDOG_MS * 1000
                    {
                        return Err(ParamResult::OutOfRange);
                    }
                    self.cfg = cfg;
                    Ok(())
                })
            } else {
                self.robot.set_params(items).map_err(|(_, e)| e)
            }
        } else {
            self.robot.set_params(items).map_err(|(_, e)| e)
        };
        for &(id, _) in items {
            match result {
                Ok(()) => {
                    let v = self.param(id).unwrap_or(0.0);
                    self.ack(id, v, ParamResult::Ok);
                }
                Err(e) => self.ack(id, 0.0, e),
            }
        }
    }

    fn ack(&mut self, param_id: u16, value: f32, result: ParamResult) {
        // a value outside the wire range (|v| > 1e6) cannot be acknowledged as such
        let value = if value.is_finite() && value.abs() <= 1.0e6 {
            value
        } else {
            0.0
        };
        self.send(&Message::ParamAck(ParamAck {
            param_id,
            value,
            result,
        }));
    }

    fn on_mode(&mut self, request: ModeRequest, now: u64) {
        let watchdog = watchdog_us(self.robot.period_s(), self.cfg.watchdog_periods);
        let next = match state::transition(self.state, request) {
            // Run needs a set-point and a watchdog time within its bound (T_c may have been
            // raised after `watchdog_periods` was set)
            Some(NodeState::Run)
                if self.setpoint.is_none() || watchdog > MAX_WATCHDOG_MS * 1000 =>
            {
                None
            }
            other => other,
        };
        let Some(next) = next else {
            bump(&mut self.stats.refused_requests);
            return;
        };
        if next == NodeState::Run && self.state != NodeState::Run {
            self.tau_limit = self.torque_limits();
            self.robot.start();
            // frames received before Run (in Config, Stopped) are not a sample of this run
            self.sampler.clear_joints();
            self.watchdog_us = watchdog;
            // A frame older than the watchdog time (<= MAX_WATCHDOG_MS) is never part of a
            // set: the same configurable bound as the watchdog, so a lock-step HIL on a slow
            // (emulated) host configures both at once, and a stale backlog is never used.
            self.sample_age_us = u32::try_from(watchdog).unwrap_or(u32::MAX);
            self.last_sample_us = now;
            self.telemetry_left = self.cfg.telemetry_divider;
        }
        if self.state == NodeState::Run && next != NodeState::Run {
            self.zero_pending = true;
        }
        if next != NodeState::Fault {
            self.fault = FaultCode::None;
        }
        if matches!(next, NodeState::Config | NodeState::Stopped) {
            // Run needs a set-point received after this
            self.setpoint = None;
        }
        self.state = next;
    }

    /// Per joint max(min(robot limit, wire limit), 0), by comparisons (`f32::min`/`max` are
    /// libm calls on the Cortex-M4F).
    fn torque_limits(&self) -> [f32; MAX_JOINTS] {
        let mut lim = self.robot.tau_max();
        for (m, &wire) in lim.iter_mut().zip(&self.tau_wire) {
            let x = if *m < wire { *m } else { wire };
            *m = if x > 0.0 { x } else { 0.0 };
        }
        lim
    }

    /// Latches `fault`: zero torque now, the set-point dropped.
    fn trip(&mut self, fault: FaultCode) {
        self.state = NodeState::Fault;
        self.fault = fault;
        self.setpoint = None;
        self.zero_pending = true;
        self.report.tripped = Some(fault);
    }

    fn control(&mut self, s: &Sample, now: u64) {
        let Some(setpoint) = self.setpoint else {
            self.trip(FaultCode::Config);
            return;
        };
        self.last_sample_us = now;
        self.stats.samples_missed = self.stats.samples_missed.saturating_add(s.missed);
        self.torque_seq = s.seq;
        // q and qdot are in `self.input` already (`Sampler::take`)
        self.input.sample = s.count;
        self.input.setpoint = setpoint;
        self.input.force = self.sampler.latest_force();
        let out = self.robot.step(&self.input);
        if let Some(f) = out.fault {
            self.trip(f);
            return;
        }
        let mut tau = out.tau;
        let [l1, l2, l3] = self.tau_limit;
        let [t1, t2, t3] = tau;
        // Nominally every torque is inside its limit; otherwise clamp it, or trip on a NaN.
        if !(t1.abs() <= l1 && t2.abs() <= l2 && t3.abs() <= l3) {
            for (t, &m) in tau.iter_mut().zip(&self.tau_limit) {
                if !t.is_finite() {
                    self.trip(FaultCode::NonFinite);
                    return;
                }
                *t = clamp_abs(*t, m);
            }
        }
        bump(&mut self.stats.steps);
        self.send_torque(tau);
        // every `telemetry_divider`-th step (never with 0)
        if self.telemetry_left > 1 {
            self.telemetry_left -= 1;
        } else if self.cfg.telemetry_divider > 0 {
            self.telemetry_left = self.cfg.telemetry_divider;
            if let Some(t) = self.robot.telemetry() {
                self.send_telemetry(t);
            }
        }
    }

    fn send_telemetry(&mut self, t: R::Telemetry) {
        self.transmit(t.frame(&self.topology));
    }

    #[inline(always)]
    fn send_torque(&mut self, tau: [f32; MAX_JOINTS]) -> bool {
        let cmd = TorqueCommand {
            tau,
            seq: self.torque_seq,
        };
        // the per-tick frame: `Topology::encode_torque`, the same frame as `encode`
        let sent = self.transmit(self.topology.encode_torque(&cmd));
        if sent {
            self.report.torque = Some(tau);
        }
        sent
    }

    /// Encodes and transmits; counts and drops what the bus refuses.
    #[inline(never)]
    fn send(&mut self, msg: &Message) -> bool {
        self.transmit(self.topology.encode(BusNode::Controller, msg))
    }

    /// Transmits an encoded frame; counts and drops what the bus refuses or could not be
    /// encoded.
    #[inline(always)]
    fn transmit(&mut self, frame: Result<B::Frame, EncodeError>) -> bool {
        let Ok(frame) = frame else {
            bump(&mut self.stats.tx_dropped);
            return false;
        };
        match self.bus.transmit(&frame) {
            Ok(None) => true,
            Ok(Some(_replaced)) => {
                // a lower-priority frame was pushed out of the mailbox for this one
                bump(&mut self.stats.tx_dropped);
                true
            }
            Err(_) => {
                bump(&mut self.stats.tx_dropped);
                false
            }
        }
    }
}
