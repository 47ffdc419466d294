//! The run-time robot choice on the node ([`AnyRobot`], row `robot`) and the RRP arm on it
//! (seed Ex. 1): the choice is refused outside Config and for unknown codes, swaps the rows
//! the node serves, keeps another robot's set-point out; the RRP gravity hold at rest gives
//! the gravity torque of an independently written potential energy (central differences of
//! U from the DH geometry, f64), and `RrpMotion` starts and stops the self-motion (5) with
//! its progress in `RrpProgress`; the RRP node identifies rho_g from static poses it captures
//! itself (`RrpPoseCommand`/`RrpPoseReport`): a rank-deficient set refused with its rank, a
//! good one reproducing the gravity torque of a mismatched model's true arm.
mod node_support;

use firmware::config::{id_of, Described};
use firmware::control::hybrid::HybridConfig;
use firmware::model::rrp::RrpParams;
use firmware::node::rrp::RrpControl;
use firmware::node::select::{AnyRobot, RobotKind, ROBOT};
use firmware::node::{ControllerNode, ManualClock, MemBus, NodeConfig, Robot};
use firmware::protocol::{
    CanFrame, JointState, Message, ModeCommand, ModeRequest, Node as BusNode, NodeState, ParamGet,
    ParamResult, ParamSet, RrpMotion, RrpMotionCode, RrpPoseCommand,
    RrpPoseCommandCode::{self, Apply, Capture, Goto, Report, Reset, Solve},
    RrpPoseReason, RrpPoseReport, RrpPoseState, Setpoint, Topology,
};

type Node<'c> = ControllerNode<MemBus<256>, &'c ManualClock, AnyRobot>;

fn node(clock: &ManualClock) -> Node<'_> {
    ControllerNode::new(
        MemBus::new(),
        clock,
        AnyRobot::with_defaults(RobotKind::Rp).unwrap(),
        Topology::DEFAULT,
        NodeConfig::default(),
    )
}

fn host(msg: Message) -> CanFrame {
    Topology::DEFAULT.encode(BusNode::Controller, &msg).unwrap()
}

fn mode(request: ModeRequest) -> CanFrame {
    host(Message::Mode(ModeCommand { request }))
}

fn set(id: u16, value: f32) -> CanFrame {
    host(Message::ParamSet(ParamSet {
        param_id: id,
        value,
    }))
}

fn motion(m: RrpMotionCode) -> CanFrame {
    host(Message::RrpMotion(RrpMotion { motion: m }))
}

/// Injects `frames`, ticks once (after 1 ms), returns what the node sent.
fn exchange(n: &mut Node<'_>, clock: &ManualClock, frames: &[CanFrame]) -> Vec<Message> {
    for f in frames {
        assert!(n.bus_mut().inject(*f));
    }
    clock.advance(1000);
    n.tick();
    let mut out = Vec::new();
    while let Some(f) = n.bus_mut().pop_sent() {
        out.push(Topology::DEFAULT.decode(&f).unwrap().1);
    }
    out
}

fn acks(msgs: &[Message]) -> Vec<(u16, f32, ParamResult)> {
    msgs.iter()
        .filter_map(|m| match m {
            Message::ParamAck(a) => Some((a.param_id, a.value, a.result)),
            _ => None,
        })
        .collect()
}

fn joints(q: [f32; 3], seq: u8) -> Vec<CanFrame> {
    joints_moving(q, [0.0; 3], seq)
}

fn joints_moving(q: [f32; 3], qd: [f32; 3], seq: u8) -> Vec<CanFrame> {
    (0..3u8)
        .map(|i| {
            Topology::DEFAULT
                .encode(
                    BusNode::Joint(i),
                    &Message::JointState(JointState {
                        q: q[usize::from(i)],
                        qdot: qd[usize::from(i)],
                        seq,
                    }),
                )
                .unwrap()
        })
        .collect()
}

fn select_rrp(n: &mut Node<'_>, clock: &ManualClock) {
    exchange(n, clock, &[mode(ModeRequest::Config)]);
    let a = acks(&exchange(n, clock, &[set(ROBOT, 1.0)]));
    assert_eq!(a, vec![(ROBOT, 1.0, ParamResult::Ok)]);
    assert_eq!(n.robot().kind(), RobotKind::Rrp);
}

