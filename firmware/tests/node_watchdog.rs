//! Watchdog: the joint states stop mid-run -> zero torque within 3 periods, the fault in the
//! heartbeat, set-points ignored until the fault is cleared (and a new one given).
mod node_support;

use firmware::node::ManualClock;
use firmware::protocol::{FaultCode, Message, ModeRequest, NodeState};
use node_support::*;

fn last_heartbeat(msgs: &[Message]) -> Option<(NodeState, FaultCode)> {
    msgs.iter().rev().find_map(|m| match m {
        Message::Heartbeat(h) => Some((h.state, h.fault)),
        _ => None,
    })
}

#[test]
fn states_stop_mid_run_then_zero_torque_fault_and_setpoints_ignored() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let (q, qd) = on_guide(0.8, 0.0);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    let armed = arm(&n);
    inject(&mut n, &[setpoint(0.0, 5.0), armed, mode(ModeRequest::Run)]);
    n.tick();
    let mut k = 0u8;
    let mut last = [0.0; 3];
    for _ in 0..50 {
        inject(&mut n, &sample(q, qd, k, 5.0));
        k = k.wrapping_add(1);
        clock.advance(T_US);
        let r = n.tick();
        last = r
            .torque
            .expect("a torque every period while samples arrive");
    }
    // (the first torque is 0: z(0) continues lambda(0^-) = 0; then the integral pushes)
    assert!(last.iter().any(|&x| x != 0.0), "{last:?}");
    sent(&mut n);
    // the plant's state frames stop; the tick goes on at the control rate
    let mut zero_at = None;
    for period in 1..=10u32 {
        clock.advance(T_US);
        let r = n.tick();
        if let Some(t) = r.torque {
            assert_eq!(t, [0.0; 3], "only zero torque after the states stop");
            zero_at.get_or_insert(period);
        }
    }
    let zero_at = zero_at.expect("no zero torque was sent");
    assert!(zero_at <= 3, "zero torque after {zero_at} periods");
    assert_eq!(
        (n.state(), n.fault()),
        (NodeState::Fault, FaultCode::Watchdog)
    );
    assert_eq!(n.stats().watchdog_trips, 1);
    let out = sent(&mut n);
    assert_eq!(
        torques(&out),
        vec![[0.0; 3]],
        "exactly one zero-torque frame"
    );
    // the heartbeat reports it
    clock.advance(100 * T_US);
    n.tick();
    assert_eq!(
        last_heartbeat(&sent(&mut n)),
        Some((NodeState::Fault, FaultCode::Watchdog))
    );

    // the states come back and a torque-producing set-point arrives: ignored while faulted
    let armed = arm(&n);
    inject(
        &mut n,
        &[setpoint(0.1, 20.0), armed, mode(ModeRequest::Run)],
    );
    for _ in 0..5 {
        inject(&mut n, &sample(q, qd, k, 5.0));
        k = k.wrapping_add(1);
        clock.advance(T_US);
        n.tick();
    }
    assert!(torques(&sent(&mut n)).is_empty());
    assert_eq!(n.state(), NodeState::Fault);
    assert_eq!(n.stats().ignored, 1);
    assert_eq!(n.setpoint(), None);

    // cleared: Stopped; Run still needs a fresh set-point (the old one was dropped)
    let armed = arm(&n);
    inject(
        &mut n,
        &[mode(ModeRequest::ClearFault), armed, mode(ModeRequest::Run)],
    );
    n.tick();
    assert_eq!(n.state(), NodeState::Stopped);
    let armed = arm(&n);
    inject(&mut n, &[setpoint(0.0, 5.0), armed, mode(ModeRequest::Run)]);
    inject(&mut n, &sample(q, qd, k, 5.0));
    clock.advance(T_US);
    let r = n.tick();
    assert_eq!(n.state(), NodeState::Run);
    assert!(
        r.torque.is_some(),
        "torque again after clear, set-point and Run"
    );
}

#[test]
fn watchdog_counts_configured_periods_and_only_in_run() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    // no states at all in Config for a long time: no fault
    inject(&mut n, &[mode(ModeRequest::Config)]);
    for _ in 0..100 {
        clock.advance(T_US);
        n.tick();
    }
    assert_eq!(n.state(), NodeState::Config);
    let armed = arm(&n);
    inject(
        &mut n,
        &[
            host(Message::ParamSet(firmware::protocol::ParamSet {
                param_id: param::WATCHDOG_PERIODS,
                value: 10.0,
            })),
            setpoint(0.0, 0.0),
            armed,
            mode(ModeRequest::Run),
        ],
    );
    n.tick();
    // entering Run starts the count: no sample for 9 periods is fine, the 10th trips
    for p in 1..=9 {
        clock.advance(T_US);
        assert_eq!(n.tick().tripped, None, "period {p}");
    }
    clock.advance(T_US);
    assert_eq!(n.tick().tripped, Some(FaultCode::Watchdog));
}
