//! THE message table: every message and signal of the protocol (name, command, DLC, bit
//! position, width, scale, offset, range, unit, choices). Encode/decode ([`super::spec`]), the
//! DBC (`host-sim gen dbc`), the doc table and the bus-load figures are all driven by these rows.
//!
//! Encoding choices (protocol version 2: CAN FD, 1 Mbit/s arbitration, 5 Mbit/s data, 1 kHz
//! tick): the per-tick frames use scaled integers sized for any of the robots and a user's arm
//! up to 1000 N m and +-100 rad or m: joint position 1 urad in 28 bits (+-134 rad), velocity
//! 0.1 mrad/s in 24 bits (+-839 rad/s), a 4-bit sequence (7 bytes); force 1 mN in 24 bits
//! (+-8389 N); three torques 1 mN m in 24 bits each (+-8389 N m), one in the top of each 32-bit
//! word, and the sample's 4-bit sequence (12 bytes, so CAN FD); the tick stays under a quarter of the bus (`bus_load`). The
//! rare configuration frames (set-point, gains, parameters) carry raw `f32`, lossless and with
//! a wide range.
use super::enums::{
    FaultCode, ForceStatus, LambdaSourceCode, LinkCommandCode, LinkIdentReason, LinkIdentState,
    ModeRequest, NodeState, ParamResult, RrpMotionCode, RrpPoseCommandCode, RrpPoseReason,
    RrpPoseState,
};
use super::frame::{is_fd_length, MAX_DLC};
use super::spec::{host_text, Unit};
use super::spec::{Encoding, Endpoint, JointQuantity, JointRef, MessageSpec, Role, SignalSpec};

/// No unit (counts, codes, ids).
const NO_UNIT: Unit = Unit::Si("");

/// Command numbers (lower 5 bits of the id).
pub mod cmd {
    /// Controller status and heartbeat.
    pub const HEARTBEAT: u8 = 0x00;
    /// Mode (state-transition) command.
    pub const MODE: u8 = 0x01;
    /// Task set-point (u_d, lambda_d).
    pub const SETPOINT: u8 = 0x02;
    /// Feedback gains (k_u, k_lambda).
    pub const GAINS: u8 = 0x03;
    /// Lambda source selection.
    pub const LAMBDA_SOURCE: u8 = 0x04;
    /// Packed joint torque command.
    pub const TORQUE: u8 = 0x05;
    /// Task-space telemetry.
    pub const TELEMETRY: u8 = 0x06;
    /// Parameter write.
    pub const PARAM_SET: u8 = 0x07;
    /// Parameter read.
    pub const PARAM_GET: u8 = 0x08;
    /// Parameter get/set answer.
    pub const PARAM_ACK: u8 = 0x09;
    /// Joint state of one joint (under the joint's node id).
    pub const JOINT_STATE: u8 = 0x10;
    /// Force-sensor reading.
    pub const FORCE: u8 = 0x11;
    /// Store the configuration in force in the node's flash (answered by `ParamAck`).
    pub const CONFIG_SAVE: u8 = 0x17;
    /// Erase the stored configuration: the defaults at the next boot (answered by `ParamAck`).
    pub const CONFIG_ERASE: u8 = 0x18;
    /// RRP arm: hold / self-motion / stop (the RRP set-point).
    pub const RRP_MOTION: u8 = 0x0A;
    /// RRP arm: self-motion progress (U, |p - p0|, distance to q_m).
    pub const RRP_PROGRESS: u8 = 0x0B;
    /// Host heartbeat: the host is alive and echoes the node's arm token.
    pub const HOST_HEARTBEAT: u8 = 0x0E;
    /// Payload link: hold / identify / stop / apply (the link's set-point).
    pub const LINK_COMMAND: u8 = 0x0C;
    /// Payload link: identification estimates, standard errors, verdict.
    pub const LINK_IDENT: u8 = 0x0D;
    /// RRP arm: static-pose identification of rho_g (go to a pose, capture, solve, apply,
    /// reset, report).
    pub const RRP_POSE_COMMAND: u8 = 0x13;
    /// RRP arm: the answer to `RrpPoseCommand` (poses taken, rank, verdict, rho_g).
    pub const RRP_POSE_REPORT: u8 = 0x14;
}

