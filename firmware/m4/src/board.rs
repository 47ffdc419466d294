//! The control path the board-like image `m4-board` links, and nothing else, so that its
//! flash/RAM figures and its symbol table (no f64 routine) are those of the firmware proper.
//!
//! It is the real controller node, `firmware::node::ControllerNode` with the RP hybrid robot
//! ([`RpRobot`], seed Ex. 3, model-based lambda, default parameters and settings), as
//! `firmware/board-g4` runs it, on the in-memory bus [`MemBus`] with a hand-driven clock.
//! [`Rig`] plays the other side of the bus: it configures the node (Config, set-point, Run),
//! and each [`Rig::tick`] queues one joint sample set (the `JointState` frames of joints 1 and 2,
//! sequence numbers advancing), advances the clock by one control period, runs
//! [`ControllerNode::tick`] and takes the frames the node sent (a `TorqueCommand` every tick, `Telemetry`
//! every 10th, a `Heartbeat` every 100th at the default rates).
use core::fmt;

use embedded_can::nb::Can;

use firmware::control::hybrid::HybridConfig;
use firmware::model::rp::{RpArm, RpParams};
use firmware::node::{
    first_session_token, Clock, ControllerNode, ManualClock, MemBus, NodeConfig, Robot, RpRobot,
    TickReport,
};
use firmware::protocol::{
    CanFrame, EncodeError, FaultCode, HostHeartbeat, JointState, Message, ModeCommand, ModeRequest,
    Node as BusNode, NodeState, Setpoint, Topology, MAX_JOINTS,
};
use firmware::ModelError;

/// Queue depth of the in-memory bus (a tick receives 2 frames and sends at most 3).
pub const BUS_DEPTH: usize = 8;

/// Control period of the rig (the default T_c = 1 ms), us.
pub const T_US: u64 = 1000;

/// Desired tangent speed u_d (m/s) and normal force lambda_d (N) of the set-point.
pub const SETPOINT: Setpoint = Setpoint {
    u_d: 0.2,
    lambda_d: 0.0,
};

/// The node's settings of the rig: the defaults, with a host (command) timeout of 10 s, longer
/// than any run of the rig (which sends no host heartbeat after the start): the check runs on
/// every tick, and never trips.
pub fn rig_config() -> NodeConfig {
    NodeConfig {
        host_timeout_s: 10.0,
        ..NodeConfig::default()
    }
}

/// The host heartbeat that echoes the arm token a node picks when its clock first reads
/// `now_us` ([`first_session_token`]): Run needs it after Config.
pub fn arm_frame(topo: &Topology, now_us: u64) -> Result<CanFrame, RigError> {
    let hb = Message::HostHeartbeat(HostHeartbeat {
        arm_token: first_session_token(now_us),
    });
    topo.encode::<CanFrame>(BusNode::Controller, &hb)
        .map_err(RigError::Encode)
}

/// The node the board runs: RP hybrid controller on the in-memory bus.
pub type BoardNode<'c> = ControllerNode<MemBus<BUS_DEPTH>, &'c ManualClock, RpRobot>;

/// Why the rig could not run a tick on the node's nominal path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RigError {
    /// The model refused the rig's sample state.
    Model(ModelError),
    /// A frame of the rig could not be encoded.
    Encode(EncodeError),
    /// The bus queue was full.
    BusFull,
    /// The node is not running (its state and latched fault).
    NotRunning(NodeState, FaultCode),
    /// The tick sent no torque command.
    NoTorque,
}

impl RigError {
    /// What went wrong, without the values (printing an `f32` would link `core::fmt`'s float
    /// formatting, ~20 KiB, into the board image; a board reports codes, not text).
    pub fn what(&self) -> &'static str {
        match self {
            Self::Model(_) => "the model refused the sample state",
            Self::Encode(_) => "a rig frame could not be encoded",
            Self::BusFull => "in-memory bus full",
            Self::NotRunning(..) => "node not running (fault or wrong state)",
            Self::NoTorque => "no torque command this tick",
        }
    }
}

