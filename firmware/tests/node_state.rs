//! Node state machine, parameter access and control path, on the in-memory bus.
mod node_support;

use firmware::control::hybrid::{HybridConfig, HybridController, HybridInput};
use firmware::model::rp::{RpArm, RpParams};
use firmware::node::{ManualClock, Robot};
use firmware::protocol::{
    FaultCode, Gains, LambdaSourceCode, LambdaSourceSelect, Message, ModeRequest, NodeState,
    ParamAck, ParamGet, ParamResult, ParamSet, Topology,
};
use nalgebra::Vector2;
use node_support::*;

fn acks(msgs: &[Message]) -> Vec<ParamAck> {
    msgs.iter()
        .filter_map(|m| match m {
            Message::ParamAck(a) => Some(*a),
            _ => None,
        })
        .collect()
}

fn set(id: u16, value: f32) -> firmware::protocol::CanFrame {
    host(Message::ParamSet(ParamSet {
        param_id: id,
        value,
    }))
}

fn heartbeat_state(msgs: &[Message]) -> Option<(NodeState, FaultCode)> {
    msgs.iter().rev().find_map(|m| match m {
        Message::Heartbeat(h) => Some((h.state, h.fault)),
        _ => None,
    })
}

#[test]
fn boots_in_init_and_configures_only_in_config() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    n.tick();
    let out = sent(&mut n);
    assert_eq!(
        heartbeat_state(&out),
        Some((NodeState::Init, FaultCode::None))
    );

    // Init: parameters refused with WrongState, Run refused
    let armed = arm(&n);
    inject(
        &mut n,
        &[set(param::K_U, 15.0), armed, mode(ModeRequest::Run)],
    );
    n.tick();
    let a = acks(&sent(&mut n));
    assert_eq!(a.len(), 1);
    assert_eq!(
        (a[0].param_id, a[0].result, a[0].value),
        (param::K_U, ParamResult::WrongState, 0.0)
    );
    assert_eq!(n.state(), NodeState::Init);
    assert_eq!(n.stats().refused_requests, 1);
    assert_eq!(n.robot().param(param::K_U), Some(10.0));

    // Config: valid writes are taken, invalid ones refused and the value kept
    inject(
        &mut n,
        &[
            mode(ModeRequest::Config),
            set(param::K_U, 15.0),
            set(param::K_LAMBDA, 2500.0), // k T_c = 2.5 >= 2: the one-step-delay loop diverges
            set(param::M2, -1.0),
            set(0x7777, 1.0),
            set(param::WATCHDOG_PERIODS, 5.0),
            set(param::WATCHDOG_PERIODS, 2.5),
            host(Message::Gains(Gains {
                k_u: 12.0,
                k_lambda: 30.0,
            })),
            host(Message::LambdaSource(LambdaSourceSelect {
                source: LambdaSourceCode::Sensor,
            })),
            host(Message::ParamGet(ParamGet {
                param_id: param::LAMBDA_SOURCE,
            })),
        ],
    );
    n.tick();
    assert_eq!(n.state(), NodeState::Config);
    let a: Vec<(u16, ParamResult, f32)> = acks(&sent(&mut n))
        .iter()
        .map(|a| (a.param_id, a.result, a.value))
        .collect();
    assert_eq!(
        a,
        vec![
            (param::K_U, ParamResult::Ok, 15.0),
            (param::K_LAMBDA, ParamResult::OutOfRange, 0.0),
            (param::M2, ParamResult::OutOfRange, 0.0),
            (0x7777, ParamResult::UnknownParam, 0.0),
            (param::WATCHDOG_PERIODS, ParamResult::Ok, 5.0),
            (param::WATCHDOG_PERIODS, ParamResult::OutOfRange, 0.0),
            (param::K_U, ParamResult::Ok, 12.0),
            (param::K_LAMBDA, ParamResult::Ok, 30.0),
            (param::LAMBDA_SOURCE, ParamResult::Ok, 1.0),
            (param::LAMBDA_SOURCE, ParamResult::Ok, 1.0),
        ]
    );
    assert_eq!(n.robot().param(param::K_LAMBDA), Some(30.0));
    assert_eq!(n.robot().param(param::M2), Some(2.0));
    assert_eq!(n.config().watchdog_periods, 5);

    // Gains are all or none: one bad gain leaves both unchanged
    inject(
        &mut n,
        &[host(Message::Gains(Gains {
            k_u: 1.0,
            k_lambda: 5000.0,
        }))],
    );
    n.tick();
    let a = acks(&sent(&mut n));
    assert!(
        a.iter().all(|a| a.result == ParamResult::OutOfRange),
        "{a:?}"
    );
    assert_eq!(n.robot().param(param::K_U), Some(12.0));

    // Run needs a set-point; in Run parameters are refused
    let armed = arm(&n);
    inject(&mut n, &[armed, mode(ModeRequest::Run)]);
    n.tick();
    assert_eq!(n.state(), NodeState::Config);
    let armed = arm(&n);
    inject(
        &mut n,
        &[
            setpoint(0.2, 10.0),
            armed,
            mode(ModeRequest::Run),
            set(param::K_U, 20.0),
        ],
    );
    n.tick();
    assert_eq!(n.state(), NodeState::Run);
    let a = acks(&sent(&mut n));
    assert_eq!(a[0].result, ParamResult::WrongState);
    assert_eq!(n.robot().param(param::K_U), Some(12.0));
    assert_eq!(n.stats().errors.total(), 0);
}

