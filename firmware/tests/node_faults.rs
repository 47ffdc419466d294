//! Node-local defects of issue 14 as typed faults: an implausible force sample (ForceRange),
//! a stale one (ForceStale, not the joint watchdog's code), a frozen one (ForceFrozen), a
//! joint jump, the constraint residual |h(q)|, one torque limit and sustained saturation, the
//! arm token, the set-point slew, the host timeout (zero or damped), a second controller,
//! bus-off and receive errors, position and velocity limits with hysteresis; a fresh seq on
//! every zero-torque frame, Stop/Config dropping the set-point, the watchdog time bound, and
//! joint frames from Config or too old not used (docs/safety.md ties each fault to its test).
mod node_support;

use embedded_can::nb::Can;
use embedded_can::ErrorKind;
use firmware::config::{id_of, Described};
use firmware::control::hybrid::HybridConfig;
use firmware::model::rp::{RpArm, RpParams};
use firmware::node::{
    ControllerNode, ForceInput, ManualClock, MemBus, NodeConfig, RpRobot, MAX_WATCHDOG_MS,
};
use firmware::protocol::{
    CanFrame, FaultCode, ForceReading, ForceStatus, Heartbeat, LinkIdent, LinkIdentReason,
    LinkIdentState, Message, ModeRequest, Node as BusNode, NodeState, ParamAck, ParamGet,
    ParamResult, ParamSet, RrpMotionCode, RrpProgress, Topology,
};
use nalgebra::Vector2;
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

// ---- issue 14, the remaining points: plausibility, one torque limit, arming, bus, limits ----

/// Wire id of a node row by name.
fn node_id(name: &str) -> u16 {
    id_of(NodeConfig::FIELDS, name)
}

/// The heartbeats in `msgs`.
fn heartbeats(msgs: &[Message]) -> Vec<Heartbeat> {
    msgs.iter()
        .filter_map(|m| match m {
            Message::Heartbeat(h) => Some(*h),
            _ => None,
        })
        .collect()
}

/// Config, the `rows` written, the set-point, the token echoed, Run: the node in Run.
fn run_with(n: &mut TestNode<'_>, rows: &[(u16, f32)], sp: (f32, f32)) {
    inject(n, &[mode(ModeRequest::Config)]);
    n.tick();
    let mut frames: Vec<_> = rows.iter().map(|&(id, v)| set(id, v)).collect();
    frames.extend([setpoint(sp.0, sp.1), arm(n), mode(ModeRequest::Run)]);
    inject(n, &frames);
    n.tick();
    assert!(
        acks(&sent(n)).iter().all(|a| a.result == ParamResult::Ok),
        "a row was refused"
    );
    assert_eq!(n.state(), NodeState::Run);
}

/// One sample set (q, qdot, seq k, lambda) in, one period on, the report.
fn step(
    n: &mut TestNode<'_>,
    clock: &ManualClock,
    q: [f32; 2],
    qd: [f32; 2],
    k: u8,
    lambda: f32,
) -> firmware::node::TickReport {
    inject(n, &sample(q, qd, k, lambda));
    clock.advance(T_US);
    n.tick()
}

#[test]
fn a_frozen_force_value_is_a_fault_after_its_bound() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let frozen = 5;
    run_with(
        &mut n,
        &[
            (param::LAMBDA_SOURCE, 1.0),
            (node_id("force_frozen_samples"), frozen as f32),
        ],
        (0.05, 5.0),
    );
    let (q, qd) = on_guide(0.8, 0.05);
    // a live sensor: the value changes every sample, no trip for many samples
    for k in 0..40u8 {
        let r = step(&mut n, &clock, q, qd, k, 5.0 + 0.001 * f32::from(k));
        assert!(r.tripped.is_none(), "a changing value tripped at {k}");
    }
    sent(&mut n);
    // frozen: the same value with the seq advancing; the (frozen + 1)-th equal sample trips
    let mut tripped_at = None;
    for k in 40..60u8 {
        let r = step(&mut n, &clock, q, qd, k, 7.5);
        if let Some(f) = r.tripped {
            tripped_at = Some((k - 40 + 1, f));
            break;
        }
        sent(&mut n);
    }
    assert_eq!(tripped_at, Some((frozen + 1, FaultCode::ForceFrozen)));
    // the last torque answered the sample before
    assert_tripped(&mut n, FaultCode::ForceFrozen, (40 + frozen - 1) & 15);
}

#[test]
fn a_joint_jump_is_a_fault_at_once() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    run_with(&mut n, &[], (0.05, 5.0));
    let (q, qd) = on_guide(0.8, 0.05);
    for k in 0..3u8 {
        assert!(step(&mut n, &clock, q, qd, k, 5.0).tripped.is_none());
    }
    sent(&mut n);
    // 0.2 rad along the guide in one period (still on the guide: only the jump is wrong)
    let (q2, qd2) = on_guide(1.0, 0.05);
    let r = step(&mut n, &clock, q2, qd2, 3, 5.0);
    assert_eq!(r.tripped, Some(FaultCode::JointJump));
    assert_tripped(&mut n, FaultCode::JointJump, 2);
    // a jump within the bound per period, over a gap of 3 lost samples, is not one
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    run_with(&mut n, &[], (0.05, 5.0));
    assert!(step(&mut n, &clock, q, qd, 0, 5.0).tripped.is_none());
    let (q3, qd3) = on_guide(0.8 + 0.35, 0.05);
    let r = step(&mut n, &clock, q3, qd3, 4, 5.0);
    assert_eq!(r.tripped, None, "4 periods allow 0.4 rad");
    assert!(r.torque.is_some());
}

