//! The benchmark list. To add one, add a line to [`run_all`]:
//! `b.run("name", input, |x| firmware_call(x));` — `input` is black-boxed before every call and
//! the result after it; build what the call needs (models, controllers, states) before the line.
//! Calls that keep state (controllers, RLS) take `&mut` captures; they must stay on their
//! nominal path for the whole run (e.g. advance the sequence counters), which `expect_ok` checks.
use firmware::control::hybrid::HybridInput;
use firmware::ident::rls::{Rls, RlsConfig};
use firmware::protocol::{CanFrame, Message, Node, TorqueCommand};
use nalgebra::{Vector2, Vector3};

use crate::bench::Bench;
use crate::board::Board;

/// Runs every benchmark once, in table order. Parameters and settings are the documented defaults.
pub fn run_all(b: &mut Bench<'_>) {
    b.run("sin_cos", 0.7_f32, firmware::math::sin_cos);
    b.run("libm sinf+cosf", 0.7_f32, |x| {
        (libm::sinf(x), libm::cosf(x))
    });

    let Ok(mut node) = Board::with_defaults() else {
        return b.missing("Board::with_defaults");
    };
    let Ok(s) = node.sample_sensors() else {
        return b.missing("Board::sample_sensors");
    };
    let arm = node.rrp;
    let rp_arm = *node.hybrid.arm();
    let (q, qd) = (s.rrp_q, s.rrp_qd);
    let Ok((rp_q, rp_qd)) = rp_arm.initial_state(0.4, s.u_d) else {
        return b.missing("RpArm::initial_state");
    };
    let tau = Vector2::new(0.5_f32, -0.2);

    b.run("rrp m+c+g", (q, qd), |(q, qd)| {
        (arm.m(&q), arm.c(&q, &qd), arm.g(&q))
    });
    b.run("rp lambda", (rp_q, rp_qd, tau), |(q, qd, tau)| {
        rp_arm.lambda(&q, &qd, &tau)
    });
    b.run("rp tau_d", (rp_q, rp_qd, s.u_d), |(q, qd, u_d)| {
        rp_arm.tau_d(&q, &qd, u_d)
    });

    let mut hybrid = node.hybrid.clone();
    let mut seq = 0_u32;
    b.run("hybrid step (24)", (rp_q, rp_qd), |(q, qd)| {
        seq = seq.wrapping_add(1);
        let input = HybridInput {
            q,
            qd,
            joint_seq: seq,
            u_d: s.u_d,
            lambda_d: 0.0,
            force: None,
        };
        hybrid.step(&input)
    });
    b.expect_ok("hybrid step (24)", hybrid.fault().is_none());

    let (gravity, self_motion) = (node.gravity, node.self_motion);
    b.run("gravity hold step", (q, qd), |(q, qd)| {
        gravity.step(
            &arm,
            &q,
            &qd,
            &Vector3::new(0.3, -0.7, 0.9),
            &Vector3::zeros(),
        )
    });
    b.run("self-motion (5)", q, |q| self_motion.command(&arm, &q));

    if let Ok(mut rls) = Rls::<3>::new(RlsConfig::default(), Vector3::zeros()) {
        let phi = Vector3::new(0.8_f32, -0.3, 0.5);
        b.run("rls update (3 params)", (phi, 1.2_f32), |(phi, y)| {
            rls.update(&phi, y)
        });
        b.expect_ok("rls update (3 params)", rls.stats().rejected == 0);
    } else {
        b.missing("Rls::new");
    }

    let topo = node.topology;
    let cmd = Message::Torque(TorqueCommand {
        tau: [1.25, -0.5, 3.0],
        seq: 7,
    });
    b.run("torque frame encode", cmd, |m| {
        topo.encode::<CanFrame>(Node::Controller, &m)
    });
    let [frame, _] = s.rp_frames;
    b.run("joint frame decode", frame, |f| topo.decode(&f));

    let mut seq = 0_u32;
    b.run("board tick", s, |mut s| {
        seq = seq.wrapping_add(1);
        s.joint_seq = seq;
        node.tick(&s)
    });
}
