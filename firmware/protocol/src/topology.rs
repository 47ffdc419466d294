//! Who is who on the bus: the node ids of the controller, the joints and the force sensor,
//! and the addressed encode/decode that every transport uses.
use embedded_can::{Frame, Id};

use super::enums::ParamResult;
use super::error::{DecodeError, EncodeError, ValueError};
use super::fast;
use super::frame::{compose_id, extended_raw, split_id, NodeId, MAX_DLC};
use super::messages::{
    Heartbeat, JointState, Message, RrpProgress, Telemetry, TorqueCommand, MAX_JOINTS,
};
use super::spec::{MessageSpec, Role};
use super::table::{spec_of, MESSAGES, PARAM_SET};

/// A bus participant with a node id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Node {
    /// The control node.
    Controller,
    /// Joint device `i` (0-based: `Joint(0)` is seed joint 1, DBC `JointState_1`).
    Joint(u8),
    /// The tip force/torque sensor.
    ForceSensor,
}

impl Node {
    /// The role whose messages this node carries.
    pub const fn role(self) -> Role {
        match self {
            Self::Controller => Role::Controller,
            Self::Joint(_) => Role::Joint,
            Self::ForceSensor => Role::ForceSensor,
        }
    }
}

/// The frame of `data[..dlc]` under `node_id` and `cmd` (inlined: the per-tick encodes build
/// their frames with it).
#[inline(always)]
fn frame_of<F: Frame>(
    node_id: NodeId,
    cmd: u8,
    data: &[u8; MAX_DLC],
    dlc: u8,
) -> Result<F, EncodeError> {
    let id = compose_id(node_id, cmd).ok_or(EncodeError::Frame)?;
    let bytes = data.get(..usize::from(dlc)).ok_or(EncodeError::Frame)?;
    F::new(id, bytes).ok_or(EncodeError::Frame)
}

/// A received frame as the controller node reads it ([`Topology::decode_inbound`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Inbound {
    /// A message a controller receives, and the node it concerns.
    Message(Node, Message),
    /// A controller's own output addressed to this node (not unpacked): on the controller's
    /// id, a second controller on the bus.
    ControllerOutput(Node),
}

/// Why a topology was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TopologyError {
    /// Two nodes share this id.
    DuplicateId(u8),
}

impl core::fmt::Display for TopologyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::DuplicateId(id) => write!(f, "node id {id} is used twice"),
        }
    }
}

/// Node ids of the bus (all distinct).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Topology {
    controller: NodeId,
    joints: [NodeId; MAX_JOINTS],
    force_sensor: NodeId,
    /// Joint index of each node id (`NO_JOINT` where none): the per-tick joint-state decode
    /// finds the joint with one load.
    joint_of: [u8; 64],
}

/// [`Topology::joint_of`] of an id that is no joint's.
const NO_JOINT: u8 = u8::MAX;

/// The joint index of every node id.
const fn joint_table(joints: [NodeId; MAX_JOINTS]) -> [u8; 64] {
    let mut t = [NO_JOINT; 64];
    let [j0, j1, j2] = joints;
    let mut rest: &mut [u8] = &mut t;
    let mut id = 0_u8;
    // the first joint wins if two share an id (refused by `Topology::new` anyway)
    while let Some((slot, more)) = rest.split_first_mut() {
        *slot = if id == j0.get() {
            0
        } else if id == j1.get() {
            1
        } else if id == j2.get() {
            2
        } else {
            NO_JOINT
        };
        rest = more;
        id += 1;
    }
    t
}

// Literal ids below 64 (masking changes nothing).
const fn nid(id: u8) -> NodeId {
    NodeId::masked(id)
}