/// `ParamAck.param_id` of the answers to commands that are no parameter: `0xFF00 | cmd`
/// (the range 0xFF00..=0xFFFF holds no parameter of any description).
pub mod ack_id {
    /// The answer to `ConfigSave` (value: the number of stored values).
    pub const CONFIG_SAVE: u16 = 0xFF00 | super::cmd::CONFIG_SAVE as u16;
    /// The answer to `ConfigErase` (value 0).
    pub const CONFIG_ERASE: u16 = 0xFF00 | super::cmd::CONFIG_ERASE as u16;
}

/// Unsigned integer, scale 1, raw `0..=raw_max`.
// the unit and comment are host text (not on the MCU: `SignalSpec`)
#[cfg_attr(target_os = "none", allow(unused_variables))]
const fn uint(
    name: &'static str,
    start: u8,
    len: u8,
    raw_max: i32,
    comment: &'static str,
) -> SignalSpec {
    SignalSpec {
        name,
        start,
        len,
        encoding: Encoding::Int {
            signed: false,
            scale: 1.0,
            offset: 0.0,
            raw_min: 0,
            raw_max,
        },
        #[cfg(not(target_os = "none"))]
        unit: NO_UNIT,
        choices: &[],
        is_version: false,
        #[cfg(not(target_os = "none"))]
        comment,
    }
}

/// Signed scaled integer with the symmetric range `-(2^(len-1) - 1)..=2^(len-1) - 1` (the most
/// negative code is refused, so the range is symmetric about 0).
// the unit and comment are host text (not on the MCU: `SignalSpec`)
#[cfg_attr(target_os = "none", allow(unused_variables))]
const fn sint(
    name: &'static str,
    start: u8,
    len: u8,
    scale: f32,
    unit: Unit,
    comment: &'static str,
) -> SignalSpec {
    let raw_max = (1 << (len - 1)) - 1;
    SignalSpec {
        encoding: Encoding::Int {
            signed: true,
            scale,
            offset: 0.0,
            raw_min: -raw_max,
            raw_max,
        },
        #[cfg(not(target_os = "none"))]
        unit,
        ..uint(name, start, len, raw_max, comment)
    }
}

/// Unsigned scaled integer `0..=2^len - 1` times `scale` (a magnitude, e.g. a standard error).
// the unit and comment are host text (not on the MCU: `SignalSpec`)
#[cfg_attr(target_os = "none", allow(unused_variables))]
const fn ufix(
    name: &'static str,
    start: u8,
    len: u8,
    scale: f32,
    unit: Unit,
    comment: &'static str,
) -> SignalSpec {
    let raw_max = (1 << len) - 1;
    SignalSpec {
        encoding: Encoding::Int {
            signed: false,
            scale,
            offset: 0.0,
            raw_min: 0,
            raw_max,
        },
        #[cfg(not(target_os = "none"))]
        unit,
        ..uint(name, start, len, raw_max, comment)
    }
}

/// Unsigned counter or id with the full range of `len` bits, scale 1.
const fn count(name: &'static str, start: u8, len: u8, comment: &'static str) -> SignalSpec {
    uint(name, start, len, (1 << len) - 1, comment)
}

/// Enumerated signal; `choices` ascending, so the last code is the raw maximum.
const fn choice(
    name: &'static str,
    start: u8,
    len: u8,
    choices: &'static [(u8, &'static str)],
    comment: &'static str,
) -> SignalSpec {
    let raw_max = match choices {
        [.., (last, _)] => *last as i32,
        [] => 0,
    };
    SignalSpec {
        choices,
        ..uint(name, start, len, raw_max, comment)
    }
}

const fn version(start: u8) -> SignalSpec {
    SignalSpec {
        is_version: true,
        ..count(
            "version",
            start,
            8,
            "Protocol version; frames of another version are refused",
        )
    }
}

// the unit and comment are host text (not on the MCU: `SignalSpec`)
#[cfg_attr(target_os = "none", allow(unused_variables))]
const fn float(
    name: &'static str,
    start: u8,
    min: f32,
    max: f32,
    unit: Unit,
    comment: &'static str,
) -> SignalSpec {
    SignalSpec {
        name,
        start,
        len: 32,
        encoding: Encoding::F32 { min, max },
        #[cfg(not(target_os = "none"))]
        unit,
        choices: &[],
        is_version: false,
        #[cfg(not(target_os = "none"))]
        comment,
    }
}

