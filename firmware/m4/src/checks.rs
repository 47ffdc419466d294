//! The on-target checks: one function each, listed in [`ALL`]. To add one, write
//! `fn name(ctx: &mut Ctx<'_>) -> Outcome` comparing firmware results with references through
//! `ctx`, and add `name` to [`ALL`].
use firmware::control::hybrid::{HybridConfig, HybridController, HybridInput, Law};
use firmware::model::{rp, rrp};
use firmware::protocol::embedded_can::{Frame, StandardId};
use firmware::protocol::{CanFrame, JointState, Message, Node, Topology, TorqueCommand};
use nalgebra::{Vector2, Vector3};

use crate::check::{Check, Ctx, Outcome, Tol};
use crate::link_parity::link_parity;
use crate::parity::hybrid_parity;
use crate::parity::rrp::rrp_parity;
use crate::reference;

/// Every check, in the order the test image runs them.
pub const ALL: &[Check] = crate::checks![
    sin_cos,
    rrp_m_c_g,
    rp_lambda,
    rp_tau_d,
    hybrid_feedforward,
    protocol_round_trip,
    protocol_fast_path,
    hybrid_parity,
    link_parity,
    rrp_parity,
];

/// Tolerance of the f32 models against the f64 references: 1e-5 of the largest entry of each
/// compared vector or matrix (f32 rounding through a few dozen operations stays below 1e-6; a wrong
/// term is off by far more).
const MODEL_TOL: Tol = Tol::rel(1e-5);

/// `firmware::math::sin_cos` against f64 `sin`/`cos`: within 3e-7 absolute (a few ulp of values
/// of magnitude up to 1) over +-4 pi.
fn sin_cos(ctx: &mut Ctx<'_>) -> Outcome {
    let tol = Tol {
        abs: 3e-7,
        rel: 0.0,
    };
    for (case, &(x, s, c)) in reference::SIN_COS.iter().enumerate() {
        let (gs, gc) = firmware::math::sin_cos(x);
        ctx.close(case, "sin", &[gs], &[s], tol)?;
        ctx.close(case, "cos", &[gc], &[c], tol)?;
    }
    Ok(())
}

fn rrp_arm(p: &[f32; 11]) -> rrp::RrpParams {
    let [l, m1, m2, m3, dc1, dc2, dc3, ic1, ic2, ic3, g0] = *p;
    rrp::RrpParams {
        l,
        m1,
        m2,
        m3,
        dc1,
        dc2,
        dc3,
        ic1,
        ic2,
        ic3,
        g0,
    }
}

fn rp_arm(p: &[f32; 5]) -> rp::RpParams {
    let [i1, i2, m2, d, l] = *p;
    rp::RpParams { i1, i2, m2, d, l }
}

/// RRP arm (Ex. 1): `m` (a), `c` (Christoffel) and `g` (3) against Pinocchio (CRBA, RNEA).
fn rrp_m_c_g(ctx: &mut Ctx<'_>) -> Outcome {
    for (case, r) in reference::RRP.iter().enumerate() {
        let arm = ctx.ok(case, "RrpArm::new", rrp::RrpArm::new(rrp_arm(&r.params)))?;
        let (q, qd) = (Vector3::from(r.q), Vector3::from(r.qd));
        let m = ctx.ok(case, "m", arm.m(&q))?.transpose();
        ctx.close(case, "M (row-major)", m.as_slice(), &r.m, MODEL_TOL)?;
        let c = ctx.ok(case, "c", arm.c(&q, &qd))?;
        ctx.close(case, "c", c.as_slice(), &r.c, MODEL_TOL)?;
        let g = ctx.ok(case, "g", arm.g(&q))?;
        ctx.close(case, "g", g.as_slice(), &r.g, MODEL_TOL)?;
    }
    Ok(())
}

/// RP arm (Ex. 3): `lambda` (18) against Pinocchio's KKT solution. The scale of the tolerance is
/// that of the torques involved (lambda itself may be near zero).
fn rp_lambda(ctx: &mut Ctx<'_>) -> Outcome {
    for (case, r) in reference::RP.iter().enumerate() {
        let arm = ctx.ok(case, "RpArm::new", rp::RpArm::new(rp_arm(&r.params)))?;
        let (q, qd, tau) = (
            Vector2::from(r.q),
            Vector2::from(r.qd),
            Vector2::from(r.tau),
        );
        let lambda = ctx.ok(case, "lambda", arm.lambda(&q, &qd, &tau))?;
        let scale = f64::from(tau.amax()).max(r.lambda.abs()).max(1.0);
        let tol = Tol {
            abs: MODEL_TOL.abs * scale,
            rel: 0.0,
        };
        ctx.close(case, "lambda", &[lambda], &[r.lambda], tol)?;
    }
    Ok(())
}