#[test]
fn a_joint_off_the_guide_is_a_constraint_residual_fault() {
    // the spoof: q2 = 3 m, 3.2 m off the guide; first caught as a jump ...
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    run_with(&mut n, &[], (0.05, 5.0));
    let (q, qd) = on_guide(0.8, 0.05);
    assert!(step(&mut n, &clock, q, qd, 0, 5.0).tripped.is_none());
    let r = step(&mut n, &clock, [q[0], 3.0], qd, 1, 5.0);
    assert_eq!(r.tripped, Some(FaultCode::JointJump));
    // ... and with the jump check off, by |h(q)| > h_max (a drift of 6 cm over 60 periods)
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    run_with(&mut n, &[(node_id("joint_jump_max"), 0.0)], (0.05, 5.0));
    let h_max = HybridConfig::default().h_max;
    let mut tripped = None;
    for k in 0..80u8 {
        let off = 0.001 * f32::from(k);
        let r = step(&mut n, &clock, [q[0], q[1] + off], qd, k, 5.0);
        if let Some(f) = r.tripped {
            tripped = Some((k, f));
            break;
        }
        sent(&mut n);
    }
    // h = (q2 + off) sigma - L = off sigma: the first sample with off sigma > h_max trips
    let sigma = q[0].sin() + q[0].cos();
    let first = (0..80u8)
        .find(|&k| 0.001 * f32::from(k) * sigma > h_max)
        .unwrap();
    assert_eq!(tripped, Some((first, FaultCode::ConstraintResidual)));
    assert_tripped(&mut n, FaultCode::ConstraintResidual, (first - 1) & 15);
}

/// The RP arm on the guide as a plant (the firmware's model, seed (17)/(18)): state q1 and u,
/// q2 = L / sigma, qdot = G u; explicit Euler at T_c.
struct GuidePlant {
    arm: RpArm,
    q1: f32,
    u: f32,
}

impl GuidePlant {
    fn state(&self) -> ([f32; 2], [f32; 2]) {
        on_guide(self.q1, self.u)
    }
    /// Applies `tau` for one period; returns lambda under it (18).
    fn advance(&mut self, tau: [f32; 3]) -> f32 {
        let (q, qd) = self.state();
        let (q, qd) = (Vector2::new(q[0], q[1]), Vector2::new(qd[0], qd[1]));
        let tau = Vector2::new(tau[0], tau[1]);
        let lambda = self.arm.lambda(&q, &qd, &tau).unwrap();
        let udot = self.arm.udot(&q, &qd, &tau).unwrap();
        self.q1 += qd.x * 1e-3;
        self.u += udot * 1e-3;
        lambda
    }
}

#[test]
fn one_torque_limit_the_reported_lambda_is_the_plants_and_long_saturation_faults() {
    // the case: lambda_d = 40 N beyond what a 32.767 N m / N actuator can press
    let limit = 32.767;
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let tau1 = id_of(HybridConfig::FIELDS, "tau_max_1");
    let tau2 = id_of(HybridConfig::FIELDS, "tau_max_2");
    run_with(&mut n, &[(tau1, limit), (tau2, limit)], (0.0, 40.0));
    let mut plant = GuidePlant {
        arm: RpArm::new(RpParams::default()).unwrap(),
        q1: 0.8,
        u: 0.0,
    };
    let (mut worst, mut compared, mut saturated_run, mut warned) = (0.0f32, 0, 0u32, false);
    let mut lambda_prev: Option<f32> = None;
    let mut trip = None;
    for k in 0..1500u32 {
        let (q, qd) = plant.state();
        if k % 100 == 0 {
            // the host is alive
            let hb = arm(&n);
            inject(&mut n, &[hb]);
        }
        let r = step(&mut n, &clock, q, qd, k as u8, 0.0);
        let msgs = sent(&mut n);
        if let Some(f) = r.tripped {
            trip = Some((k, f, saturated_run));
            break;
        }
        let tau = r.torque.expect("a torque every period");
        assert!(tau.iter().all(|t| t.abs() <= limit), "{tau:?}");
        // the law at its limit: clamped, or held just inside it by the anti-windup (the
        // torque stops changing while lambda_d is out of reach)
        if tau[1].abs() > 0.95 * limit {
            saturated_run += 1;
        } else {
            saturated_run = 0;
        }
        warned |= heartbeats(&msgs)
            .iter()
            .any(|h| h.warnings & Heartbeat::WARN_SATURATED != 0);
        // telemetry: lambda_{k-1}, the estimate over the last period, against the plant's
        for m in &msgs {
            if let (Message::Telemetry(t), Some(l)) = (m, lambda_prev) {
                worst = worst.max((t.lambda - l).abs());
                compared += 1;
                assert!(t.lambda < 39.0, "telemetry says lambda = {} N", t.lambda);
            }
        }
        lambda_prev = Some(plant.advance(tau));
    }
    assert!(compared > 50, "{compared}");
    assert!(worst < 0.5, "telemetry lambda off the plant's by {worst} N");
    assert!(warned, "no heartbeat warned of the saturation");
    // saturated for saturation_max_s = 1 s (1000 periods): the next saturated step faults
    // (counted here from |tau_2| > 95 % of the limit, a few periods before the law's hold)
    let (_, fault, run) = trip.expect("no Saturation fault in 1.5 s at the limit");
    assert_eq!(fault, FaultCode::Saturation);
    assert!(
        (1000..=1005).contains(&run),
        "tripped after {run} periods at the limit"
    );
}

#[test]
fn tau_max_beyond_the_wire_is_refused() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let tau1 = id_of(HybridConfig::FIELDS, "tau_max_1");
    let wire = firmware::control::hybrid::wire_tau_max(0);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    inject(&mut n, &[set(tau1, wire), set(tau1, wire * 1.001)]);
    n.tick();
    let a = acks(&sent(&mut n));
    assert_eq!(
        a.iter().map(|a| a.result).collect::<Vec<_>>(),
        [ParamResult::Ok, ParamResult::OutOfRange]
    );
}