const CONTROLLER_AND_HOST: &[Endpoint] = &[Endpoint::Host, Endpoint::Controller];
const TO_CONTROLLER: &[Endpoint] = &[Endpoint::Controller];
const TO_HOST: &[Endpoint] = &[Endpoint::Host];

/// Controller status and heartbeat, 10 Hz.
pub static HEARTBEAT: MessageSpec = MessageSpec {
    name: "Heartbeat",
    cmd: cmd::HEARTBEAT,
    dlc: 12,
    role: Role::Controller,
    sender: Endpoint::Controller,
    receivers: &[Endpoint::Host, Endpoint::Joints],
    period_s: 0.1,
    comment: host_text("Controller state, latched fault, refused-frame counters by kind, protocol version, arm token, warnings, identification state"),
    signals: &[
        version(0),
        choice("state", 8, 8, NodeState::CHOICES, "Node state"),
        choice("fault", 16, 8, FaultCode::CHOICES, "Latched fault cause"),
        count(
            "err_length",
            24,
            8,
            "Frames refused for their length (saturating)",
        ),
        count(
            "err_unknown_id",
            32,
            8,
            "Frames refused for their identifier (saturating)",
        ),
        count(
            "err_version",
            40,
            8,
            "Frames refused for their version (saturating)",
        ),
        count(
            "err_value",
            48,
            8,
            "Frames refused for a value (saturating)",
        ),
        count("seq", 56, 8, "Heartbeat counter (wraps)"),
        count(
            "arm_token",
            64,
            16,
            "Arm token of this session (new at boot and on every entry into Stopped or Fault): Run needs a HostHeartbeat echoing it, received after the last Config or Stop",
        ),
        count(
            "warnings",
            80,
            8,
            "Bit 0: torque saturated at the last step; bit 1: CAN receive errors (error frames, error-passive) since the last heartbeat; bit 2: transmit failures since the last heartbeat; bit 3: a joint position or velocity inside its hysteresis band",
        ),
        // appended in bits the earlier table left zero (same DLC): a decoder of that table
        // ignores it, a frame of that table reads as Idle
        choice(
            "ident_state",
            88,
            3,
            LinkIdentState::CHOICES,
            "The robot's on-node identification (payload link, Ex. 2): Idle (none, or another robot), Identifying, Converged, NotExciting; the LinkIdent state",
        ),
    ],
};

/// Mode command (state transition), on event.
pub static MODE_COMMAND: MessageSpec = MessageSpec {
    name: "ModeCommand",
    cmd: cmd::MODE,
    dlc: 2,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("State transition request; carries the sender's protocol version"),
    signals: &[
        version(0),
        choice(
            "request",
            8,
            8,
            ModeRequest::CHOICES,
            "Requested transition",
        ),
    ],
};

/// Task set-point of the hybrid law (seed (19)/(24)), on event.
pub static SETPOINT: MessageSpec = MessageSpec {
    name: "Setpoint",
    cmd: cmd::SETPOINT,
    dlc: 8,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("Desired tangent velocity u_d and normal force lambda_d, seed (19)/(24)"),
    signals: &[
        float(
            "u_d",
            0,
            -10.0,
            10.0,
            Unit::Si("m/s"),
            "Desired reduced velocity u_d",
        ),
        float(
            "lambda_d",
            32,
            -1000.0,
            1000.0,
            Unit::Si("N"),
            "Desired constraint force lambda_d",
        ),
    ],
};

/// Feedback gains of (24), on event.
pub static GAINS: MessageSpec = MessageSpec {
    name: "Gains",
    cmd: cmd::GAINS,
    dlc: 8,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("Feedback gains of seed (24); 0 disables that feedback term"),
    signals: &[
        float(
            "k_u",
            0,
            0.0,
            10000.0,
            Unit::Si("1/s"),
            "Velocity-error gain k_u",
        ),
        float(
            "k_lambda",
            32,
            0.0,
            10000.0,
            Unit::Si("1/s"),
            "Force-error integral gain k_lambda",
        ),
    ],
};

/// Lambda source selection (seed Ex. 3 c), on event.
pub static LAMBDA_SOURCE: MessageSpec = MessageSpec {
    name: "LambdaSourceSelect",
    cmd: cmd::LAMBDA_SOURCE,
    dlc: 1,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("Lambda for (24): model (18) with one-step delay, or the F/T sensor"),
    signals: &[choice(
        "source",
        0,
        8,
        LambdaSourceCode::CHOICES,
        "Lambda source",
    )],
};

