//! Typed messages, one struct per table row, and the [`Message`] sum type.
//!
//! Each struct lists its fields in the order of its row's signals; the generic codec in
//! [`super::spec`] does all bit work, range and version checks.
use super::enums::{
    FaultCode, ForceStatus, LambdaSourceCode, LinkCommandCode, LinkIdentReason, LinkIdentState,
    ModeRequest, NodeState, ParamResult, RrpMotionCode, RrpPoseCommandCode, RrpPoseReason,
    RrpPoseState,
};
use super::error::{DecodeError, ErrorCounters, ValueError};
use super::frame::MAX_DLC;
use super::spec::{decode_payload, encode_payload, MessageSpec, Payload, Values, MAX_SIGNALS};
use super::table;
use super::PROTOCOL_VERSION;

/// Number of joints a torque command carries (the RRP arm has three, the RP arm two).
pub const MAX_JOINTS: usize = 3;

/// A value already checked to be an integer in `0..=255` by the codec. Out of line: one copy
/// of the saturating cast for every field (issue 15's flash budget).
// Values reaching here passed the row's raw-range check, so the cast is exact.
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
#[inline(never)]
fn small(v: f32) -> u8 {
    v as u8
}

// As `small`, for 16-bit ids.
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
fn word(v: f32) -> u16 {
    v as u16
}

fn pick<E>(
    spec: &MessageSpec,
    index: usize,
    v: f32,
    from_code: fn(u8) -> Option<E>,
) -> Result<E, ValueError> {
    let code = small(v);
    from_code(code).ok_or(ValueError::InvalidChoice {
        message: spec.name,
        signal: spec.signals.get(index).map_or("?", |s| s.name),
        raw: u32::from(code),
    })
}

/// Builds a [`Values`] array from up to [`MAX_SIGNALS`] leading values.
fn values<const N: usize>(head: [f32; N]) -> Values {
    let mut v = [0.0; MAX_SIGNALS];
    for (slot, x) in v.iter_mut().zip(head) {
        *slot = x;
    }
    v
}

/// Controller status and heartbeat (sent at 10 Hz; the version byte is always
/// [`PROTOCOL_VERSION`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heartbeat {
    /// Node state.
    pub state: NodeState,
    /// Latched fault cause.
    pub fault: FaultCode,
    /// Refused-frame counters by kind.
    pub errors: ErrorCounters,
    /// Heartbeat counter (wraps at 255).
    pub seq: u8,
    /// Arm token of the node's current session: a [`HostHeartbeat`] echoing it arms Run.
    pub arm_token: u16,
    /// Warning bits (`HEARTBEAT` row `warnings`: torque saturated, receive errors, transmit
    /// failures, a joint in its limit's hysteresis band).
    pub warnings: u8,
    /// The robot's on-node identification state (the payload link's `LinkIdent` state; Idle
    /// for a robot that identifies nothing). Appended in bits that earlier decoders ignore.
    pub ident_state: LinkIdentState,
}

impl Heartbeat {
    /// `warnings` bit: the torque was at its limit at the last step.
    pub const WARN_SATURATED: u8 = 1;
    /// `warnings` bit: CAN receive errors (error frames, error-passive) since the last heartbeat.
    pub const WARN_RX_ERRORS: u8 = 2;
    /// `warnings` bit: transmit failures since the last heartbeat.
    pub const WARN_TX_FAILED: u8 = 4;
    /// `warnings` bit: a joint position or velocity inside its limit's hysteresis band.
    pub const WARN_NEAR_LIMIT: u8 = 8;
}

