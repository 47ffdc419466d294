//! Host cost (ns per call) of the functions issue 7 times on the emulated Cortex-M4
//! (`scripts/m4-bench`, instructions per call): the hybrid step (24) with model-based lambda,
//! M + c + g of the RRP arm, one self-motion step (5), one RLS update (N = 2 and 3), decoding a
//! tick's two joint-state frames and encoding its torque frame, and the whole node tick
//! (`firmware::node::ControllerNode` with the RP robot on the in-memory bus). Same inputs as the M4
//! benchmarks (`firmware/m4/src/benches.rs`), so the figures compare with a desktop library
//! such as Pinocchio on the same machine. Run: `cargo bench -p firmware --bench control`.
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use firmware::control::hybrid::{HybridConfig, HybridController, HybridInput};
use firmware::control::self_motion::{SelfMotion, SelfMotionConfig};
use firmware::ident::rls::{Rls, RlsConfig};
use firmware::model::{rp, rrp};
use firmware::node::{ControllerNode, ManualClock, MemBus, NodeConfig, RpRobot};
use firmware::protocol::{
    CanFrame, JointState, Message, ModeCommand, ModeRequest, Node as BusNode, Setpoint, Topology,
    TorqueCommand,
};
use nalgebra::{Vector2, Vector3};

const U_D: f32 = 0.2;

fn models(c: &mut Criterion) {
    let arm = rrp::RrpArm::new(rrp::RrpParams::default()).unwrap();
    let rp_arm = rp::RpArm::new(rp::RpParams::default()).unwrap();
    let (q, qd) = (
        Vector3::new(0.3_f32, -0.7, 0.9),
        Vector3::new(0.2_f32, 0.1, -0.4),
    );
    let (rp_q, rp_qd) = rp_arm.initial_state(0.4, U_D).unwrap();

    c.bench_function("sin_cos", |b| {
        b.iter(|| firmware::math::sin_cos(black_box(0.7)))
    });
    c.bench_function("rrp m+c+g (RrpArm::dynamics)", |b| {
        b.iter(|| arm.dynamics(black_box(&q), black_box(&qd)))
    });
    let mut hybrid = HybridController::new(rp_arm, HybridConfig::default()).unwrap();
    let mut seq = 0_u32;
    c.bench_function("hybrid step (24), model lambda", |b| {
        b.iter(|| {
            seq = seq.wrapping_add(1);
            hybrid.step(black_box(&HybridInput {
                q: rp_q,
                qd: rp_qd,
                joint_seq: seq,
                u_d: U_D,
                lambda_d: 0.0,
                force: None,
            }))
        })
    });
    assert!(hybrid.fault().is_none());
    let sm = SelfMotion::new(SelfMotionConfig::default(), arm.k(&q).unwrap()).unwrap();
    c.bench_function("self-motion step (5)", |b| {
        b.iter(|| sm.command(&arm, black_box(&q)))
    });
    let mut rls2 = Rls::<2>::new(RlsConfig::default(), Vector2::zeros()).unwrap();
    let phi2 = Vector2::new(0.8_f32, -0.3);
    c.bench_function("rls update (N = 2)", |b| {
        b.iter(|| rls2.update(black_box(&phi2), black_box(1.2)))
    });
    let mut rls3 = Rls::<3>::new(RlsConfig::default(), Vector3::zeros()).unwrap();
    let phi3 = Vector3::new(0.8_f32, -0.3, 0.5);
    c.bench_function("rls update (N = 3)", |b| {
        b.iter(|| rls3.update(black_box(&phi3), black_box(1.2)))
    });
    assert_eq!(rls2.stats().rejected + rls3.stats().rejected, 0);
}

/// The two joint-state frames of the RP arm on the guide (q1 = 0.4 rad, qdot = G u_d), for
/// each 4-bit sequence number.
fn joint_frames(topo: &Topology) -> Vec<[CanFrame; 2]> {
    let arm = rp::RpArm::new(rp::RpParams::default()).unwrap();
    let (q, qd) = arm.initial_state(0.4, U_D).unwrap();
    let js = |i: u8, q: f32, qdot: f32, seq: u8| {
        let m = Message::JointState(JointState { q, qdot, seq });
        topo.encode::<CanFrame>(BusNode::Joint(i), &m).unwrap()
    };
    (0..16)
        .map(|s| [js(0, q.x, qd.x, s), js(1, q.y, qd.y, s)])
        .collect()
}

fn frames_and_node(c: &mut Criterion) {
    let topo = Topology::DEFAULT;
    let frames = joint_frames(&topo);
    let cmd = Message::Torque(TorqueCommand {
        tau: [1.25, -0.5, 0.0],
        seq: 7,
    });
    c.bench_function("tick frames: decode 2 joint + encode torque", |b| {
        b.iter(|| {
            let [a, f] = black_box(&frames[3]);
            (
                topo.decode(a),
                topo.decode(f),
                topo.encode::<CanFrame>(BusNode::Controller, black_box(&cmd)),
            )
        })
    });

    let clock = ManualClock::new(0);
    let robot = RpRobot::new(rp::RpParams::default(), HybridConfig::default()).unwrap();
    let mut node = ControllerNode::new(
        MemBus::<8>::new(),
        &clock,
        robot,
        topo,
        // no host timeout: the bench sends no host heartbeat while it runs
        NodeConfig {
            host_timeout_s: 0.0,
            ..NodeConfig::default()
        },
    );
    let host = |m: Message| topo.encode::<CanFrame>(BusNode::Controller, &m).unwrap();
    let sp = Setpoint {
        u_d: U_D,
        lambda_d: 0.0,
    };
    assert!(node.bus_mut().inject(host(Message::Mode(ModeCommand {
        request: ModeRequest::Config,
    }))));
    node.tick();
    let arm = Message::HostHeartbeat(firmware::protocol::HostHeartbeat {
        arm_token: node.arm_token(),
    });
    for m in [
        Message::Setpoint(sp),
        arm,
        Message::Mode(ModeCommand {
            request: ModeRequest::Run,
        }),
    ] {
        assert!(node.bus_mut().inject(host(m)));
    }
    node.tick();
    assert_eq!(node.state(), firmware::protocol::NodeState::Run);
    while node.bus_mut().pop_sent().is_some() {}
    let mut k = 0_usize;
    c.bench_function(
        "node tick (ControllerNode::tick, 2 frames in, torque out)",
        |b| {
            b.iter(|| {
                k = (k + 1) & 15;
                let [a, f] = frames[k];
                node.bus_mut().inject(a);
                node.bus_mut().inject(f);
                clock.advance(1000);
                let r = node.tick();
                while node.bus_mut().pop_sent().is_some() {}
                r
            })
        },
    );
    assert_eq!(node.stats().errors.total(), 0);
    assert_eq!(node.fault(), firmware::protocol::FaultCode::None);
}

criterion_group!(benches, models, frames_and_node);
criterion_main!(benches);
