//! Shared rig of the node tests: the node on the in-memory bus with a hand-driven clock, and
//! helpers that speak the protocol from the other side (host, joints, force sensor).
#![allow(dead_code)]
use firmware::control::hybrid::HybridConfig;
use firmware::model::rp::RpParams;
use firmware::node::{ControllerNode, ManualClock, MemBus, NodeConfig, RpRobot};
use firmware::protocol::{
    CanFrame, ForceReading, ForceStatus, HostHeartbeat, JointState, Message, ModeCommand,
    ModeRequest, Node as BusNode, Setpoint, Topology,
};

/// Wire ids of the rows the tests write, looked up by name in the descriptions.
pub mod param {
    use firmware::config::{id_of, Described};
    use firmware::control::hybrid::HybridConfig;
    use firmware::model::rp::RpParams;
    use firmware::node::NodeConfig;

    pub const K_U: u16 = id_of(HybridConfig::FIELDS, "k_u");
    pub const K_LAMBDA: u16 = id_of(HybridConfig::FIELDS, "k_lambda");
    pub const LAMBDA_SOURCE: u16 = id_of(HybridConfig::FIELDS, "lambda_source");
    pub const M2: u16 = id_of(RpParams::FIELDS, "m2");
    pub const WATCHDOG_PERIODS: u16 = id_of(NodeConfig::FIELDS, "watchdog_periods");
}

/// Queue depth of the in-memory bus.
pub const DEPTH: usize = 256;
/// Control period of the rig, us.
pub const T_US: u64 = 1000;

pub type TestNode<'c> = ControllerNode<MemBus<DEPTH>, &'c ManualClock, RpRobot>;

pub fn node(clock: &ManualClock) -> TestNode<'_> {
    node_with(
        clock,
        RpRobot::new(RpParams::default(), HybridConfig::default()).unwrap(),
    )
}

/// The node running `robot` on the rig's bus, default topology and node settings.
pub fn node_with<R: firmware::node::Robot>(
    clock: &ManualClock,
    robot: R,
) -> ControllerNode<MemBus<DEPTH>, &ManualClock, R> {
    ControllerNode::new(
        MemBus::new(),
        clock,
        robot,
        Topology::DEFAULT,
        NodeConfig::default(),
    )
}

/// A frame from `from` carrying `msg`.
pub fn frame(from: BusNode, msg: Message) -> CanFrame {
    Topology::DEFAULT.encode(from, &msg).unwrap()
}

pub fn host(msg: Message) -> CanFrame {
    frame(BusNode::Controller, msg)
}

pub fn mode(r: ModeRequest) -> CanFrame {
    host(Message::Mode(ModeCommand { request: r }))
}

/// A host heartbeat echoing `arm_token`.
pub fn host_heartbeat(arm_token: u16) -> CanFrame {
    host(Message::HostHeartbeat(HostHeartbeat { arm_token }))
}

/// The host heartbeat that arms `n`: its current token echoed (what a host reads from the
/// node's heartbeat; `node_faults::arming_needs_the_token_of_this_session` checks the two agree).
pub fn arm<B, C, R: firmware::node::Robot, F>(n: &ControllerNode<B, C, R, F>) -> CanFrame
where
    B: embedded_can::nb::Can,
    C: firmware::node::Clock,
    F: firmware::node::ForceInput,
{
    host_heartbeat(n.arm_token())
}

pub fn setpoint(u_d: f32, lambda_d: f32) -> CanFrame {
    host(Message::Setpoint(Setpoint { u_d, lambda_d }))
}

/// The two joint-state frames and the force frame of one sample.
pub fn sample(q: [f32; 2], qd: [f32; 2], seq: u8, lambda: f32) -> [CanFrame; 3] {
    let js = |i: u8| {
        frame(
            BusNode::Joint(i),
            Message::JointState(JointState {
                q: q[usize::from(i)],
                qdot: qd[usize::from(i)],
                seq: seq & 15,
            }),
        )
    };
    let f = frame(
        BusNode::ForceSensor,
        Message::Force(ForceReading {
            lambda_meas: lambda,
            status: ForceStatus::Ok,
            seq: seq & 15,
        }),
    );
    [js(0), js(1), f]
}

/// Queues `frames` for a node on the test bus (any robot).
pub fn inject<C: firmware::node::Clock, R: firmware::node::Robot>(
    n: &mut ControllerNode<MemBus<DEPTH>, C, R>,
    frames: &[CanFrame],
) {
    for f in frames {
        assert!(n.bus_mut().inject(*f), "rig queue full");
    }
}

/// Every frame the node sent since the last call, decoded.
pub fn sent<C: firmware::node::Clock, R: firmware::node::Robot>(
    n: &mut ControllerNode<MemBus<DEPTH>, C, R>,
) -> Vec<Message> {
    let mut out = Vec::new();
    while let Some(f) = n.bus_mut().pop_sent() {
        let (who, msg) = Topology::DEFAULT
            .decode(&f)
            .expect("the node sent a frame it cannot decode");
        assert_eq!(who, BusNode::Controller);
        out.push(msg);
    }
    out
}

/// The `ParamAck`s among `msgs`.
pub fn acks(msgs: &[Message]) -> Vec<firmware::protocol::ParamAck> {
    msgs.iter()
        .filter_map(|m| match m {
            Message::ParamAck(a) => Some(*a),
            _ => None,
        })
        .collect()
}

pub fn torques(msgs: &[Message]) -> Vec<[f32; 3]> {
    msgs.iter()
        .filter_map(|m| match m {
            Message::Torque(t) => Some(t.tau),
            _ => None,
        })
        .collect()
}

/// A point on the guide x + y = L (L = 1 m of the default parameters) at angle q1, moving
/// along it with tangent speed u: q2 = L / (sin q1 + cos q1), qdot = G(q) u, written out
/// from the geometry (seed (14)-(16)), not from the firmware.
pub fn on_guide(q1: f32, u: f32) -> ([f32; 2], [f32; 2]) {
    let (s, c) = (q1.sin(), q1.cos());
    let q2 = 1.0 / (s + c);
    ([q1, q2], [-(s + c) / q2 * u, (c - s) * u])
}