impl fmt::Display for RigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Model(e) => write!(f, "model: {e}"),
            Self::Encode(e) => write!(f, "encode: {e}"),
            Self::BusFull => write!(f, "in-memory bus full"),
            Self::NotRunning(s, c) => write!(f, "node not running: state {s:?}, fault {c:?}"),
            Self::NoTorque => write!(f, "no torque command this tick"),
        }
    }
}

/// The node plus the joint devices' side of the bus (see the module doc).
pub struct Rig<'c> {
    node: BoardNode<'c>,
    clock: &'c ManualClock,
    /// The two joint-state frames of the sample state, for each 4-bit sequence number.
    frames: [[CanFrame; 2]; 16],
    seq: u8,
}

/// The node's parameters, its bus topology and the joint devices' frames of the rig's sample
/// state (every 4-bit sequence number), shared by [`Rig`] and [`Preloaded`].
struct Setup {
    robot: RpRobot,
    topo: Topology,
    frames: [[CanFrame; 2]; 16],
    /// Config, the set-point [`SETPOINT`], Run.
    start: [CanFrame; 3],
}

impl Setup {
    /// Every documented default; the sample state is the RP arm on the guide at q1 = 0.4 rad
    /// moving with u_d (qdot = G u_d, seed (20)-(22)).
    fn new() -> Result<Self, RigError> {
        let params = RpParams::default();
        let arm = RpArm::new(params).map_err(RigError::Model)?;
        let (q, qd) = arm
            .initial_state(0.4, SETPOINT.u_d)
            .map_err(RigError::Model)?;
        let robot = RpRobot::new(params, HybridConfig::default()).map_err(RigError::Model)?;
        let topo = Topology::DEFAULT;
        let encode = |from: BusNode, msg: Message| {
            topo.encode::<CanFrame>(from, &msg)
                .map_err(RigError::Encode)
        };
        let joint = |i: u8, q: f32, qdot: f32, seq: u8| {
            encode(
                BusNode::Joint(i),
                Message::JointState(JointState { q, qdot, seq }),
            )
        };
        let setpoint = encode(BusNode::Controller, Message::Setpoint(SETPOINT))?;
        let mut frames = [[setpoint; 2]; 16];
        for (seq, pair) in (0_u8..).zip(frames.iter_mut()) {
            *pair = [joint(0, q.x, qd.x, seq)?, joint(1, q.y, qd.y, seq)?];
        }
        let mode = |request| encode(BusNode::Controller, Message::Mode(ModeCommand { request }));
        Ok(Self {
            robot,
            topo,
            frames,
            start: [
                mode(ModeRequest::Config)?,
                setpoint,
                mode(ModeRequest::Run)?,
            ],
        })
    }

    /// A node on an empty in-memory bus, configured and running (its sent frames dropped).
    fn node<const D: usize, C: Clock>(
        &self,
        clock: C,
    ) -> Result<ControllerNode<MemBus<D>, C, RpRobot>, RigError> {
        let [config, setpoint, run] = self.start;
        let arm = arm_frame(&self.topo, clock.now_us())?;
        let mut node = ControllerNode::new(
            MemBus::new(),
            clock,
            self.robot.clone(),
            self.topo,
            rig_config(),
        );
        for f in [config, setpoint, arm, run] {
            if !node.bus_mut().inject(f) {
                return Err(RigError::BusFull);
            }
        }
        node.tick();
        node.bus_mut().clear_sent();
        match node.state() {
            NodeState::Run => Ok(node),
            s => Err(RigError::NotRunning(s, node.fault())),
        }
    }
}

impl<'c> Rig<'c> {
    /// A node with every documented default, configured and running (Config, set-point
    /// [`SETPOINT`], Run), on the state of the RP arm on the guide at q1 = 0.4 rad moving with
    /// u_d (qdot = G u_d, seed (20)-(22)).
    pub fn new(clock: &'c ManualClock) -> Result<Self, RigError> {
        let setup = Setup::new()?;
        Ok(Self {
            node: setup.node(clock)?,
            clock,
            frames: setup.frames,
            seq: 0,
        })
    }

    fn running(&self) -> Result<(), RigError> {
        match self.node.state() {
            NodeState::Run => Ok(()),
            s => Err(RigError::NotRunning(s, self.node.fault())),
        }
    }