impl Default for Topology {
    /// Controller 1, joints 8, 9, 10, force sensor 16 (the ids of `docs/robot.dbc`).
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Topology {
    /// Controller 1, joints 8, 9, 10, force sensor 16.
    pub const DEFAULT: Topology = Topology {
        controller: nid(1),
        joints: [nid(8), nid(9), nid(10)],
        force_sensor: nid(16),
        joint_of: joint_table([nid(8), nid(9), nid(10)]),
    };

    /// A topology with these ids; refuses duplicates.
    pub fn new(
        controller: NodeId,
        joints: [NodeId; MAX_JOINTS],
        force_sensor: NodeId,
    ) -> Result<Self, TopologyError> {
        let t = Self {
            controller,
            joints,
            force_sensor,
            joint_of: joint_table(joints),
        };
        let ids = t.all();
        for (i, a) in ids.iter().enumerate() {
            if ids.iter().skip(i + 1).any(|b| b == a) {
                return Err(TopologyError::DuplicateId(a.get()));
            }
        }
        Ok(t)
    }

    fn all(&self) -> [NodeId; MAX_JOINTS + 2] {
        let [j0, j1, j2] = self.joints;
        [self.controller, j0, j1, j2, self.force_sensor]
    }

    /// The node id of a node; `None` for a joint index >= [`MAX_JOINTS`].
    pub fn node_id(&self, node: Node) -> Option<NodeId> {
        match node {
            Node::Controller => Some(self.controller),
            Node::Joint(i) => self.joints.get(usize::from(i)).copied(),
            Node::ForceSensor => Some(self.force_sensor),
        }
    }

    /// The node that has this id, if any.
    pub fn node(&self, id: NodeId) -> Option<Node> {
        if id == self.controller {
            return Some(Node::Controller);
        }
        if id == self.force_sensor {
            return Some(Node::ForceSensor);
        }
        let i = self.joints.iter().position(|&j| j == id)?;
        u8::try_from(i).ok().map(Node::Joint)
    }

    /// Encodes `msg` addressed with `node`'s id (`id = node_id << 5 | cmd`). Refuses a message
    /// whose role is not `node`'s, an unknown joint, and any non-finite or out-of-range field.
    pub fn encode<F: Frame>(&self, node: Node, msg: &Message) -> Result<F, EncodeError> {
        let spec = msg.spec();
        if spec.role != node.role() {
            return Err(EncodeError::WrongNode { message: spec.name });
        }
        let node_id = self.node_id(node).ok_or(match node {
            Node::Joint(joint) => EncodeError::NoSuchJoint { joint },
            _ => EncodeError::WrongNode { message: spec.name },
        })?;
        let (data, dlc) = msg.encode_data()?;
        frame_of(node_id, spec.cmd, &data, dlc)
    }

    /// [`Topology::encode`] of a message the controller node sends under its own id (a row
    /// sent by `Endpoint::Controller` of the controller's role: heartbeat, telemetry,
    /// answers, ...); any other message is refused as `WrongNode`, and the controller's image
    /// links no encoder of the messages it never sends.
    pub fn encode_outbound<F: Frame>(&self, msg: &Message) -> Result<F, EncodeError> {
        let spec = msg.spec();
        // every row a controller sends has the controller's role (firmware/tests/protocol_table.rs)
        let (data, dlc) = msg
            .encode_outbound_data()
            .ok_or(EncodeError::WrongNode { message: spec.name })??;
        self.controller_frame(spec.cmd, dlc, &data)
    }

    /// Decodes a received frame into the node it concerns and its message. Extended ids,
    /// remote frames, unknown commands or nodes, a wrong length or version, and non-finite,
    /// out-of-range or unknown enumerated values are refused with a typed error.
    pub fn decode<F: Frame>(&self, frame: &F) -> Result<(Node, Message), DecodeError> {
        let (node, node_id, spec) = self.header(frame)?;
        let msg =
            Message::decode_data(spec.cmd, frame.data()).ok_or(DecodeError::UnknownCmd {
                node_id,
                cmd: spec.cmd,
            })??;
        Ok((node, msg))
    }

    /// A received frame as the controller node reads it: as [`Topology::decode`] (the same
    /// refusals) for a message a controller receives; for a controller's own output (a row
    /// sent by `Endpoint::Controller`: heartbeat, torque, telemetry, answers) of the right
    /// length, only the node it is addressed to ([`Inbound::ControllerOutput`]), its payload
    /// not unpacked: no controller acts on one, and the controller's image links none of
    /// their decoders (about 2.6 KB of the board's flash).
    pub fn decode_inbound<F: Frame>(&self, frame: &F) -> Result<Inbound, DecodeError> {
        let (node, node_id, spec) = self.header(frame)?;
        if spec.sender.is_controller() {
            let seen = frame.data().len();
            if seen != usize::from(spec.dlc) {
                return Err(DecodeError::WrongLength {
                    message: spec.name,
                    expected: spec.dlc,
                    seen,
                });
            }
            return Ok(Inbound::ControllerOutput(node));
        }
        let msg =
            Message::decode_inbound(spec.cmd, frame.data()).ok_or(DecodeError::UnknownCmd {
                node_id,
                cmd: spec.cmd,
            })??;
        Ok(Inbound::Message(node, msg))
    }

    /// The node, its raw id and the table row of a standard-id data frame (the refusals of
    /// [`Topology::decode`] before the payload).
    fn header<F: Frame>(&self, frame: &F) -> Result<(Node, u8, &'static MessageSpec), DecodeError> {
        let id = match frame.id() {
            Id::Standard(id) => id,
            Id::Extended(id) => {
                return Err(DecodeError::ExtendedId {
                    raw: extended_raw(id),
                })
            }
        };
        if frame.is_remote_frame() {
            return Err(DecodeError::RemoteFrame { id: id.as_raw() });
        }
        let (node_id, cmd) = split_id(id);
        let spec = spec_of(cmd).ok_or(DecodeError::UnknownCmd {
            node_id: node_id.get(),
            cmd,
        })?;
        let unknown_node = DecodeError::UnknownNode {
            node_id: node_id.get(),
            cmd,
        };
        let node = self.node(node_id).ok_or(unknown_node)?;
        if node.role() != spec.role {
            return Err(unknown_node);
        }
        Ok((node, node_id.get(), spec))
    }

    /// The answer a controller owes for a `ParamSet` that [`Topology::decode`] refused for
    /// its value: `Some((param_id, NotFinite | BeyondWire))` when `frame` is a standard-id
    /// `ParamSet` to the controller, of the right length, whose value field is NaN or infinite
    /// or finite with |value| > 1e6 (`err` is the decoder's verdict on it); `None` for every
    /// other frame or error (a wrong length, version or id gets no answer: it names no
    /// parameter for sure). So every `ParamSet` a node can read is answered by a `ParamAck`.
    pub fn refused_param_set<F: Frame>(
        &self,
        frame: &F,
        err: &DecodeError,
    ) -> Option<(u16, ParamResult)> {
        let DecodeError::Value(v) = err else {
            return None;
        };
        let result = match v {
            ValueError::NonFinite { message, .. } if *message == PARAM_SET.name => {
                ParamResult::NotFinite
            }
            ValueError::OutOfRange { message, .. } if *message == PARAM_SET.name => {
                ParamResult::BeyondWire
            }
            _ => return None,
        };
        let Id::Standard(id) = frame.id() else {
            return None;
        };
        let (node_id, cmd) = split_id(id);
        if cmd != PARAM_SET.cmd || self.node(node_id) != Some(Node::Controller) {
            return None;
        }
        match frame.data() {
            [lo, hi, ..] if frame.data().len() == usize::from(PARAM_SET.dlc) => {
                Some((u16::from_le_bytes([*lo, *hi]), result))
            }
            _ => None,
        }
    }

    /// The per-tick hot path of [`Topology::decode`] for a joint state (`table::JOINT_STATE`,
    /// the layout [`fast::JOINT_STATE`] derived from it at build time): `Some((joint, state))`
    /// exactly when `self.decode(frame)` is `Ok((Node::Joint(joint), Message::JointState(state)))`
    /// (the same values, bit for bit), `None` for every other frame. A caller falls back to
    /// [`Topology::decode`] on `None` for the typed error or the other message.
    ///
    /// Relies on the topology's ids being distinct ([`Topology::new`]), so a joint's id is
    /// never the controller's or the force sensor's.
    #[inline]
    pub fn decode_joint_state<F: Frame>(&self, frame: &F) -> Option<(u8, JointState)> {
        let Id::Standard(id) = frame.id() else {
            return None;
        };
        let (node_id, cmd) = split_id(id);
        if cmd != fast::JOINT_STATE.cmd {
            return None;
        }
        let joint = match self.joint_of.get(usize::from(node_id.get())) {
            Some(&j) if j != NO_JOINT => j,
            _ => return None,
        };
        // The length first: for `CanFrame` a data frame of the row's length is never a remote
        // frame, so the compiler drops the second test (one compare for both).
        let data = frame.data();
        if data.len() != usize::from(fast::JOINT_STATE.dlc) || frame.is_remote_frame() {
            return None;
        }
        let state = fast::decode_joint_state(data)?;
        Some((joint, state))
    }

    /// The per-tick hot path of [`Topology::encode`] for the torque command
    /// (`table::TORQUE_COMMAND`, the layout [`fast::TORQUE_COMMAND`] derived from it at build
    /// time): the same result as `self.encode(Node::Controller, &Message::Torque(*cmd))` for
    /// every input, frame or error. Fields are rounded with the generic codec's
    /// `round_half_away`; a non-finite or out-of-range field goes to the generic path, which
    /// names it in the error.
    #[inline]
    pub fn encode_torque<F: Frame>(&self, cmd: &TorqueCommand) -> Result<F, EncodeError> {
        match fast::encode_torque_command(cmd) {
            Some(data) => {
                self.controller_frame(fast::TORQUE_COMMAND.cmd, fast::TORQUE_COMMAND.dlc, &data)
            }
            None => self.encode_refused(&Message::Torque(*cmd)),
        }
    }

    /// The torque frame of a command the caller has put in the wire's range (the node's torque
    /// clamp; seq mod 16): the same frame as [`Topology::encode_torque`] for every such command,
    /// without a range check per field ([`fast::encode_torque_in_range`], its precondition).
    #[inline]
    pub fn encode_torque_in_range<F: Frame>(&self, cmd: &TorqueCommand) -> Result<F, EncodeError> {
        let data = fast::encode_torque_in_range(cmd);
        self.controller_frame(fast::TORQUE_COMMAND.cmd, fast::TORQUE_COMMAND.dlc, &data)
    }

    /// The hot path of [`Topology::encode`] for the telemetry frame (`table::TELEMETRY`, layout
    /// [`fast::TELEMETRY`]): the same result as `self.encode(Node::Controller,
    /// &Message::Telemetry(*t))` for every input, frame or error (as
    /// [`Topology::encode_torque`]).
    #[inline]
    pub fn encode_telemetry<F: Frame>(&self, t: &Telemetry) -> Result<F, EncodeError> {
        match fast::encode_telemetry(t) {
            Some(data) => self.controller_frame(fast::TELEMETRY.cmd, fast::TELEMETRY.dlc, &data),
            None => self.encode_refused(&Message::Telemetry(*t)),
        }
    }

    /// The telemetry frame of `[u, e_u, lambda, e_lambda]` saturated to the wire: the same
    /// frame as `self.encode_telemetry(&Telemetry::saturating(v))` for every input (never an
    /// error of the values: saturation puts each in range and flags it).
    #[inline]
    pub fn encode_telemetry_saturating<F: Frame>(&self, v: [f32; 4]) -> Result<F, EncodeError> {
        let data = fast::encode_telemetry_saturating(v);
        self.controller_frame(fast::TELEMETRY.cmd, fast::TELEMETRY.dlc, &data)
    }

    /// The hot path of [`Topology::encode`] for the RRP arm's progress (`table::RRP_PROGRESS`,
    /// layout [`fast::RRP_PROGRESS`]): the same result as `self.encode(Node::Controller,
    /// &Message::RrpProgress(*p))` for every input, frame or error.
    #[inline]
    pub fn encode_rrp_progress<F: Frame>(&self, p: &RrpProgress) -> Result<F, EncodeError> {
        match fast::encode_rrp_progress(p) {
            Some(data) => {
                self.controller_frame(fast::RRP_PROGRESS.cmd, fast::RRP_PROGRESS.dlc, &data)
            }
            None => self.encode_refused(&Message::RrpProgress(*p)),
        }
    }

    /// The heartbeat frame: the same result as `self.encode(Node::Controller,
    /// &Message::Heartbeat(*h))` for every heartbeat ([`fast::encode_heartbeat`]; an
    /// unencodable one, which no heartbeat is, takes the generic path for its error).
    #[inline]
    pub fn encode_heartbeat<F: Frame>(&self, h: &Heartbeat) -> Result<F, EncodeError> {
        match fast::encode_heartbeat(h) {
            Some(data) => self.controller_frame(fast::HEARTBEAT.cmd, fast::HEARTBEAT.dlc, &data),
            None => self.encode_refused(&Message::Heartbeat(*h)),
        }
    }

    /// The frame `cmd` under the controller's id with the first `dlc` bytes of `data`.
    #[inline(always)]
    fn controller_frame<F: Frame>(
        &self,
        cmd: u8,
        dlc: u8,
        data: &[u8; MAX_DLC],
    ) -> Result<F, EncodeError> {
        frame_of(self.controller, cmd, data, dlc)
    }

    /// The generic encode of a controller message a fast path refused (for its typed error).
    #[cold]
    #[inline(never)]
    fn encode_refused<F: Frame>(&self, msg: &Message) -> Result<F, EncodeError> {
        self.encode_outbound(msg)
    }
}

/// One addressed instance of a message under a topology: its row, frame id and node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Instance {
    /// The table row.
    pub spec: &'static MessageSpec,
    /// 11-bit frame id under the topology.
    pub frame_id: u16,
    /// The node whose id addresses it.
    pub node: Node,
}

/// Calls `f` for every addressed message instance of `topology`, in table order
/// (a joint message once per joint).
pub fn for_each_instance<E>(
    topology: &Topology,
    mut f: impl FnMut(Instance) -> Result<(), E>,
) -> Result<(), E> {
    for spec in MESSAGES.iter().copied() {
        // MAX_JOINTS is 3: the range fits u8.
        #[allow(clippy::cast_possible_truncation)]
        let joints = 0..MAX_JOINTS as u8;
        let mut one = |node: Node| -> Result<(), E> {
            let id = topology.node_id(node).and_then(|n| compose_id(n, spec.cmd));
            match id {
                Some(id) => f(Instance {
                    spec,
                    frame_id: id.as_raw(),
                    node,
                }),
                None => Ok(()),
            }
        };
        match spec.role {
            Role::Controller => one(Node::Controller)?,
            Role::ForceSensor => one(Node::ForceSensor)?,
            Role::Joint => {
                for j in joints {
                    one(Node::Joint(j))?;
                }
            }
        }
    }
    Ok(())
}
