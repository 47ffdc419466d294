//! The benchmark list. To add one, add a line to [`run_all`]:
//! `b.run("name", input, |x| firmware_call(x));` — `input` is black-boxed before every call and
//! the result after it; build what the call needs (models, controllers, states) before the line.
//! Calls that keep state (controllers, RLS, the node) take `&mut` captures; they must stay on
//! their nominal path for the whole run (e.g. advance the sequence counters), which `expect_ok`
//! checks.
//!
//! The rows follow issue 7, item 3: the hybrid step (24) with model-based lambda, M + c + g of
//! the RRP arm, one self-motion step (5), one RLS update (N = 2, the payload link, and N = 3),
//! decoding a tick's input frames and encoding its output frame, the whole node tick.
use firmware::control::gravity::{GravityHold, PdGains};
use firmware::control::hybrid::{HybridConfig, HybridController, HybridInput};
use firmware::control::limits::TorqueLimit;
use firmware::control::self_motion::{SelfMotion, SelfMotionConfig};
use firmware::ident::rls::{Rls, RlsConfig};
use firmware::model::{rp, rrp};
use firmware::node::ManualClock;
use firmware::protocol::{CanFrame, Topology, TorqueCommand};
use nalgebra::{Vector2, Vector3};

use crate::bench::Bench;
use crate::board::{Preloaded, Rig, Schedule, SETPOINT};

/// Frames of the preloaded node's schedule: the start frames and the joint frames of 1100
/// periods (the timed calls and the stack measurement), and as many to send.
const PRELOAD_FRAMES: usize = crate::board::START_FRAMES + 2 * 1100;