#[test]
fn the_robot_is_chosen_in_config_only_and_swaps_the_rows_served() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    // Init: refused, the RP arm stays
    let a = acks(&exchange(&mut n, &clock, &[set(ROBOT, 1.0)]));
    assert_eq!(a, vec![(ROBOT, 0.0, ParamResult::WrongState)]);
    assert_eq!(n.robot().kind(), RobotKind::Rp);
    exchange(&mut n, &clock, &[mode(ModeRequest::Config)]);
    // an unknown code and a fractional one are refused
    for bad in [3.0, 0.5, -1.0] {
        let a = acks(&exchange(&mut n, &clock, &[set(ROBOT, bad)]));
        assert_eq!(a, vec![(ROBOT, 0.0, ParamResult::OutOfRange)], "{bad}");
    }
    let k_u = id_of(HybridConfig::FIELDS, "k_u");
    let kp_hold = id_of(RrpControl::FIELDS, "kp_hold");
    let m3 = id_of(RrpParams::FIELDS, "m3");
    assert_eq!(
        acks(&exchange(&mut n, &clock, &[set(kp_hold, 10.0)])),
        vec![(kp_hold, 0.0, ParamResult::UnknownParam)]
    );
    let a = acks(&exchange(&mut n, &clock, &[set(ROBOT, 1.0)]));
    assert_eq!(a, vec![(ROBOT, 1.0, ParamResult::Ok)]);
    // the RRP rows now, not the RP ones
    assert_eq!(
        acks(&exchange(&mut n, &clock, &[set(kp_hold, 10.0)])),
        vec![(kp_hold, 10.0, ParamResult::Ok)]
    );
    assert_eq!(
        acks(&exchange(&mut n, &clock, &[set(k_u, 1.0)])),
        vec![(k_u, 0.0, ParamResult::UnknownParam)]
    );
    assert_eq!(n.robot().joints(), 3);
    // choosing the robot in force keeps its settings; another one brings its defaults
    exchange(&mut n, &clock, &[set(ROBOT, 1.0)]);
    assert_eq!(n.robot().param(kp_hold), Some(10.0));
    exchange(&mut n, &clock, &[set(ROBOT, 0.0)]);
    assert_eq!(n.robot().joints(), 2);
    exchange(&mut n, &clock, &[set(ROBOT, 1.0)]);
    assert_eq!(
        n.robot().param(kp_hold),
        Some(RrpControl::default().kp_hold)
    );
    assert_eq!(n.robot().param(m3), Some(RrpParams::default().m3));
    // in Run: refused
    exchange(&mut n, &clock, &[motion(RrpMotionCode::Hold)]);
    let armed = arm(&n);
    exchange(&mut n, &clock, &[armed, mode(ModeRequest::Run)]);
    assert_eq!(n.state(), NodeState::Run);
    let a = acks(&exchange(&mut n, &clock, &[set(ROBOT, 0.0)]));
    assert_eq!(a, vec![(ROBOT, 0.0, ParamResult::WrongState)]);
    assert_eq!(n.robot().kind(), RobotKind::Rrp);
}

#[test]
fn another_robots_setpoint_is_ignored_and_run_needs_the_own_one() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    select_rrp(&mut n, &clock);
    let ignored = n.stats().ignored;
    exchange(
        &mut n,
        &clock,
        &[host(Message::Setpoint(Setpoint {
            u_d: 0.1,
            lambda_d: 0.0,
        }))],
    );
    assert_eq!(n.stats().ignored, ignored + 1);
    // armed (the session's token echoed), still no Run without the robot's own set-point
    let armed = arm(&n);
    exchange(&mut n, &clock, &[armed, mode(ModeRequest::Run)]);
    assert_eq!(n.state(), NodeState::Config, "Run without an RRP set-point");
    exchange(&mut n, &clock, &[motion(RrpMotionCode::Hold)]);
    let armed = arm(&n);
    exchange(&mut n, &clock, &[armed, mode(ModeRequest::Run)]);
    assert_eq!(n.state(), NodeState::Run);
}

/// The host heartbeat that arms `n` (its current arm token echoed).
fn arm(n: &Node<'_>) -> firmware::protocol::CanFrame {
    host(Message::HostHeartbeat(firmware::protocol::HostHeartbeat {
        arm_token: n.arm_token(),
    }))
}

/// U(q) of the RRP arm written from the DH geometry (f64): the COMs at heights dc1 s1,
/// L s1 + dc2 c12 and L s1 - (q3 - dc3) c12 (z2 = (s12, -c12) in the plane).
fn potential(p: &RrpParams, q: [f64; 3]) -> f64 {
    let f = |x: f32| f64::from(x);
    let (s1, c12) = (q[0].sin(), (q[0] + q[1]).cos());
    f(p.g0)
        * (f(p.m1) * f(p.dc1) * s1
            + f(p.m2) * (f(p.l) * s1 + f(p.dc2) * c12)
            + f(p.m3) * (f(p.l) * s1 - (q[2] - f(p.dc3)) * c12))
}