#[test]
fn arming_needs_the_token_of_this_session() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    // the heartbeat of this tick carries the session's token
    let hb = heartbeats(&sent(&mut n));
    let token = hb.last().expect("a heartbeat on the new session").arm_token;
    assert_eq!(token, n.arm_token());
    // no echo: refused; a wrong one: refused and counted
    inject(&mut n, &[setpoint(0.0, 1.0), mode(ModeRequest::Run)]);
    n.tick();
    assert_eq!(n.state(), NodeState::Config);
    inject(
        &mut n,
        &[host_heartbeat(token ^ 0x5A5A), mode(ModeRequest::Run)],
    );
    n.tick();
    assert_eq!((n.state(), n.stats().bad_tokens), (NodeState::Config, 1));
    // the echo arms
    let session: Vec<_> = vec![
        setpoint(0.0, 1.0),
        host_heartbeat(token),
        mode(ModeRequest::Run),
    ];
    inject(&mut n, &session);
    n.tick();
    assert_eq!(n.state(), NodeState::Run);
    // Stop ends the session: the recorded session replayed (Config, set-point, echo, Run)
    // cannot arm again
    inject(&mut n, &[mode(ModeRequest::Stop)]);
    n.tick();
    assert_ne!(n.arm_token(), token);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    inject(&mut n, &session);
    n.tick();
    assert_eq!(n.state(), NodeState::Config, "a replayed session armed");
    assert_eq!(n.stats().bad_tokens, 2);
}

#[test]
fn the_setpoint_slew_is_limited() {
    // the step (0.1 m/s, 5 N -> 10 m/s, 1000 N) against a node that gets the
    // set-point moved by exactly one period's slew: the same torque, bit for bit
    let c = HybridConfig::default();
    let (du, dl) = (c.u_d_rate_max * c.t_c, c.lambda_d_rate_max * c.t_c);
    let (q, qd) = on_guide(0.8, 0.1);
    let mut tau = Vec::new();
    for target in [(10.0, 1000.0), (0.1 + du, 5.0 + dl)] {
        let clock = ManualClock::new(0);
        let mut n = node(&clock);
        run_with(&mut n, &[], (0.1, 5.0));
        for k in 0..3u8 {
            step(&mut n, &clock, q, qd, k, 5.0);
        }
        inject(&mut n, &[setpoint(target.0, target.1)]);
        let r = step(&mut n, &clock, q, qd, 3, 5.0);
        tau.push(r.torque.unwrap());
    }
    assert_eq!(tau[0], tau[1], "the set-point jumped past its slew limit");
}

#[test]
fn the_host_timeout_trips_with_zero_torque_or_holds_damped() {
    for damp in [false, true] {
        let clock = ManualClock::new(0);
        let mut n = node(&clock);
        let mut rows = vec![(node_id("host_timeout_s"), 0.01), (node_id("damping"), 2.0)];
        if damp {
            rows.push((node_id("host_timeout_action"), 1.0));
        }
        run_with(&mut n, &rows, (0.05, 5.0));
        let (q, qd) = on_guide(0.8, 0.05);
        // the host keeps answering for 20 periods, then falls silent
        let mut k = 0u8;
        for _ in 0..20 {
            let hb = arm(&n);
            inject(&mut n, &[hb]);
            assert!(step(&mut n, &clock, q, qd, k, 5.0).tripped.is_none());
            k = k.wrapping_add(1);
        }
        sent(&mut n);
        let mut periods = 0;
        let trip = loop {
            periods += 1;
            let r = step(&mut n, &clock, q, qd, k, 5.0);
            k = k.wrapping_add(1);
            if let Some(f) = r.tripped {
                break f;
            }
            sent(&mut n);
            assert!(periods < 20, "no host timeout");
        };
        // 10 ms (10 periods) after the last host heartbeat
        assert_eq!((trip, periods), (FaultCode::HostTimeout, 10));
        assert_eq!(n.stats().host_timeouts, 1);
        assert_tripped(&mut n, FaultCode::HostTimeout, k.wrapping_sub(2) & 15);
        // then: nothing (zero), or tau = -damping qdot on each sample until ClearFault
        let r = step(&mut n, &clock, q, qd, k, 5.0);
        match (r.torque, damp) {
            (None, false) => {}
            (Some(t), true) => {
                // up to the wire's quantisation of qdot (0.1 mrad/s) and tau (1 mN m)
                for (t, qd) in t.iter().zip([qd[0], qd[1], 0.0]) {
                    assert!((t + 2.0 * qd).abs() < 1e-3, "{t} vs -2 x {qd}");
                }
            }
            other => panic!("{other:?} after the timeout"),
        }
        assert_eq!(n.state(), NodeState::Fault);
        inject(&mut n, &[mode(ModeRequest::ClearFault)]);
        n.tick();
        assert_eq!(step(&mut n, &clock, q, qd, k + 1, 5.0).torque, None);
    }
}

/// `host_timeout_s` = 0 is "no command timeout": Run is entered and kept with the host silent
/// for 2 s (four times the default timeout); with a timeout, a host heartbeat older than it
/// does not arm Run (entered with a fresh one).
#[test]
fn no_host_timeout_means_none_and_a_stale_host_heartbeat_does_not_arm() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    run_with(&mut n, &[(node_id("host_timeout_s"), 0.0)], (0.05, 5.0));
    let (q, qd) = on_guide(0.8, 0.05);
    for k in 0..2000u32 {
        let r = step(&mut n, &clock, q, qd, k as u8, 5.0);
        assert!(
            r.tripped.is_none() && r.torque.is_some(),
            "period {k}: {r:?}"
        );
        sent(&mut n);
    }
    assert_eq!(n.state(), NodeState::Run);

    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    let hb = arm(&n);
    inject(
        &mut n,
        &[
            set(node_id("host_timeout_s"), 0.01),
            setpoint(0.05, 5.0),
            hb,
        ],
    );
    n.tick();
    // 20 ms later (twice the timeout) the heartbeat is stale: Run refused
    clock.advance(20_000);
    inject(&mut n, &[mode(ModeRequest::Run)]);
    n.tick();
    assert_eq!(n.state(), NodeState::Config);
    // a fresh one arms it
    let hb = arm(&n);
    inject(&mut n, &[hb, mode(ModeRequest::Run)]);
    n.tick();
    assert_eq!(n.state(), NodeState::Run);
}