/// Runs every benchmark once, in table order. Parameters and settings are the documented defaults.
pub fn run_all(b: &mut Bench<'_>) {
    b.run("sin_cos", 0.7_f32, firmware::math::sin_cos);
    b.run("libm sinf+cosf", 0.7_f32, |x| {
        (libm::sinf(x), libm::cosf(x))
    });

    let Ok(arm) = rrp::RrpArm::new(rrp::RrpParams::default()) else {
        return b.missing("RrpArm::new");
    };
    let Ok(rp_arm) = rp::RpArm::new(rp::RpParams::default()) else {
        return b.missing("RpArm::new");
    };
    let (q, qd) = (
        Vector3::new(0.3_f32, -0.7, 0.9),
        Vector3::new(0.2_f32, 0.1, -0.4),
    );
    let u_d = SETPOINT.u_d;
    let Ok((rp_q, rp_qd)) = rp_arm.initial_state(0.4, u_d) else {
        return b.missing("RpArm::initial_state");
    };
    let tau = Vector2::new(0.5_f32, -0.2);

    b.run("rrp m+c+g (RrpArm::dynamics)", (q, qd), |(q, qd)| {
        arm.dynamics(&q, &qd)
    });
    b.run("rrp m, c, g (three calls)", (q, qd), |(q, qd)| {
        (arm.m(&q), arm.c(&q, &qd), arm.g(&q))
    });
    b.run("rp lambda", (rp_q, rp_qd, tau), |(q, qd, tau)| {
        rp_arm.lambda(&q, &qd, &tau)
    });
    b.run("rp tau_d", (rp_q, rp_qd, u_d), |(q, qd, u_d)| {
        rp_arm.tau_d(&q, &qd, u_d)
    });

    let Ok(mut hybrid) = HybridController::new(rp_arm, HybridConfig::default()) else {
        return b.missing("HybridController::new");
    };
    // The input lives in memory, as the node's does; each call advances its sequence number
    // (the step faults on a repeated one) and the step reads it through an opaque reference.
    let mut input = HybridInput {
        q: rp_q,
        qd: rp_qd,
        joint_seq: 0,
        u_d,
        lambda_d: 0.0,
        force: None,
    };
    b.run("hybrid step (24), model lambda", (), |()| {
        input.joint_seq = input.joint_seq.wrapping_add(1);
        hybrid.step(core::hint::black_box(&input))
    });
    b.expect_ok("hybrid step (24)", hybrid.fault().is_none());

    let gains = PdGains {
        kp: Vector3::new(50.0, 50.0, 200.0),
        kd: Vector3::new(5.0, 5.0, 20.0),
    };
    let gravity = TorqueLimit::new("tau_rrp", Vector3::new(50.0, 50.0, 200.0))
        .and_then(|limit| GravityHold::new(arm.rho_g(), gains, limit));
    let Ok(gravity) = gravity else {
        return b.missing("GravityHold::new");
    };
    b.run("gravity hold step", (q, qd), |(q, qd)| {
        gravity.step(
            &arm,
            &q,
            &qd,
            &Vector3::new(0.3, -0.7, 0.9),
            &Vector3::zeros(),
        )
    });
    let Ok(self_motion) = arm
        .k(&q)
        .and_then(|p0| SelfMotion::new(SelfMotionConfig::default(), p0))
    else {
        return b.missing("SelfMotion::new");
    };
    b.run("self-motion step (5)", q, |q| self_motion.command(&arm, &q));

    if let Ok(mut rls) = Rls::<2>::new(RlsConfig::default(), Vector2::zeros()) {
        let phi = Vector2::new(0.8_f32, -0.3);
        b.run("rls update (N = 2)", (phi, 1.2_f32), |(phi, y)| {
            rls.update(&phi, y)
        });
        b.expect_ok("rls update (N = 2)", rls.stats().rejected == 0);
    } else {
        b.missing("Rls::<2>::new");
    }
    if let Ok(mut rls) = Rls::<3>::new(RlsConfig::default(), Vector3::zeros()) {
        let phi = Vector3::new(0.8_f32, -0.3, 0.5);
        b.run("rls update (N = 3)", (phi, 1.2_f32), |(phi, y)| {
            rls.update(&phi, y)
        });
        b.expect_ok("rls update (N = 3)", rls.stats().rejected == 0);
    } else {
        b.missing("Rls::<3>::new");
    }

    let clock = ManualClock::new(0);
    let mut rig = match Rig::new(&clock) {
        Ok(r) => r,
        Err(_) => return b.missing("board::Rig::new"),
    };
    let topo = Topology::DEFAULT;
    let torque = TorqueCommand {
        tau: [1.25, -0.5, 0.0],
        seq: 7,
    };
    let frames = *rig.frames(3);
    let [frame, _] = frames;
    b.run("joint frame decode", frame, |f| topo.decode_joint_state(&f));
    b.run("torque frame encode", torque, |t| {
        topo.encode_torque::<CanFrame>(&t)
    });
    b.run(
        "tick frames: decode 2 joint + encode torque",
        (frames, torque),
        |([a, b], t)| {
            (
                topo.decode_joint_state(&a),
                topo.decode_joint_state(&b),
                topo.encode_torque::<CanFrame>(&t),
            )
        },
    );

    node_tick(b);
    robot_node_ticks(b);
    link_parts(b);
    // The same with the rig's own work around it: queue the two joint frames, advance the
    // clock, drop the sent frames, check the state (board::Rig::tick).
    b.run(
        "rig tick (frames in, ControllerNode::tick, frames out)",
        (),
        |()| rig.tick().is_ok(),
    );
    let steps_ok = rig.node().stats().steps > b.reps() && rig.node().stats().errors.total() == 0;
    b.expect_ok("rig tick", steps_ok);
}

/// Frames of a three-joint preloaded schedule (the RRP arm): start frames and 1100 periods.
const PRELOAD_FRAMES_3: usize = crate::board::START_FRAMES + 3 * 1100;

/// The node tick of each robot behind the run-time choice (`AnyRobot`, the board image's): the
/// RP arm (against the row above: the cost of the choice), the RRP arm holding (gravity hold
/// (4)) and in the self-motion (5), the payload link identifying (Ex. 2).
fn robot_node_ticks(b: &mut Bench<'_>) {
    use firmware::protocol::RrpMotionCode;
    node_tick_of::<PRELOAD_FRAMES>(b, "node tick, robot choice: RP", crate::robots::any_rp());
    node_tick_of::<PRELOAD_FRAMES_3>(
        b,
        "node tick, robot choice: RRP gravity hold (4)",
        crate::robots::rrp(RrpMotionCode::Hold),
    );
    node_tick_of::<PRELOAD_FRAMES_3>(
        b,
        "node tick, robot choice: RRP self-motion (5)",
        crate::robots::rrp(RrpMotionCode::SelfMotion),
    );
    node_tick_of::<PRELOAD_FRAMES_1>(
        b,
        "node tick, robot choice: link identifying (Ex. 2)",
        crate::robots::link_identify(),
    );
}