/// RP arm (Ex. 3): `tau_d` (19) against the lambda = 0, du/dt = 0 KKT torque built from
/// Pinocchio's M, c, A, Adot qdot (see build.rs), at u_d = D(q) qdot.
fn rp_tau_d(ctx: &mut Ctx<'_>) -> Outcome {
    for (case, r) in reference::RP.iter().enumerate() {
        let arm = ctx.ok(case, "RpArm::new", rp::RpArm::new(rp_arm(&r.params)))?;
        let (q, qd) = (Vector2::from(r.q), Vector2::from(r.qd));
        let tau_d = ctx.ok(case, "tau_d", arm.tau_d(&q, &qd, r.u_d))?;
        ctx.close(case, "tau_d", tau_d.as_slice(), &r.tau_d, MODEL_TOL)?;
    }
    Ok(())
}

/// The hybrid controller's feedforward law at lambda_d = 0 is the nominal torque (19): its first
/// step on every reference state must give the KKT torque of `rp_tau_d` (limits set out of reach).
fn hybrid_feedforward(ctx: &mut Ctx<'_>) -> Outcome {
    let cfg = HybridConfig {
        law: Law::Feedforward,
        tau_max_1: 8000.0,
        tau_max_2: 8000.0,
        ..HybridConfig::default()
    };
    for (case, r) in reference::RP.iter().enumerate() {
        let arm = ctx.ok(case, "RpArm::new", rp::RpArm::new(rp_arm(&r.params)))?;
        let mut ctrl = ctx.ok(
            case,
            "HybridController::new",
            HybridController::new(arm, cfg),
        )?;
        let out = ctrl.step(&HybridInput {
            q: Vector2::from(r.q),
            qd: Vector2::from(r.qd),
            joint_seq: 1,
            u_d: r.u_d,
            lambda_d: 0.0,
            force: None,
        });
        ctx.ensure(case, "no fault", out.fault.is_none())?;
        ctx.ensure(case, "not saturated", out.saturated == [false; 2])?;
        ctx.close(case, "tau", out.tau.as_slice(), &r.tau_d, MODEL_TOL)?;
    }
    Ok(())
}

/// CAN frames round-trip through the message set: a joint state and a torque command encoded and
/// decoded come back from the same node with every field within half its quantum (1e-6 rad,
/// 1e-4 rad/s, 1 mN m) plus f32 rounding, and the sequence counters exactly.
fn protocol_round_trip(ctx: &mut Ctx<'_>) -> Outcome {
    let topo = Topology::DEFAULT;
    let states = [
        (0.123_456_7_f32, -1.234_5_f32, 3_u8),
        (-3.1, 40.0, 15),
        (8.0, -52.0, 0),
        (-100.0, 700.0, 7),
    ];
    for (case, &(q, qdot, seq)) in states.iter().enumerate() {
        let msg = Message::JointState(JointState { q, qdot, seq });
        let frame = ctx.ok(
            case,
            "encode",
            topo.encode::<CanFrame>(Node::Joint(1), &msg),
        )?;
        let back = ctx.ok(case, "decode", topo.decode(&frame))?;
        let (Node::Joint(1), Message::JointState(s)) = back else {
            return ctx.ensure(case, "decoded as JointState of joint 1", false);
        };
        let quantum = |half: f64, v: f32| Tol {
            abs: half + 2.0 * f64::from(f32::EPSILON) * f64::from(v.abs()),
            rel: 0.0,
        };
        ctx.close(case, "q", &[s.q], &[f64::from(q)], quantum(0.5e-6, q))?;
        ctx.close(
            case,
            "qdot",
            &[s.qdot],
            &[f64::from(qdot)],
            quantum(0.5e-4, qdot),
        )?;
        ctx.ensure(case, "seq", s.seq == seq)?;
    }
    let tau = [1.2345_f32, -420.0, 1000.0004];
    let msg = Message::Torque(TorqueCommand { tau, seq: 9 });
    let frame = ctx.ok(3, "encode", topo.encode::<CanFrame>(Node::Controller, &msg))?;
    let back = ctx.ok(3, "decode", topo.decode(&frame))?;
    let (Node::Controller, Message::Torque(t)) = back else {
        return ctx.ensure(3, "decoded as the controller's TorqueCommand", false);
    };
    for (i, (&got, &sent)) in t.tau.iter().zip(&tau).enumerate() {
        let tol = Tol {
            abs: 0.5e-3 + 2.0 * f64::from(f32::EPSILON) * f64::from(sent.abs()),
            rel: 0.0,
        };
        ctx.close(3 + i, "tau", &[got], &[f64::from(sent)], tol)?;
    }
    ctx.ensure(3, "seq", t.seq == 9)
}