/// A parameter whose value the wire cannot carry (|v| > 1e6, e.g. a slew limit of 5e6 N/s,
/// valid by its description up to 1e9) is still answered: `Ok` with the value 0, never a
/// dropped answer.
#[test]
fn a_value_beyond_the_wire_is_answered_with_zero() {
    let clock = ManualClock::new(0);
    let cfg = HybridConfig {
        lambda_d_rate_max: 5.0e6,
        ..HybridConfig::default()
    };
    let robot = RpRobot::new(RpParams::default(), cfg).unwrap();
    let mut n = node_support::node_with(&clock, robot);
    let id = id_of(HybridConfig::FIELDS, "lambda_d_rate_max");
    inject(
        &mut n,
        &[host(Message::ParamGet(ParamGet { param_id: id }))],
    );
    n.tick();
    let a = acks(&sent(&mut n));
    assert_eq!(a.len(), 1, "{a:?}");
    assert_eq!(
        (a[0].param_id, a[0].value, a[0].result),
        (id, 0.0, ParamResult::Ok)
    );
}

/// A write that puts a lower position limit above its upper one is refused, and the limit
/// keeps its value.
#[test]
fn a_lower_limit_above_the_upper_one_is_refused() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    inject(
        &mut n,
        &[set(node_id("q_max_1"), 0.5), set(node_id("q_min_1"), 0.8)],
    );
    n.tick();
    let a = acks(&sent(&mut n));
    assert_eq!(a.len(), 2, "{a:?}");
    assert_eq!(a[0].result, ParamResult::Ok);
    assert_ne!(a[1].result, ParamResult::Ok, "{a:?}");
    assert_eq!(n.config().q_min_1, -100.0);
}

#[test]
fn a_second_controller_on_the_bus_is_a_fault() {
    // every message the table has a controller send, under the controller's id, that this
    // node did not send: a heartbeat, and the other robots' outputs (an RP node seeing an RRP
    // controller's progress or a link controller's report has a second controller beside it)
    let others = [
        Message::Heartbeat(Heartbeat {
            state: NodeState::Run,
            fault: FaultCode::None,
            errors: Default::default(),
            seq: 7,
            arm_token: 1,
            warnings: 0,
            ident_state: firmware::protocol::LinkIdentState::Idle,
        }),
        Message::RrpProgress(RrpProgress {
            u: 1.0,
            p_err: 0.0,
            dist_q_m: 0.0,
            motion: RrpMotionCode::Hold,
        }),
        Message::LinkIdent(LinkIdent {
            theta_1: 1.0,
            theta_2: 0.0,
            se_1: 0.0,
            se_2: 0.0,
            state: LinkIdentState::Idle,
            reason: LinkIdentReason::None,
            horizontal: false,
            applied: false,
        }),
    ];
    for other in others {
        let clock = ManualClock::new(0);
        let mut n = node(&clock);
        let steps = running(&mut n, &clock, false, 3);
        let (q, qd) = on_guide(0.8, 0.05);
        inject(&mut n, &[host(other)]);
        let r = step(&mut n, &clock, q, qd, steps, 5.0);
        assert_eq!(r.tripped, Some(FaultCode::SecondController), "{other:?}");
        assert_eq!(n.stats().foreign_frames, 1);
        assert_tripped(&mut n, FaultCode::SecondController, steps - 1);
    }
}

/// The rig's bus, with transmit failures and receive errors on demand.
struct FlakyBus {
    inner: MemBus<DEPTH>,
    fail_tx: bool,
    rx_error: Option<ErrorKind>,
}

#[derive(Debug)]
struct BusError(ErrorKind);

impl embedded_can::Error for BusError {
    fn kind(&self) -> ErrorKind {
        self.0
    }
}

impl Can for FlakyBus {
    type Frame = CanFrame;
    type Error = BusError;
    fn transmit(&mut self, f: &CanFrame) -> nb::Result<Option<CanFrame>, BusError> {
        if self.fail_tx {
            return Err(nb::Error::Other(BusError(ErrorKind::Acknowledge)));
        }
        self.inner.transmit(f).map_err(|_| nb::Error::WouldBlock)
    }
    fn receive(&mut self) -> nb::Result<CanFrame, BusError> {
        if let Some(k) = self.rx_error.take() {
            return Err(nb::Error::Other(BusError(k)));
        }
        self.inner.receive().map_err(|_| nb::Error::WouldBlock)
    }
}

type FlakyNode<'c> = ControllerNode<FlakyBus, &'c ManualClock, RpRobot>;

/// The RP node on a [`FlakyBus`] that works until told otherwise.
fn flaky_node(clock: &ManualClock) -> FlakyNode<'_> {
    let robot = RpRobot::new(RpParams::default(), HybridConfig::default()).unwrap();
    let bus = FlakyBus {
        inner: MemBus::new(),
        fail_tx: false,
        rx_error: None,
    };
    ControllerNode::new(bus, clock, robot, Topology::DEFAULT, NodeConfig::default())
}

/// Queues `f` on a [`FlakyNode`]'s bus.
fn put(n: &mut FlakyNode<'_>, f: firmware::protocol::CanFrame) {
    assert!(n.bus_mut().inner.inject(f));
}