fn gravity(p: &RrpParams, q: [f64; 3]) -> [f64; 3] {
    let h = 1e-6;
    let mut g = [0.0; 3];
    for (i, gi) in g.iter_mut().enumerate() {
        let (mut a, mut b) = (q, q);
        a[i] += h;
        b[i] -= h;
        *gi = (potential(p, a) - potential(p, b)) / (2.0 * h);
    }
    g
}

#[test]
fn the_rrp_hold_at_rest_balances_gravity_and_the_self_motion_starts_and_stops_over_can() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    select_rrp(&mut n, &clock);
    let cfg = RrpControl::default();
    let p = RrpParams::default();
    let q = [cfg.q_hold_1, cfg.q_hold_2, cfg.q_hold_3];
    exchange(&mut n, &clock, &[motion(RrpMotionCode::Hold)]);
    let armed = arm(&n);
    exchange(&mut n, &clock, &[armed, mode(ModeRequest::Run)]);
    assert_eq!(n.state(), NodeState::Run);
    let mut seq = 0u8;
    // the host's heartbeat with every sample set (the node's command timeout)
    let mut step = |n: &mut Node<'_>, extra: &[CanFrame]| {
        let mut frames = extra.to_vec();
        frames.push(arm(n));
        frames.extend(joints(q, seq));
        seq = (seq + 1) & 15;
        exchange(n, &clock, &frames)
    };
    let out = step(&mut n, &[]);
    let tau = out
        .iter()
        .find_map(|m| match m {
            Message::Torque(t) => Some(t.tau),
            _ => None,
        })
        .expect("a torque");
    let g = gravity(&p, q.map(f64::from));
    for (t, g) in tau.iter().zip(g) {
        // the wire's quantum (1 mN m) and f32
        assert!((f64::from(*t) - g).abs() <= 2e-3, "tau {tau:?} vs g {g}");
    }
    // self-motion started over CAN: telemetry says so, p held where it started
    let mut progress = Vec::new();
    for k in 0..30 {
        let extra = if k == 0 {
            vec![motion(RrpMotionCode::SelfMotion)]
        } else {
            vec![]
        };
        for m in step(&mut n, &extra) {
            if let Message::RrpProgress(pr) = m {
                progress.push(pr);
            }
        }
    }
    assert_eq!(n.state(), NodeState::Run);
    let last = progress.last().expect("RrpProgress at the telemetry rate");
    assert_eq!(last.motion, RrpMotionCode::SelfMotion);
    assert!(last.p_err < 1e-5, "p_err {}", last.p_err);
    let u = potential(&p, q.map(f64::from));
    assert!(
        (f64::from(last.u) - u).abs() <= 1e-4 * u.abs(),
        "U {} vs {u}",
        last.u
    );
    assert!(last.dist_q_m > 0.1, "the hold pose is far from q_m");
    // stopped over CAN: a hold again
    let mut stopped = None;
    for k in 0..20 {
        let extra = if k == 0 {
            vec![motion(RrpMotionCode::Stop)]
        } else {
            vec![]
        };
        for m in step(&mut n, &extra) {
            if let Message::RrpProgress(pr) = m {
                stopped = Some(pr.motion);
            }
        }
    }
    assert_eq!(stopped, Some(RrpMotionCode::Stop));
    assert_eq!(n.state(), NodeState::Run);
}

fn pose(command: RrpPoseCommandCode, q: [f32; 3]) -> CanFrame {
    host(Message::RrpPoseCommand(RrpPoseCommand { command, q }))
}

fn report(msgs: &[Message]) -> RrpPoseReport {
    let r: Vec<_> = msgs
        .iter()
        .filter_map(|m| match m {
            Message::RrpPoseReport(r) => Some(*r),
            _ => None,
        })
        .collect();
    assert_eq!(r.len(), 1, "one RrpPoseReport per command: {msgs:?}");
    r[0]
}

/// The static pose where the node's hold toward `q_d` (model `model`, gain kp) balances the
/// true arm `truth`: q = q_d + (g_model(q) - g_true(q)) / kp, by fixed-point iteration (a
/// contraction: |dg/dq| ~ 50 N m/rad < kp), both g from the independent f64 potential.
fn equilibrium(model: &RrpParams, truth: &RrpParams, kp: f64, q_d: [f64; 3]) -> [f64; 3] {
    let mut q = q_d;
    for _ in 0..200 {
        let (gm, gt) = (gravity(model, q), gravity(truth, q));
        for i in 0..3 {
            q[i] = q_d[i] + (gm[i] - gt[i]) / kp;
        }
    }
    q
}

