//! The node of the board image with the run-time robot choice ([`AnyRobot`], as
//! `firmware/board-g4` runs it) on a [`Schedule`] for each robot: the RP arm (as the `RpRobot`
//! rows, to show the cost of the choice), the RRP arm in gravity hold and in the self-motion
//! (5) (seed Ex. 1). Each preset is every documented default; the RRP sample state is the
//! default hold pose q_hold at rest.
use firmware::node::rrp::{RrpControl, RrpRobot};
use firmware::node::AnyRobot;
use firmware::protocol::{
    CanFrame, JointState, Message, ModeCommand, ModeRequest, Node as BusNode, RrpMotion,
    RrpMotionCode, Topology, MAX_JOINTS,
};

use crate::board::{Preset, RigError, MAX_START};

/// The RP preset ([`Preset::rp`]) with its robot behind the run-time choice.
pub fn any_rp() -> Result<Preset<AnyRobot>, RigError> {
    let p = Preset::rp()?;
    Ok(Preset {
        robot: AnyRobot::Rp(p.robot),
        topo: p.topo,
        start: p.start,
        start_len: p.start_len,
        frames: p.frames,
        joints: p.joints,
    })
}

/// The RRP arm at its hold pose at rest, started with `motion` (Config, `RrpMotion`, the host
/// heartbeat that arms it, Run).
pub fn rrp(motion: RrpMotionCode) -> Result<Preset<AnyRobot>, RigError> {
    let cfg = RrpControl::default();
    let robot =
        RrpRobot::new(firmware::model::rrp::RrpParams::default(), cfg).map_err(RigError::Model)?;
    let topo = Topology::DEFAULT;
    let encode = |from: BusNode, msg: Message| {
        topo.encode::<CanFrame>(from, &msg)
            .map_err(RigError::Encode)
    };
    let q = [cfg.q_hold_1, cfg.q_hold_2, cfg.q_hold_3];
    let mut frames = [[CanFrame::EMPTY; MAX_JOINTS]; 16];
    for (seq, set) in (0_u8..).zip(frames.iter_mut()) {
        for ((i, slot), q) in (0_u8..).zip(set.iter_mut()).zip(q) {
            let js = JointState { q, qdot: 0.0, seq };
            *slot = encode(BusNode::Joint(i), Message::JointState(js))?;
        }
    }
    let mode = |request| encode(BusNode::Controller, Message::Mode(ModeCommand { request }));
    let mut start = [CanFrame::EMPTY; MAX_START];
    let first = [
        mode(ModeRequest::Config)?,
        encode(
            BusNode::Controller,
            Message::RrpMotion(RrpMotion { motion }),
        )?,
        // the preloaded node's clock first reads one period (the start tick)
        crate::board::arm_frame(&topo, crate::board::T_US)?,
        mode(ModeRequest::Run)?,
    ];
    for (slot, f) in start.iter_mut().zip(first) {
        *slot = f;
    }
    Ok(Preset {
        robot: AnyRobot::Rrp(robot),
        topo,
        start,
        start_len: first.len(),
        frames,
        joints: 3,
    })
}