/// The effort of joint `i` (0-based) of the torque command: N m or N by the joint's kind.
const fn effort(i: u8) -> Unit {
    Unit::Joint(JointQuantity::Effort, JointRef::Index(i))
}

/// Packed torque command for up to three joints, every tick (12 bytes: a CAN FD frame). One
/// torque in the top 24 bits of each 32-bit word (bits 8, 40, 72), the seq in the first
/// word's low bits: no field crosses a word and the shift into place drops the sign bits, so
/// the per-tick encode is a few instructions per torque.
pub static TORQUE_COMMAND: MessageSpec = MessageSpec {
    name: "TorqueCommand",
    cmd: cmd::TORQUE,
    dlc: 12,
    role: Role::Controller,
    sender: Endpoint::Controller,
    receivers: &[Endpoint::Joints, Endpoint::Host],
    period_s: 0.001,
    comment: host_text("Joint torques (N for a prismatic joint) of all joints, one frame per tick"),
    signals: &[
        sint("tau_1", 8, 24, 0.001, effort(0), "Joint 1 torque"),
        sint("tau_2", 40, 24, 0.001, effort(1), "Joint 2 torque"),
        sint(
            "tau_3",
            72,
            24,
            0.001,
            effort(2),
            "Joint 3 torque (0 for a robot without)",
        ),
        count(
            "seq",
            0,
            4,
            "seq of the joint sample set this torque answers (mod 16)",
        ),
    ],
};

/// Task-space telemetry, 100 Hz (the torques are on `TorqueCommand`, every tick).
pub static TELEMETRY: MessageSpec = MessageSpec {
    name: "Telemetry",
    cmd: cmd::TELEMETRY,
    dlc: 12,
    role: Role::Controller,
    sender: Endpoint::Controller,
    receivers: TO_HOST,
    period_s: 0.01,
    comment: host_text("Reduced velocity u (14), lambda, the errors e_u, e_lambda of (24), saturation flags"),
    signals: &[
        sint("u", 0, 22, 1e-5, Unit::Si("m/s"), "Reduced velocity u, (14)"),
        sint("e_u", 22, 22, 1e-5, Unit::Si("m/s"), "e_u = u_d - u"),
        sint("lambda", 44, 24, 1e-3, Unit::Si("N"), "Constraint force lambda"),
        sint(
            "e_lambda",
            68,
            24,
            1e-3,
            Unit::Si("N"),
            "e_lambda = lambda_d - lambda",
        ),
        count(
            "saturated",
            92,
            4,
            "Bit i set: signal i (u, e_u, lambda, e_lambda) was outside its range (sent at the nearer bound) or NaN (sent as 0)",
        ),
    ],
};

/// Parameter write, on event (answered by `ParamAck`).
pub static PARAM_SET: MessageSpec = MessageSpec {
    name: "ParamSet",
    cmd: cmd::PARAM_SET,
    dlc: 6,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("Write a parameter by id (ids are defined by the node)"),
    signals: &[
        count("param_id", 0, 16, "Parameter id"),
        float("value", 16, -1.0e6, 1.0e6, Unit::Si(""), "New value (SI)"),
    ],
};

/// Parameter read, on event (answered by `ParamAck`).
pub static PARAM_GET: MessageSpec = MessageSpec {
    name: "ParamGet",
    cmd: cmd::PARAM_GET,
    dlc: 2,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("Read a parameter by id"),
    signals: &[count("param_id", 0, 16, "Parameter id")],
};

/// Answer to a parameter get or set.
pub static PARAM_ACK: MessageSpec = MessageSpec {
    name: "ParamAck",
    cmd: cmd::PARAM_ACK,
    dlc: 7,
    role: Role::Controller,
    sender: Endpoint::Controller,
    receivers: TO_HOST,
    period_s: 0.0,
    comment: host_text("Parameter value after a get or set, and the result code"),
    signals: &[
        count("param_id", 0, 16, "Parameter id"),
        float(
            "value",
            16,
            -1.0e6,
            1.0e6,
            Unit::Si(""),
            "Current value (SI); 0 on error",
        ),
        choice("result", 48, 8, ParamResult::CHOICES, "Result code"),
    ],
};

