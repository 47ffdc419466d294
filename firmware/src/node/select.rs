//! The robot chosen at run time: one node type ([`AnyRobot`], an enum of the robots, no heap)
//! that holds any robot of the seed, the choice being the configuration row `robot`
//! ([`Selection`], writable in Config only like every row). Writing `robot` replaces the robot
//! by the chosen one with its documented defaults (then its rows are written); writing the
//! robot in force keeps its settings.
//!
//! Each call is one `match` on the variant, which hands the node's input to the robot's own
//! step without copying it.
use super::link::{LinkControl, LinkRobot, LinkTelemetry};
use super::robot::{ParamWrites, Robot, RobotInput, RobotOutput, TaskTelemetry, TelemetryFrame};
use super::rp::RpRobot;
use super::rrp::{RrpControl, RrpPoseRows, RrpRobot, RrpTelemetry};
use crate::config::{Choice, Described, Field};
use crate::control::hybrid::HybridConfig;
use crate::error::ModelError;
use crate::model::link::{LinkParams, Payload};
use crate::model::rp::RpParams;
use crate::model::rrp::RrpParams;
use crate::protocol::{
    EncodeError, FaultCode, LinkCommandCode, Message, ParamResult, RrpMotionCode, Setpoint,
    Topology, MAX_JOINTS,
};

crate::described_enum! {
    /// The robot a node runs (seed Ex. 3, Ex. 1, Ex. 2).
    pub enum RobotKind (default Rp) {
        /// RP arm on the guide x + y = L, hybrid force/velocity control (seed Ex. 3).
        Rp = 0 => "rp",
        /// RRP arm in the vertical plane: gravity hold (4), self-motion (5) (seed Ex. 1).
        Rrp = 1 => "rrp",
        /// Single link with a tip payload: identify the payload, then compensate (seed Ex. 2).
        Link = 2 => "link",
    }
}

crate::described! {
    /// Which robot the node runs (one board image holds them all).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Selection {
        /// The robot: writing it (in Config) replaces the robot by the chosen one with its
        /// defaults; its own rows follow.
        robot: RobotKind = RobotKind::Rp, choice("robot", 0x0060),
    }
}

/// Wire id of the `robot` row.
pub const ROBOT: u16 = crate::config::id_of(Selection::FIELDS, "robot");

/// Most rows one [`Robot::set_params`] call of [`AnyRobot`] takes with the `robot` row (a
/// stored configuration's: every row of a robot).
const MAX_SET: usize = 64;

/// Any robot's set-point: the node keeps the one of the robot in force ([`AnyRobot::takes`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnySetpoint {
    /// The RP arm's (u_d, lambda_d).
    Rp(Setpoint),
    /// The RRP arm's motion.
    Rrp(RrpMotionCode),
    /// The payload link's command.
    Link(LinkCommandCode),
}

/// Any robot's telemetry frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyTelemetry {
    /// The RP arm's task telemetry.
    Rp(TaskTelemetry),
    /// The RRP arm's progress.
    Rrp(RrpTelemetry),
    /// The payload link's identification.
    Link(LinkTelemetry),
}

impl TelemetryFrame for AnyTelemetry {
    #[inline(always)]
    fn frame<F: embedded_can::Frame>(&self, topology: &Topology) -> Result<F, EncodeError> {
        match self {
            Self::Rp(t) => t.frame(topology),
            Self::Rrp(t) => t.frame(topology),
            Self::Link(t) => t.frame(topology),
        }
    }
}

/// One of the robots, chosen by the `robot` row (module doc).
///
/// An explicit tag byte (`repr(u8)`): with the niche layout the variant was decoded from a tag
/// word inside the RRP arm's state at every `match` of the tick (four instructions each, ~40
/// per RRP tick). The tag is the robot's number of joints ([`Robot::joints`], asked once per
/// received joint frame and per step): one byte load instead of a table lookup.
#[derive(Debug, Clone)]
#[repr(u8)]
pub enum AnyRobot {
    /// The RP arm (seed Ex. 3).
    Rp(RpRobot) = RpRobot::JOINTS as u8,
    /// The RRP arm (seed Ex. 1).
    Rrp(RrpRobot) = RrpRobot::JOINTS as u8,
    /// The payload link (seed Ex. 2).
    Link(LinkRobot) = LinkRobot::JOINTS as u8,
}

