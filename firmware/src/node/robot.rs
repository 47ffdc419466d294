//! The robot-specific part of the node: a small trait the RP hybrid controller (seed Ex. 3) and
//! the RRP gravity hold (seed Ex. 1) both fit. The node owns the bus, the state machine, the
//! watchdog and the frames; a [`Robot`] owns its parameters (validated) and its control law.
use crate::config::Field;
use crate::protocol::{FaultCode, ParamResult, Setpoint, MAX_JOINTS};

/// One joint sample set, as the node assembled it from the joint-state frames of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotInput {
    /// Joint positions q (rad or m); entries past [`Robot::JOINTS`] are 0.
    pub q: [f32; MAX_JOINTS],
    /// Joint velocities qdot (rad/s or m/s).
    pub qd: [f32; MAX_JOINTS],
    /// Running sample number: advances by the number of sensor periods since the previous
    /// sample set (1 normally, more when samples were lost).
    pub sample: u32,
    /// The task set-point in force (u_d, lambda_d of seed (19)/(24)).
    pub setpoint: Setpoint,
    /// Latest valid force-sensor reading (lambda_meas, N) and its running sample number.
    pub force: Option<(f32, u32)>,
}

/// What one control step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotOutput {
    /// Joint torques (N m, N) for every joint; within [`Robot::tau_max`], finite.
    pub tau: [f32; MAX_JOINTS],
    /// A fault the law detected (the node latches it and sends zero torque).
    pub fault: Option<FaultCode>,
}

/// The robot-specific part of a controller node (parameters and control law).
pub trait Robot {
    /// Number of joints (at most [`MAX_JOINTS`]); the node waits for this many joint states.
    const JOINTS: usize;

    /// Parameter ids the `Gains` message (k_u, k_lambda of seed (24)) writes, if the law has
    /// them; `None` answers it with `UnknownParam`.
    const GAIN_IDS: Option<[u16; 2]> = None;

    /// Parameter id the `LambdaSourceSelect` message writes (0 model, 1 sensor), if any.
    const LAMBDA_SOURCE_ID: Option<u16> = None;

    /// The robot's configuration description: the sections whose rows [`Robot::param`] and
    /// [`Robot::set_params`] serve (wire ids unique together with the node's own rows).
    const FIELDS: &'static [&'static [Field]];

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
    fn step(&mut self, input: &RobotInput) -> RobotOutput;

    /// Task telemetry of the last step, if the robot has any: (u, e_u, lambda, e_lambda) of seed
    /// (24). The node asks for it only on the steps it sends a `Telemetry` frame.
    fn telemetry(&self) -> Option<[f32; 4]> {
        None
    }

    /// Per-joint torque limits (N m, N) in force; entries past `JOINTS` are 0.
    fn tau_max(&self) -> [f32; MAX_JOINTS];
}