/// The RRP node captures static poses itself and identifies rho_g (seed (4)) with
/// `RhoGIdentifier`: the node's model has a 30 % heavier m3 and a lighter m2 than the arm the
/// joint samples come from (each sample set is the static pose where the node's own hold
/// balances the true arm's gravity, from an independent f64 potential), so the torque it
/// captures is the true g(q), not its model's. Refusals are typed: Goto outside Run, a
/// capture of a moving arm, a rank-deficient set (every pose with q1 + q2 = 0: s12 = 0 leaves
/// rho_g2 undetermined) refused by Solve and Apply with rank 2 and nothing applied; after
/// three general poses Apply switches the hold to the estimate (rows rho_g_1..3 readable by
/// ParamGet), whose torque at an unseen pose is the true arm's gravity there.
#[test]
fn the_rrp_node_identifies_rho_g_from_poses_it_captures_and_refuses_a_rank_deficient_set() {
    use firmware::node::rrp::RrpPoseRows;
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    select_rrp(&mut n, &clock);
    let truth = RrpParams::default();
    let model = RrpParams {
        m2: truth.m2 * 0.8,
        m3: truth.m3 * 1.3,
        ..truth
    };
    let row = |name: &str| id_of(RrpPoseRows::FIELDS, name);
    for (id, v) in [
        (id_of(RrpParams::FIELDS, "m2"), model.m2),
        (id_of(RrpParams::FIELDS, "m3"), model.m3),
        (row("capture_periods"), 20.0),
        (row("v_pose"), 50.0),
        // the commands below between sample sets take a few periods each
        (id_of(NodeConfig::FIELDS, "watchdog_periods"), 1000.0),
    ] {
        assert_eq!(
            acks(&exchange(&mut n, &clock, &[set(id, v)]))[0].2,
            ParamResult::Ok
        );
    }
    // Goto outside Run: refused, typed
    let r = report(&exchange(&mut n, &clock, &[pose(Goto, [0.1, 0.2, 1.0])]));
    assert_eq!(
        (r.reason, r.poses, r.rank),
        (RrpPoseReason::NotRunning, 0, 0)
    );
    exchange(&mut n, &clock, &[motion(RrpMotionCode::Hold)]);
    let armed = arm(&n);
    exchange(&mut n, &clock, &[armed, mode(ModeRequest::Run)]);
    assert_eq!(n.state(), NodeState::Run);
    let kp = f64::from(RrpControl::default().kp_hold);
    let mut seq = 0u8;
    let mut step = |n: &mut Node<'_>, extra: &[CanFrame], q: [f64; 3], qd: [f32; 3]| {
        let mut frames = extra.to_vec();
        frames.push(arm(n));
        frames.extend(joints_moving(q.map(|x| x as f32), qd, seq));
        seq = (seq + 1) & 15;
        exchange(n, &clock, &frames)
    };
    // (a pose command before the run's first step is refused: the hold starts at that step)
    let r = report(&step(
        &mut n,
        &[pose(Capture, [0.0; 3])],
        [0.4, -0.9, 1.2],
        [0.0; 3],
    ));
    assert_eq!(r.reason, RrpPoseReason::NotRunning);
    // one pose: Goto, settle (the ramp), capture over 20 periods; the report of the command
    // (the samples move to the new pose in 40 steps: within the node's joint-jump bound)
    let mut at = [0.4, -0.9, 1.2];
    let mut take = |n: &mut Node<'_>, q_d: [f64; 3], qd: [f32; 3]| -> RrpPoseReport {
        let q = equilibrium(&model, &truth, kp, q_d);
        let target = q_d.map(|x| x as f32);
        let from = at;
        at = q;
        let r = report(&step(n, &[pose(Goto, target)], from, [0.0; 3]));
        assert_eq!(
            r.reason,
            RrpPoseReason::None,
            "{:?} {:?}",
            n.state(),
            n.fault()
        );
        // the set-point ramps at v_pose = 50 rad/s (0.05 a period): after 3 periods a move of
        // more than 0.2 is still under way, after 40 (2 rad) every move of the test is done
        let far = (0..3).any(|i| (f64::from(target[i]) - from[i]).abs() > 0.2);
        for k in 1..=40 {
            let f = f64::from(k) / 40.0;
            let between = [0, 1, 2].map(|i| from[i] + f * (q[i] - from[i]));
            step(n, &[], between, [0.0; 3]);
            if k == 3 && far {
                // a Capture while the set-point ramps is refused as busy
                let r = report(&step(n, &[pose(Capture, [0.0; 3])], between, [0.0; 3]));
                assert_eq!(
                    (r.reason, r.state),
                    (RrpPoseReason::Busy, RrpPoseState::Ramping),
                    "{r:?}"
                );
            }
        }
        let r = report(&step(n, &[pose(Report, [0.0; 3])], q, [0.0; 3]));
        assert_eq!(r.state, RrpPoseState::Idle, "the ramp is over: {r:?}");
        let r = report(&step(n, &[pose(Capture, [0.0; 3])], q, qd));
        assert_eq!(
            (r.reason, r.state),
            (RrpPoseReason::None, RrpPoseState::Capturing)
        );
        // mid-capture (11 of the 20 periods): still capturing, no pose added yet
        for _ in 0..10 {
            step(n, &[], q, qd);
        }
        // a second Capture mid-way is refused as busy, the capture goes on
        let mid = report(&step(n, &[pose(Capture, [0.0; 3])], q, qd));
        if qd == [0.0; 3] {
            assert_eq!(
                (mid.reason, mid.state),
                (RrpPoseReason::Busy, RrpPoseState::Capturing),
                "{mid:?}"
            );
        }
        for _ in 0..14 {
            step(n, &[], q, qd);
        }
        report(&step(n, &[pose(Report, [0.0; 3])], q, [0.0; 3]))
    };
    // a moving arm is not a static pose
    let r = take(&mut n, [0.3, -0.3, 1.0], [0.0, 0.05, 0.0]);
    assert_eq!((r.reason, r.poses), (RrpPoseReason::NotStatic, 0));
    // rank-deficient: q1 + q2 = 0 at every pose
    for q in [[0.3, -0.3, 1.0], [-0.5, 0.5, 1.4]] {
        let r = take(&mut n, q, [0.0; 3]);
        assert_eq!(
            (r.reason, r.state),
            (RrpPoseReason::None, RrpPoseState::Idle)
        );
    }
    for c in [Solve, Apply] {
        let r = report(&exchange(&mut n, &clock, &[pose(c, [0.0; 3])]));
        assert_eq!(
            (r.reason, r.rank, r.poses),
            (RrpPoseReason::RankDeficient, 2, 2)
        );
        assert!(!r.applied && r.rho_g == [0.0; 3], "{r:?}");
    }
    let source = row("rho_g_source");
    let get = |n: &mut Node<'_>, id: u16| {
        let a = acks(&exchange(
            n,
            &clock,
            &[host(Message::ParamGet(ParamGet { param_id: id }))],
        ));
        assert_eq!(a[0].2, ParamResult::Ok);
        a[0].1
    };
    assert_eq!(get(&mut n, source), 0.0, "the model's rho_g stays in force");
    for q in [[0.4, -0.9, 1.2], [1.1, 0.3, 0.8], [-0.7, 1.6, 1.5]] {
        assert_eq!(take(&mut n, q, [0.0; 3]).reason, RrpPoseReason::None);
    }
    let solved = report(&exchange(&mut n, &clock, &[pose(Solve, [0.0; 3])]));
    assert_eq!(
        (solved.reason, solved.rank, solved.poses),
        (RrpPoseReason::None, 3, 5)
    );
    // m3 is rho_g1 itself: the truth, not the model's 1.3 m3
    assert!(
        (solved.rho_g[0] - truth.m3).abs() < 1e-3 * truth.m3,
        "{solved:?}"
    );
    let applied = report(&exchange(&mut n, &clock, &[pose(Apply, [0.0; 3])]));
    assert!(
        applied.applied && applied.reason == RrpPoseReason::None,
        "{applied:?}"
    );
    assert_eq!(get(&mut n, source), 1.0);
    for (i, name) in ["rho_g_1", "rho_g_2", "rho_g_3"].iter().enumerate() {
        let v = get(&mut n, row(name));
        assert!(
            (v - applied.rho_g[i]).abs() <= 1e-5,
            "{name} {v} vs {applied:?}"
        );
    }
    // at an unseen pose held exactly (no PD term) the torque is the true arm's gravity
    let unseen = [-0.2, 2.1, 0.9];
    let g = gravity(&truth, unseen);
    step(
        &mut n,
        &[pose(Goto, unseen.map(|x| x as f32))],
        at,
        [0.0; 3],
    );
    let mut tau = [0.0; 3];
    for k in 1..=60 {
        let f = (f64::from(k) / 40.0).min(1.0);
        let between = [0, 1, 2].map(|i| at[i] + f * (unseen[i] - at[i]));
        if let Some(t) = step(&mut n, &[], between, [0.0; 3])
            .iter()
            .find_map(|m| match m {
                Message::Torque(t) => Some(t.tau),
                _ => None,
            })
        {
            tau = t;
        }
    }
    for (t, g) in tau.iter().zip(g) {
        // the wire's quantum (1 mN m), f32, and q quantised to 1e-6 in the captures
        assert!(
            (f64::from(*t) - g).abs() <= 5e-3 + 1e-3 * g.abs(),
            "tau {tau:?} vs g {g:?}"
        );
    }
    // Reset: the poses forgotten, the model's rho_g back
    let r = report(&exchange(&mut n, &clock, &[pose(Reset, [0.0; 3])]));
    assert_eq!((r.poses, r.rank, r.applied), (0, 0, false));
    assert_eq!(get(&mut n, source), 0.0);
    assert_eq!(n.state(), NodeState::Run);
}