/// The payload link's parts of its node tick: the robot's step (identifying, on the bench
/// preset's trajectory), the `LinkIdent` report and its frame (both every
/// `IDENT_DIVIDER` x `telemetry_divider` steps in the tick).
#[inline(never)]
fn link_parts(b: &mut Bench<'_>) {
    use firmware::node::{Robot, RobotInput};
    use firmware::protocol::{LinkCommandCode, Message, Node as BusNode, MAX_JOINTS};
    let Ok(preset) = crate::robots::link_identify() else {
        return b.missing("robots::link_identify");
    };
    let firmware::node::AnyRobot::Link(mut robot) = preset.robot else {
        return b.missing("the link preset's robot");
    };
    let cfg = *robot.config();
    let inputs: [(f32, f32); 16] = core::array::from_fn(|k| {
        #[allow(clippy::cast_precision_loss)]
        let (q, qd, _) = cfg.trajectory(k as f32 * cfg.t_c);
        (q, qd)
    });
    robot.start();
    let mut k = 0_u32;
    b.run("link step, identifying (LinkRobot)", (), |()| {
        let (q, qd) = inputs.get((k % 16) as usize).copied().unwrap_or_default();
        let mut qa = [0.0_f32; MAX_JOINTS];
        let mut qda = [0.0_f32; MAX_JOINTS];
        qa[0] = q;
        qda[0] = qd;
        k += 1;
        robot.step(&RobotInput {
            q: qa,
            qd: qda,
            sample: k,
            setpoint: LinkCommandCode::Identify,
            force: None,
        })
    });
    b.expect_ok(
        "link step, identifying (LinkRobot)",
        robot.ident().rejected() == 0,
    );
    b.run(
        "link report (LinkIdent: estimates, se, verdict)",
        (),
        |()| robot.ident_message(),
    );
    let m = robot.ident_message();
    let topo = preset.topo;
    b.run("LinkIdent frame encode", m, |m| {
        topo.encode::<firmware::protocol::CanFrame>(BusNode::Controller, &Message::LinkIdent(m))
    });
}

/// Frames of a one-joint preloaded schedule (the payload link): start frames and 2 x 1100
/// (the schedule's N sizes both directions: the node sends 1.11 frames per period, the torque,
/// `LinkIdent` every 10th and the heartbeat every 100th, more than its one joint state in; with
/// N = 1100 + 4 its send room ran out after 995 periods, the "left the nominal path" of the
/// withdrawn row).
const PRELOAD_FRAMES_1: usize = crate::board::START_FRAMES + 2 * 1100;

/// One `node tick` row of `preset` on its own schedule (out of line: the schedule lives on this
/// function's stack only).
#[inline(never)]
fn node_tick_of<const N: usize>(
    b: &mut Bench<'_>,
    name: &str,
    preset: Result<crate::board::Preset<firmware::node::AnyRobot>, crate::board::RigError>,
) {
    let Ok(preset) = preset else {
        return b.missing(name);
    };
    let mut schedule = Schedule::<N>::of(&preset);
    match Preloaded::with(&mut schedule, preset) {
        Ok(mut node) => {
            b.run(name, (), |()| node.tick());
            let s = node.node().stats();
            let ok = s.steps > b.reps() && s.errors.total() == 0 && s.tx_dropped == 0;
            b.expect_ok(name, ok);
        }
        Err(_) => b.missing(name),
    }
}

/// The `node tick (ControllerNode::tick)` row, out of line: its schedule (~70 KiB) lives on this
/// function's stack only, so the other rows keep a small frame (short stack offsets).
#[inline(never)]
fn node_tick(b: &mut Bench<'_>) {
    // ControllerNode::tick alone: the bus plays a schedule of the joint frames of every call, one
    // period's pair released per tick as the clock advances one period per reading
    // (board::Preloaded).
    match Schedule::<PRELOAD_FRAMES>::new() {
        Ok(mut schedule) => match Preloaded::new(&mut schedule) {
            Ok(mut node) => {
                b.run("node tick (ControllerNode::tick)", (), |()| node.tick());
                let s = node.node().stats();
                let ok = s.steps > b.reps() && s.errors.total() == 0 && s.tx_dropped == 0;
                b.expect_ok("node tick (ControllerNode::tick)", ok);
            }
            Err(_) => b.missing("board::Preloaded::new"),
        },
        Err(_) => b.missing("board::Schedule::new"),
    }
}