/// The per-tick hot paths on the target FPU: `Topology::decode_joint_state` answers exactly
/// where `Topology::decode` gives a joint state, bit for bit (joint and other node ids, other
/// commands, DLCs 6..=8, the refused and extreme codes of q and qdot), and
/// `Topology::encode_torque` gives the frame or error of `Topology::encode` (range ends, exact
/// halves of the 1 mN m quantum, NaN, infinities), its raw torques being `libm::roundf` of
/// `tau / 0.001` (halves away from zero).
fn protocol_fast_path(ctx: &mut Ctx<'_>) -> Outcome {
    let topo = Topology::DEFAULT;
    // q (bits 0..28), qdot (28..52), seq (52..56) as 56-bit words.
    let payloads: [u64; 8] = [
        0,
        0x800_0000,                   // q = -2^27: refused
        0x800_0001,                   // q = -2^27 + 1
        0x7FF_FFFF | 0x7F_FFFF << 28, // q, qdot at their maxima
        0x80_0000 << 28,              // qdot = -2^23: refused
        0x80_0001 << 28 | 0xF << 52,  // qdot = -2^23 + 1, seq 15
        0x12_3456_789A_BCDE,
        0xFF_FFFF_FFFF_FFFF, // q = qdot = -1, seq 15
    ];
    let mut case = 0;
    for node in [8_u16, 9, 10, 1, 16, 63] {
        for cmd in [0x10_u16, 0x11] {
            let Some(id) = StandardId::new(node << 5 | cmd) else {
                return ctx.ensure(case, "standard id", false);
            };
            for &p in &payloads {
                let bytes = p.to_le_bytes();
                for dlc in 6..=8 {
                    let Some(frame) = bytes.get(..dlc).and_then(|d| CanFrame::new(id, d)) else {
                        return ctx.ensure(case, "frame", false);
                    };
                    let generic = match topo.decode(&frame) {
                        Ok((Node::Joint(i), Message::JointState(s))) => Some((i, s)),
                        _ => None,
                    };
                    let bits = |x: Option<(u8, JointState)>| {
                        x.map(|(i, s)| (i, s.q.to_bits(), s.qdot.to_bits(), s.seq))
                    };
                    let fast = topo.decode_joint_state(&frame);
                    ctx.ensure(case, "fast decode == decode", bits(fast) == bits(generic))?;
                    case += 1;
                }
            }
        }
    }
    let taus = [
        0.0_f32,
        -0.0,
        1.2345,
        12.3455,
        0.0005,
        -0.0005,
        0.0015,
        -0.0025,
        8388.607,
        -8388.607,
        8388.608,
        420.0005,
        1e-8,
        f32::NAN,
        f32::INFINITY,
    ];
    for (k, &t) in taus.iter().enumerate() {
        let cmd = TorqueCommand {
            tau: [t, -t, 0.5 * t],
            seq: (k * 37 % 16) as u8,
        };
        let fast = topo.encode_torque::<CanFrame>(&cmd);
        let generic = topo.encode::<CanFrame>(Node::Controller, &Message::Torque(cmd));
        ctx.ensure(case, "fast encode == encode", fast == generic)?;
        if let Ok(frame) = fast {
            let d = frame.data();
            for (i, &tau) in cmd.tau.iter().enumerate() {
                // 24-bit little-endian fields at bytes 4i + 1..4i + 4, sign-extended
                let raw = match (d.get(4 * i + 1), d.get(4 * i + 2), d.get(4 * i + 3)) {
                    (Some(&a), Some(&b), Some(&c)) => i32::from_le_bytes([0, a, b, c]) >> 8,
                    _ => return ctx.ensure(case, "12 data bytes", false),
                };
                let expected = libm::roundf(tau / 0.001) as i32;
                ctx.ensure(case, "raw torque == roundf(tau / 0.001)", raw == expected)?;
            }
        }
        case += 1;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::string::String;

    #[test]
    fn all_checks_pass_on_the_host() {
        let mut out = String::new();
        let r = crate::check::run_all(&mut out, super::ALL);
        assert!(r.is_ok(), "{out}");
    }
}