impl Payload for Heartbeat {
    const SPEC: &'static MessageSpec = &table::HEARTBEAT;
    fn to_values(&self) -> Values {
        let e = &self.errors;
        values([
            f32::from(PROTOCOL_VERSION),
            f32::from(self.state.code()),
            f32::from(self.fault.code()),
            f32::from(e.length),
            f32::from(e.unknown_id),
            f32::from(e.version),
            f32::from(e.value),
            f32::from(self.seq),
            f32::from(self.arm_token),
            f32::from(self.warnings),
            f32::from(self.ident_state.code()),
        ])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        let [_, state, fault, length, unknown_id, version, value, seq, token, warnings, ident] = *v;
        Ok(Self {
            state: pick(Self::SPEC, 1, state, NodeState::from_code)?,
            fault: pick(Self::SPEC, 2, fault, FaultCode::from_code)?,
            errors: ErrorCounters {
                length: small(length),
                unknown_id: small(unknown_id),
                version: small(version),
                value: small(value),
            },
            seq: small(seq),
            arm_token: word(token),
            warnings: small(warnings),
            ident_state: pick(Self::SPEC, 10, ident, LinkIdentState::from_code)?,
        })
    }
}

/// Host heartbeat: the host is alive and echoes the node's arm token (from its latest
/// [`Heartbeat`]); the node's command timeout and arming (docs/safety.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HostHeartbeat {
    /// The echoed arm token.
    pub arm_token: u16,
}

impl Payload for HostHeartbeat {
    const SPEC: &'static MessageSpec = &table::HOST_HEARTBEAT;
    fn to_values(&self) -> Values {
        values([f32::from(PROTOCOL_VERSION), f32::from(self.arm_token)])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            arm_token: word(v[1]),
        })
    }
}

/// Mode command: a requested state transition (carries the sender's protocol version).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModeCommand {
    /// The transition.
    pub request: ModeRequest,
}

impl Payload for ModeCommand {
    const SPEC: &'static MessageSpec = &table::MODE_COMMAND;
    fn to_values(&self) -> Values {
        values([f32::from(PROTOCOL_VERSION), f32::from(self.request.code())])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            request: pick(Self::SPEC, 1, v[1], ModeRequest::from_code)?,
        })
    }
}

/// Task set-point of the hybrid law: desired reduced velocity u_d (14) and constraint force
/// lambda_d, seed (19)/(24).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// u_d, m/s.
    pub u_d: f32,
    /// lambda_d, N.
    pub lambda_d: f32,
}

impl Payload for Setpoint {
    const SPEC: &'static MessageSpec = &table::SETPOINT;
    fn to_values(&self) -> Values {
        values([self.u_d, self.lambda_d])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            u_d: v[0],
            lambda_d: v[1],
        })
    }
}

/// Feedback gains of seed (24).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// k_u, 1/s.
    pub k_u: f32,
    /// k_lambda, 1/s.
    pub k_lambda: f32,
}

impl Payload for Gains {
    const SPEC: &'static MessageSpec = &table::GAINS;
    fn to_values(&self) -> Values {
        values([self.k_u, self.k_lambda])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            k_u: v[0],
            k_lambda: v[1],
        })
    }
}

/// Selects where (24) takes lambda from (seed Ex. 3 c).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LambdaSourceSelect {
    /// The source.
    pub source: LambdaSourceCode,
}

impl Payload for LambdaSourceSelect {
    const SPEC: &'static MessageSpec = &table::LAMBDA_SOURCE;
    fn to_values(&self) -> Values {
        values([f32::from(self.source.code())])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            source: pick(Self::SPEC, 0, v[0], LambdaSourceCode::from_code)?,
        })
    }
}

/// Packed joint torque command, one frame per tick; `tau[i]` is seed joint `i + 1`
/// (N·m, or N for a prismatic joint; unused joints 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueCommand {
    /// Joint torques, quantum 1 mN·m, range ±8388.607.
    pub tau: [f32; MAX_JOINTS],
    /// The seq (0..=15) of the joint sample set this torque answers, so a drive can match it
    /// to its sample.
    pub seq: u8,
}

impl Payload for TorqueCommand {
    const SPEC: &'static MessageSpec = &table::TORQUE_COMMAND;
    fn to_values(&self) -> Values {
        let [t1, t2, t3] = self.tau;
        values([t1, t2, t3, f32::from(self.seq)])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            tau: [v[0], v[1], v[2]],
            seq: small(v[3]),
        })
    }
}

