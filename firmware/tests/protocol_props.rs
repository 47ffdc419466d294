//! Property tests of the protocol: encode -> decode round trip for every message within the
//! documented quantisation, random frames never panic and either decode to in-range values or
//! are refused, and each kind of corruption is refused with its error kind.
use embedded_can::{ExtendedId, Frame, Id, StandardId};
use firmware::protocol::spec::{Encoding, Payload, SignalSpec};
use firmware::protocol::{
    CanFrame, ConfigErase, ConfigSave, DecodeError, ErrorCounters, ErrorKind, FaultCode,
    ForceReading, ForceStatus, Gains, Heartbeat, HostHeartbeat, JointState, LambdaSourceCode,
    LambdaSourceSelect, LinkCommand, LinkCommandCode, LinkIdent, LinkIdentReason, LinkIdentState,
    Message, ModeCommand, ModeRequest, Node, NodeState, ParamAck, ParamGet, ParamResult, ParamSet,
    RrpMotion, RrpMotionCode, RrpPoseCommand, RrpPoseCommandCode, RrpPoseReason, RrpPoseReport,
    RrpPoseState, RrpProgress, Setpoint, Telemetry, Topology, TorqueCommand, ValueError, MESSAGES,
};
use proptest::prelude::*;
use proptest::sample::select;

fn in_range(sig: &SignalSpec) -> (f32, f32) {
    sig.encoding.range()
}

/// Uniform value of a signal's documented range, written from the docs' ranges.
fn value(lo: f32, hi: f32) -> impl Strategy<Value = f32> {
    lo..=hi
}