impl AnyRobot {
    /// `kind` with its documented defaults.
    pub fn with_defaults(kind: RobotKind) -> Result<Self, ModelError> {
        Ok(match kind {
            RobotKind::Rp => Self::Rp(RpRobot::new(RpParams::default(), HybridConfig::default())?),
            RobotKind::Rrp => {
                Self::Rrp(RrpRobot::new(RrpParams::default(), RrpControl::default())?)
            }
            RobotKind::Link => Self::Link(LinkRobot::new(
                LinkParams::default(),
                Payload::default(),
                LinkControl::default(),
            )?),
        })
    }

    /// The robot in force.
    pub fn kind(&self) -> RobotKind {
        match self {
            Self::Rp(_) => RobotKind::Rp,
            Self::Rrp(_) => RobotKind::Rrp,
            Self::Link(_) => RobotKind::Link,
        }
    }
}

impl From<RpRobot> for AnyRobot {
    fn from(r: RpRobot) -> Self {
        Self::Rp(r)
    }
}

impl From<RrpRobot> for AnyRobot {
    fn from(r: RrpRobot) -> Self {
        Self::Rrp(r)
    }
}

impl From<LinkRobot> for AnyRobot {
    fn from(r: LinkRobot) -> Self {
        Self::Link(r)
    }
}