/// Task-space telemetry (100 Hz): u (14), lambda, e_u = u_d - u, e_lambda = lambda_d - lambda
/// of seed (24), and which of them were saturated. The torques of the same tick are the
/// `TorqueCommand` frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Telemetry {
    /// u, m/s (quantum 0.01 mm/s, range ±20.97151).
    pub u: f32,
    /// e_u, m/s (as u).
    pub e_u: f32,
    /// lambda, N (quantum 1 mN, range ±8388.607).
    pub lambda: f32,
    /// e_lambda, N (as lambda).
    pub e_lambda: f32,
    /// Bit i (u, e_u, lambda, e_lambda = 0..=3) set: that value was outside the wire range
    /// and is the nearer bound (an infinity too), or was NaN and is 0 ([`Telemetry::saturating`]).
    pub saturated: u8,
}

impl Telemetry {
    /// The telemetry of the values `[u, e_u, lambda, e_lambda]`: each within its signal's
    /// range as it is, else at the nearer bound (NaN as 0) with its bit of
    /// [`Telemetry::saturated`] set, so a saturated value is never mistaken for a real one.
    pub fn saturating(v: [f32; 4]) -> Self {
        // the signals' ranges, constants of the table (`fast::TELEMETRY`, computed at build time)
        let [fu, fe, fl, fel, _] = &super::fast::TELEMETRY.fields;
        let [u, e_u, lambda, e_lambda] = v;
        let (u, su) = fu.saturate(u);
        let (e_u, se) = fe.saturate(e_u);
        let (lambda, sl) = fl.saturate(lambda);
        let (e_lambda, sel) = fel.saturate(e_lambda);
        Self {
            u,
            e_u,
            lambda,
            e_lambda,
            saturated: u8::from(su) | u8::from(se) << 1 | u8::from(sl) << 2 | u8::from(sel) << 3,
        }
    }
}

impl Payload for Telemetry {
    const SPEC: &'static MessageSpec = &table::TELEMETRY;
    fn to_values(&self) -> Values {
        values([
            self.u,
            self.e_u,
            self.lambda,
            self.e_lambda,
            f32::from(self.saturated),
        ])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            u: v[0],
            e_u: v[1],
            lambda: v[2],
            e_lambda: v[3],
            saturated: small(v[4]),
        })
    }
}

/// Parameter write (the node defines the ids and answers with [`ParamAck`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSet {
    /// Parameter id.
    pub param_id: u16,
    /// New value (SI), finite, |value| <= 1e6.
    pub value: f32,
}

impl Payload for ParamSet {
    const SPEC: &'static MessageSpec = &table::PARAM_SET;
    fn to_values(&self) -> Values {
        values([f32::from(self.param_id), self.value])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            param_id: word(v[0]),
            value: v[1],
        })
    }
}

/// Parameter read (answered with [`ParamAck`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamGet {
    /// Parameter id.
    pub param_id: u16,
}

impl Payload for ParamGet {
    const SPEC: &'static MessageSpec = &table::PARAM_GET;
    fn to_values(&self) -> Values {
        values([f32::from(self.param_id)])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            param_id: word(v[0]),
        })
    }
}

/// Answer to a parameter get or set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamAck {
    /// Parameter id.
    pub param_id: u16,
    /// Current value (SI); 0 on error.
    pub value: f32,
    /// Result code.
    pub result: ParamResult,
}

impl Payload for ParamAck {
    const SPEC: &'static MessageSpec = &table::PARAM_ACK;
    fn to_values(&self) -> Values {
        values([
            f32::from(self.param_id),
            self.value,
            f32::from(self.result.code()),
        ])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            param_id: word(v[0]),
            value: v[1],
            result: pick(Self::SPEC, 2, v[2], ParamResult::from_code)?,
        })
    }
}

/// State of one joint (which joint follows from the sender's node id, see `Topology`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    /// q, rad (revolute) or m (prismatic); quantum 1e-6, range ±134.217727.
    pub q: f32,
    /// qdot, rad/s or m/s; quantum 1e-4, range ±838.8607.
    pub qdot: f32,
    /// Sample counter mod 16 (0..=15; the sender wraps it).
    pub seq: u8,
}