/// The node's saturation count serves every joint of a three-joint robot: the RRP hold with
/// the limits of all three joints, or of joints 2 and 3 only, at 1 mN m (far below gravity)
/// and saturation_max_s = 10 periods sends ten torques clamped to the limits, the eleventh
/// step trips `Saturation`.
#[test]
fn the_rrp_arm_at_its_limits_trips_saturation_after_its_bound() {
    let limit = 1.0e-3;
    for limits in [[limit; 3], [2000.0, limit, limit]] {
        let clock = ManualClock::new(0);
        let mut n = node(&clock);
        select_rrp(&mut n, &clock);
        let rows = [
            (id_of(RrpControl::FIELDS, "tau_max_1"), limits[0]),
            (id_of(RrpControl::FIELDS, "tau_max_2"), limits[1]),
            (id_of(RrpControl::FIELDS, "tau_max_3"), limits[2]),
            (id_of(NodeConfig::FIELDS, "saturation_max_s"), 0.01),
        ];
        let frames: Vec<_> = rows.iter().map(|&(id, v)| set(id, v)).collect();
        assert!(acks(&exchange(&mut n, &clock, &frames))
            .iter()
            .all(|a| a.2 == ParamResult::Ok));
        let cfg = RrpControl::default();
        let q = [cfg.q_hold_1, cfg.q_hold_2, cfg.q_hold_3];
        exchange(&mut n, &clock, &[motion(RrpMotionCode::Hold)]);
        let armed = arm(&n);
        exchange(&mut n, &clock, &[armed, mode(ModeRequest::Run)]);
        assert_eq!(n.state(), NodeState::Run);
        for seq in 0..11u8 {
            let mut frames = vec![arm(&n)];
            frames.extend(joints(q, seq));
            let out = exchange(&mut n, &clock, &frames);
            let tau = out.iter().find_map(|m| match m {
                Message::Torque(t) => Some(t.tau),
                _ => None,
            });
            if seq < 10 {
                assert_eq!(n.state(), NodeState::Run, "step {seq}");
                let tau = tau.expect("a torque");
                for (t, l) in tau.iter().zip(limits).skip(usize::from(limits[0] > limit)) {
                    assert_eq!(t.abs(), l, "step {seq}: {tau:?}");
                }
            } else {
                assert_eq!(n.state(), NodeState::Fault);
                assert_eq!(n.fault(), firmware::protocol::FaultCode::Saturation);
                assert_eq!(tau, Some([0.0; 3]), "the zero torque of the trip");
            }
        }
    }
}

