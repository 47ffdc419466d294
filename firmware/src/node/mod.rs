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
pub mod link;
pub mod membus;
pub mod params;
pub mod robot;
pub mod rp;
pub mod rrp;
pub mod sample;
pub mod select;
pub mod state;
pub mod stats;
pub mod store;

pub use clock::{Clock, ManualClock};
pub use force::{ForceInput, NoForceInput};
pub use link::{LinkControl, LinkRobot};
pub use membus::MemBus;
pub use params::{NodeConfig, TimeoutAction};
pub use robot::{ParamWrites, Robot, RobotInput, RobotOutput, TelemetryFrame};
pub use rp::RpRobot;
pub use rrp::{RhoGSource, RrpControl, RrpPoseRows, RrpRobot};
pub use select::{AnyRobot, RobotKind};
pub use stats::{ErrorTotals, NodeStats};
pub use store::StoreRequest;

use embedded_can::nb::Can;

use crate::config::Described;
use crate::math::clamp_abs;

use crate::protocol::table::{FORCE_READING, TORQUE_COMMAND};
use crate::protocol::{
    EncodeError, ErrorKind, FaultCode, ForceReading, Heartbeat, HostHeartbeat, Inbound, Message,
    MessageSpec, ModeRequest, Node as BusNode, NodeState, ParamAck, ParamResult, Topology,
    TorqueCommand, MAX_JOINTS,
};
use sample::{beyond, ForceVerdict, JointBounds, Sample, Sampler};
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

/// A time in s (a described row in [0, 100] s) in us, rounded.
fn seconds_us(t: f32) -> u64 {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let us = libm::roundf(t * 1.0e6) as u64;
    us
}

/// Seed of the arm-token generator at boot.
const TOKEN_SEED: u32 = 0x2545_F491;

/// The arm token a node picks on its first entry into Config at time `now_us` of its clock
/// (for rigs that must write a host's echo before the node runs; a host reads it from the
/// heartbeat).
pub fn first_session_token(now_us: u64) -> u16 {
    next_token(TOKEN_SEED, now_us, 0).1
}

/// The next arm token after `state` (xorshift32 of the state mixed with the clock): a new
/// value per session (different sessions get different tokens; this is freshness, not
/// secrecy), never 0 and never the previous token.
fn next_token(state: u32, now_us: u64, previous: u16) -> (u32, u16) {
    #[allow(clippy::cast_possible_truncation)] // the low bits of the clock
    let mut x = state ^ (now_us as u32) ^ 0x9E37_79B9;
    // xorshift32 (13, 17, 5). cargo-mutants: the shift directions and the `^` of the mixing
    // line are equivalent mutants for what is asked of a token (new per session, never 0 or
    // the previous one, `arm_tokens_are_new_every_session_and_the_first_is_the_rigs`): any
    // mixing with a long enough period passes; a mutant that collapses the state loops forever
    // (a timeout, caught); `&&` -> `||` below lets a 0 or repeated token through only when
    // the generator draws one (2^-15 per session), which no test can force. Not equivalent but
    // accepted: `^=` -> `|=` in a step weakens the mixing (the tokens stay new per session and
    // spread, as the test checks; docs/safety-mutants.tsv)
    loop {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        #[allow(clippy::cast_possible_truncation)] // the high half
        let t = (x >> 16) as u16;
        if t != 0 && t != previous {
            return (x, t);
        }
    }
}

/// The largest |value| the wire carries for signal `i` of `spec` (0 if there is none).
pub(crate) fn wire_max(spec: &MessageSpec, i: usize) -> f32 {
    spec.signals.get(i).map_or(0.0, |s| {
        let (lo, hi) = s.encoding.range();
        hi.min(-lo)
    })
}