impl Payload for JointState {
    const SPEC: &'static MessageSpec = &table::JOINT_STATE;
    fn to_values(&self) -> Values {
        values([self.q, self.qdot, f32::from(self.seq)])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            q: v[0],
            qdot: v[1],
            seq: small(v[2]),
        })
    }
}

/// Force-sensor reading: lambda_meas with the sign of seed (12) (`M qdd + c = tau + A^T lambda`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceReading {
    /// lambda_meas, N; quantum 1 mN, range ±8388.607.
    pub lambda_meas: f32,
    /// Reading status.
    pub status: ForceStatus,
    /// Sample counter mod 16 (0..=15; the sender wraps it).
    pub seq: u8,
}

impl Payload for ForceReading {
    const SPEC: &'static MessageSpec = &table::FORCE_READING;
    fn to_values(&self) -> Values {
        values([
            self.lambda_meas,
            f32::from(self.status.code()),
            f32::from(self.seq),
        ])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            lambda_meas: v[0],
            status: pick(Self::SPEC, 1, v[1], ForceStatus::from_code)?,
            seq: small(v[2]),
        })
    }
}

/// Store the configuration in force in flash (carries the sender's protocol version).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigSave;

impl Payload for ConfigSave {
    const SPEC: &'static MessageSpec = &table::CONFIG_SAVE;
    fn to_values(&self) -> Values {
        values([f32::from(PROTOCOL_VERSION)])
    }
    fn from_values(_: &Values) -> Result<Self, ValueError> {
        Ok(Self)
    }
}

/// Erase the stored configuration (carries the sender's protocol version).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigErase;

impl Payload for ConfigErase {
    const SPEC: &'static MessageSpec = &table::CONFIG_ERASE;
    fn to_values(&self) -> Values {
        values([f32::from(PROTOCOL_VERSION)])
    }
    fn from_values(_: &Values) -> Result<Self, ValueError> {
        Ok(Self)
    }
}

/// The RRP arm's set-point (seed Ex. 1): hold, self-motion (5) or stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RrpMotion {
    /// What the arm does.
    pub motion: RrpMotionCode,
}

impl Payload for RrpMotion {
    const SPEC: &'static MessageSpec = &table::RRP_MOTION;
    fn to_values(&self) -> Values {
        values([f32::from(self.motion.code())])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            motion: pick(Self::SPEC, 0, v[0], RrpMotionCode::from_code)?,
        })
    }
}

/// Progress of the RRP arm (seed Ex. 1 d): U(q), |p - p0|, distance to the seed's q_m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrpProgress {
    /// Potential energy U(q), J.
    pub u: f32,
    /// |p - p0|, m.
    pub p_err: f32,
    /// Distance to the seed's q_m (max over the joints; rad or m), quantum 1e-5.
    pub dist_q_m: f32,
    /// What the arm does.
    pub motion: RrpMotionCode,
}

impl Payload for RrpProgress {
    const SPEC: &'static MessageSpec = &table::RRP_PROGRESS;
    fn to_values(&self) -> Values {
        values([
            self.u,
            self.p_err,
            self.dist_q_m,
            f32::from(self.motion.code()),
        ])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            u: v[0],
            p_err: v[1],
            dist_q_m: v[2],
            motion: pick(Self::SPEC, 3, v[3], RrpMotionCode::from_code)?,
        })
    }
}

/// The payload link's set-point (seed Ex. 2): hold, identify, stop, apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkCommand {
    /// What the link does.
    pub command: LinkCommandCode,
}

impl Payload for LinkCommand {
    const SPEC: &'static MessageSpec = &table::LINK_COMMAND;
    fn to_values(&self) -> Values {
        values([f32::from(self.command.code())])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            command: pick(Self::SPEC, 0, v[0], LinkCommandCode::from_code)?,
        })
    }
}