/// End-effector point of the RRP arm written from the DH geometry (f64): link 1 of length L
/// at q1, the prismatic axis z2 = (s12, -c12) at distance q3.
fn point(p: &RrpParams, q: [f64; 3]) -> [f64; 2] {
    let l = f64::from(p.l);
    let (s12, c12) = ((q[0] + q[1]).sin(), (q[0] + q[1]).cos());
    [l * q[0].cos() + q[2] * s12, l * q[0].sin() - q[2] * c12]
}

/// In a hold the progress' |p - p0| is the distance of the measured point from the hold
/// pose's, |k(q) - k(q_hold)|, by the geometry written again in f64, and its distance to q_m
/// the largest of the wrapped angle and the q3 differences (six offsets of the measured pose,
/// some beyond a turn; the wire's 1 um joint quantum).
#[test]
fn the_rrp_progress_reports_the_distance_from_the_held_point() {
    let cfg = RrpControl::default();
    let p = RrpParams::default();
    let q_hold = [cfg.q_hold_1, cfg.q_hold_2, cfg.q_hold_3];
    // the seed's q_m for the held point's x (the model's, checked against the KKT solution
    // elsewhere): the distance's own rule (angles wrapped to [0, pi], the largest of the three)
    // is written again here in f64
    let model = firmware::model::rrp::RrpArm::new(p).unwrap();
    let q_m = {
        let hold = nalgebra::Vector3::new(q_hold[0], q_hold[1], q_hold[2]);
        let p0 = model.k(&hold).unwrap();
        model.q_m(p0.x).unwrap()
    };
    let wrapped = |x: f64| {
        let r = x.rem_euclid(std::f64::consts::TAU);
        r.min(std::f64::consts::TAU - r)
    };
    for dq in [
        [0.01_f32, -0.02, 0.03],
        [-0.2, 0.1, 0.0],
        [0.0, 0.0, -0.25],
        [5.0, 0.0, 0.0],
        [0.0, -4.5, 0.1],
        [7.0, 3.0, 0.0],
    ] {
        let clock = ManualClock::new(0);
        let mut n = node(&clock);
        select_rrp(&mut n, &clock);
        exchange(&mut n, &clock, &[motion(RrpMotionCode::Hold)]);
        let armed = arm(&n);
        exchange(&mut n, &clock, &[armed, mode(ModeRequest::Run)]);
        let q: [f32; 3] = core::array::from_fn(|i| q_hold[i] + dq[i]);
        let mut progress = None;
        for seq in 0..12u8 {
            let mut frames = vec![arm(&n)];
            frames.extend(joints(q, seq));
            for m in exchange(&mut n, &clock, &frames) {
                if let Message::RrpProgress(pr) = m {
                    progress = Some(pr);
                }
            }
        }
        let pr = progress.expect("RrpProgress");
        let (a, b) = (
            point(&p, q.map(f64::from)),
            point(&p, q_hold.map(f64::from)),
        );
        let want = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert!(want > 1e-3);
        assert!(
            (f64::from(pr.p_err) - want).abs() <= 1e-5 * (1.0 + want),
            "dq {dq:?}: p_err {} vs {want}",
            pr.p_err
        );
        let d = [0, 1]
            .map(|i| wrapped(f64::from(q[i]) - f64::from(q_m[i])))
            .into_iter()
            .fold((f64::from(q[2]) - f64::from(q_m[2])).abs(), f64::max);
        assert!(
            (f64::from(pr.dist_q_m) - d).abs() <= 3e-5,
            "dq {dq:?}: dist_q_m {} vs {d}",
            pr.dist_q_m
        );
    }
}

