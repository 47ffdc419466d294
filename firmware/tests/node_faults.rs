//! Node-local defects of issue 14 as typed faults: an implausible force sample (ForceRange),
//! a stale one (ForceStale, not the joint watchdog's code), a fresh seq on every zero-torque
//! frame, Stop/Config dropping the set-point, the watchdog time bound, and joint frames from
//! Config or too old not used.
mod node_support;

use firmware::config::{id_of, Described};
use firmware::control::hybrid::HybridConfig;
use firmware::model::rp::RpParams;
use firmware::node::{
    ControllerNode, ForceInput, ManualClock, MemBus, NodeConfig, RpRobot, MAX_WATCHDOG_MS,
};
use firmware::protocol::{
    FaultCode, ForceReading, ForceStatus, Message, ModeRequest, Node as BusNode, NodeState,
    ParamAck, ParamResult, ParamSet, Topology,
};
use node_support::*;

const T_C: u16 = id_of(HybridConfig::FIELDS, "T_c");

fn set(id: u16, value: f32) -> firmware::protocol::CanFrame {
    host(Message::ParamSet(ParamSet {
        param_id: id,
        value,
    }))
}

/// (tau, seq) of every torque frame in `msgs`.
fn torque_frames(msgs: &[Message]) -> Vec<([f32; 3], u8)> {
    msgs.iter()
        .filter_map(|m| match m {
            Message::Torque(t) => Some((t.tau, t.seq)),
            _ => None,
        })
        .collect()
}

fn acks(msgs: &[Message]) -> Vec<ParamAck> {
    msgs.iter()
        .filter_map(|m| match m {
            Message::ParamAck(a) => Some(*a),
            _ => None,
        })
        .collect()
}

/// A node in Run with the sensor lambda source (or the model's), `steps` samples stepped on.
fn running(n: &mut TestNode<'_>, clock: &ManualClock, sensor: bool, steps: u8) -> u8 {
    inject(n, &[mode(ModeRequest::Config)]);
    n.tick();
    let mut start = vec![];
    if sensor {
        start.push(set(param::LAMBDA_SOURCE, 1.0));
    }
    start.extend([setpoint(0.05, 5.0), arm(n), mode(ModeRequest::Run)]);
    inject(n, &start);
    n.tick();
    assert_eq!(n.state(), NodeState::Run);
    let (q, qd) = on_guide(0.8, 0.05);
    for k in 0..steps {
        inject(n, &sample(q, qd, k, 5.0));
        clock.advance(T_US);
        let r = n.tick();
        assert!(r.torque.is_some() && r.tripped.is_none(), "step {k}");
    }
    sent(n);
    steps
}

fn force_frame(lambda_meas: f32, status: ForceStatus, seq: u8) -> firmware::protocol::CanFrame {
    frame(
        BusNode::ForceSensor,
        Message::Force(ForceReading {
            lambda_meas,
            status,
            seq,
        }),
    )
}

/// The fault is latched and one zero torque goes out with a seq other than the last torque's.
fn assert_tripped(n: &mut TestNode<'_>, fault: FaultCode, last_seq: u8) {
    assert_eq!((n.state(), n.fault()), (NodeState::Fault, fault));
    let t = torque_frames(&sent(n));
    assert_eq!(t.len(), 1, "{t:?}");
    assert_eq!(t[0].0, [0.0; 3]);
    assert_ne!(
        t[0].1, last_seq,
        "the zero torque reuses the last torque's seq"
    );
}