/// The payload identification (seed Ex. 2): estimates, standard errors, verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkIdent {
    /// m_p (kg) of (8), or I_p + m_p l^2 (kg m^2) of (10) in the horizontal case.
    pub theta_1: f32,
    /// I_p (kg m^2) of (8); 0 in the horizontal case.
    pub theta_2: f32,
    /// Standard error of `theta_1` (quantum 1e-5, at most 0.04095).
    pub se_1: f32,
    /// Standard error of `theta_2` (quantum 1e-6, at most 0.004095).
    pub se_2: f32,
    /// Identification state.
    pub state: LinkIdentState,
    /// Why the verdict is what it is.
    pub reason: LinkIdentReason,
    /// The horizontal case (10).
    pub horizontal: bool,
    /// The feedforward uses the identified payload.
    pub applied: bool,
}

impl Payload for LinkIdent {
    const SPEC: &'static MessageSpec = &table::LINK_IDENT;
    fn to_values(&self) -> Values {
        values([
            self.theta_1,
            self.theta_2,
            self.se_1,
            self.se_2,
            f32::from(self.state.code()),
            f32::from(self.reason.code()),
            f32::from(u8::from(self.horizontal)),
            f32::from(u8::from(self.applied)),
        ])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            theta_1: v[0],
            theta_2: v[1],
            se_1: v[2],
            se_2: v[3],
            state: pick(Self::SPEC, 4, v[4], LinkIdentState::from_code)?,
            reason: pick(Self::SPEC, 5, v[5], LinkIdentReason::from_code)?,
            horizontal: v[6] != 0.0,
            applied: v[7] != 0.0,
        })
    }
}

/// The RRP arm's static-pose identification of rho_g (seed (4)): the command and, for `Goto`,
/// the pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrpPoseCommand {
    /// What the identification does.
    pub command: RrpPoseCommandCode,
    /// `Goto`: the pose (rad, rad, m; quantum 1e-6, range +-134.217727); else 0.
    pub q: [f32; 3],
}

impl Payload for RrpPoseCommand {
    const SPEC: &'static MessageSpec = &table::RRP_POSE_COMMAND;
    fn to_values(&self) -> Values {
        let [q1, q2, q3] = self.q;
        values([f32::from(self.command.code()), q1, q2, q3])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            command: pick(Self::SPEC, 0, v[0], RrpPoseCommandCode::from_code)?,
            q: [v[1], v[2], v[3]],
        })
    }
}

/// The answer to an [`RrpPoseCommand`]: the estimate of rho_g (seed (4)), the rank of the
/// poses taken, the verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrpPoseReport {
    /// The estimate (kg, kg m, kg m; quantum 1e-5, range +-335.54431) when `rank` is 3, else 0.
    pub rho_g: [f32; 3],
    /// The command answered.
    pub command: RrpPoseCommandCode,
    /// Why it (or the capture it started) ended as it did.
    pub reason: RrpPoseReason,
    /// Ramp or capture under way.
    pub state: RrpPoseState,
    /// Numerical rank of the poses' stacked Y_g (0..=3).
    pub rank: u8,
    /// The hold's feedforward uses the identified rho_g.
    pub applied: bool,
    /// Static poses taken (0..=63, saturated).
    pub poses: u8,
}

impl Payload for RrpPoseReport {
    const SPEC: &'static MessageSpec = &table::RRP_POSE_REPORT;
    fn to_values(&self) -> Values {
        let [r1, r2, r3] = self.rho_g;
        values([
            r1,
            r2,
            r3,
            f32::from(self.command.code()),
            f32::from(self.reason.code()),
            f32::from(self.state.code()),
            f32::from(self.rank),
            f32::from(u8::from(self.applied)),
            f32::from(self.poses),
        ])
    }
    fn from_values(v: &Values) -> Result<Self, ValueError> {
        Ok(Self {
            rho_g: [v[0], v[1], v[2]],
            command: pick(Self::SPEC, 3, v[3], RrpPoseCommandCode::from_code)?,
            reason: pick(Self::SPEC, 4, v[4], RrpPoseReason::from_code)?,
            state: pick(Self::SPEC, 5, v[5], RrpPoseState::from_code)?,
            rank: small(v[6]),
            applied: v[7] != 0.0,
            poses: small(v[8]),
        })
    }
}