/// Every run enters its motion afresh: a self-motion run at one pose, Stop, and a new
/// self-motion run at another pose holds the new pose's point (|p - p0| ~ 0 there), not the
/// first run's.
#[test]
fn each_rrp_run_enters_its_motion_afresh() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    select_rrp(&mut n, &clock);
    let mut seq = 0u8;
    let mut last_p_err = f32::NAN;
    for q in [[0.4_f32, -0.9, 1.2], [0.9, -0.4, 1.5]] {
        exchange(&mut n, &clock, &[mode(ModeRequest::Config)]);
        exchange(&mut n, &clock, &[motion(RrpMotionCode::SelfMotion)]);
        let armed = arm(&n);
        exchange(&mut n, &clock, &[armed, mode(ModeRequest::Run)]);
        assert_eq!(n.state(), NodeState::Run);
        for _ in 0..12 {
            let mut frames = vec![arm(&n)];
            frames.extend(joints(q, seq));
            seq = (seq + 1) & 15;
            for m in exchange(&mut n, &clock, &frames) {
                if let Message::RrpProgress(pr) = m {
                    last_p_err = pr.p_err;
                }
            }
        }
        assert!(last_p_err < 1e-5, "at {q:?}: p_err {last_p_err}");
        exchange(&mut n, &clock, &[mode(ModeRequest::Stop)]);
    }
}

/// What a node running `robot` sends for the script `steps` (each: frames in, with the arm
/// token's heartbeat first if `true`, then one 1 ms period): torques, acks, telemetry and
/// the heartbeat's identification state (the rest of the heartbeat names the robot).
fn drive<R: Robot>(robot: R, steps: &[(Vec<CanFrame>, bool)]) -> Vec<String> {
    let clock = ManualClock::new(0);
    let mut n = node_support::node_with(&clock, robot);
    let mut out = Vec::new();
    for (frames, with_arm) in steps {
        if *with_arm {
            let hb = host(Message::HostHeartbeat(firmware::protocol::HostHeartbeat {
                arm_token: n.arm_token(),
            }));
            assert!(n.bus_mut().inject(hb));
        }
        for f in frames {
            assert!(n.bus_mut().inject(*f));
        }
        clock.advance(1000);
        n.tick();
        while let Some(f) = n.bus_mut().pop_sent() {
            match Topology::DEFAULT.decode(&f).unwrap().1 {
                Message::Heartbeat(h) => out.push(format!("ident {:?}", h.ident_state)),
                m @ (Message::Torque(_)
                | Message::ParamAck(_)
                | Message::Telemetry(_)
                | Message::LinkIdent(_)) => out.push(format!("{m:?}")),
                _ => {}
            }
        }
    }
    out
}