#[test]
fn a_saturated_force_sample_is_a_fault_not_zero_newtons() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    // in Config a saturated sample is not a fault (and not kept)
    inject(
        &mut n,
        &[
            mode(ModeRequest::Config),
            force_frame(0.0, ForceStatus::Saturated, 1),
        ],
    );
    n.tick();
    assert_eq!(n.state(), NodeState::Config);
    let steps = running(&mut n, &clock, true, 5);
    let (q, qd) = on_guide(0.8, 0.05);
    let [j0, j1, _] = sample(q, qd, steps, 5.0);
    inject(
        &mut n,
        &[force_frame(0.0, ForceStatus::Saturated, steps), j0, j1],
    );
    clock.advance(T_US);
    let r = n.tick();
    assert_eq!(r.tripped, Some(FaultCode::ForceRange));
    // the last torque's seq was steps - 1
    assert_tripped(&mut n, FaultCode::ForceRange, steps - 1);
}

/// A local port that hands out one given sample when asked.
#[derive(Default)]
struct OnePort(Option<ForceReading>);

impl ForceInput for OnePort {
    fn poll(&mut self, _now_us: u64) -> Option<ForceReading> {
        self.0.take()
    }
}

#[test]
fn an_out_of_range_or_nan_local_force_sample_is_a_fault() {
    for lambda in [1.0e7_f32, -1.0e7, f32::NAN, f32::INFINITY] {
        let clock = ManualClock::new(0);
        let robot = RpRobot::new(RpParams::default(), HybridConfig::default()).unwrap();
        let mut n = ControllerNode::with_force_input(
            MemBus::<DEPTH>::new(),
            &clock,
            robot,
            OnePort::default(),
            Topology::DEFAULT,
            NodeConfig::default(),
        );
        assert!(n.bus_mut().inject(mode(ModeRequest::Config)));
        n.tick();
        for f in [setpoint(0.0, 5.0), arm(&n), mode(ModeRequest::Run)] {
            assert!(n.bus_mut().inject(f));
        }
        n.tick();
        assert_eq!(n.state(), NodeState::Run);
        n.force_input_mut().0 = Some(ForceReading {
            lambda_meas: lambda,
            status: ForceStatus::Ok,
            seq: 1,
        });
        clock.advance(T_US);
        assert_eq!(n.tick().tripped, Some(FaultCode::ForceRange), "{lambda}");
        assert_eq!(n.fault(), FaultCode::ForceRange);
    }
}

#[test]
fn a_stale_force_sample_has_its_own_code() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let steps = running(&mut n, &clock, true, 3);
    // joint samples keep coming, the force sensor stops: the law's stale check, not the watchdog
    let (q, qd) = on_guide(0.8, 0.05);
    let mut tripped = None;
    let mut periods = 0;
    for k in steps..steps + 10 {
        let [j0, j1, _] = sample(q, qd, k, 5.0);
        inject(&mut n, &[j0, j1]);
        clock.advance(T_US);
        periods += 1;
        if let Some(f) = n.tick().tripped {
            tripped = Some(f);
            break;
        }
    }
    assert_eq!(tripped, Some(FaultCode::ForceStale));
    // max_force_age = 3 periods by default: the 4th sample without a new force sample trips
    assert_eq!(periods, HybridConfig::default().max_force_age + 1);
    assert_eq!(n.stats().watchdog_trips, 0);
}

#[test]
fn every_zero_torque_frame_has_a_fresh_seq() {
    // after a watchdog trip
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let steps = running(&mut n, &clock, false, 4);
    for _ in 0..3 {
        clock.advance(T_US);
        n.tick();
    }
    assert_tripped(&mut n, FaultCode::Watchdog, steps - 1);
    // after a stop
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let steps = running(&mut n, &clock, false, 7);
    inject(&mut n, &[mode(ModeRequest::Stop)]);
    n.tick();
    let t = torque_frames(&sent(&mut n));
    assert_eq!(t.len(), 1);
    assert_eq!(t[0].0, [0.0; 3]);
    assert_ne!(t[0].1, steps - 1);
}