/// State of one joint, every tick, under that joint's node id.
pub static JOINT_STATE: MessageSpec = MessageSpec {
    name: "JointState",
    cmd: cmd::JOINT_STATE,
    dlc: 7,
    role: Role::Joint,
    sender: Endpoint::Joints,
    receivers: CONTROLLER_AND_HOST,
    period_s: 0.001,
    comment: host_text(
        "Position and velocity of one joint (rad or m), one frame per joint per tick",
    ),
    signals: &[
        sint(
            "q",
            0,
            28,
            1e-6,
            Unit::Joint(JointQuantity::Position, JointRef::Sender),
            "Joint position q",
        ),
        sint(
            "qdot",
            28,
            24,
            1e-4,
            Unit::Joint(JointQuantity::Velocity, JointRef::Sender),
            "Joint velocity qdot",
        ),
        count(
            "seq",
            52,
            4,
            "Sample counter mod 16; a repeat means a stale sample",
        ),
    ],
};

/// Force-sensor reading, every tick.
pub static FORCE_READING: MessageSpec = MessageSpec {
    name: "ForceReading",
    cmd: cmd::FORCE,
    dlc: 4,
    role: Role::ForceSensor,
    sender: Endpoint::ForceSensor,
    receivers: CONTROLLER_AND_HOST,
    period_s: 0.001,
    comment: host_text(
        "Measured constraint force lambda_meas (sign of seed (12)), status, sequence",
    ),
    signals: &[
        sint("lambda_meas", 0, 24, 1e-3, Unit::Si("N"), "Measured lambda"),
        choice("status", 24, 4, ForceStatus::CHOICES, "Reading status"),
        count(
            "seq",
            28,
            4,
            "Sample counter mod 16; a repeat means a stale sample",
        ),
    ],
};

/// The RRP arm's set-point (seed Ex. 1), on event: gravity hold at q_hold, self-motion (5)
/// with p held, or stop (hold where the reference is).
pub static RRP_MOTION: MessageSpec = MessageSpec {
    name: "RrpMotion",
    cmd: cmd::RRP_MOTION,
    dlc: 1,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("RRP arm: gravity hold (4) at q_hold, self-motion (5) with p held, or stop"),
    signals: &[choice(
        "motion",
        0,
        8,
        RrpMotionCode::CHOICES,
        "What the RRP arm does",
    )],
};

/// Progress of the RRP arm (seed Ex. 1 d), at the telemetry rate (100 Hz).
pub static RRP_PROGRESS: MessageSpec = MessageSpec {
    name: "RrpProgress",
    cmd: cmd::RRP_PROGRESS,
    dlc: 12,
    role: Role::Controller,
    sender: Endpoint::Controller,
    receivers: TO_HOST,
    period_s: 0.01,
    comment: host_text("RRP arm: potential energy U, |p - p0|, distance to the seed's q_m, motion"),
    signals: &[
        float(
            "U",
            0,
            -1.0e6,
            1.0e6,
            Unit::Si("J"),
            "Potential energy U(q) of the model",
        ),
        float(
            "p_err",
            32,
            0.0,
            1.0e6,
            Unit::Si("m"),
            "|p - p0|, p0 held since the self-motion started (the hold pose's point in a hold)",
        ),
        sint(
            "dist_q_m",
            64,
            24,
            1e-5,
            NO_UNIT,
            "max(|q1 - q_m1|, |q2 - q_m2| (wrapped, rad), |q3 - q_m3| (m)) to the seed's q_m",
        ),
        choice("motion", 88, 4, RrpMotionCode::CHOICES, "What the arm does"),
    ],
};

/// Store the configuration in flash, on event (Config only; answered by `ParamAck` with
/// `param_id` [`ack_id::CONFIG_SAVE`]).
pub static CONFIG_SAVE: MessageSpec = MessageSpec {
    name: "ConfigSave",
    cmd: cmd::CONFIG_SAVE,
    dlc: 1,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("Store the configuration in force in flash (Config only; loaded at boot); answered by ParamAck 0xFF17"),
    signals: &[version(0)],
};

