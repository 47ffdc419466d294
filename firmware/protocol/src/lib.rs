//! The CAN message set of the controller node and the robot's devices (`no_std`, no I/O).
//!
//! CAN FD (ISO 11898-1:2015) with bit-rate switch, 1 Mbit/s arbitration and 5 Mbit/s data
//! ([`bus_load`]), frames of 1..=8 or 12 bytes, 11-bit identifiers `id = node_id << 5 | cmd`
//! (ODrive's CANSimple layout; node ids 0..=63, commands 0..=31), little-endian (Intel)
//! signals. Version 2 widened the per-tick frames so the wire carries every robot (the RRP
//! arm's 272-420 N m, a user's arm up to 1000 N m and +-100 rad or m, see `docs/protocol.md`).
//! [`table`] is the single source of truth: [`spec`] encodes and decodes any row of it; the
//! host side (`host-sim gen`) writes `docs/robot.dbc` and the tables of `docs/protocol.md` from
//! it. No I/O here: transports (`hal-socketcan`, the board's FDCAN) live apart, as in moteus'
//! `moteus-protocol`.
//!
//! Receiving: [`Topology::decode`] takes any `embedded_can::Frame` and returns the node it
//! concerns and a typed [`Message`], or a [`DecodeError`] (extended or remote frame, unknown
//! command or node, wrong DLC, wrong protocol version, non-finite or out-of-range value, unknown
//! enumeration code); [`DecodeError::kind`] is what [`ErrorCounters`] counts for the heartbeat.
//! It never panics and never returns a partly valid message. Sending: [`Topology::encode`]
//! refuses non-finite or out-of-range fields ([`EncodeError`]) instead of clamping them.
//!
//! Per-tick hot path: [`Topology::decode_joint_state`] and [`Topology::encode_torque`] give
//! the same answers as `decode`/`encode` for those two frames without the [`Message`] sum type,
//! through [`fast`]'s layouts, which are computed from the table rows at build time.
//!
//! Versioning: [`PROTOCOL_VERSION`] travels in the heartbeat and in every mode command; a frame
//! of those two with another version is refused, so a node never enters Run for a peer that
//! speaks another protocol. The per-tick frames carry no version byte (bus budget).
//!
//! Quantisation: a scaled-integer signal round-trips to within half its quantum plus f32
//! rounding (`0.5 * scale + 2 * f32::EPSILON * |value|`); `f32` signals round-trip exactly.

#![no_std]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]

pub mod bus_load;
pub mod enums;
pub mod error;
pub mod fast;
pub mod frame;
pub mod messages;
pub mod profile;
pub mod spec;
pub mod table;
pub mod topology;

/// The frame-type boundary crate, re-exported so users name the same `Frame` trait.
pub use embedded_can;
pub use enums::{
    FaultCode, ForceStatus, LambdaSourceCode, LinkCommandCode, LinkIdentReason, LinkIdentState,
    ModeRequest, NodeState, ParamResult, RrpMotionCode, RrpPoseCommandCode, RrpPoseReason,
    RrpPoseState,
};
pub use error::{
    Count, DecodeError, EncodeError, ErrorCounters, ErrorCounts, ErrorKind, ValueError,
};
pub use frame::{compose_id, is_fd_length, split_id, CanFrame, NodeId, MAX_DLC};
pub use messages::{
    ConfigErase, ConfigSave, ForceReading, Gains, Heartbeat, HostHeartbeat, JointState,
    LambdaSourceSelect, LinkCommand, LinkIdent, Message, ModeCommand, ParamAck, ParamGet, ParamSet,
    RrpMotion, RrpPoseCommand, RrpPoseReport, RrpProgress, Setpoint, Telemetry, TorqueCommand,
    MAX_JOINTS,
};
pub use profile::{Profile, PROFILES};
pub use spec::{
    Encoding, JointKind, JointQuantity, JointRef, MessageSpec, Payload, SignalSpec, Unit,
};
pub use table::MESSAGES;
pub use topology::{Inbound, Node, Topology, TopologyError};

/// Version of this message set; bump on any change of the table.
pub const PROTOCOL_VERSION: u8 = 2;

/// Next value of a wrapping sequence counter of `bits` width (4 for joint states, force
/// readings and the torque command, 8 for the heartbeat).
pub const fn next_seq(seq: u8, bits: u32) -> u8 {
    let mask = if bits >= 8 { 0xFF } else { (1u8 << bits) - 1 };
    seq.wrapping_add(1) & mask
}