#[test]
fn stop_and_config_drop_the_setpoint_so_a_bare_run_cannot_rearm() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    running(&mut n, &clock, false, 2);
    inject(&mut n, &[mode(ModeRequest::Stop)]);
    n.tick();
    assert_eq!(n.setpoint(), None);
    let refused = n.stats().refused_requests;
    let armed = arm(&n);
    inject(&mut n, &[armed, mode(ModeRequest::Run)]);
    n.tick();
    assert_eq!(
        n.state(),
        NodeState::Stopped,
        "a bare Run re-armed with the old set-point"
    );
    assert_eq!(n.stats().refused_requests, refused + 1);
    // Config drops one given in Stopped as well
    let armed = arm(&n);
    inject(
        &mut n,
        &[
            setpoint(0.0, 1.0),
            mode(ModeRequest::Config),
            armed,
            mode(ModeRequest::Run),
        ],
    );
    n.tick();
    assert_eq!(n.state(), NodeState::Config);
    assert_eq!(n.stats().refused_requests, refused + 2);
    // a fresh one arms
    let armed = arm(&n);
    inject(&mut n, &[setpoint(0.0, 1.0), armed, mode(ModeRequest::Run)]);
    n.tick();
    assert_eq!(n.state(), NodeState::Run);
}

#[test]
fn the_watchdog_time_is_bounded_whatever_t_c_and_n() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    // T_c = 1 ms: N = MAX_WATCHDOG_MS periods is the bound, one more is refused
    let n_max = u32::try_from(MAX_WATCHDOG_MS).unwrap();
    inject(
        &mut n,
        &[
            mode(ModeRequest::Config),
            set(param::WATCHDOG_PERIODS, n_max as f32),
            set(param::WATCHDOG_PERIODS, (n_max + 1) as f32),
        ],
    );
    n.tick();
    let a = acks(&sent(&mut n));
    assert_eq!(
        a.iter().map(|a| a.result).collect::<Vec<_>>(),
        [ParamResult::Ok, ParamResult::OutOfRange]
    );
    assert_eq!(n.config().watchdog_periods, n_max);
    // T_c raised to 2 ms afterwards (N = 1000: 2 s): Run is refused
    let armed = arm(&n);
    inject(
        &mut n,
        &[
            set(T_C, 2.0e-3),
            setpoint(0.0, 1.0),
            armed,
            mode(ModeRequest::Run),
        ],
    );
    n.tick();
    assert_eq!(acks(&sent(&mut n))[0].result, ParamResult::Ok);
    assert_eq!(n.state(), NodeState::Config);
    // and N = 10000 (issue 14: 10000 periods of T_c) is refused outright
    inject(&mut n, &[set(param::WATCHDOG_PERIODS, 10_000.0)]);
    n.tick();
    assert_eq!(acks(&sent(&mut n))[0].result, ParamResult::OutOfRange);
}

#[test]
fn joint_frames_older_than_the_watchdog_time_are_not_used() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let steps = running(&mut n, &clock, false, 2);
    let (q, qd) = on_guide(0.8, 0.05);
    // joint 0's frame, then joint 1's with the same seq two periods later (within the
    // watchdog's 3): used
    let [j0, j1, _] = sample(q, qd, steps, 5.0);
    inject(&mut n, &[j0]);
    assert_eq!(n.tick().torque, None);
    clock.advance(2 * T_US);
    inject(&mut n, &[j1]);
    assert!(n.tick().torque.is_some());
    // joint 1's frame 3.2 periods after joint 0's (beyond the watchdog time): the set is not
    // used, the watchdog trips and only the zero torque goes out
    let [j0, j1, _] = sample(q, qd, steps + 1, 5.0);
    inject(&mut n, &[j0]);
    assert_eq!(n.tick().torque, None);
    clock.advance(3 * T_US + T_US / 5);
    inject(&mut n, &[j1]);
    let r = n.tick();
    assert_eq!(r.tripped, Some(FaultCode::Watchdog));
    assert!(
        r.torque.is_none_or(|t| t.iter().all(|&x| x == 0.0)),
        "a set with a frame older than the watchdog time drove a torque: {:?}",
        r.torque
    );
}