fn message() -> impl Strategy<Value = (Node, Message)> {
    let c = Node::Controller;
    prop_oneof![
        (
            select(NodeState::ALL),
            select(FaultCode::ALL),
            any::<[u8; 6]>(),
            any::<u16>()
        )
            .prop_map(
                move |(state, fault, [a, b, d, e, seq, warnings], arm_token)| (
                    c,
                    Message::Heartbeat(Heartbeat {
                        state,
                        fault,
                        errors: ErrorCounters {
                            length: a,
                            unknown_id: b,
                            version: d,
                            value: e
                        },
                        seq,
                        arm_token,
                        warnings,
                        ident_state: firmware::protocol::LinkIdentState::ALL
                            [usize::from(seq) % firmware::protocol::LinkIdentState::ALL.len()],
                    })
                )
            ),
        select(ModeRequest::ALL)
            .prop_map(move |request| (c, Message::Mode(ModeCommand { request }))),
        Just((c, Message::ConfigSave(ConfigSave))),
        Just((c, Message::ConfigErase(ConfigErase))),
        (value(-10.0, 10.0), value(-1000.0, 1000.0))
            .prop_map(move |(u_d, lambda_d)| (c, Message::Setpoint(Setpoint { u_d, lambda_d }))),
        (value(0.0, 1e4), value(0.0, 1e4))
            .prop_map(move |(k_u, k_lambda)| (c, Message::Gains(Gains { k_u, k_lambda }))),
        select(LambdaSourceCode::ALL)
            .prop_map(move |source| (c, Message::LambdaSource(LambdaSourceSelect { source }))),
        (
            [
                value(-8388.607, 8388.607),
                value(-8388.607, 8388.607),
                value(-8388.607, 8388.607)
            ],
            0u8..16
        )
            .prop_map(move |(tau, seq)| (c, Message::Torque(TorqueCommand { tau, seq }))),
        (
            value(-20.971_51, 20.971_51),
            value(-20.971_51, 20.971_51),
            value(-8388.607, 8388.607),
            value(-8388.607, 8388.607),
            0u8..16
        )
            .prop_map(move |(u, e_u, lambda, e_lambda, saturated)| (
                c,
                Message::Telemetry(Telemetry {
                    u,
                    e_u,
                    lambda,
                    e_lambda,
                    saturated
                })
            )),
        (any::<u16>(), value(-1e6, 1e6)).prop_map(move |(param_id, value)| (
            c,
            Message::ParamSet(ParamSet { param_id, value })
        )),
        any::<u16>().prop_map(move |param_id| (c, Message::ParamGet(ParamGet { param_id }))),
        (any::<u16>(), value(-1e6, 1e6), select(ParamResult::ALL)).prop_map(
            move |(param_id, value, result)| (
                c,
                Message::ParamAck(ParamAck {
                    param_id,
                    value,
                    result
                })
            )
        ),
        (
            0u8..3,
            value(-134.217_73, 134.217_73),
            value(-838.8607, 838.8607),
            0u8..16
        )
            .prop_map(|(j, q, qdot, seq)| (
                Node::Joint(j),
                Message::JointState(JointState { q, qdot, seq })
            )),
        (
            value(-8388.607, 8388.607),
            select(ForceStatus::ALL),
            0u8..16
        )
            .prop_map(|(lambda_meas, status, seq)| (
                Node::ForceSensor,
                Message::Force(ForceReading {
                    lambda_meas,
                    status,
                    seq
                })
            )),
        select(RrpMotionCode::ALL)
            .prop_map(move |motion| (c, Message::RrpMotion(RrpMotion { motion }))),
        (
            value(-1.0e6, 1.0e6),
            value(0.0, 1.0e6),
            value(-83.88607, 83.88607),
            select(RrpMotionCode::ALL)
        )
            .prop_map(move |(u, p_err, dist_q_m, motion)| (
                c,
                Message::RrpProgress(RrpProgress {
                    u,
                    p_err,
                    dist_q_m,
                    motion
                })
            )),
        any::<u16>()
            .prop_map(move |arm_token| (c, Message::HostHeartbeat(HostHeartbeat { arm_token }))),
        select(LinkCommandCode::ALL)
            .prop_map(move |command| (c, Message::LinkCommand(LinkCommand { command }))),
        (
            (value(-1.0e6, 1.0e6), value(-1.0e6, 1.0e6)),
            (value(0.0, 0.040_95), value(0.0, 0.004_095)),
            (select(LinkIdentState::ALL), select(LinkIdentReason::ALL)),
            (any::<bool>(), any::<bool>())
        )
            .prop_map(
                move |(
                    (theta_1, theta_2),
                    (se_1, se_2),
                    (state, reason),
                    (horizontal, applied),
                )| (
                    c,
                    Message::LinkIdent(LinkIdent {
                        theta_1,
                        theta_2,
                        se_1,
                        se_2,
                        state,
                        reason,
                        horizontal,
                        applied
                    })
                )
            ),
        (
            select(RrpPoseCommandCode::ALL),
            [
                value(-134.217_73, 134.217_73),
                value(-134.217_73, 134.217_73),
                value(-134.217_73, 134.217_73)
            ]
        )
            .prop_map(move |(command, [q1, q2, q3])| (
                c,
                Message::RrpPoseCommand(RrpPoseCommand {
                    command,
                    q: [q1, q2, q3]
                })
            )),
        (
            [
                value(-335.544_3, 335.544_3),
                value(-335.544_3, 335.544_3),
                value(-335.544_3, 335.544_3)
            ],
            (select(RrpPoseCommandCode::ALL), select(RrpPoseReason::ALL)),
            (select(RrpPoseState::ALL), 0u8..4, any::<bool>(), 0u8..64)
        )
            .prop_map(
                move |([r1, r2, r3], (command, reason), (state, rank, applied, poses))| (
                    c,
                    Message::RrpPoseReport(RrpPoseReport {
                        rho_g: [r1, r2, r3],
                        command,
                        reason,
                        state,
                        rank,
                        applied,
                        poses
                    })
                )
            ),
    ]
}