#[test]
fn refused_transmits_are_bus_off_and_receive_errors_are_warned() {
    let clock = ManualClock::new(0);
    let mut n = flaky_node(&clock);
    put(&mut n, mode(ModeRequest::Config));
    n.tick();
    for f in [setpoint(0.05, 5.0), arm(&n), mode(ModeRequest::Run)] {
        put(&mut n, f);
    }
    n.tick();
    assert_eq!(n.state(), NodeState::Run);
    let (q, qd) = on_guide(0.8, 0.05);
    // an error frame and an overrun: counted by kind, the next heartbeat warns
    n.bus_mut().rx_error = Some(ErrorKind::Bit);
    clock.advance(T_US);
    for f in sample(q, qd, 0, 5.0) {
        put(&mut n, f);
    }
    // the frames behind the error frame are read in the same tick
    assert!(
        n.tick().torque.is_some(),
        "an error frame stopped the receive loop"
    );
    n.bus_mut().rx_error = Some(ErrorKind::Overrun);
    n.tick();
    assert_eq!((n.stats().rx_bus_errors, n.stats().rx_overruns), (1, 1));
    clock.advance(100_000);
    n.tick();
    let mut warned = false;
    while let Some(f) = n.bus_mut().inner.pop_sent() {
        if let Ok((_, Message::Heartbeat(h))) = Topology::DEFAULT.decode(&f) {
            // the receive errors, and nothing else (no torque at a limit, no refused frame)
            warned |= h.warnings == Heartbeat::WARN_RX_ERRORS;
        }
    }
    assert!(warned, "no heartbeat warned of the receive errors");
    // the transceiver gone (bus-off): tx_fail_max refused frames in a row trip BusOff
    put(&mut n, mode(ModeRequest::ClearFault));
    n.tick();
    for f in [setpoint(0.05, 5.0), arm(&n), mode(ModeRequest::Run)] {
        put(&mut n, f);
    }
    n.tick();
    assert_eq!(n.state(), NodeState::Run);
    let dropped = n.stats().tx_dropped;
    n.bus_mut().fail_tx = true;
    let max = NodeConfig::default().tx_fail_max;
    let mut k = 1u8;
    let mut tripped = None;
    for _ in 0..200 {
        for f in sample(q, qd, k, 5.0) {
            put(&mut n, f);
        }
        k = k.wrapping_add(1);
        clock.advance(T_US);
        if let Some(f) = n.tick().tripped {
            tripped = Some(f);
            break;
        }
    }
    assert_eq!(tripped, Some(FaultCode::BusOff));
    // the max-th refusal trips; the zero torque and the heartbeat of that tick are refused too
    assert_eq!(n.stats().tx_dropped - dropped, max + 2);
    // the bus back: the next heartbeat warns of the refused frames
    n.bus_mut().fail_tx = false;
    clock.advance(200_000);
    n.tick();
    let mut tx_warned = false;
    while let Some(f) = n.bus_mut().inner.pop_sent() {
        if let Ok((_, Message::Heartbeat(h))) = Topology::DEFAULT.decode(&f) {
            tx_warned |= h.warnings & Heartbeat::WARN_TX_FAILED != 0;
        }
    }
    assert!(tx_warned, "no heartbeat warned of the refused frames");
}

#[test]
fn position_and_velocity_limits_fault_and_rearm_with_hysteresis() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let rows = [
        (node_id("q_max_1"), 0.85),
        (node_id("limit_hysteresis"), 0.02),
    ];
    run_with(&mut n, &rows, (0.05, 5.0));
    // q1 creeping up 5 mrad a period: the first sample beyond 0.85 trips
    let mut tripped = None;
    for k in 0..20u8 {
        let q1 = 0.8 + 0.005 * f32::from(k);
        let (q, qd) = on_guide(q1, 0.05);
        if let Some(f) = step(&mut n, &clock, q, qd, k, 5.0).tripped {
            tripped = Some((q1, f));
            break;
        }
    }
    let (q1, f) = tripped.unwrap();
    assert_eq!(f, FaultCode::PositionLimit);
    assert!(q1 > 0.85 && q1 < 0.85 + 0.006, "{q1}");
    // back inside the limit but within the hysteresis band: Run refused, the heartbeat warns
    inject(&mut n, &[mode(ModeRequest::ClearFault)]);
    n.tick();
    let (q, qd) = on_guide(0.84, 0.0);
    inject(&mut n, &sample(q, qd, 1, 5.0));
    let hb = arm(&n);
    inject(&mut n, &[setpoint(0.0, 5.0), hb, mode(ModeRequest::Run)]);
    clock.advance(200_000);
    n.tick();
    assert_eq!(n.state(), NodeState::Stopped);
    let hb = heartbeats(&sent(&mut n));
    assert!(hb
        .iter()
        .any(|h| h.warnings & Heartbeat::WARN_NEAR_LIMIT != 0));
    // out of the band: Run
    let (q, qd) = on_guide(0.82, 0.0);
    inject(&mut n, &sample(q, qd, 2, 5.0));
    let hb = arm(&n);
    inject(&mut n, &[setpoint(0.0, 5.0), hb, mode(ModeRequest::Run)]);
    n.tick();
    assert_eq!(n.state(), NodeState::Run);
    // a speed beyond qd_max: VelocityLimit
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    run_with(&mut n, &[(node_id("qd_max_1"), 0.5)], (0.05, 5.0));
    let (q, mut qd) = on_guide(0.8, 0.05);
    assert!(step(&mut n, &clock, q, qd, 0, 5.0).tripped.is_none());
    qd[0] = -0.6;
    assert_eq!(
        step(&mut n, &clock, q, qd, 1, 5.0).tripped,
        Some(FaultCode::VelocityLimit)
    );
}