    /// The node.
    pub fn node(&self) -> &BoardNode<'c> {
        &self.node
    }

    /// The joint-state frames (joints 1, 2) of the sample state with sequence number `seq` mod 16.
    pub fn frames(&self, seq: u8) -> &[CanFrame; 2] {
        let [first, ..] = &self.frames;
        self.frames.get(usize::from(seq & 15)).unwrap_or(first)
    }

    /// One control period: queue the next joint sample set, advance the clock by [`T_US`], run
    /// [`ControllerNode::tick`], take what it sent. Returns the node's report.
    #[inline]
    pub fn tick(&mut self) -> Result<TickReport, RigError> {
        self.seq = self.seq.wrapping_add(1) & 15;
        let [a, b] = *self.frames(self.seq);
        if !(self.node.bus_mut().inject(a) && self.node.bus_mut().inject(b)) {
            return Err(RigError::BusFull);
        }
        self.clock.advance(T_US);
        let report = self.node.tick();
        self.node.bus_mut().clear_sent();
        self.running()?;
        if report.torque.is_none() {
            return Err(RigError::NoTorque);
        }
        Ok(report)
    }
}

/// Frames of the joint devices released to the node so far: the first `released` frames of
/// the schedule (shared by [`ScheduleClock`] and [`ScheduledBus`]).
#[derive(Debug, Default)]
pub struct Released(core::cell::Cell<usize>);

/// A clock that starts the next control period ([`T_US`] later) at every reading and releases
/// that period's joint-state frames (one per joint): the node reads the clock once per
/// [`ControllerNode::tick`], before it reads the bus.
#[derive(Debug)]
pub struct ScheduleClock<'a> {
    t_us: core::cell::Cell<u64>,
    released: &'a Released,
    per_tick: usize,
}

impl Clock for ScheduleClock<'_> {
    #[inline]
    fn now_us(&self) -> u64 {
        let t = self.t_us.get().wrapping_add(T_US);
        self.t_us.set(t);
        self.released
            .0
            .set(self.released.0.get().wrapping_add(self.per_tick));
        t
    }
}

/// A bus that plays a schedule of received frames (a slice, read in order up to what the clock
/// released) and records what the node sends into a slice (refusing with `WouldBlock` once it
/// is full), with nothing to run between ticks (for [`Preloaded`]).
#[derive(Debug)]
pub struct ScheduledBus<'a> {
    rx: &'a [CanFrame],
    read: usize,
    released: &'a Released,
    tx: &'a mut [CanFrame],
    sent: usize,
}

impl Can for ScheduledBus<'_> {
    type Frame = CanFrame;
    type Error = <MemBus<1> as Can>::Error;

    #[inline]
    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, Self::Error> {
        let Some(slot) = self.tx.get_mut(self.sent) else {
            return Err(nb::Error::WouldBlock);
        };
        *slot = *frame;
        self.sent += 1;
        Ok(None)
    }

    #[inline]
    fn receive(&mut self) -> nb::Result<CanFrame, Self::Error> {
        if self.read >= self.released.0.get() {
            return Err(nb::Error::WouldBlock);
        }
        let frame = *self.rx.get(self.read).ok_or(nb::Error::WouldBlock)?;
        self.read += 1;
        Ok(frame)
    }
}

/// Most start frames of a [`Preset`].
pub const MAX_START: usize = 4;

/// Start frames of the RP presets: Config, the set-point, the host heartbeat echoing the arm
/// token, Run.
pub const START_FRAMES: usize = 4;

/// What a [`Preloaded`] node runs: its robot, the start frames (Config, robot choice and
/// set-point, Run) and its sample state's joint-state frames for each 4-bit sequence number.
pub struct Preset<R> {
    /// The robot.
    pub robot: R,
    /// The bus topology.
    pub topo: Topology,
    /// The start frames (the first `start_len`).
    pub start: [CanFrame; MAX_START],
    /// How many start frames.
    pub start_len: usize,
    /// The joint-state frames of each sequence number (the first `joints`).
    pub frames: [[CanFrame; MAX_JOINTS]; 16],
    /// Joints of the robot.
    pub joints: usize,
}