/// Per-signal physical values of a message, via its payload type.
fn values_of(m: &Message) -> [f32; firmware::protocol::spec::MAX_SIGNALS] {
    match m {
        Message::Heartbeat(p) => p.to_values(),
        Message::Mode(p) => p.to_values(),
        Message::Setpoint(p) => p.to_values(),
        Message::Gains(p) => p.to_values(),
        Message::LambdaSource(p) => p.to_values(),
        Message::Torque(p) => p.to_values(),
        Message::Telemetry(p) => p.to_values(),
        Message::ParamSet(p) => p.to_values(),
        Message::ParamGet(p) => p.to_values(),
        Message::ParamAck(p) => p.to_values(),
        Message::JointState(p) => p.to_values(),
        Message::Force(p) => p.to_values(),
        Message::ConfigSave(p) => p.to_values(),
        Message::ConfigErase(p) => p.to_values(),
        Message::RrpMotion(p) => p.to_values(),
        Message::RrpProgress(p) => p.to_values(),
        Message::HostHeartbeat(p) => p.to_values(),
        Message::LinkCommand(p) => p.to_values(),
        Message::LinkIdent(p) => p.to_values(),
        Message::RrpPoseCommand(p) => p.to_values(),
        Message::RrpPoseReport(p) => p.to_values(),
    }
}

/// The documented quantisation bound: half a quantum plus f32 rounding; exact for f32.
fn tolerance(sig: &SignalSpec, v: f32) -> f32 {
    match sig.encoding {
        Encoding::Int { scale, .. } => 0.5 * scale + 2.0 * f32::EPSILON * v.abs(),
        Encoding::F32 { .. } => 0.0,
    }
}

fn assert_close(sent: &Message, got: &Message) -> Result<(), TestCaseError> {
    prop_assert!(core::ptr::eq(sent.spec(), got.spec()));
    let (a, b) = (values_of(sent), values_of(got));
    for ((sig, x), y) in sent.spec().signals.iter().zip(a).zip(b) {
        prop_assert!(
            (x - y).abs() <= tolerance(sig, x),
            "{}.{}: sent {x}, got {y}",
            sent.spec().name,
            sig.name
        );
    }
    Ok(())
}

fn std_id(id: u16) -> StandardId {
    StandardId::new(id).unwrap()
}

fn frame_id(f: &CanFrame) -> u16 {
    match f.id() {
        Id::Standard(s) => s.as_raw(),
        Id::Extended(_) => panic!("extended"),
    }
}

/// Every frame id of the default topology.
fn valid_ids() -> Vec<u16> {
    let mut ids = Vec::new();
    firmware::protocol::topology::for_each_instance(&T, |i| {
        ids.push(i.frame_id);
        Ok::<(), ()>(())
    })
    .unwrap();
    ids
}

/// (message index, signal index) of every signal of the table.
fn all_signals() -> Vec<(usize, usize)> {
    MESSAGES
        .iter()
        .enumerate()
        .flat_map(|(m, spec)| (0..spec.signals.len()).map(move |s| (m, s)))
        .collect()
}