/// The robot behind the run-time choice behaves as the robot itself, frame for frame: the RP
/// arm (its `Gains` message, a set-point slewed in Run, a second run after Stop) and the
/// payload link (identifying: torques, `LinkIdent`, the heartbeat's identification state).
#[test]
fn the_chosen_robot_sends_what_the_robot_itself_sends() {
    use firmware::model::link::{LinkParams, Payload};
    use firmware::model::rp::RpParams;
    use firmware::node::{LinkControl, LinkRobot, RpRobot};
    use firmware::protocol::{Gains, LinkCommand, LinkCommandCode, Setpoint};
    let sp = |u_d, lambda_d| host(Message::Setpoint(Setpoint { u_d, lambda_d }));
    let (q, qd) = node_support::on_guide(0.8, 0.1);
    let mut rp: Vec<(Vec<CanFrame>, bool)> = vec![
        (vec![mode(ModeRequest::Config)], false),
        (
            vec![host(Message::Gains(Gains {
                k_u: 7.0,
                k_lambda: 9.0,
            }))],
            false,
        ),
        (vec![sp(0.1, 5.0)], false),
        (vec![mode(ModeRequest::Run)], true),
    ];
    for k in 0..30u8 {
        let mut f = node_support::sample(q, qd, k, 4.0).to_vec();
        if k == 10 {
            f.push(sp(1.0, 8.0));
        }
        rp.push((f, true));
    }
    rp.push((vec![mode(ModeRequest::Stop)], false));
    rp.push((vec![mode(ModeRequest::Config)], false));
    rp.push((vec![sp(0.1, 5.0)], false));
    rp.push((vec![mode(ModeRequest::Run)], true));
    for k in 30..40u8 {
        rp.push((node_support::sample(q, qd, k, 4.0).to_vec(), true));
    }
    let own = drive(
        RpRobot::new(RpParams::default(), HybridConfig::default()).unwrap(),
        &rp,
    );
    let chosen = drive(AnyRobot::with_defaults(RobotKind::Rp).unwrap(), &rp);
    assert!(own.iter().filter(|m| m.starts_with("Torque")).count() >= 40);
    assert_eq!(own, chosen);

    let cmd = host(Message::LinkCommand(LinkCommand {
        command: LinkCommandCode::Identify,
    }));
    let mut link: Vec<(Vec<CanFrame>, bool)> = vec![
        (vec![mode(ModeRequest::Config)], false),
        (vec![cmd], false),
        (vec![mode(ModeRequest::Run)], true),
    ];
    for k in 0..700u16 {
        let t = f32::from(k) * 1e-3;
        let js = Topology::DEFAULT
            .encode(
                BusNode::Joint(0),
                &Message::JointState(JointState {
                    q: 0.3 * t,
                    qdot: 0.3,
                    seq: (k & 15) as u8,
                }),
            )
            .unwrap();
        link.push((vec![js], true));
    }
    let own = drive(
        LinkRobot::new(
            LinkParams::default(),
            Payload::default(),
            LinkControl::default(),
        )
        .unwrap(),
        &link,
    );
    let chosen = drive(AnyRobot::with_defaults(RobotKind::Link).unwrap(), &link);
    // (the samples are no plant's: not exciting, but not idle)
    assert!(own.iter().any(|m| m == "ident NotExciting"), "{own:?}");
    assert_eq!(own, chosen);
}

/// A parameter set naming the row `robot` twice is refused whole.
#[test]
fn a_set_with_the_robot_row_twice_is_refused() {
    let mut r = AnyRobot::with_defaults(RobotKind::Rp).unwrap();
    assert_eq!(
        r.set_params(&[(ROBOT, 1.0), (ROBOT, 2.0)]),
        Err((ROBOT, ParamResult::OutOfRange))
    );
    assert_eq!(r.kind(), RobotKind::Rp);
    assert_eq!(r.set_params(&[(ROBOT, 2.0)]), Ok(()));
    assert_eq!(r.kind(), RobotKind::Link);
}