/// Declares [`Message`] over the payload types, with table lookup and dispatch.
macro_rules! message_set {
    ($($(#[$m:meta])* $var:ident($ty:ty)),+ $(,)?) => {
        /// Any message of the protocol (without its address; see `Topology`).
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum Message {
            $($(#[$m])* $var($ty)),+
        }

        /// The table rows that have a `Message` variant (checked against `MESSAGES` in tests).
        pub const VARIANT_SPECS: &[&MessageSpec] = &[$(<$ty as Payload>::SPEC),+];

        impl Message {
            /// This message's table row.
            pub fn spec(&self) -> &'static MessageSpec {
                match self {
                    $(Self::$var(_) => <$ty as Payload>::SPEC),+
                }
            }

            /// Packs the payload: `(data, dlc)`.
            pub fn encode_data(&self) -> Result<([u8; MAX_DLC], u8), ValueError> {
                match self {
                    $(Self::$var(p) => encode_payload(p)),+
                }
            }

            /// As [`Message::encode_data`] for a message a controller sends (a row whose sender
            /// is `Endpoint::Controller`); `None` for any other, whose encoders the controller
            /// node then does not link
            /// ([`Topology::encode_outbound`](crate::Topology::encode_outbound)).
            pub fn encode_outbound_data(
                &self,
            ) -> Option<Result<([u8; MAX_DLC], u8), ValueError>> {
                match self {
                    $(Self::$var(p) => {
                        if const { <$ty as Payload>::SPEC.sender.is_controller() } {
                            Some(encode_payload(p))
                        } else {
                            None
                        }
                    }),+
                }
            }

            /// Unpacks the payload of command `cmd`; `None` if no message has that command.
            pub fn decode_data(cmd: u8, data: &[u8]) -> Option<Result<Self, DecodeError>> {
                $(
                    if cmd == <$ty as Payload>::SPEC.cmd {
                        return Some(decode_payload::<$ty>(data).map(Self::$var));
                    }
                )+
                None
            }

            /// As [`Message::decode_data`] for the messages a controller receives (every row
            /// whose sender is not `Endpoint::Controller`); `None` for the controller's own
            /// outputs too, whose decoders the controller node then does not link
            /// ([`Topology::decode_inbound`](crate::Topology::decode_inbound)).
            pub fn decode_inbound(cmd: u8, data: &[u8]) -> Option<Result<Self, DecodeError>> {
                $(
                    if const { !<$ty as Payload>::SPEC.sender.is_controller() }
                        && cmd == <$ty as Payload>::SPEC.cmd
                    {
                        return Some(decode_payload::<$ty>(data).map(Self::$var));
                    }
                )+
                None
            }
        }
    };
}

message_set! {
    /// Controller status and heartbeat.
    Heartbeat(Heartbeat),
    /// Mode command.
    Mode(ModeCommand),
    /// Task set-point.
    Setpoint(Setpoint),
    /// Feedback gains.
    Gains(Gains),
    /// Lambda source selection.
    LambdaSource(LambdaSourceSelect),
    /// Packed torque command.
    Torque(TorqueCommand),
    /// Task-space telemetry.
    Telemetry(Telemetry),
    /// Parameter write.
    ParamSet(ParamSet),
    /// Parameter read.
    ParamGet(ParamGet),
    /// Parameter answer.
    ParamAck(ParamAck),
    /// Joint state of one joint.
    JointState(JointState),
    /// Force-sensor reading.
    Force(ForceReading),
    /// Store the configuration in flash.
    ConfigSave(ConfigSave),
    /// Erase the stored configuration.
    ConfigErase(ConfigErase),
    /// RRP arm: hold / self-motion / stop.
    RrpMotion(RrpMotion),
    /// RRP arm: progress.
    RrpProgress(RrpProgress),
    /// Host heartbeat (arm token echo).
    HostHeartbeat(HostHeartbeat),
    /// Payload link: hold / identify / stop / apply.
    LinkCommand(LinkCommand),
    /// Payload link: identification estimates and verdict.
    LinkIdent(LinkIdent),
    /// RRP arm: static-pose identification of rho_g.
    RrpPoseCommand(RrpPoseCommand),
    /// RRP arm: the answer to a pose command.
    RrpPoseReport(RrpPoseReport),
}