const T: Topology = Topology::DEFAULT;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn every_message_round_trips_within_its_quantum((node, msg) in message()) {
        let f: CanFrame = T.encode(node, &msg).unwrap();
        prop_assert_eq!(f.dlc(), usize::from(msg.spec().dlc));
        let (node2, msg2) = T.decode(&f).unwrap();
        prop_assert_eq!(node2, node);
        assert_close(&msg, &msg2)?;
        // Decoded values are themselves encodable and decode to within one more quantum.
        let f2: CanFrame = T.encode(node2, &msg2).unwrap();
        let (_, msg3) = T.decode(&f2).unwrap();
        assert_close(&msg2, &msg3)?;
    }

    #[test]
    fn random_frames_never_panic_and_decode_only_to_in_range_values(
        id in prop_oneof![0u16..0x800, select(valid_ids())],
        ext in prop::option::weighted(0.05, 0u32..0x2000_0000),
        remote in prop::bool::weighted(0.05),
        data in prop_oneof![prop::collection::vec(any::<u8>(), 0..=8), (select(vec![1usize, 2, 4, 6, 7, 8, 12])).prop_flat_map(|n| prop::collection::vec(any::<u8>(), n))],
    ) {
        let f = match (ext, remote) {
            (Some(e), _) => CanFrame::new(ExtendedId::new(e).unwrap(), &data).unwrap(),
            (None, true) => CanFrame::new_remote(std_id(id), data.len().min(8)).unwrap(),
            (None, false) => CanFrame::new(std_id(id), &data).unwrap(),
        };
        match T.decode(&f) {
            Ok((node, msg)) => {
                prop_assert!(ext.is_none() && !remote);
                let spec = msg.spec();
                for (sig, v) in spec.signals.iter().zip(values_of(&msg)) {
                    let (lo, hi) = in_range(sig);
                    prop_assert!(v.is_finite() && lo <= v && v <= hi, "{}.{} = {v}", spec.name, sig.name);
                }
                // What was accepted can be sent again under the same id and length.
                let again: CanFrame = T.encode(node, &msg).unwrap();
                prop_assert_eq!(frame_id(&again), id);
                prop_assert_eq!(again.dlc(), data.len());
            }
            Err(e) => {
                // Display works and the kind matches the variant.
                prop_assert!(!e.to_string().is_empty());
                let kind = e.kind();
                let expected = match e {
                    DecodeError::WrongLength { .. } => ErrorKind::Length,
                    DecodeError::WrongVersion { .. } => ErrorKind::Version,
                    DecodeError::Value(_) => ErrorKind::Value,
                    _ => ErrorKind::UnknownId,
                };
                prop_assert_eq!(kind, expected);
                if ext.is_some() || remote {
                    prop_assert_eq!(kind, ErrorKind::UnknownId);
                }
            }
        }
    }

    #[test]
    fn a_wrong_length_is_refused_as_length((node, msg) in message(), len in select(vec![0usize, 1, 2, 3, 4, 5, 6, 7, 8, 12])) {
        let good: CanFrame = T.encode(node, &msg).unwrap();
        prop_assume!(len != good.dlc());
        let mut data = [0u8; 12];
        data[..good.dlc()].copy_from_slice(good.data());
        let bad = CanFrame::new(std_id(frame_id(&good)), &data[..len]).unwrap();
        let e = T.decode(&bad).unwrap_err();
        prop_assert_eq!(e.kind(), ErrorKind::Length, "{}", e);
    }

    #[test]
    fn an_unknown_command_or_node_is_refused_as_unknown_id((node, msg) in message(), other in 0u8..64, cmd in 0u8..32) {
        let good: CanFrame = T.encode(node, &msg).unwrap();
        let id = frame_id(&good);
        // Same payload under another command that no message uses.
        if MESSAGES.iter().all(|m| m.cmd != cmd) {
            let bad = CanFrame::new(std_id((id & !0x1F) | u16::from(cmd)), good.data()).unwrap();
            let e = T.decode(&bad).unwrap_err();
            prop_assert!(matches!(e, DecodeError::UnknownCmd { .. }), "{e}");
            prop_assert_eq!(e.kind(), ErrorKind::UnknownId);
        }
        // Same command under a node id whose role does not carry it.
        let role_ok = match T.node(firmware::protocol::NodeId::new(other).unwrap()) {
            Some(n) => n.role() == msg.spec().role,
            None => false,
        };
        if !role_ok {
            let bad = CanFrame::new(std_id((u16::from(other) << 5) | (id & 0x1F)), good.data()).unwrap();
            let e = T.decode(&bad).unwrap_err();
            prop_assert!(matches!(e, DecodeError::UnknownNode { .. }), "{e}");
            prop_assert_eq!(e.kind(), ErrorKind::UnknownId);
        }
    }

    #[test]
    fn another_protocol_version_is_refused_as_version(
        version in any::<u8>(), request in select(ModeRequest::ALL), state in select(NodeState::ALL), hb in any::<bool>(),
    ) {
        prop_assume!(version != firmware::protocol::PROTOCOL_VERSION);
        let node = Node::Controller;
        let msg = if hb {
            Message::Heartbeat(Heartbeat { state, fault: FaultCode::None, errors: ErrorCounters::default(), seq: 0, arm_token: 0, warnings: 0, ident_state: firmware::protocol::LinkIdentState::Idle })
        } else {
            Message::Mode(ModeCommand { request })
        };
        let good: CanFrame = T.encode(node, &msg).unwrap();
        let mut data = good.data().to_vec();
        data[0] = version;
        let e = T.decode(&CanFrame::new(std_id(frame_id(&good)), &data).unwrap()).unwrap_err();
        prop_assert_eq!(e, DecodeError::WrongVersion { message: msg.spec().name, expected: 2, seen: version });
        prop_assert_eq!(e.kind(), ErrorKind::Version);
    }

    #[test]
    fn non_finite_or_out_of_range_floats_are_refused_both_ways(
        bits in any::<u32>(), which in 0usize..2,
    ) {
        // Setpoint carries two f32 signals; put arbitrary bits in one of them.
        let good: CanFrame = T.encode(Node::Controller, &Message::Setpoint(Setpoint { u_d: 0.0, lambda_d: 0.0 })).unwrap();
        let mut data = good.data().to_vec();
        data[4 * which..4 * which + 4].copy_from_slice(&bits.to_le_bytes());
        let v = f32::from_bits(bits);
        let (lo, hi) = if which == 0 { (-10.0, 10.0) } else { (-1000.0, 1000.0) };
        let res = T.decode(&CanFrame::new(std_id(frame_id(&good)), &data).unwrap());
        if v.is_finite() && (lo..=hi).contains(&v) {
            prop_assert!(res.is_ok(), "{:?}", res);
        } else {
            let e = res.unwrap_err();
            prop_assert_eq!(e.kind(), ErrorKind::Value);
            if v.is_finite() {
                prop_assert!(matches!(e, DecodeError::Value(ValueError::OutOfRange { .. })), "{e}");
            } else {
                prop_assert!(matches!(e, DecodeError::Value(ValueError::NonFinite { .. })), "{e}");
            }
            // And the encoder refuses the same value.
            let sp = if which == 0 { Setpoint { u_d: v, lambda_d: 0.0 } } else { Setpoint { u_d: 0.0, lambda_d: v } };
            let enc: Result<CanFrame, _> = T.encode(Node::Controller, &Message::Setpoint(sp));
            prop_assert!(enc.is_err(), "{:?}", enc);
        }
    }

    #[test]
    fn every_signal_refuses_out_of_range_and_non_finite_values(
        (m, s) in select(all_signals()), excess in 1e-3f32..1e6, above in any::<bool>(),
        nan in prop::sample::select(vec![f32::NAN, f32::INFINITY, f32::NEG_INFINITY]),
    ) {
        let spec = MESSAGES[m];
        let sig = &spec.signals[s];
        let (lo, hi) = sig.encoding.range();
        // Beyond the range by more than rounding can explain.
        let v = if above { hi + excess.max(hi.abs() * 1e-5) } else { lo - excess.max(lo.abs() * 1e-5) };
        prop_assert!(matches!(sig.to_raw(spec.name, v), Err(ValueError::OutOfRange { .. })), "{}.{} = {v}", spec.name, sig.name);
        let r = sig.to_raw(spec.name, nan);
        prop_assert!(matches!(r, Err(ValueError::NonFinite { .. })), "{:?}", r);
    }

    #[test]
    fn integer_raw_codes_outside_the_table_are_refused_as_value(
        raw_q in prop::sample::select(vec![0x800_0000u32]), status in 3u8..16, seq in 0u8..16,
    ) {
        // JointState.q: the most negative 28-bit code is outside the symmetric range.
        let data = [raw_q as u8, (raw_q >> 8) as u8, (raw_q >> 16) as u8, (raw_q >> 24) as u8, 0, 0, 0];
        let e = T.decode(&CanFrame::new(std_id(0x110), &data).unwrap()).unwrap_err();
        prop_assert!(matches!(e, DecodeError::Value(ValueError::OutOfRange { signal: "q", .. })), "{e}");
        // ForceReading.status: codes 3..15 name no status.
        let data = [0, 0, 0, status | (seq << 4)];
        let e = T.decode(&CanFrame::new(std_id(0x211), &data).unwrap()).unwrap_err();
        prop_assert!(matches!(e, DecodeError::Value(ValueError::InvalidChoice { signal: "status", .. })), "{e}");
        prop_assert_eq!(e.kind(), ErrorKind::Value);
    }
}