/// Erase the stored configuration, on event (Config only; answered by `ParamAck` with
/// `param_id` [`ack_id::CONFIG_ERASE`]).
pub static CONFIG_ERASE: MessageSpec = MessageSpec {
    name: "ConfigErase",
    cmd: cmd::CONFIG_ERASE,
    dlc: 1,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("Forget the stored configuration: defaults at the next boot (Config only); answered by ParamAck 0xFF18"),
    signals: &[version(0)],
};

/// Host heartbeat, 10 Hz: the host is alive (the node's command timeout) and echoes the
/// node's arm token (Run needs one with the token of the current session).
pub static HOST_HEARTBEAT: MessageSpec = MessageSpec {
    name: "HostHeartbeat",
    cmd: cmd::HOST_HEARTBEAT,
    dlc: 3,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.1,
    comment: host_text("The host is alive; echoes the arm token of the node's latest Heartbeat"),
    signals: &[
        version(0),
        count(
            "arm_token",
            8,
            16,
            "The arm_token of the node's latest Heartbeat",
        ),
    ],
};

/// The payload link's set-point (seed Ex. 2), on event: hold, identify, stop, apply.
pub static LINK_COMMAND: MessageSpec = MessageSpec {
    name: "LinkCommand",
    cmd: cmd::LINK_COMMAND,
    dlc: 1,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("Payload link (Ex. 2): hold, identify the payload on the exciting trajectory, stop, apply the identified payload to the feedforward"),
    signals: &[choice(
        "command",
        0,
        8,
        LinkCommandCode::CHOICES,
        "What the payload link does",
    )],
};

/// The payload identification on the node (seed Ex. 2 a), b)), at a tenth of the telemetry
/// rate (10 Hz): the RLS estimates, their standard errors and the excitation verdict.
pub static LINK_IDENT: MessageSpec = MessageSpec {
    name: "LinkIdent",
    cmd: cmd::LINK_IDENT,
    dlc: 12,
    role: Role::Controller,
    sender: Endpoint::Controller,
    receivers: TO_HOST,
    period_s: 0.1,
    comment: host_text("Payload link (Ex. 2): estimates of (8) (m_p, I_p) or of (10) (I_p + m_p l^2, 0), standard errors, identification state and verdict"),
    signals: &[
        float(
            "theta_1",
            0,
            -1.0e6,
            1.0e6,
            NO_UNIT,
            "Gravity case (8): m_p (kg); horizontal case (10): I_p + m_p l^2 (kg m^2), the only identifiable coefficient",
        ),
        float(
            "theta_2",
            32,
            -1.0e6,
            1.0e6,
            Unit::Si("kg m^2"),
            "Gravity case (8): I_p; horizontal case: 0 (not identifiable apart)",
        ),
        ufix(
            "se_1",
            64,
            12,
            1e-5,
            NO_UNIT,
            "Standard error of theta_1 (its unit); saturates at 0.04095",
        ),
        ufix(
            "se_2",
            76,
            12,
            1e-6,
            Unit::Si("kg m^2"),
            "Standard error of theta_2; saturates at 0.004095",
        ),
        choice(
            "state",
            88,
            3,
            LinkIdentState::CHOICES,
            "Identification state",
        ),
        choice(
            "reason",
            91,
            3,
            LinkIdentReason::CHOICES,
            "Why the verdict is what it is",
        ),
        count(
            "horizontal",
            94,
            1,
            "1: horizontal case (g0 = 0, eq. (10)), theta_1 = I_p + m_p l^2",
        ),
        count(
            "applied",
            95,
            1,
            "1: the feedforward uses the identified payload",
        ),
    ],
};

/// The RRP arm's static-pose identification of rho_g (seed (4)) on the node, on event: the
/// host moves the hold set-point from pose to pose (`Goto`), captures each once settled, then
/// solves and applies; answered by `RrpPoseReport`.
pub static RRP_POSE_COMMAND: MessageSpec = MessageSpec {
    name: "RrpPoseCommand",
    cmd: cmd::RRP_POSE_COMMAND,
    dlc: 12,
    role: Role::Controller,
    sender: Endpoint::Host,
    receivers: TO_CONTROLLER,
    period_s: 0.0,
    comment: host_text("RRP arm: static-pose identification of rho_g (4): go to a pose, capture it, solve, apply, reset, report; answered by RrpPoseReport"),
    signals: &[
        choice(
            "command",
            0,
            8,
            RrpPoseCommandCode::CHOICES,
            "What the identification does",
        ),
        sint("q_1", 8, 28, 1e-6, Unit::Joint(JointQuantity::Position, JointRef::Index(0)), "Goto: pose q1 (else 0)"),
        sint("q_2", 36, 28, 1e-6, Unit::Joint(JointQuantity::Position, JointRef::Index(1)), "Goto: pose q2 (else 0)"),
        sint("q_3", 64, 28, 1e-6, Unit::Joint(JointQuantity::Position, JointRef::Index(2)), "Goto: pose q3 (else 0)"),
    ],
};