#[test]
fn torque_only_in_run_and_equal_to_the_controller_fed_directly() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    // a reference controller fed the values the node receives (the frames' quantised values)
    let mut reference = HybridController::new(
        RpArm::new(RpParams::default()).unwrap(),
        HybridConfig::default(),
    )
    .unwrap();
    let topo = Topology::DEFAULT;
    let decoded = |frames: &[firmware::protocol::CanFrame; 3]| {
        let mut q = [0.0; 2];
        let mut qd = [0.0; 2];
        for (i, f) in frames.iter().take(2).enumerate() {
            match topo.decode(f).unwrap().1 {
                Message::JointState(js) => {
                    q[i] = js.q;
                    qd[i] = js.qdot;
                }
                m => panic!("{m:?}"),
            }
        }
        (Vector2::new(q[0], q[1]), Vector2::new(qd[0], qd[1]))
    };

    let sample_at = |k: u32| {
        let (q, qd) = on_guide(0.7 + 0.001 * k as f32, 0.05);
        sample(q, qd, (k & 15) as u8, 3.0)
    };
    // Config: samples arrive, no torque
    inject(&mut n, &[mode(ModeRequest::Config), setpoint(0.2, 10.0)]);
    for k in 0..5 {
        inject(&mut n, &sample_at(k));
        clock.advance(T_US);
        n.tick();
    }
    assert!(torques(&sent(&mut n)).is_empty(), "torque outside Run");
    let armed = arm(&n);
    inject(&mut n, &[armed, mode(ModeRequest::Run)]);
    n.tick();
    // the sample received in Config (k = 4) is not used: the first one is received in Run
    assert!(
        torques(&sent(&mut n)).is_empty(),
        "a Config sample drove a torque"
    );
    let (q, qd) = decoded(&sample_at(5));
    let l0 = reference.arm().lambda(&q, &qd, &Vector2::zeros()).unwrap();
    reference.set_initial_lambda(l0).unwrap();
    let mut sample_no = 1u32;
    let mut check = |tau: [f32; 3], q, qd, reference: &mut HybridController| {
        let r = reference.step(&HybridInput {
            q,
            qd,
            joint_seq: sample_no,
            u_d: 0.2,
            lambda_d: 10.0,
            force: None,
        });
        sample_no += 1;
        for i in 0..2 {
            // wire quantum 1 mN m: within half of it
            assert!(
                (tau[i] - r.tau[i]).abs() <= 0.5e-3 + 1e-6,
                "{tau:?} vs {:?}",
                r.tau
            );
        }
        assert_eq!(tau[2], 0.0);
    };
    for k in 5..40 {
        let s = sample_at(k);
        inject(&mut n, &s);
        clock.advance(T_US);
        n.tick();
        let t = torques(&sent(&mut n));
        assert_eq!(t.len(), 1, "one torque frame per sample");
        let (q, qd) = decoded(&s);
        check(t[0], q, qd, &mut reference);
    }
    // ticks without samples: no torque (and, within the watchdog time, no fault)
    clock.advance(T_US);
    n.tick();
    assert!(torques(&sent(&mut n)).is_empty());
    // Stop: one zero torque, then nothing
    inject(&mut n, &[mode(ModeRequest::Stop)]);
    n.tick();
    assert_eq!(torques(&sent(&mut n)), vec![[0.0; 3]]);
    assert_eq!(n.state(), NodeState::Stopped);
    for k in 40..45 {
        inject(&mut n, &sample_at(k));
        clock.advance(T_US);
        n.tick();
    }
    assert!(torques(&sent(&mut n)).is_empty());
    assert_eq!(n.stats().errors.total(), 0);
    // one step per sample received in Run
    assert_eq!(n.stats().steps, 35);
}

#[test]
fn clear_fault_only_from_fault_and_stop_keeps_the_fault() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    let armed = arm(&n);
    inject(&mut n, &[setpoint(0.0, 0.0), armed, mode(ModeRequest::Run)]);
    n.tick();
    assert_eq!(n.state(), NodeState::Run);
    // a sample off the model's domain (q2 ~ 0: (A; D) singular) faults the law
    inject(&mut n, &sample([0.3, 0.0], [0.0, 0.0], 1, 0.0));
    let r = n.tick();
    assert_eq!(r.tripped, Some(FaultCode::Model));
    assert_eq!(n.state(), NodeState::Fault);
    assert_eq!(torques(&sent(&mut n)), vec![[0.0; 3]]);
    let armed = arm(&n);
    inject(
        &mut n,
        &[
            mode(ModeRequest::Stop),
            armed,
            mode(ModeRequest::Run),
            mode(ModeRequest::Config),
        ],
    );
    n.tick();
    assert_eq!((n.state(), n.fault()), (NodeState::Fault, FaultCode::Model));
    assert_eq!(n.stats().refused_requests, 3);
    inject(&mut n, &[mode(ModeRequest::ClearFault)]);
    n.tick();
    assert_eq!(
        (n.state(), n.fault()),
        (NodeState::Stopped, FaultCode::None)
    );
}
