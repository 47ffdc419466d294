//! The node of the board image with the run-time robot choice ([`AnyRobot`], as
//! `firmware/board-g4` runs it) on a [`Schedule`] for each robot: the RP arm (as the `RpRobot`
//! rows, to show the cost of the choice), the RRP arm in gravity hold and in the self-motion
//! (5) (seed Ex. 1), the payload link identifying (seed Ex. 2). Each preset is every documented default; the RRP sample state is the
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
    let (start, start_len) = start_frames(&topo, Message::RrpMotion(RrpMotion { motion }))?;
    Ok(Preset {
        robot: AnyRobot::Rrp(robot),
        topo,
        start,
        start_len,
        frames,
        joints: 3,
    })
}

/// The payload link identifying (seed Ex. 2), the heaviest of its states: every RLS update,
/// the `LinkIdent` report (estimates, standard errors, verdict: past its condition test with
/// `cond_max` at its top, then NotExciting/LowInformation) at the telemetry rate. Every
/// default but the trajectory: one with the schedule's period (16 control periods, w_f =
/// 2 pi / (16 T_c)) about q0 = 1 rad, the default coefficients scaled by 0.03 (|tau| within the
/// wire's range), so
/// the joint frames (16 periods of it, repeated) are the node's own reference and it stays on
/// its nominal path for as long as the schedule runs. The cost of a step does not depend on
/// the coefficients' values.
pub fn link_identify() -> Result<Preset<AnyRobot>, RigError> {
    use firmware::config::Described;
    use firmware::model::link::{LinkParams, Payload};
    use firmware::node::link::{LinkControl, LinkRobot};
    use firmware::protocol::{LinkCommand, LinkCommandCode};
    let mut cfg = LinkControl::default();
    let w_f = core::f32::consts::TAU / (16.0 * cfg.t_c);
    let row = |cfg: &mut LinkControl, name: &'static str, value: f32| {
        cfg.set_named(name, value).map_err(|_| {
            RigError::Model(firmware::error::ModelError::InvalidParameter {
                name,
                value,
                expected: "a row value",
            })
        })
    };
    row(&mut cfg, "w_f", w_f)?;
    // about q0 = 1 rad: sin q and qdd apart, the two columns of (8) independent; the 16-period
    // motion moves sin q little against qdd (cond ~1e4), so the widest accepted condition
    // number: the verdict runs all its tests (the heaviest report)
    row(&mut cfg, "q0", 1.0)?;
    row(&mut cfg, "cond_max", 1.0e7)?;
    for name in ["a_1", "b_1", "a_2", "b_2", "a_3", "b_3"] {
        let v = cfg.get_named(name).unwrap_or(0.0);
        row(&mut cfg, name, 0.03 * v)?;
    }
    let robot =
        LinkRobot::new(LinkParams::default(), Payload::default(), cfg).map_err(RigError::Model)?;
    let topo = Topology::DEFAULT;
    let encode = |from: BusNode, msg: Message| {
        topo.encode::<CanFrame>(from, &msg)
            .map_err(RigError::Encode)
    };
    let mut frames = [[CanFrame::EMPTY; MAX_JOINTS]; 16];
    for (seq, set) in (0_u8..).zip(frames.iter_mut()) {
        let (q, qdot, _) = cfg.trajectory(f32::from(seq) * cfg.t_c);
        if let Some(slot) = set.first_mut() {
            *slot = encode(
                BusNode::Joint(0),
                Message::JointState(JointState { q, qdot, seq }),
            )?;
        }
    }
    let command = LinkCommandCode::Identify;
    let (start, start_len) = start_frames(&topo, Message::LinkCommand(LinkCommand { command }))?;
    Ok(Preset {
        robot: AnyRobot::Link(robot),
        topo,
        start,
        start_len,
        frames,
        joints: 1,
    })
}

/// The start frames of a preset whose set-point is `setpoint`: Config, the set-point, the host
/// heartbeat that arms the node, Run (and how many there are).
fn start_frames(
    topo: &Topology,
    setpoint: Message,
) -> Result<([CanFrame; MAX_START], usize), RigError> {
    let encode = |from: BusNode, msg: Message| {
        topo.encode::<CanFrame>(from, &msg)
            .map_err(RigError::Encode)
    };
    let mode = |request| encode(BusNode::Controller, Message::Mode(ModeCommand { request }));
    let mut start = [CanFrame::EMPTY; MAX_START];
    let first = [
        mode(ModeRequest::Config)?,
        encode(BusNode::Controller, setpoint)?,
        // the preloaded node's clock first reads one period (the start tick)
        crate::board::arm_frame(topo, crate::board::T_US)?,
        mode(ModeRequest::Run)?,
    ];
    for (slot, f) in start.iter_mut().zip(first) {
        *slot = f;
    }
    Ok((start, first.len()))
}

#[cfg(test)]
mod tests {
    use crate::board::{Preloaded, Schedule, START_FRAMES};
    use firmware::protocol::{LinkIdentReason, LinkIdentState};

    /// The link's bench preset stays on its nominal path for the bench's whole schedule (1100
    /// periods: past the filter's settling, the RLS updating every tick, no fault, no
    /// saturation, every torque within the limit), identifying.
    #[test]
    fn the_link_preset_identifies_on_its_nominal_path_for_the_whole_schedule() {
        let preset = super::link_identify().unwrap();
        // the bench's schedule (benches.rs PRELOAD_FRAMES_1), its first 1100 periods
        let mut schedule = Schedule::<{ START_FRAMES + 2 * 1100 }>::of(&preset);
        assert_eq!(schedule.ticks(), 2200);
        let ticks = 1100;
        let mut p = Preloaded::with(&mut schedule, preset).unwrap();
        for k in 0..ticks {
            let r = p.tick();
            assert!(
                r.received == 1 && r.torque.is_some() && r.tripped.is_none(),
                "tick {k}: {r:?}, fault {:?}, state {:?}, {:?}",
                p.node().fault(),
                p.node().state(),
                p.node().stats()
            );
        }
        let s = p.node().stats();
        assert_eq!((s.steps, s.errors.total(), s.tx_dropped), (1100, 0, 0));
        let firmware::node::AnyRobot::Link(link) = p.node().robot() else {
            panic!("not the link");
        };
        // identifying (the RLS updated, no row refused), the verdict past its condition test
        // (the small motion gives little information in its weakest direction: LowInformation)
        let m = link.ident_message();
        assert_eq!(link.ident().rejected(), 0);
        assert_ne!(m.state, LinkIdentState::Idle, "{m:?}");
        assert_ne!(m.reason, LinkIdentReason::IllConditioned, "{m:?}");
    }
}
