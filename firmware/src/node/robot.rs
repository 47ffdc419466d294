//! The robot-specific part of the node: a trait the RP hybrid controller (seed Ex. 3) and the
//! RRP gravity hold / self-motion (seed Ex. 1) both fit. The node owns the bus, the state
//! machine, the watchdog and the frames; a [`Robot`] owns its parameters (its configuration
//! description, validated), its control law and the types of its set-point and telemetry, so a
//! robot plugs in without the node knowing its fields.
use embedded_can::Frame;

use crate::config::{self, Described, Field};
use crate::protocol::{
    EncodeError, FaultCode, LinkIdentState, Message, NodeState, ParamResult, Topology, MAX_JOINTS,
};

/// One joint sample set, as the node assembled it from the joint-state frames of one tick,
/// with the set-point in force (of the robot's type `S`) and the latest force-sensor sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotInput<S> {
    /// Joint positions q (rad or m); entries past [`Robot::JOINTS`] are 0.
    pub q: [f32; MAX_JOINTS],
    /// Joint velocities qdot (rad/s or m/s).
    pub qd: [f32; MAX_JOINTS],
    /// Running sample number: advances by the number of sensor periods since the previous
    /// sample set (1 normally, more when samples were lost).
    pub sample: u32,
    /// The task set-point in force.
    pub setpoint: S,
    /// Latest valid force-sensor reading (lambda_meas, N) and its running sample number.
    pub force: Option<(f32, u32)>,
}

/// What one control step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotOutput {
    /// Joint torques (N m, N) for every joint, finite; the node clamps them into its limits
    /// (the least of [`Robot::tau_max`] and the wire's range) and counts the saturation, so a
    /// robot may leave that to it.
    pub tau: [f32; MAX_JOINTS],
    /// A fault the law detected (the node latches it and sends zero torque).
    pub fault: Option<FaultCode>,
}

/// Parameter writes one configuration message stands for (at most four, all or none).
pub type ParamWrites = heapless::Vec<(u16, f32), 4>;

/// A robot's telemetry as the node sends it: one frame from the node's topology.
pub trait TelemetryFrame: Copy {
    /// The frame (values outside the wire range saturated and flagged, or refused).
    fn frame<F: Frame>(&self, topology: &Topology) -> Result<F, EncodeError>;
}

impl TelemetryFrame for crate::protocol::Telemetry {
    #[inline(always)]
    fn frame<F: Frame>(&self, topology: &Topology) -> Result<F, EncodeError> {
        topology.encode_telemetry(self)
    }
}

/// Task telemetry (u, e_u, lambda, e_lambda of seed (24)) as the law computed it: the frame
/// shows an out-of-range value at the wire's bound and a non-finite one as 0, each with its
/// bit set in the frame's `saturated` flag (`Telemetry::saturating`), so a clipped value can
/// be told from a real one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskTelemetry(pub [f32; 4]);

impl TelemetryFrame for TaskTelemetry {
    #[inline(always)]
    fn frame<F: Frame>(&self, topology: &Topology) -> Result<F, EncodeError> {
        topology.encode_telemetry_saturating(self.0)
    }
}

/// The robot-specific part of a controller node (parameters, set-point, telemetry, law).
pub trait Robot {
    /// Number of joints (at most [`MAX_JOINTS`]); the node waits for this many joint states.
    const JOINTS: usize;