#[test]
fn extended_and_remote_frames_are_refused_as_unknown_id() {
    let e = T
        .decode(&CanFrame::new(ExtendedId::new(0x110).unwrap(), &[0; 6]).unwrap())
        .unwrap_err();
    assert_eq!(e, DecodeError::ExtendedId { raw: 0x110 });
    let e = T
        .decode(&CanFrame::new_remote(std_id(0x110), 6).unwrap())
        .unwrap_err();
    assert_eq!(e, DecodeError::RemoteFrame { id: 0x110 });
    assert_eq!(e.kind(), ErrorKind::UnknownId);
}

#[test]
fn encoder_refuses_wrong_node_and_sequence_overflow() {
    let js = Message::JointState(JointState {
        q: 0.0,
        qdot: 0.0,
        seq: 0,
    });
    let r: Result<CanFrame, _> = T.encode(Node::Controller, &js);
    assert!(r.is_err());
    let r: Result<CanFrame, _> = T.encode(Node::Joint(3), &js);
    assert_eq!(
        r.unwrap_err(),
        firmware::protocol::EncodeError::NoSuchJoint { joint: 3 }
    );
    let bad_seq = Message::JointState(JointState {
        q: 0.0,
        qdot: 0.0,
        seq: 16,
    });
    let r: Result<CanFrame, _> = T.encode(Node::Joint(0), &bad_seq);
    assert!(r.is_err());
    // the torque command's seq is the sample's 4-bit one (v1 took 0..=255, a tick counter)
    let bad_seq = Message::Torque(TorqueCommand {
        tau: [0.0; 3],
        seq: 16,
    });
    let r: Result<CanFrame, _> = T.encode(Node::Controller, &bad_seq);
    assert!(r.is_err());
}

