//! The control path the board-like image `m4-board` links, and nothing else, so that its
//! flash/RAM figures and its symbol table (no f64 routine) are those of the firmware proper.
//!
//! Until `firmware::node` lands, one [`Board::tick`] is what a control node does each period:
//! decode the joint-state frames, run the RP hybrid force/velocity controller (19)/(24) and the
//! RRP gravity hold with Y_g rho_g (4) plus the self-motion command (5), and encode the torque
//! command frame. Replace the body with the node's tick when it exists.
use core::fmt;

use firmware::control::gravity::{GravityHold, PdGains};
use firmware::control::hybrid::{HybridConfig, HybridController, HybridInput};
use firmware::control::limits::TorqueLimit;
use firmware::control::self_motion::{SelfMotion, SelfMotionConfig};
use firmware::model::{rp, rrp};
use firmware::protocol::{
    CanFrame, DecodeError, EncodeError, JointState, Message, Node, Topology, TorqueCommand,
};
use firmware::ModelError;
use nalgebra::{Vector2, Vector3};

/// Why a tick failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TickError {
    /// A model or controller refused its input.
    Model(ModelError),
    /// A received frame was refused.
    Decode(DecodeError),
    /// The torque command could not be encoded.
    Encode(EncodeError),
    /// A joint frame carried another message, or came from another node.
    UnexpectedFrame,
    /// The hybrid controller latched a fault (its code).
    Fault(u8),
}

impl fmt::Display for TickError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Model(e) => write!(f, "model: {e}"),
            Self::Decode(e) => write!(f, "decode: {e}"),
            Self::Encode(e) => write!(f, "encode: {e}"),
            Self::UnexpectedFrame => write!(f, "unexpected joint frame"),
            Self::Fault(code) => write!(f, "hybrid controller fault {code}"),
        }
    }
}

impl From<ModelError> for TickError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

/// The control node: both robots' controllers and the bus addresses.
#[derive(Debug, Clone)]
pub struct Board {
    /// RRP arm (Ex. 1), default parameters.
    pub rrp: rrp::RrpArm,
    /// RP hybrid controller (Ex. 3), default arm and settings.
    pub hybrid: HybridController,
    /// RRP gravity hold with the model's rho_g.
    pub gravity: GravityHold,
    /// RRP self-motion command around the current tip position.
    pub self_motion: SelfMotion,
    /// Node ids.
    pub topology: Topology,
    seq: u8,
}

/// One period's inputs: the RP joint frames and the RRP state.
#[derive(Debug, Clone, Copy)]
pub struct Sensors {
    /// JointState frames of RP joints 1 and 2.
    pub rp_frames: [CanFrame; 2],
    /// Sample counter of the RP joints (advances every tick).
    pub joint_seq: u32,
    /// RRP joint positions.
    pub rrp_q: Vector3<f32>,
    /// RRP joint velocities.
    pub rrp_qd: Vector3<f32>,
    /// Desired RP tangent speed u_d (m/s).
    pub u_d: f32,
}

/// One period's outputs.
#[derive(Debug, Clone, Copy)]
pub struct Outputs {
    /// The encoded RP torque command.
    pub rp_frame: CanFrame,
    /// RRP joint torques (gravity hold).
    pub rrp_tau: Vector3<f32>,
    /// RRP self-motion joint velocity command.
    pub rrp_qdot: Vector3<f32>,
}

impl Board {
    /// The node with every documented default (parameters, gains, limits, ids).
    pub fn with_defaults() -> Result<Self, ModelError> {
        let rrp = rrp::RrpArm::new(rrp::RrpParams::default())?;
        let hybrid = HybridController::new(
            rp::RpArm::new(rp::RpParams::default())?,
            HybridConfig::default(),
        )?;
        let gains = PdGains {
            kp: Vector3::new(50.0, 50.0, 200.0),
            kd: Vector3::new(5.0, 5.0, 20.0),
        };
        let limit = TorqueLimit::new("tau_rrp", Vector3::new(50.0, 50.0, 200.0))?;
        let gravity = GravityHold::new(rrp.rho_g(), gains, limit)?;
        let q0 = Vector3::new(0.3, -0.7, 0.9);
        let self_motion = SelfMotion::new(SelfMotionConfig::default(), rrp.k(&q0)?)?;
        Ok(Self {
            rrp,
            hybrid,
            gravity,
            self_motion,
            topology: Topology::DEFAULT,
            seq: 0,
        })
    }

    /// Sensors of a plausible state: RP on the guide with qdot = G u_d, RRP at q0.
    pub fn sample_sensors(&self) -> Result<Sensors, TickError> {
        let u_d = 0.2;
        let (q, qd) = self.hybrid.arm().initial_state(0.4, u_d)?;
        let frame = |joint: u8, q: f32, qdot: f32| {
            let msg = Message::JointState(JointState { q, qdot, seq: 0 });
            self.topology
                .encode::<CanFrame>(Node::Joint(joint), &msg)
                .map_err(TickError::Encode)
        };
        Ok(Sensors {
            rp_frames: [frame(0, q.x, qd.x)?, frame(1, q.y, qd.y)?],
            joint_seq: 0,
            rrp_q: Vector3::new(0.3, -0.7, 0.9),
            rrp_qd: Vector3::new(0.2, 0.1, -0.4),
            u_d,
        })
    }

    fn joint(&self, frame: &CanFrame, joint: u8) -> Result<JointState, TickError> {
        match self.topology.decode(frame).map_err(TickError::Decode)? {
            (Node::Joint(j), Message::JointState(s)) if j == joint => Ok(s),
            _ => Err(TickError::UnexpectedFrame),
        }
    }

    /// One control period (see the module doc).
    pub fn tick(&mut self, s: &Sensors) -> Result<Outputs, TickError> {
        let [f1, f2] = &s.rp_frames;
        let (j1, j2) = (self.joint(f1, 0)?, self.joint(f2, 1)?);
        let out = self.hybrid.step(&HybridInput {
            q: Vector2::new(j1.q, j2.q),
            qd: Vector2::new(j1.qdot, j2.qdot),
            joint_seq: s.joint_seq,
            u_d: s.u_d,
            lambda_d: 0.0,
            force: None,
        });
        if let Some(fault) = out.fault {
            return Err(TickError::Fault(fault.code()));
        }
        self.seq = self.seq.wrapping_add(1);
        let cmd = Message::Torque(TorqueCommand {
            tau: [out.tau.x, out.tau.y, 0.0],
            seq: self.seq,
        });
        let rp_frame = self
            .topology
            .encode(Node::Controller, &cmd)
            .map_err(TickError::Encode)?;
        let q_hold = Vector3::new(0.3, -0.7, 0.9);
        let (rrp_tau, _) =
            self.gravity
                .step(&self.rrp, &s.rrp_q, &s.rrp_qd, &q_hold, &Vector3::zeros())?;
        let rrp_qdot = self.self_motion.command(&self.rrp, &s.rrp_q)?.qdot;
        Ok(Outputs {
            rp_frame,
            rrp_tau,
            rrp_qdot,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_ticks_are_finite_and_fault_free() {
        let mut board = Board::with_defaults().unwrap();
        let mut s = board.sample_sensors().unwrap();
        for k in 0..10 {
            s.joint_seq = k;
            let o = board.tick(&s).unwrap();
            assert!(o
                .rrp_tau
                .iter()
                .chain(o.rrp_qdot.iter())
                .all(|x| x.is_finite()));
        }
    }
}