/// The near-limit band lies inside every edge, the lower position limit and the speed limit as
/// the upper one: a joint within `limit_hysteresis` of q_min or of qd_max is warned of in the
/// heartbeat (no fault: it is inside its limits), one outside the band is not.
#[test]
fn the_near_limit_band_lies_inside_the_lower_and_the_speed_limits_too() {
    let warned = |q1: f32, qd1: f32| {
        let clock = ManualClock::new(0);
        let mut n = node(&clock);
        let rows = [
            (node_id("q_min_1"), 0.5),
            (node_id("qd_max_1"), 0.5),
            (node_id("limit_hysteresis"), 0.02),
        ];
        run_with(&mut n, &rows, (0.0, 5.0));
        // on the guide, moving so that qdot_1 = qd1
        let u = qd1 / on_guide(q1, 1.0).1[0];
        let (q, qd) = on_guide(q1, u);
        assert!((qd[0] - qd1).abs() < 1e-6);
        let mut warned = false;
        for k in 0..300u32 {
            if k % 100 == 0 {
                let hb = arm(&n);
                inject(&mut n, &[hb]);
            }
            let r = step(&mut n, &clock, q, qd, k as u8, 5.0);
            assert!(r.tripped.is_none(), "q1 {q1}, qd1 {qd1}: {:?}", r.tripped);
            warned |= heartbeats(&sent(&mut n))
                .iter()
                .any(|h| h.warnings & Heartbeat::WARN_NEAR_LIMIT != 0);
        }
        warned
    };
    assert!(!warned(0.55, 0.45), "outside the band");
    assert!(warned(0.51, 0.0), "within 0.02 above q_min");
    assert!(warned(0.55, 0.49), "within 0.02 below qd_max");
    assert!(warned(0.55, -0.49), "within 0.02 above -qd_max");
}

#[test]
fn arm_tokens_are_new_every_session_and_the_first_is_the_rigs() {
    let clock = ManualClock::new(12_345);
    let mut n = node(&clock);
    assert_eq!(n.arm_token(), 0, "no session before the first Config");
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    assert_eq!(n.arm_token(), firmware::node::first_session_token(12_345));
    // 300 sessions (Stop, Config) at irregular times: never 0, never the previous token, and
    // spread over the 16 bits (a uniform draw repeats ~0.7 of 300 by the birthday bound)
    let mut seen = std::collections::HashSet::new();
    let mut last = n.arm_token();
    seen.insert(last);
    for k in 0..300u64 {
        clock.advance(1 + (k * 7919) % 1013);
        inject(
            &mut n,
            &[mode(ModeRequest::Stop), mode(ModeRequest::Config)],
        );
        n.tick();
        let t = n.arm_token();
        assert!(t != 0 && t != last, "session {k}: token {t:#06x}");
        seen.insert(t);
        last = t;
    }
    assert!(seen.len() >= 296, "{} distinct tokens of 301", seen.len());
}

#[test]
fn a_nominal_run_warns_of_nothing() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    run_with(&mut n, &[], (0.05, 5.0));
    let (q, qd) = on_guide(0.8, 0.05);
    let mut beats = 0;
    for k in 0..300u32 {
        if k % 100 == 0 {
            let hb = arm(&n);
            inject(&mut n, &[hb]);
        }
        assert!(step(&mut n, &clock, q, qd, k as u8, 5.0).tripped.is_none());
        for h in heartbeats(&sent(&mut n)) {
            assert_eq!(h.warnings, 0, "{h:?}");
            beats += 1;
        }
    }
    assert!(beats >= 2);
}

/// The position and speed limits are inclusive ("outside [q_min, q_max]", "|qdot| > qd_max"):
/// a joint exactly at q_max, or exactly at qd_max, as the node decodes it from the wire, is
/// inside; one wire quantum beyond trips. The limits are set to the decoded values so the
/// comparisons meet them exactly. Which code a broken set gets is judged by the same inclusive
/// rule: at q_max with a speed beyond qd_max is `VelocityLimit`, at qd_max with a jump is
/// `JointJump` (`JointBounds::outside` against `>=`).
#[test]
fn a_joint_exactly_at_its_limit_is_inside_and_one_quantum_beyond_trips() {
    // the value the node decodes from a JointState carrying (q, qdot)
    let wire = |q: f32, qdot: f32| {
        let t = Topology::DEFAULT;
        let js = firmware::protocol::JointState { q, qdot, seq: 0 };
        let f: CanFrame = t
            .encode(BusNode::Joint(0), &Message::JointState(js))
            .unwrap();
        match t.decode(&f).unwrap() {
            (_, Message::JointState(js)) => (js.q, js.qdot),
            other => panic!("{other:?}"),
        }
    };
    let (q_at, v_at) = wire(0.85, 0.5);
    let (q_beyond, v_beyond) = wire(0.850_001, 0.5001);
    assert!(q_beyond > q_at && v_beyond > v_at);
    // joint 2 held where the guide has it at q1 = 0.8 (|h(q)| stays ~1e-3 m), its position
    // limit 1 mm above
    let g2 = on_guide(0.8, 0.0).0[1];
    let rows = [
        (node_id("q_min_1"), -q_at),
        (node_id("q_max_1"), q_at),
        (node_id("qd_max_1"), v_at),
        (node_id("q_max_2"), g2 + 0.001),
        (node_id("qd_max_2"), v_at),
    ];
    let beyond2 = g2 + 0.002;
    // (q1 of the first set, (q, qdot) of the second, the fault of the second)
    let cases = [
        (0.8, ([q_at, g2], [0.0, 0.0]), None),
        (
            0.8,
            ([q_beyond, g2], [0.0, 0.0]),
            Some(FaultCode::PositionLimit),
        ),
        (0.8, ([0.8, g2], [v_at, 0.0]), None),
        (0.8, ([0.8, g2], [-v_at, 0.0]), None),
        (
            0.8,
            ([0.8, g2], [v_beyond, 0.0]),
            Some(FaultCode::VelocityLimit),
        ),
        (
            0.8,
            ([0.8, g2], [-v_beyond, 0.0]),
            Some(FaultCode::VelocityLimit),
        ),
        (
            0.8,
            ([q_at, g2], [v_beyond, 0.0]),
            Some(FaultCode::VelocityLimit),
        ),
        (0.6, ([0.8, g2], [v_at, 0.0]), Some(FaultCode::JointJump)),
        // both joints beyond: still the limit's code (not cancelled out)
        (
            0.8,
            ([q_beyond, beyond2], [0.0, 0.0]),
            Some(FaultCode::PositionLimit),
        ),
        (
            0.8,
            ([0.8, g2], [v_beyond, -v_beyond]),
            Some(FaultCode::VelocityLimit),
        ),
    ];
    for (q0, (q, qd), fault) in cases {
        let clock = ManualClock::new(0);
        let mut n = node(&clock);
        run_with(&mut n, &rows, (0.05, 5.0));
        assert!(step(&mut n, &clock, [q0, g2], [0.0; 2], 0, 5.0)
            .tripped
            .is_none());
        let got = step(&mut n, &clock, q, qd, 1, 5.0).tripped;
        assert_eq!(got, fault, "q1 {q0} -> {q:?}, qdot {qd:?}");
    }
}