#[test]
fn error_counters_count_each_kind_and_saturate() {
    let mut c = ErrorCounters::default();
    for _ in 0..300 {
        c.record(ErrorKind::Length);
    }
    c.record(ErrorKind::Version);
    c.record(ErrorKind::Value);
    c.record(ErrorKind::Value);
    assert_eq!((c.length, c.unknown_id, c.version, c.value), (255, 0, 1, 2));
    assert_eq!(c.get(ErrorKind::Value), 2);
}

#[test]
fn topology_refuses_duplicate_ids() {
    use firmware::protocol::NodeId;
    let n = |i| NodeId::new(i).unwrap();
    assert!(Topology::new(n(1), [n(2), n(3), n(4)], n(5)).is_ok());
    assert!(Topology::new(n(1), [n(2), n(1), n(4)], n(5)).is_err());
    assert!(NodeId::new(64).is_none());
}

/// Telemetry marks what it clamps: a value inside its range goes as it is with its flag clear;
/// one beyond goes at the bound, a non-finite one as 0, each with its own flag set (the ranges
/// written from the documented layout: 22 bits at 1e-5 m/s, 24 bits at 1 mN).
#[test]
fn telemetry_flags_every_saturated_value() {
    let u_max = 2_097_151.0 * 1e-5_f64;
    let l_max = 8_388_607.0 * 1e-3_f64;
    let t = Telemetry::saturating([0.25, 5.0e3, -9000.0, f32::NAN]);
    assert_eq!(t.saturated, 0b1110);
    assert_eq!(t.u, 0.25);
    assert!((f64::from(t.e_u) - u_max).abs() < 1e-5, "{}", t.e_u);
    assert!((f64::from(t.lambda) + l_max).abs() < 1e-3, "{}", t.lambda);
    assert_eq!(t.e_lambda, 0.0);
    let ok = Telemetry::saturating([-20.0, 20.0, 8000.0, -8000.0]);
    assert_eq!(ok.saturated, 0);
    assert_eq!(
        (ok.u, ok.e_u, ok.lambda, ok.e_lambda),
        (-20.0, 20.0, 8000.0, -8000.0)
    );
    // the flags survive the wire
    for x in [ok, t] {
        let f: CanFrame = T.encode(Node::Controller, &Message::Telemetry(x)).unwrap();
        let (_, Message::Telemetry(back)) = T.decode(&f).unwrap() else {
            panic!("not telemetry")
        };
        assert_eq!(back.saturated, x.saturated);
    }
    // e_u = 5 m/s (u_d = 5) now fits: the v1 wire clamped it at 3.2767 without a flag
    assert_eq!(Telemetry::saturating([0.0, 5.0, 0.0, 0.0]).saturated, 0);
}