    /// The robot's configuration description: the sections whose rows [`Robot::param`] and
    /// [`Robot::set_params`] serve (wire ids unique together with the node's own rows).
    const FIELDS: &'static [&'static [Field]];

    /// The task set-point the law follows (the RP arm: u_d, lambda_d of seed (19)/(24)).
    type Setpoint: Copy + core::fmt::Debug;

    /// The set-point the node's input holds before any was received (never stepped on: Run
    /// needs a received set-point).
    const NO_SETPOINT: Self::Setpoint;

    /// The task telemetry of one step (the RP arm: u, e_u, lambda, e_lambda of seed (24)).
    type Telemetry: TelemetryFrame;

    /// The set-point `msg` carries, if it is this robot's set-point message.
    fn setpoint_of(msg: &Message) -> Option<Self::Setpoint>;

    /// Number of joints of the robot in force ([`Robot::JOINTS`]; a robot chosen at run time,
    /// [`super::select::AnyRobot`], has the chosen one's).
    #[inline(always)]
    fn joints(&self) -> usize {
        Self::JOINTS
    }

    /// Whether the robot in force follows set-point `sp` (a run-time choice keeps another
    /// robot's out; counted as ignored by the node).
    #[inline(always)]
    fn takes(&self, _sp: &Self::Setpoint) -> bool {
        true
    }

    /// The parameter writes `msg` stands for, if it is one of this robot's configuration
    /// messages (the RP arm: `Gains` -> k_u, k_lambda; `LambdaSourceSelect` -> its row).
    /// `None` answers it with `UnknownParam`.
    fn param_writes(_msg: &Message) -> Option<ParamWrites> {
        None
    }

    /// Control period T_c (s) in force; the watchdog counts in these periods.
    fn period_s(&self) -> f32;

    /// Value of parameter `id`, or `None` if the robot has no such parameter.
    fn param(&self, id: u16) -> Option<f32>;

    /// Sets several parameters at once, all or none: each value is validated (with the others
    /// applied) before anything changes. On refusal returns the first offending id and why.
    fn set_params(&mut self, items: &[(u16, f32)]) -> Result<(), (u16, ParamResult)>;

    /// Forgets the law's history (integral state, previous sample, latched law faults): the
    /// next [`Robot::step`] is a first step. Called on entering Run.
    fn start(&mut self);

    /// One control step on a fresh sample set.
    fn step(&mut self, input: &RobotInput<Self::Setpoint>) -> RobotOutput;

    /// Task telemetry of the last step, if the robot has any. The node asks for it only on the
    /// steps it sends a telemetry frame.
    fn telemetry(&self) -> Option<Self::Telemetry> {
        None
    }

    /// Per-joint torque limits (N m, N) in force; entries past `JOINTS` are 0.
    fn tau_max(&self) -> [f32; MAX_JOINTS];

    /// The robot's on-node identification state, for the heartbeat's `ident_state` (the
    /// payload link's, seed Ex. 2). Default: Idle (nothing identified).
    fn ident_state(&self) -> LinkIdentState {
        LinkIdentState::Idle
    }

    /// The answer to a robot's own command that is no set-point (the RRP arm's
    /// `RrpPoseCommand`, its static-pose identification of rho_g), taken with the node in
    /// `state`, off the per-tick path; the node sends it. `None`: not this robot's command
    /// (counted as ignored). Default: none.
    fn command(&mut self, _msg: &Message, _state: NodeState) -> Option<Message> {
        None
    }

    /// The set-point in force one step after `current` towards the commanded `target`, within
    /// the robot's slew limit, `periods` sample periods later, and whether it reached `target`.
    /// The node calls it only while a set-point received in Run is not yet reached (the first
    /// step of a run takes its set-point as it is). Default: `target` at once.
    fn slew(
        &self,
        _current: &Self::Setpoint,
        target: &Self::Setpoint,
        _periods: u32,
    ) -> (Self::Setpoint, bool) {
        (*target, true)
    }
}

/// Writes `items` into the rows of `a` or, for an id `a` does not have, of `b` (a robot's two
/// described configurations, e.g. controller settings and model), checking each value against
/// its row; on the first refusal returns its id and why. Callers pass copies and keep them
/// only if the whole set (and the checks that combine fields) passes: all or none.
pub fn write_rows<A: Described, B: Described>(
    a: &mut A,
    b: &mut B,
    items: &[(u16, f32)],
) -> Result<(), (u16, ParamResult)> {
    for &(id, v) in items {
        match a.set(id, v) {
            Err(config::Error::UnknownId(_)) => b.set(id, v),
            other => other,
        }
        .map_err(|e| (id, e.into()))?;
    }
    Ok(())
}

/// The fault code of a model's refusal in a robot's step: a non-finite state (an overflow in
/// the law, a NaN) is `NonFinite`, every other refusal `Model`.
pub(crate) fn model_fault(e: crate::error::ModelError) -> FaultCode {
    match e {
        crate::error::ModelError::NonFiniteState { .. } => FaultCode::NonFinite,
        _ => FaultCode::Model,
    }
}