/// The set-point in force keeps moving by one period's slew at every step until it reaches
/// the commanded one. Under the feedforward law the torque is a function of the state and the
/// set-point alone, so step j's torque equals that of a node that entered Run at the
/// set-point slewed j + 1 times (`HybridConfig::slew`, checked on its own in control_hybrid).
#[test]
fn the_setpoint_slews_on_at_every_step_until_it_arrives() {
    let law = id_of(HybridConfig::FIELDS, "law");
    let c = HybridConfig::default();
    let (q, qd) = on_guide(0.8, 0.1);
    let target = (0.1 + 3.5 * c.u_d_rate_max * c.t_c, 5.0);
    let torque_at = |sp: (f32, f32), later: Option<(f32, f32)>, steps: u8| {
        let clock = ManualClock::new(0);
        let mut n = node(&clock);
        run_with(&mut n, &[(law, 0.0)], sp);
        let mut tau = Vec::new();
        for k in 0..steps {
            if k == 1 {
                if let Some(t) = later {
                    inject(&mut n, &[setpoint(t.0, t.1)]);
                }
            }
            tau.push(step(&mut n, &clock, q, qd, k, 5.0).torque.unwrap());
        }
        tau
    };
    let slewed = torque_at((0.1, 5.0), Some(target), 7);
    let mut sp = (0.1, 5.0);
    let mut arrived = false;
    for (j, got) in slewed.iter().enumerate().skip(1) {
        (sp, arrived) = c.slew(sp, target, 1);
        let want = torque_at(sp, None, 1)[0];
        assert_eq!(*got, want, "step {j}: set-point in force {sp:?}");
    }
    assert!(arrived && sp == target, "{sp:?}");
    assert_ne!(slewed[1], slewed[3]);
}

/// Saturation counts exactly: with saturation_max_s = 10 periods and BOTH joints at their
/// limit every step, the first ten saturated steps are sent (at the limits) and the eleventh
/// trips `Saturation` with zero torque.
#[test]
fn saturation_of_every_joint_trips_exactly_one_step_after_its_bound() {
    let hc = |name| id_of(HybridConfig::FIELDS, name);
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let limit = 1.0e-3;
    run_with(
        &mut n,
        &[
            (hc("tau_max_1"), limit),
            (hc("tau_max_2"), limit),
            (node_id("saturation_max_s"), 0.01),
        ],
        (0.3, 20.0),
    );
    let (q, qd) = on_guide(0.8, 0.1);
    for k in 0..10u8 {
        let r = step(&mut n, &clock, q, qd, k, 5.0);
        assert!(r.tripped.is_none(), "step {k}: {:?}", r.tripped);
        let tau = r.torque.expect("a torque");
        assert_eq!([tau[0].abs(), tau[1].abs()], [limit, limit], "step {k}");
    }
    let r = step(&mut n, &clock, q, qd, 10, 5.0);
    assert_eq!(r.tripped, Some(FaultCode::Saturation));
    assert_eq!(n.state(), NodeState::Fault);
}

/// A lost sample set (sequence numbers 0, 1, 3): it is counted in `samples_missed`, and the
/// set-point in force moves by two periods' slew at the sample after the gap (feedforward law:
/// the torque equals that of a node started at the set-point slewed once, then by 2 periods).
#[test]
fn a_lost_sample_is_counted_and_the_slew_spans_the_gap() {
    let law = id_of(HybridConfig::FIELDS, "law");
    let c = HybridConfig::default();
    let (q, qd) = on_guide(0.8, 0.1);
    let target = (0.1 + 5.5 * c.u_d_rate_max * c.t_c, 5.0);
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    run_with(&mut n, &[(law, 0.0)], (0.1, 5.0));
    step(&mut n, &clock, q, qd, 0, 5.0);
    inject(&mut n, &[setpoint(target.0, target.1)]);
    step(&mut n, &clock, q, qd, 1, 5.0);
    assert_eq!(n.stats().samples_missed, 0);
    // sample 2 lost: one period without a sample set
    clock.advance(T_US);
    n.tick();
    let got = step(&mut n, &clock, q, qd, 3, 5.0).torque.unwrap();
    assert_eq!(n.stats().samples_missed, 1);
    let (sp1, _) = c.slew((0.1, 5.0), target, 1);
    let (sp3, done) = c.slew(sp1, target, 2);
    assert!(!done);
    let reference = {
        let clock = ManualClock::new(0);
        let mut m = node(&clock);
        run_with(&mut m, &[(law, 0.0)], sp3);
        step(&mut m, &clock, q, qd, 0, 5.0).torque.unwrap()
    };
    assert_eq!(
        got, reference,
        "the set-point in force after the gap is not {sp3:?}"
    );
}