/// The answer to `RrpPoseCommand` (seed (4)): the poses taken, the rank they reach, the
/// verdict of the command with its reason, the estimate of rho_g.
pub static RRP_POSE_REPORT: MessageSpec = MessageSpec {
    name: "RrpPoseReport",
    cmd: cmd::RRP_POSE_REPORT,
    dlc: 12,
    role: Role::Controller,
    sender: Endpoint::Controller,
    receivers: TO_HOST,
    period_s: 0.0,
    comment: host_text("RRP arm: answer to RrpPoseCommand: rho_g estimate (4), rank, poses taken, state, reason, applied"),
    signals: &[
        sint(
            "rho_g_1",
            0,
            26,
            1e-5,
            Unit::Si("kg"),
            "Estimate of rho_g1 = m3 when rank = 3 (else 0); saturates at +-335.54431",
        ),
        sint(
            "rho_g_2",
            26,
            26,
            1e-5,
            Unit::Si("kg m"),
            "Estimate of rho_g2 = m2 dc2 + m3 dc3 when rank = 3 (else 0)",
        ),
        sint(
            "rho_g_3",
            52,
            26,
            1e-5,
            Unit::Si("kg m"),
            "Estimate of rho_g3 = m1 dc1 + (m2 + m3) L when rank = 3 (else 0)",
        ),
        choice(
            "command",
            78,
            3,
            RrpPoseCommandCode::CHOICES,
            "The command answered",
        ),
        choice(
            "reason",
            81,
            4,
            RrpPoseReason::CHOICES,
            "Why the command (or the capture it started) ended as it did; None: done or under way",
        ),
        choice("state", 85, 2, RrpPoseState::CHOICES, "Ramp or capture under way"),
        uint(
            "rank",
            87,
            2,
            3,
            "Numerical rank of the stacked Y_g of the poses taken (3: rho_g determined)",
        ),
        count(
            "applied",
            89,
            1,
            "1: the hold's feedforward uses the identified rho_g (rho_g_source = identified)",
        ),
        count("poses", 90, 6, "Static poses taken (saturates at 63)"),
    ],
};

/// Every message of the protocol: the first twelve in command order, later ones in the order
/// they were added (new messages at the end).
pub static MESSAGES: [&MessageSpec; 21] = [
    &HEARTBEAT,
    &MODE_COMMAND,
    &SETPOINT,
    &GAINS,
    &LAMBDA_SOURCE,
    &TORQUE_COMMAND,
    &TELEMETRY,
    &PARAM_SET,
    &PARAM_GET,
    &PARAM_ACK,
    &JOINT_STATE,
    &FORCE_READING,
    &RRP_MOTION,
    &RRP_PROGRESS,
    &CONFIG_SAVE,
    &CONFIG_ERASE,
    &HOST_HEARTBEAT,
    &LINK_COMMAND,
    &LINK_IDENT,
    &RRP_POSE_COMMAND,
    &RRP_POSE_REPORT,
];

/// The largest payload of the table: the frame type's capacity ([`MAX_DLC`]).
const fn max_dlc() -> usize {
    let mut max = 0;
    let mut rest: &[&MessageSpec] = &MESSAGES;
    while let Some((m, more)) = rest.split_first() {
        assert!(
            is_fd_length(m.dlc as usize),
            "a DLC that is no CAN FD length"
        );
        if m.dlc as usize > max {
            max = m.dlc as usize;
        }
        rest = more;
    }
    max
}
const _: () = assert!(
    max_dlc() == MAX_DLC,
    "MAX_DLC is not the table's largest payload"
);

/// The table row of a command number.
pub fn spec_of(cmd: u8) -> Option<&'static MessageSpec> {
    MESSAGES.iter().copied().find(|m| m.cmd == cmd)
}