/// The torque bounds of [`sample::beyond`] for the limits `limit` (each >= +0, finite) of a
/// robot with `joints` joints: the top bit of `beyond(tau_j, bound_j)` is clear exactly when
/// |tau_j| < limit_j for a joint of the robot, |tau_j| <= limit_j for one it lacks (the bits of
/// non-negative floats order as the floats, so |tau| < l is |tau|'s bits <= l's bits - 1; a
/// limit 0 of a robot's joint wraps to u32::MAX, below which no torque is).
// mutant: returning bounds of all 0 or all 1 is equivalent (see the loop's comment)
fn inside_bounds(limit: &[f32; MAX_JOINTS], joints: usize) -> [u32; MAX_JOINTS] {
    let mut b = [0; MAX_JOINTS];
    for (j, (b, l)) in b.iter_mut().zip(limit).enumerate() {
        // The bounds only decide whether a step may skip `limit_torque`, which gives a torque
        // strictly inside its limit back unchanged and resets the saturation count, so a
        // bound that sends more steps there is equivalent: all bounds 0 or 1, and
        // mutant: `j < joints` -> `<=` or `==` (the first joint a robot lacks, torque 0 from
        // every robot, gets bound u32::MAX: all steps go there; the RRP arm lacks none and
        // never sends a torque exactly at its limit: it leaves the clamp to the node)
        *b = l.to_bits().wrapping_sub(u32::from(j < joints));
    }
    b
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
    /// Per joint, the bound of `tau_limit` as [`sample::beyond`] takes it: the limit's bits
    /// minus 1 for a joint of the robot (inside: |tau| < limit), its bits for a joint the robot
    /// lacks (inside: |tau| <= limit = 0, a zero torque), set with `tau_limit`.
    tau_inside: [u32; MAX_JOINTS],
    /// Jump and position/velocity bounds of a sample set, set on entering Run.
    bounds: JointBounds,
    /// Consecutive steps with a torque at its limit, and the bound (steps; 0: none), set on
    /// entering Run from `saturation_max_s`.
    sat_steps: u32,
    sat_max_steps: u32,
    /// The arm token of this session (in the heartbeat) and the generator's state.
    arm_token: u16,
    token_state: u32,
    /// A HostHeartbeat with this session's token arrived (Run needs it).
    armed: bool,
    /// When the last valid HostHeartbeat arrived (us), the command timeout (us; 0: none), set
    /// on entering Run from `host_timeout_s`, and their sum (u64::MAX without a timeout): Run
    /// trips at the deadline.
    host_seen_us: u64,
    host_timeout_us: u64,
    host_deadline_us: u64,
    /// In Fault after a host timeout with the damped fallback: damping torques go out.
    damping_hold: bool,
    /// The set-point in force (`input.setpoint`) is still slewing towards `setpoint`.
    slewing: bool,
    /// Transmissions refused in a row (the bus-off detector).
    tx_fail_run: u32,
    /// `stats.rx_bus_errors` and `stats.tx_dropped` at the last heartbeat (its warnings).
    warn_rx: u32,
    warn_tx: u32,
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
            tau_inside: [0; MAX_JOINTS],
            bounds: JointBounds::new(0.0, [0.0; MAX_JOINTS], [0.0; MAX_JOINTS], [0.0; MAX_JOINTS]),
            sat_steps: 0,
            sat_max_steps: 0,
            arm_token: 0,
            token_state: TOKEN_SEED,
            armed: false,
            host_seen_us: 0,
            host_timeout_us: 0,
            host_deadline_us: u64::MAX,
            damping_hold: false,
            slewing: false,
            tx_fail_run: 0,
            warn_rx: 0,
            warn_tx: 0,
            report: TickReport::default(),
            store: store::StoreLink::default(),
        }
    }

    /// A fresh arm token at `now` (a new session: Config entered from Init, Stopped or Fault
    /// entered): the previous one no longer arms, and the heartbeat at the end of this tick
    /// tells the new one.
    fn new_token(&mut self, now: u64) {
        let (st, t) = next_token(self.token_state, now, self.arm_token);
        self.token_state = st;
        self.arm_token = t;
        self.armed = false;
        self.next_heartbeat_us = 0;
    }

    /// The arm token of the current session (as the heartbeat carries it; 0 before the first
    /// Config).
    pub fn arm_token(&self) -> u16 {
        self.arm_token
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
                    accepted += u32::from(self.on_frame(frame, now));
                }
                Err(nb::Error::WouldBlock) => break,
                // an error frame (or a driver error) is counted and the frames behind it are
                // still read (an error flood cannot starve the node; the loop is bounded)
                Err(nb::Error::Other(e)) => self.on_rx_error(&e),
            }
        }
        self.report.received = received;
        self.stats.rx_frames = self.stats.rx_frames.saturating_add(received);
        self.stats.accepted = self.stats.accepted.saturating_add(accepted);
        if self.state == NodeState::Run {
            if now >= self.host_deadline_us {
                self.host_timeout();
            } else {
                match self.take_sample(now) {
                    Some(s) => self.control(&s, now),
                    None => {
                        if now.saturating_sub(self.last_sample_us) >= self.watchdog_us {
                            bump(&mut self.stats.watchdog_trips);
                            self.trip(FaultCode::Watchdog);
                        }
                    }
                }
            }
        } else if self.damping_hold {
            self.damp(now);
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

    /// The next complete, young enough sample set, its q and qdot written to the robot's input
    /// ([`Sampler::take`] with the node's bounds).
    #[inline(always)]
    fn take_sample(&mut self, now: u64) -> Option<Sample> {
        self.sampler.take(
            self.robot.joints(),
            &mut self.input.q,
            &mut self.input.qd,
            now,
            self.sample_age_us,
            &self.bounds,
        )
    }

    /// A force sample from the bus or the local port: kept if plausible; an implausible one
    /// latches [`FaultCode::ForceRange`] in Run, a frozen one [`FaultCode::ForceFrozen`].
    fn on_force(&mut self, f: &ForceReading) {
        let verdict = self
            .sampler
            .force(f, self.force_wire, self.cfg.force_frozen_samples);
        // the robot's input follows the sampler's force reading here, where it changes (not
        // copied on every control step)
        self.input.force = self.sampler.latest_force();
        if self.state == NodeState::Run {
            match verdict {
                ForceVerdict::Implausible => self.trip(FaultCode::ForceRange),
                ForceVerdict::Frozen => self.trip(FaultCode::ForceFrozen),
                ForceVerdict::Kept | ForceVerdict::Dropped => {}
            }
        }
    }

    /// A receive error from the driver: an overrun (frames lost in the driver) or a bus error
    /// (error frames, error-passive; the heartbeat's warning); counted by kind.
    #[cold]
    #[inline(never)]
    fn on_rx_error<E: embedded_can::Error>(&mut self, e: &E) {
        match e.kind() {
            embedded_can::ErrorKind::Overrun => bump(&mut self.stats.rx_overruns),
            _ => bump(&mut self.stats.rx_bus_errors),
        }
    }

    /// No valid HostHeartbeat within the command timeout: latch `HostTimeout`; with the damped
    /// fallback, damping torques follow (see [`ControllerNode::damp`]).
    #[cold]
    #[inline(never)]
    fn host_timeout(&mut self) {
        bump(&mut self.stats.host_timeouts);
        self.trip(FaultCode::HostTimeout);
        self.damping_hold = self.cfg.host_timeout_action == TimeoutAction::Damp;
    }

    /// The damped hold after a host timeout: on each fresh sample set, tau_i = -damping qdot_i
    /// within the torque limit (its seq the sample's), until ClearFault.
    #[cold]
    #[inline(never)]
    fn damp(&mut self, now: u64) {
        let Some(s) = self.take_sample(now) else {
            return;
        };
        let mut tau = [0.0; MAX_JOINTS];
        for ((t, &qd), &m) in tau.iter_mut().zip(&self.input.qd).zip(&self.tau_limit) {
            let x = -self.cfg.damping * qd;
            // a NaN velocity gives no torque
            *t = if x.is_finite() { clamp_abs(x, m) } else { 0.0 };
        }
        self.torque_seq = s.seq;
        self.send_torque(tau);
    }

    /// The heartbeat's warning bits (see [`Heartbeat::WARN_SATURATED`] and the others); the
    /// receive and transmit bits cover the time since the last heartbeat.
    fn warnings(&mut self) -> u8 {
        let mut w = 0;
        if self.sat_steps > 0 {
            w |= Heartbeat::WARN_SATURATED;
        }
        if self.stats.rx_bus_errors != self.warn_rx {
            w |= Heartbeat::WARN_RX_ERRORS;
        }
        if self.stats.tx_dropped != self.warn_tx {
            w |= Heartbeat::WARN_TX_FAILED;
        }
        if !self.inside_band() {
            w |= Heartbeat::WARN_NEAR_LIMIT;
        }
        self.warn_rx = self.stats.rx_bus_errors;
        self.warn_tx = self.stats.tx_dropped;
        w
    }

    /// Whether the latest joint frames (if any) lie inside every position and speed limit by
    /// `limit_hysteresis` (Run's condition after a limit fault, and the near-limit warning).
    fn inside_band(&self) -> bool {
        let Some((q, qd)) = self.sampler.latest(self.robot.joints()) else {
            return true;
        };
        let h = self.cfg.limit_hysteresis;
        let (lo, hi, vmax) = self.cfg.joint_limits();
        let joints = q.iter().zip(&qd).zip(lo.iter().zip(&hi)).zip(&vmax);
        joints
            .take(self.robot.joints())
            .all(|(((&q, &qd), (&lo, &hi)), &vmax)| {
                q >= lo + h && q <= hi - h && qd.abs() <= vmax - h
            })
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
            arm_token: self.arm_token,
            warnings: self.warnings(),
            ident_state: self.robot.ident_state(),
        };
        self.heartbeat_seq = self.heartbeat_seq.wrapping_add(1);
        // the fast encode (the generic one cost ~11 instructions per tick, amortized)
        self.transmit(self.topology.encode_heartbeat(&hb));
    }

    /// Acts on one received frame; `true` if it was accepted (addressed to this node and
    /// valid), `false` if it was refused (counted in `stats.errors`).
    ///
    /// The frame by value, also to [`ControllerNode::on_other_frame`]: its copy is made on that
    /// path only, so a joint state is decoded from the registers the bus read it into.
    #[inline]
    fn on_frame(&mut self, frame: B::Frame, now: u64) -> bool {
        // The per-tick frames first: a joint state costs a few dozen instructions this way
        // (`Topology::decode_joint_state`, same result as `decode`), everything else takes the
        // generic table-driven decode.
        if let Some((i, js)) = self.topology.decode_joint_state(&frame) {
            if self
                .sampler
                .joint(usize::from(i), &js, self.robot.joints(), now)
            {
                return true;
            }
            self.stats.errors.record(ErrorKind::UnknownId);
            return false;
        }
        self.on_other_frame(frame, now)
    }

    /// Every frame but a valid joint state: the generic decode and the dispatch.
    #[inline(never)]
    fn on_other_frame(&mut self, frame: B::Frame, now: u64) -> bool {
        let (node, msg) = match self.topology.decode_inbound(&frame) {
            Ok(Inbound::Message(node, msg)) => (node, msg),
            // frames only this node sends (heartbeat, torque, telemetry, answers, ...) from
            // someone else: never acted on, a second controller (every row a controller sends
            // has the controller's role, so it arrives under the controller's id only:
            // firmware/tests/protocol_table.rs)
            Ok(Inbound::ControllerOutput(_)) => {
                self.stats.errors.record(ErrorKind::UnknownId);
                self.second_controller();
                return false;
            }
            Err(e) => {
                self.stats.errors.record(e.kind());
                // a parameter write refused for its value is still answered, with the reason
                if let Some((id, why)) = self.topology.refused_param_set(&frame, &e) {
                    self.ack(id, 0.0, why);
                }
                return false;
            }
        };
        let ours = match (node, msg) {
            // mutant: this arm and the JointState arm of the dispatch below are equivalent when
            // deleted or changed: `on_frame` takes every frame that decodes to a JointState
            // (`Topology::decode_joint_state`: the same result as `decode`, checked bit for bit
            // in firmware/protocol/src/fast.rs' tests), so none reaches this function
            (BusNode::Joint(i), Message::JointState(_)) => usize::from(i) < self.robot.joints(),
            (BusNode::ForceSensor, Message::Force(_)) => true,
            (
                BusNode::Controller,
                Message::Mode(_)
                | Message::Setpoint(_)
                | Message::RrpMotion(_)
                | Message::LinkCommand(_)
                | Message::Gains(_)
                | Message::LambdaSource(_)
                | Message::ParamSet(_)
                | Message::ParamGet(_)
                | Message::ConfigSave(_)
                | Message::ConfigErase(_)
                | Message::HostHeartbeat(_)
                | Message::RrpPoseCommand(_),
            ) => true,
            _ => false,
        };
        if !ours {
            // Valid, but not a message this node receives (a joint the robot lacks): never
            // acted on.
            self.stats.errors.record(ErrorKind::UnknownId);
            return false;
        }
        match (node, msg) {
            // mutant: deleting this arm is equivalent (no JointState reaches here: see `ours`)
            (BusNode::Joint(i), Message::JointState(js)) => {
                self.sampler
                    .joint(usize::from(i), &js, self.robot.joints(), now);
            }
            (BusNode::ForceSensor, Message::Force(f)) => self.on_force(&f),
            (BusNode::Controller, Message::Mode(m)) => self.on_mode(m.request, now),
            (
                BusNode::Controller,
                Message::Setpoint(_) | Message::RrpMotion(_) | Message::LinkCommand(_),
            ) => {
                match R::setpoint_of(&msg) {
                    Some(sp) if self.state != NodeState::Fault && self.robot.takes(&sp) => {
                        self.setpoint = Some(sp);
                        // in Run the set-point in force follows it within the slew limit
                        self.slewing = self.state == NodeState::Run;
                    }
                    // faulted (or not this robot's set-point): ignored, counted
                    _ => bump(&mut self.stats.ignored),
                }
            }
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
            (BusNode::Controller, Message::HostHeartbeat(h)) => self.on_host_heartbeat(h, now),
            (BusNode::Controller, Message::RrpPoseCommand(_)) => self.on_robot_command(&msg),
            _ => {}
        }
        true
    }

    /// A robot's own command ([`Robot::command`]): its answer sent, or counted as ignored.
    #[inline(never)]
    fn on_robot_command(&mut self, msg: &Message) {
        match self.robot.command(msg, self.state) {
            Some(answer) => {
                self.send(&answer);
            }
            None => bump(&mut self.stats.ignored),
        }
    }

    /// A host heartbeat: with this session's token it arms Run and feeds the command timeout;
    /// with another (stale, replayed, from another session) it is ignored (counted).
    fn on_host_heartbeat(&mut self, h: HostHeartbeat, now: u64) {
        if h.arm_token == self.arm_token && self.state != NodeState::Fault {
            self.armed = true;
            self.host_seen_us = now;
            self.set_host_deadline();
        } else {
            bump(&mut self.stats.bad_tokens);
        }
    }

    /// The command timeout's deadline: the last valid host heartbeat plus the timeout (never
    /// without a timeout).
    fn set_host_deadline(&mut self) {
        self.host_deadline_us = if self.host_timeout_us > 0 {
            self.host_seen_us.saturating_add(self.host_timeout_us)
        } else {
            u64::MAX
        };
    }

    /// Frames only this node sends (heartbeat, torque, telemetry, parameter answers) arrived
    /// under its id: another controller is on the bus. Latched (the first fault is kept).
    #[cold]
    #[inline(never)]
    fn second_controller(&mut self) {
        bump(&mut self.stats.foreign_frames);
        if self.state != NodeState::Fault {
            self.trip(FaultCode::SecondController);
        }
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
                    // the watchdog time stays within its bound, and q_min_i <= q_max_i
                    if watchdog_us(self.robot.period_s(), cfg.watchdog_periods)
                        > MAX_WATCHDOG_MS * 1000
                        || !cfg.limits_ordered()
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
        let host_timeout = seconds_us(self.cfg.host_timeout_s);
        let next = match state::transition(self.state, request) {
            // Run needs a set-point, the arm token echoed (a HostHeartbeat of this session,
            // recent enough), the joints inside their limits by the hysteresis, and a watchdog
            // time within its bound (T_c may have been raised after `watchdog_periods` was set)
            Some(NodeState::Run)
                if self.setpoint.is_none()
                    || !self.armed
                    || (host_timeout > 0
                        && now.saturating_sub(self.host_seen_us) >= host_timeout)
                    || !self.inside_band()
                    || watchdog > MAX_WATCHDOG_MS * 1000 =>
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
            self.tau_inside = inside_bounds(&self.tau_limit, self.robot.joints());
            let (q_min, q_max, qd_max) = self.cfg.joint_limits();
            self.bounds = JointBounds::new(self.cfg.joint_jump_max, q_min, q_max, qd_max);
            let period = period_us(self.robot.period_s()).max(1);
            self.sat_max_steps =
                u32::try_from(seconds_us(self.cfg.saturation_max_s) / period).unwrap_or(u32::MAX);
            self.sat_steps = 0;
            // the first step takes the set-point as it is
            if let Some(sp) = self.setpoint {
                self.input.setpoint = sp;
            }
            self.slewing = false;
            self.host_timeout_us = host_timeout;
            self.set_host_deadline();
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
            // Run needs a set-point and a HostHeartbeat with the token received after this;
            // a session starts on leaving Init and ends on entering Stopped (or Fault): a new
            // token
            self.setpoint = None;
            self.damping_hold = false;
            self.armed = false;
            if (next == NodeState::Stopped && self.state != NodeState::Stopped)
                || self.state == NodeState::Init
            {
                self.new_token(now);
            }
        }
        self.state = next;
    }

    /// Per joint max(min(robot limit, wire limit), 0), by comparisons (`f32::min`/`max` are
    /// libm calls on the Cortex-M4F).
    fn torque_limits(&self) -> [f32; MAX_JOINTS] {
        let mut lim = self.robot.tau_max();
        for (m, &wire) in lim.iter_mut().zip(&self.tau_wire) {
            // mutant: `<` -> `<=` and `>` -> `>=` are equivalent: at equality both branches
            // give the same value (a robot's limit is +0.0 or positive, never -0.0)
            let x = if *m < wire { *m } else { wire };
            *m = if x > 0.0 { x } else { 0.0 };
        }
        lim
    }

    /// Latches `fault`: zero torque now (from Run), the set-point and the arm token dropped.
    #[cold]
    #[inline(never)]
    fn trip(&mut self, fault: FaultCode) {
        // out of Run the torque is zero already: no frame owed
        self.zero_pending |= self.state == NodeState::Run;
        self.state = NodeState::Fault;
        self.fault = fault;
        self.setpoint = None;
        self.report.tripped = Some(fault);
        let now = self.clock.now_us();
        self.new_token(now);
    }

    /// The set-point in force one step (`periods` sample periods) nearer the commanded one,
    /// within the robot's slew limit ([`Robot::slew`]).
    #[cold]
    #[inline(never)]
    fn slew(&mut self, periods: u32) {
        if let Some(target) = self.setpoint {
            let (next, done) = self.robot.slew(&self.input.setpoint, &target, periods);
            self.input.setpoint = next;
            self.slewing = !done;
        }
    }

    /// A sample set that broke a bound of [`JointBounds`] ([`Sample::broken`]): a non-finite
    /// value, else a position beyond its limits, a speed beyond its limit, else the jump.
    #[cold]
    #[inline(never)]
    fn sample_fault(&mut self) {
        let finite = self
            .input
            .q
            .iter()
            .chain(&self.input.qd)
            .all(|x| x.is_finite());
        let (position, speed) =
            self.bounds
                .outside(self.robot.joints(), &self.input.q, &self.input.qd);
        let fault = if !finite {
            FaultCode::NonFinite
        } else if position {
            FaultCode::PositionLimit
        } else if speed {
            FaultCode::VelocityLimit
        } else {
            FaultCode::JointJump
        };
        self.trip(fault);
    }

    /// The torque of a step outside (or at) a limit (a law sends its limit when it is limited:
    /// the RP law clamps, also while its anti-windup holds): a NaN trips `NonFinite`; otherwise
    /// each joint is clamped, and a step at a limit for longer than `saturation_max_s`
    /// (consecutive steps) trips `Saturation`. The torque to send, `None` if it tripped (the
    /// torques as scalars: the nominal step keeps them in registers).
    #[cold]
    #[inline(never)]
    fn limit_torque(&mut self, t1: f32, t2: f32, t3: f32) -> Option<[f32; MAX_JOINTS]> {
        let mut tau = [t1, t2, t3];
        let mut at_limit = false;
        for (j, (t, &m)) in tau.iter_mut().zip(&self.tau_limit).enumerate() {
            if !t.is_finite() {
                self.trip(FaultCode::NonFinite);
                return None;
            }
            *t = clamp_abs(*t, m);
            // mutant: `&&` -> `||` and `j < joints` -> `j <= joints` are equivalent: this runs
            // only when a joint the robot has is at or beyond its limit (`control`'s test lets
            // a joint the robot lacks through only with torque 0, which every robot sends), so
            // at_limit is true with or without the joint filter
            at_limit |= j < self.robot.joints() && t.abs() >= m;
        }
        if !at_limit {
            self.sat_steps = 0;
            return Some(tau);
        }
        self.sat_steps = self.sat_steps.saturating_add(1);
        if self.sat_max_steps > 0 && self.sat_steps > self.sat_max_steps {
            self.trip(FaultCode::Saturation);
            return None;
        }
        Some(tau)
    }

    fn control(&mut self, s: &Sample, now: u64) {
        if self.setpoint.is_none() {
            self.trip(FaultCode::Config);
            return;
        }
        if s.broken {
            self.sample_fault();
            return;
        }
        self.last_sample_us = now;
        if s.missed != 0 {
            self.stats.samples_missed = self.stats.samples_missed.saturating_add(s.missed);
        }
        self.torque_seq = s.seq;
        // q and qdot are in `self.input` already (`Sampler::take`), the set-point in force too
        self.input.sample = s.count;
        if self.slewing {
            self.slew(s.missed + 1);
        }
        // (`self.input.force` is the sampler's latest force reading: `on_force`)
        let out = self.robot.step(&self.input);
        if let Some(f) = out.fault {
            self.trip(f);
            return;
        }
        let [t1, t2, t3] = out.tau;
        // Nominally every torque is strictly inside its limit (a joint the robot lacks has
        // limit 0 and torque 0); otherwise clamp it, count the saturation, or trip. One test
        // for the three on the bits (`tau_inside`: no FPU flag transfer per joint; a NaN is
        // outside every bound).
        let [b1, b2, b3] = self.tau_inside;
        let outside = beyond(t1, b1) | beyond(t2, b2) | beyond(t3, b3);
        let tau = if outside >> 31 == 0 {
            self.sat_steps = 0;
            [t1, t2, t3]
        } else if let Some(limited) = self.limit_torque(t1, t2, t3) {
            limited
        } else {
            return;
        };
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
        // the per-tick frame: every torque sent is within `tau_limit` <= the wire's limit (the
        // law's output checked in `control`, the zero torque, the damped hold's clamp), so
        // `Topology::encode_torque_in_range` is the frame of `encode` without a range check
        // per field (torque_seq is 4 bits)
        let sent = self.transmit(self.topology.encode_torque_in_range(&cmd));
        if sent {
            self.report.torque = Some(tau);
        }
        sent
    }

    /// Encodes and transmits; counts and drops what the bus refuses.
    #[inline(never)]
    fn send(&mut self, msg: &Message) -> bool {
        self.transmit(self.topology.encode_outbound(msg))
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
            Ok(None) => {
                self.tx_fail_run = 0;
                true
            }
            Ok(Some(_replaced)) => {
                // a lower-priority frame was pushed out of the mailbox for this one
                bump(&mut self.stats.tx_dropped);
                self.tx_fail_run = 0;
                true
            }
            Err(_) => {
                self.tx_failed();
                false
            }
        }
    }

    /// The bus refused a frame: counted; `tx_fail_max` refusals in a row (bus-off, a dead
    /// transceiver, a full mailbox that never drains) latch `BusOff`.
    #[cold]
    #[inline(never)]
    fn tx_failed(&mut self) {
        bump(&mut self.stats.tx_dropped);
        self.tx_fail_run = self.tx_fail_run.saturating_add(1);
        let max = self.cfg.tx_fail_max;
        if max > 0 && self.tx_fail_run >= max && self.state != NodeState::Fault {
            self.trip(FaultCode::BusOff);
        }
    }
}