/// Torques of the RRP arm (272..420 N m in the scenarios) and of a user's arm up to 1000 N m,
/// positions of +-100 rad or m: on the wire at 1 mN m and 1 urad (v1 refused all of them).
#[test]
fn the_wire_carries_every_robot() {
    for tau in [272.0_f32, -420.0, 1000.0, -1000.0] {
        let cmd = TorqueCommand {
            tau: [tau, -tau, 0.001],
            seq: 15,
        };
        let f: CanFrame = T.encode_torque(&cmd).unwrap();
        let (_, Message::Torque(back)) = T.decode(&f).unwrap() else {
            panic!("not a torque command")
        };
        for (a, b) in back.tau.iter().zip(cmd.tau) {
            assert!(
                (a - b).abs() <= 0.0005 + 2.0 * f32::EPSILON * b.abs(),
                "{a} vs {b}"
            );
        }
    }
    for q in [100.0_f32, -100.0, 8.5] {
        let js = JointState {
            q,
            qdot: -100.0,
            seq: 1,
        };
        let f: CanFrame = T.encode(Node::Joint(2), &Message::JointState(js)).unwrap();
        let (_, back) = T.decode_joint_state(&f).unwrap();
        assert!((back.q - q).abs() <= 0.5e-6 + 2.0 * f32::EPSILON * q.abs());
        assert!((back.qdot + 100.0).abs() <= 0.5e-4 + 2.0 * f32::EPSILON * 100.0);
    }
    // the torque command's seq is the sample's 4-bit seq: 16 and above are refused
    let bad = TorqueCommand {
        tau: [0.0; 3],
        seq: 16,
    };
    assert!(T.encode_torque::<CanFrame>(&bad).is_err());
}

/// The node's refusal of an extended-id frame holds for every message's id: a 29-bit 0x110
/// is not joint 1's state (the DBC marks its messages as standard-id CAN FD frames).
#[test]
fn extended_ids_are_refused_for_every_message() {
    for id in valid_ids() {
        let good: CanFrame = T
            .encode(
                Node::Joint(0),
                &Message::JointState(JointState {
                    q: 0.0,
                    qdot: 0.0,
                    seq: 0,
                }),
            )
            .unwrap();
        let f = CanFrame::new(ExtendedId::new(u32::from(id)).unwrap(), good.data()).unwrap();
        assert!(matches!(T.decode(&f), Err(DecodeError::ExtendedId { .. })));
        assert!(T.decode_joint_state(&f).is_none());
    }
}