impl Robot for AnyRobot {
    /// The most joints of any robot; [`Robot::joints`] gives the chosen robot's.
    const JOINTS: usize = MAX_JOINTS;
    const FIELDS: &'static [&'static [Field]] = &[
        Selection::FIELDS,
        HybridConfig::FIELDS,
        RpParams::FIELDS,
        RrpControl::FIELDS,
        RrpParams::FIELDS,
        RrpPoseRows::FIELDS,
        LinkControl::FIELDS,
        LinkParams::FIELDS,
        Payload::FIELDS,
    ];
    type Setpoint = AnySetpoint;
    const NO_SETPOINT: AnySetpoint = AnySetpoint::Rp(RpRobot::NO_SETPOINT);
    type Telemetry = AnyTelemetry;

    #[inline(always)]
    fn joints(&self) -> usize {
        match self {
            Self::Rp(_) => RpRobot::JOINTS,
            Self::Rrp(_) => RrpRobot::JOINTS,
            Self::Link(_) => LinkRobot::JOINTS,
        }
    }

    #[inline(always)]
    fn setpoint_of(msg: &Message) -> Option<AnySetpoint> {
        RpRobot::setpoint_of(msg)
            .map(AnySetpoint::Rp)
            .or_else(|| RrpRobot::setpoint_of(msg).map(AnySetpoint::Rrp))
            .or_else(|| LinkRobot::setpoint_of(msg).map(AnySetpoint::Link))
    }

    fn takes(&self, sp: &AnySetpoint) -> bool {
        matches!(
            (self, sp),
            (Self::Rp(_), AnySetpoint::Rp(_))
                | (Self::Rrp(_), AnySetpoint::Rrp(_))
                | (Self::Link(_), AnySetpoint::Link(_))
        )
    }

    fn param_writes(msg: &Message) -> Option<ParamWrites> {
        RpRobot::param_writes(msg).or_else(|| RrpRobot::param_writes(msg))
    }

    fn period_s(&self) -> f32 {
        match self {
            Self::Rp(r) => r.period_s(),
            Self::Rrp(r) => r.period_s(),
            Self::Link(r) => r.period_s(),
        }
    }

    fn param(&self, id: u16) -> Option<f32> {
        if id == ROBOT {
            return Some(f32::from(self.kind().code()));
        }
        match self {
            Self::Rp(r) => r.param(id),
            Self::Rrp(r) => r.param(id),
            Self::Link(r) => r.param(id),
        }
    }

    /// The `robot` row may come with other rows (a stored configuration holds it with the
    /// chosen robot's rows): the choice is made first (another robot starts from its
    /// defaults), the other rows apply to the robot chosen; all or none.
    fn set_params(&mut self, items: &[(u16, f32)]) -> Result<(), (u16, ParamResult)> {
        let Some(&(_, v)) = items.iter().find(|i| i.0 == ROBOT) else {
            return match self {
                Self::Rp(r) => r.set_params(items),
                Self::Rrp(r) => r.set_params(items),
                Self::Link(r) => r.set_params(items),
            };
        };
        if items.iter().filter(|i| i.0 == ROBOT).count() > 1 {
            return Err((ROBOT, ParamResult::OutOfRange));
        }
        let mut s = Selection { robot: self.kind() };
        s.set(ROBOT, v).map_err(|e| (ROBOT, e.into()))?;
        let mut rest = heapless::Vec::<(u16, f32), MAX_SET>::new();
        for &item in items.iter().filter(|i| i.0 != ROBOT) {
            rest.push(item)
                .map_err(|_| (item.0, ParamResult::OutOfRange))?;
        }
        if s.robot == self.kind() {
            // the robot in force keeps its settings; its own set is all or none
            return if rest.is_empty() {
                Ok(())
            } else {
                self.set_params(&rest)
            };
        }
        let mut next =
            Self::with_defaults(s.robot).map_err(|_| (ROBOT, ParamResult::OutOfRange))?;
        if !rest.is_empty() {
            next.set_params(&rest)?;
        }
        *self = next;
        Ok(())
    }

    fn start(&mut self) {
        match self {
            Self::Rp(r) => r.start(),
            Self::Rrp(r) => r.start(),
            Self::Link(r) => r.start(),
        }
    }

    /// One match: the chosen robot's step on the node's input (a set-point of another robot,
    /// which [`AnyRobot::takes`] keeps out, is a configuration fault).
    #[inline(always)]
    fn step(&mut self, input: &RobotInput<AnySetpoint>) -> RobotOutput {
        match (self, input.setpoint) {
            (Self::Rp(r), AnySetpoint::Rp(sp)) => r.step_on(input, &sp),
            (Self::Rrp(r), AnySetpoint::Rrp(m)) => r.step_on(input, m),
            (Self::Link(r), AnySetpoint::Link(c)) => r.step_on(input, c),
            _ => RobotOutput {
                tau: [0.0; MAX_JOINTS],
                fault: Some(FaultCode::Config),
            },
        }
    }

    #[inline(always)]
    fn telemetry(&self) -> Option<AnyTelemetry> {
        match self {
            Self::Rp(r) => r.telemetry().map(AnyTelemetry::Rp),
            Self::Rrp(r) => r.telemetry().map(AnyTelemetry::Rrp),
            Self::Link(r) => r.telemetry().map(AnyTelemetry::Link),
        }
    }

    fn tau_max(&self) -> [f32; MAX_JOINTS] {
        match self {
            Self::Rp(r) => r.tau_max(),
            Self::Rrp(r) => r.tau_max(),
            Self::Link(r) => r.tau_max(),
        }
    }

    /// The RRP arm's pose commands (the others have none).
    fn command(&mut self, msg: &Message, state: crate::protocol::NodeState) -> Option<Message> {
        match self {
            Self::Rrp(r) => r.command(msg, state),
            _ => None,
        }
    }

    /// The payload link's identification state (the others: Idle).
    fn ident_state(&self) -> crate::protocol::LinkIdentState {
        match self {
            Self::Link(r) => r.ident_state(),
            _ => crate::protocol::LinkIdentState::Idle,
        }
    }

    /// The chosen robot's slew limit (the RP arm's rates; the RRP arm's motion is a choice, at
    /// once).
    fn slew(
        &self,
        current: &AnySetpoint,
        target: &AnySetpoint,
        periods: u32,
    ) -> (AnySetpoint, bool) {
        match (self, current, target) {
            (Self::Rp(r), AnySetpoint::Rp(c), AnySetpoint::Rp(t)) => {
                let (sp, done) = r.slew(c, t, periods);
                (AnySetpoint::Rp(sp), done)
            }
            _ => (*target, true),
        }
    }
}