/// Telemetry goes out on every `telemetry_divider`-th control step exactly (from the
/// divider-th step of the run on), on every step with 1, never with 0.
#[test]
fn telemetry_goes_out_on_every_divider_th_step_exactly() {
    let (q, qd) = on_guide(0.8, 0.1);
    for divider in [0_u8, 1, 3, 4] {
        let clock = ManualClock::new(0);
        let mut n = node(&clock);
        run_with(
            &mut n,
            &[(node_id("telemetry_divider"), f32::from(divider))],
            (0.1, 5.0),
        );
        let mut at = Vec::new();
        for k in 0..14u8 {
            // the host heartbeat keeps the command timeout fed
            let hb = arm(&n);
            inject(&mut n, &[hb]);
            step(&mut n, &clock, q, qd, k, 5.0);
            if sent(&mut n)
                .iter()
                .any(|m| matches!(m, Message::Telemetry(_)))
            {
                at.push(k);
            }
        }
        let want: Vec<u8> = match divider {
            0 => vec![],
            d => (1..=14).filter(|s| s % d == 0).map(|s| s - 1).collect(),
        };
        assert_eq!(at, want, "divider {divider}");
    }
}

/// `tx_fail_max = 0` turns the bus-off fault off: 300 refused frames in a row are counted
/// and the node stays in Run.
#[test]
fn a_tx_fail_max_of_zero_never_trips_bus_off() {
    let clock = ManualClock::new(0);
    let mut n = flaky_node(&clock);
    put(&mut n, mode(ModeRequest::Config));
    n.tick();
    put(&mut n, set(node_id("tx_fail_max"), 0.0));
    n.tick();
    assert_eq!(n.config().tx_fail_max, 0);
    for f in [setpoint(0.05, 5.0), arm(&n), mode(ModeRequest::Run)] {
        put(&mut n, f);
    }
    n.tick();
    assert_eq!(n.state(), NodeState::Run);
    let (q, qd) = on_guide(0.8, 0.05);
    let dropped = n.stats().tx_dropped;
    n.bus_mut().fail_tx = true;
    for k in 0..300u32 {
        for f in sample(q, qd, (k & 15) as u8, 5.0) {
            put(&mut n, f);
        }
        if k % 50 == 0 {
            let hb = arm(&n);
            put(&mut n, hb);
        }
        clock.advance(T_US);
        assert_eq!(n.tick().tripped, None, "period {k}");
    }
    assert_eq!(n.state(), NodeState::Run);
    assert!(n.stats().tx_dropped - dropped >= 300);
}

/// Every run starts the law afresh: after a run of 30 steps (z grown), Stop and a new run,
/// the first torque equals a fresh node's first torque on the same sample, bit for bit.
#[test]
fn each_run_starts_the_law_afresh() {
    let (q, qd) = on_guide(0.8, 0.1);
    let first_torque = |earlier_run: bool| {
        let clock = ManualClock::new(0);
        let mut n = node(&clock);
        let mut k = 0u8;
        if earlier_run {
            run_with(&mut n, &[], (0.1, 5.0));
            for _ in 0..30 {
                step(&mut n, &clock, q, qd, k & 15, 2.0);
                k = k.wrapping_add(1);
            }
            inject(&mut n, &[mode(ModeRequest::Stop)]);
            clock.advance(T_US);
            n.tick();
            assert_eq!(n.state(), NodeState::Stopped);
        }
        run_with(&mut n, &[], (0.1, 5.0));
        step(&mut n, &clock, q, qd, k & 15, 2.0).torque.unwrap()
    };
    assert_eq!(first_torque(true), first_torque(false));
}

/// `saturation_max_s = 0` turns the saturation fault off: 200 steps with both joints at their
/// limits run on.
#[test]
fn a_saturation_max_of_zero_never_trips() {
    let hc = |name| id_of(HybridConfig::FIELDS, name);
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    run_with(
        &mut n,
        &[
            (hc("tau_max_1"), 1.0e-3),
            (hc("tau_max_2"), 1.0e-3),
            (node_id("saturation_max_s"), 0.0),
        ],
        (0.3, 20.0),
    );
    let (q, qd) = on_guide(0.8, 0.1);
    for k in 0..200u32 {
        if k % 50 == 0 {
            let hb = arm(&n);
            inject(&mut n, &[hb]);
        }
        let r = step(&mut n, &clock, q, qd, (k & 15) as u8, 5.0);
        assert_eq!(r.tripped, None, "step {k}");
    }
    assert_eq!(n.state(), NodeState::Run);
}

/// The arm token lives for one session: a repeated Config, or Stop while stopped, keeps it
/// (the host's echo of it still arms); entering Stopped from Run ends the session (a new one).
#[test]
fn the_arm_token_changes_only_when_a_session_ends() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    let t = n.arm_token();
    clock.advance(T_US);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    assert_eq!(n.arm_token(), t, "a repeated Config changed the token");
    run_with(&mut n, &[], (0.1, 5.0));
    assert_eq!(n.arm_token(), t);
    clock.advance(T_US);
    inject(&mut n, &[mode(ModeRequest::Stop)]);
    n.tick();
    let stopped = n.arm_token();
    assert_ne!(stopped, t, "Stop from Run keeps the session");
    clock.advance(T_US);
    inject(&mut n, &[mode(ModeRequest::Stop)]);
    n.tick();
    assert_eq!(
        n.arm_token(),
        stopped,
        "a Stop while stopped changed the token"
    );
}