impl Preset<RpRobot> {
    /// The RP rig's ([`Rig`]): every documented default, the arm on the guide at q1 = 0.4 rad
    /// moving with u_d.
    pub fn rp() -> Result<Self, RigError> {
        let setup = Setup::new()?;
        // the preloaded node's clock first reads one period (the start tick)
        let [config, setpoint, run] = setup.start;
        let first = [config, setpoint, arm_frame(&setup.topo, T_US)?, run];
        let mut start = [CanFrame::EMPTY; MAX_START];
        for (slot, f) in start.iter_mut().zip(first) {
            *slot = f;
        }
        let mut frames = [[CanFrame::EMPTY; MAX_JOINTS]; 16];
        for (slot, pair) in frames.iter_mut().zip(setup.frames) {
            for (s, f) in slot.iter_mut().zip(pair) {
                *s = f;
            }
        }
        Ok(Self {
            robot: setup.robot,
            topo: setup.topo,
            start,
            start_len: first.len(),
            frames,
            joints: 2,
        })
    }
}

/// The schedule of a [`Preloaded`] run: the frames the node receives and room for what it sends.
pub struct Schedule<const N: usize> {
    rx: [CanFrame; N],
    tx: [CanFrame; N],
    released: Released,
    start_len: usize,
    joints: usize,
}

impl<const N: usize> Schedule<N> {
    /// The RP preset's schedule ([`Schedule::of`], [`Preset::rp`]).
    pub fn new() -> Result<Self, RigError> {
        Ok(Self::of(&Preset::rp()?))
    }

    /// The start frames, then the joint frames of the sample sets with sequence numbers
    /// 1, 2, ... (one per joint per period) until `N` frames; `N` frames of room to send.
    pub fn of<R>(preset: &Preset<R>) -> Self {
        let mut rx = [CanFrame::EMPTY; N];
        let start_len = preset.start_len.min(N).min(MAX_START);
        let joints = preset.joints.clamp(1, MAX_JOINTS);
        let (start, rest) = rx.split_at_mut(start_len);
        start.copy_from_slice(preset.start.get(..start_len).unwrap_or(&[]));
        let [first, ..] = preset.frames;
        for (k, set) in (1..).zip(rest.chunks_mut(joints)) {
            let frames = preset.frames.get(k % 16).copied().unwrap_or(first);
            for (slot, f) in set.iter_mut().zip(frames) {
                *slot = f;
            }
        }
        Self {
            rx,
            tx: [CanFrame::EMPTY; N],
            released: Released::default(),
            start_len,
            joints,
        }
    }

    /// Control periods the schedule holds after the start frames.
    pub const fn ticks(&self) -> usize {
        (N - self.start_len) / self.joints
    }
}

/// The preloaded node: [`ControllerNode`] on a [`ScheduledBus`] and a [`ScheduleClock`].
pub type PreloadedNode<'a, R = RpRobot> = ControllerNode<ScheduledBus<'a>, ScheduleClock<'a>, R>;

/// The rig's node on a [`Schedule`]: [`Preloaded::tick`] is exactly [`ControllerNode::tick`] (the
/// joint states from the bus, one control step, the torque command and, at their rates,
/// telemetry and heartbeat into the bus) with no test-bench work around it; what the
/// `node tick (ControllerNode::tick)` benchmarks time.
pub struct Preloaded<'a, R: Robot = RpRobot> {
    node: PreloadedNode<'a, R>,
}

impl<'a> Preloaded<'a> {
    /// The RP node configured and running on `schedule` (its start frames received).
    pub fn new<const N: usize>(schedule: &'a mut Schedule<N>) -> Result<Self, RigError> {
        Self::with(schedule, Preset::rp()?)
    }
}

impl<'a, R: Robot> Preloaded<'a, R> {
    /// `preset`'s node configured and running on `schedule` (made from the same preset).
    pub fn with<const N: usize>(
        schedule: &'a mut Schedule<N>,
        preset: Preset<R>,
    ) -> Result<Self, RigError> {
        let released = &schedule.released;
        let per_tick = schedule.joints;
        // the first reading of the clock (the start tick) releases one set more: exactly the
        // start frames then
        released.0.set(schedule.start_len.saturating_sub(per_tick));
        let bus = ScheduledBus {
            rx: &schedule.rx,
            read: 0,
            released,
            tx: &mut schedule.tx,
            sent: 0,
        };
        let clock = ScheduleClock {
            t_us: core::cell::Cell::new(0),
            released,
            per_tick,
        };
        let mut node = ControllerNode::new(bus, clock, preset.robot, preset.topo, rig_config());
        node.tick();
        match node.state() {
            NodeState::Run => Ok(Self { node }),
            s => Err(RigError::NotRunning(s, node.fault())),
        }
    }

    /// One [`ControllerNode::tick`] on the next period's sample set.
    #[inline]
    pub fn tick(&mut self) -> TickReport {
        self.node.tick()
    }

    /// The node.
    pub fn node(&self) -> &PreloadedNode<'a, R> {
        &self.node
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rig_runs_the_node_on_its_nominal_path() {
        let clock = ManualClock::new(0);
        let mut rig = Rig::new(&clock).unwrap();
        for _ in 0..250 {
            let r = rig.tick().unwrap();
            assert_eq!(r.received, 2);
            let tau = r.torque.unwrap();
            assert!(tau.iter().all(|t| t.is_finite()) && tau[0] != 0.0);
        }
        let s = rig.node().stats();
        assert_eq!((s.steps, s.errors.total(), s.tx_dropped), (250, 0, 0));
    }

    #[test]
    fn every_robot_preset_runs_every_queued_tick_on_its_nominal_path() {
        use firmware::protocol::RrpMotionCode;
        let presets = [
            crate::robots::any_rp().unwrap(),
            crate::robots::rrp(RrpMotionCode::Hold).unwrap(),
            crate::robots::rrp(RrpMotionCode::SelfMotion).unwrap(),
        ];
        for preset in presets {
            let joints = preset.joints;
            let mut schedule = Schedule::<{ 4 + 3 * 300 }>::of(&preset);
            let ticks = schedule.ticks();
            let mut p = Preloaded::with(&mut schedule, preset).unwrap();
            for k in 0..ticks {
                let r = p.tick();
                assert_eq!(r.received as usize, joints, "tick {k}");
                assert!(r.torque.is_some() && r.tripped.is_none(), "tick {k}: {r:?}");
            }
            let s = p.node().stats();
            assert_eq!((s.errors.total(), s.tx_dropped), (0, 0));
            assert_eq!(s.steps as usize, ticks);
        }
    }

    #[test]
    fn the_preloaded_node_runs_every_queued_tick_on_its_nominal_path() {
        let mut schedule = Schedule::<{ START_FRAMES + 2 * 1024 }>::new().unwrap();
        assert_eq!(schedule.ticks(), 1024);
        let mut p = Preloaded::new(&mut schedule).unwrap();
        for k in 0..1024 {
            let r = p.tick();
            assert_eq!(r.received, 2, "tick {k}");
            assert!(r.torque.is_some() && r.tripped.is_none(), "tick {k}: {r:?}");
        }
        let s = p.node().stats();
        assert_eq!((s.steps, s.errors.total(), s.tx_dropped), (1024, 0, 0));
        assert_eq!(p.node().state(), NodeState::Run);
    }
}
#[cfg(test)]
mod robot_choice {
    use super::*;

    /// The RP arm behind the run-time robot choice for longer than `saturation_max_s` (1 s):
    /// the node judged saturation over all three joint slots, and the RP arm's unused third
    /// one (limit 0) read as a torque at its limit, so the node faulted `Saturation` after
    /// 1000 ticks (the bench row found it).
    #[test]
    fn the_rp_arm_behind_the_choice_stays_on_its_nominal_path_past_the_saturation_time() {
        let preset = crate::robots::any_rp().unwrap();
        let mut schedule = Schedule::<{ START_FRAMES + 2 * 1100 }>::of(&preset);
        let ticks = schedule.ticks();
        assert_eq!(ticks, 1100);
        let mut p = Preloaded::with(&mut schedule, preset).unwrap();
        for k in 0..ticks {
            let r = p.tick();
            assert!(
                r.received == 2 && r.torque.is_some() && r.tripped.is_none(),
                "tick {k}: {r:?}, fault {:?}",
                p.node().fault()
            );
        }
        assert_eq!(p.node().stats().steps, 1100);
    }
}
