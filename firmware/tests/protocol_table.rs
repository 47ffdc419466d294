//! Consistency of the message table, and known-answer frames worked out by hand from the
//! documented layout (not from the code's output).
use embedded_can::{Frame, Id, StandardId};
use firmware::protocol::messages::VARIANT_SPECS;
use firmware::protocol::spec::{Encoding, MAX_SIGNALS};
use firmware::protocol::{
    is_fd_length, CanFrame, ErrorCounters, FaultCode, ForceReading, ForceStatus, Heartbeat,
    JointKind, JointState, Message, ModeCommand, ModeRequest, Node, NodeState, Setpoint, Telemetry,
    Topology, TorqueCommand, Unit, MAX_DLC, MESSAGES, PROTOCOL_VERSION,
};

fn is_c_ident(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic())
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

#[test]
fn commands_and_names_are_unique_and_fit_the_id() {
    for (i, a) in MESSAGES.iter().enumerate() {
        assert!(a.cmd <= 31, "{} cmd {}", a.name, a.cmd);
        assert!(is_c_ident(a.name), "{}", a.name);
        for b in MESSAGES.iter().skip(i + 1) {
            assert_ne!(a.cmd, b.cmd, "{} and {} share a command", a.name, b.name);
            assert_ne!(a.name, b.name);
        }
    }
}

#[test]
fn every_message_variant_has_exactly_its_table_row() {
    assert_eq!(VARIANT_SPECS.len(), MESSAGES.len());
    for spec in MESSAGES {
        assert_eq!(
            VARIANT_SPECS
                .iter()
                .filter(|v| core::ptr::eq(**v, spec))
                .count(),
            1,
            "{}",
            spec.name
        );
    }
}

#[test]
fn signals_fit_their_frame_without_overlap_and_their_raw_range_fits_their_width() {
    for m in MESSAGES {
        assert!(is_fd_length(usize::from(m.dlc)) && usize::from(m.dlc) <= MAX_DLC);
        assert!(!m.signals.is_empty() && m.signals.len() <= MAX_SIGNALS);
        let mut used = 0u128;
        for (i, s) in m.signals.iter().enumerate() {
            assert!(is_c_ident(s.name), "{}.{}", m.name, s.name);
            assert!(
                m.signals.iter().skip(i + 1).all(|t| t.name != s.name),
                "{}.{} twice",
                m.name,
                s.name
            );
            assert!((1..=32).contains(&s.len));
            let end = u32::from(s.start) + u32::from(s.len);
            assert!(
                end <= 8 * u32::from(m.dlc),
                "{}.{} past the DLC",
                m.name,
                s.name
            );
            let bits = ((1u128 << s.len) - 1) << s.start;
            assert_eq!(used & bits, 0, "{}.{} overlaps", m.name, s.name);
            used |= bits;
            let unit = match s.unit {
                Unit::Si(u) => u,
                Unit::Joint(q, _) => q.unit(JointKind::Revolute),
            };
            assert!(!s.comment.contains('"') && !unit.contains('"') && !unit.contains('|'));
            match s.encoding {
                Encoding::F32 { min, max } => {
                    assert_eq!(s.len, 32);
                    assert!(min.is_finite() && max.is_finite() && min < max);
                }
                Encoding::Int {
                    signed,
                    scale,
                    raw_min,
                    raw_max,
                    ..
                } => {
                    assert!(scale > 0.0 && raw_min <= raw_max);
                    let (lo, hi) = if signed {
                        (-(1i64 << (s.len - 1)), (1i64 << (s.len - 1)) - 1)
                    } else {
                        (0, (1i64 << s.len) - 1)
                    };
                    assert!(i64::from(raw_min) >= lo && i64::from(raw_max) <= hi);
                    for &(code, _) in s.choices {
                        assert!(i32::from(code) <= raw_max);
                    }
                }
            }
        }
        assert!(!m.comment.contains('"'));
    }
}

#[test]
fn version_byte_opens_heartbeat_and_mode_command() {
    // (and the store commands: a host of another version must not save or erase)
    for name in [
        "Heartbeat",
        "ModeCommand",
        "HostHeartbeat",
        "ConfigSave",
        "ConfigErase",
    ] {
        let m = MESSAGES.iter().find(|m| m.name == name).unwrap();
        let s = m.signals.first().unwrap();
        assert!(s.is_version && s.start == 0 && s.len == 8, "{name}");
    }
    let versioned = MESSAGES
        .iter()
        .flat_map(|m| m.signals.iter())
        .filter(|s| s.is_version)
        .count();
    assert_eq!(versioned, 5);
}

#[test]
fn wire_enums_round_trip_their_codes() {
    for &s in NodeState::ALL {
        assert_eq!(NodeState::from_code(s.code()), Some(s));
    }
    for &(code, name) in FaultCode::CHOICES {
        assert_eq!(format!("{:?}", FaultCode::from_code(code).unwrap()), name);
    }
    assert_eq!(ForceStatus::from_code(3), None);
    assert_eq!(ModeRequest::from_code(4), None);
}

fn frame(id: u16, data: &[u8]) -> CanFrame {
    CanFrame::new(StandardId::new(id).unwrap(), data).unwrap()
}

fn encode(node: Node, msg: Message) -> CanFrame {
    Topology::DEFAULT.encode(node, &msg).unwrap()
}

fn raw_id(f: &CanFrame) -> u32 {
    match f.id() {
        Id::Standard(s) => u32::from(s.as_raw()),
        Id::Extended(e) => e.as_raw(),
    }
}

// Joint 1 is node 8: id = 8 << 5 | 0x10 = 0x110. q = 1.0 rad -> 1_000_000 = 0x0F4240 in 28
// bits; qdot = -0.5 rad/s -> -5000 in 24 bits = 0xFFEC78 at bit 28; seq 3 in bits 52..56.
#[test]
fn joint_state_known_answer() {
    let f = encode(
        Node::Joint(0),
        Message::JointState(JointState {
            q: 1.0,
            qdot: -0.5,
            seq: 3,
        }),
    );
    assert_eq!(raw_id(&f), 0x110);
    assert_eq!(f.data(), &[0x40, 0x42, 0x0F, 0x80, 0xC7, 0xFE, 0x3F]);
    // Third joint: node 10 -> 0x150.
    let f3 = encode(
        Node::Joint(2),
        Message::JointState(JointState {
            q: 0.0,
            qdot: 0.0,
            seq: 0,
        }),
    );
    assert_eq!(raw_id(&f3), 0x150);
}

// Controller node 1, cmd 5: id 0x25, 12 bytes, one torque in the top 24 bits of each 32-bit
// word. seq 7 in bits 0..4; 1.0 N m -> 1000 = 0x0003E8 at bit 8; -1.0 -> 0xFFFC18 at 40; 0 at 72.
#[test]
fn torque_command_known_answer() {
    let f = encode(
        Node::Controller,
        Message::Torque(TorqueCommand {
            tau: [1.0, -1.0, 0.0],
            seq: 7,
        }),
    );
    assert_eq!(raw_id(&f), 0x25);
    assert_eq!(
        f.data(),
        &[0x07, 0xE8, 0x03, 0x00, 0x00, 0x18, 0xFC, 0xFF, 0x00, 0x00, 0x00, 0x00]
    );
}

// Controller node 1, cmd 6: id 0x26, 12 bytes. u = 0.5 m/s -> 50000 (22 bits); e_u = -0.25 ->
// -25000 = 0x3F9E58 at bit 22; lambda = 10 N -> 10000 (24 bits) at 44; e_lambda = -1.5 ->
// 0xFFFA24 at 68; saturated = 0b0101 at 92.
#[test]
fn telemetry_known_answer() {
    let f = encode(
        Node::Controller,
        Message::Telemetry(Telemetry {
            u: 0.5,
            e_u: -0.25,
            lambda: 10.0,
            e_lambda: -1.5,
            saturated: 0b0101,
        }),
    );
    assert_eq!(raw_id(&f), 0x26);
    assert_eq!(
        f.data(),
        &[0x50, 0xC3, 0x00, 0x96, 0xE7, 0x0F, 0x71, 0x02, 0x40, 0xA2, 0xFF, 0x5F]
    );
}

// Force sensor node 16, cmd 0x11: id 0x211. -2.5 N -> -2500 = 0xFFF63C (24 bits);
// status Saturated (1) in bits 24..28, seq 9 in bits 28..32 -> byte 3 = 0x91.
#[test]
fn force_reading_known_answer() {
    let f = encode(
        Node::ForceSensor,
        Message::Force(ForceReading {
            lambda_meas: -2.5,
            status: ForceStatus::Saturated,
            seq: 9,
        }),
    );
    assert_eq!(raw_id(&f), 0x211);
    assert_eq!(f.data(), &[0x3C, 0xF6, 0xFF, 0x91]);
}

// 0.5f32 = 0x3F000000, -2.0f32 = 0xC0000000, little-endian.
#[test]
fn setpoint_known_answer() {
    let f = encode(
        Node::Controller,
        Message::Setpoint(Setpoint {
            u_d: 0.5,
            lambda_d: -2.0,
        }),
    );
    assert_eq!(raw_id(&f), 0x22);
    assert_eq!(f.data(), &[0, 0, 0, 0x3F, 0, 0, 0, 0xC0]);
}

#[test]
fn heartbeat_and_mode_known_answer() {
    let f = encode(
        Node::Controller,
        Message::Heartbeat(Heartbeat {
            state: NodeState::Run,
            fault: FaultCode::Watchdog,
            errors: ErrorCounters {
                length: 1,
                unknown_id: 2,
                version: 3,
                value: 4,
            },
            seq: 200,
            arm_token: 0xBEEF,
            warnings: 5,
            ident_state: firmware::protocol::LinkIdentState::Idle,
        }),
    );
    assert_eq!(raw_id(&f), 0x20);
    assert_eq!(
        f.data(),
        &[PROTOCOL_VERSION, 2, 1, 1, 2, 3, 4, 200, 0xEF, 0xBE, 5, 0]
    );
    let m = encode(
        Node::Controller,
        Message::Mode(ModeCommand {
            request: ModeRequest::ClearFault,
        }),
    );
    assert_eq!(raw_id(&m), 0x21);
    assert_eq!(m.data(), &[PROTOCOL_VERSION, 3]);
}

/// The heartbeat's `ident_state` (appended in protocol 2 without a version change) sits in the
/// low bits of byte 11, which the earlier table left zero (the frame above: byte 11 is 0 for
/// Idle, every other byte as before): a frame of the earlier table (byte 11 zero) decodes as
/// Idle with every other field, and a decoder of the earlier table, which reads only the
/// other signals' bits, sees the same fields in a frame with any `ident_state`.
#[test]
fn the_heartbeat_ident_state_is_additive() {
    use firmware::protocol::LinkIdentState;
    for ident_state in LinkIdentState::ALL.iter().copied() {
        let hb = Heartbeat {
            state: NodeState::Run,
            fault: FaultCode::None,
            errors: ErrorCounters {
                length: 9,
                unknown_id: 8,
                version: 7,
                value: 6,
            },
            seq: 17,
            arm_token: 0x1234,
            warnings: 3,
            ident_state,
        };
        let f = encode(Node::Controller, Message::Heartbeat(hb));
        // byte 11, bits 0..=2 (signal start 88, 3 bits): the state's code, nothing else
        assert_eq!(f.data()[11], ident_state as u8);
        let old = Heartbeat {
            ident_state: LinkIdentState::Idle,
            ..hb
        };
        let mut data = f.data().to_vec();
        assert_eq!(
            &data[..11],
            &encode(Node::Controller, Message::Heartbeat(old)).data()[..11]
        );
        // the earlier table's frame of the same heartbeat: byte 11 zero, read as Idle
        data[11] = 0;
        let (_, back) = Topology::DEFAULT.decode(&frame(0x20, &data)).unwrap();
        assert_eq!(back, Message::Heartbeat(old));
    }
}

#[test]
fn hand_built_frames_decode_to_the_documented_values() {
    let t = Topology::DEFAULT;
    let (node, msg) = t
        .decode(&frame(0x130, &[0x40, 0x42, 0x0F, 0x80, 0xC7, 0xFE, 0x3F]))
        .unwrap();
    assert_eq!(node, Node::Joint(1));
    let Message::JointState(js) = msg else {
        panic!("{msg:?}")
    };
    assert!((js.q - 1.0).abs() < 1e-6 && (js.qdot + 0.5).abs() < 1e-6 && js.seq == 3);
    let (_, msg) = t.decode(&frame(0x211, &[0x3C, 0xF6, 0xFF, 0x91])).unwrap();
    let Message::Force(fr) = msg else {
        panic!("{msg:?}")
    };
    assert!((fr.lambda_meas + 2.5).abs() < 1e-6);
    assert_eq!((fr.status, fr.seq), (ForceStatus::Saturated, 9));
}

/// Every row a controller sends is addressed under the controller's own id (its role): the
/// controller node counts any such frame as a second controller without decoding it
/// (`Topology::decode_inbound`).
#[test]
fn every_controller_output_has_the_controller_role() {
    use firmware::protocol::spec::{Endpoint, Role};
    let outputs: Vec<_> = MESSAGES
        .iter()
        .filter(|m| m.sender == Endpoint::Controller)
        .collect();
    assert!(outputs.len() >= 7, "{} controller outputs", outputs.len());
    for m in outputs {
        assert_eq!(m.role, Role::Controller, "{}", m.name);
        assert!(m.sender.is_controller());
    }
}

/// The controller's inbound decode against the generic decode, and its outbound encode
/// against the generic encode, on 400 000 seeded random frames over every command and node
/// id (half of them of small bytes, half with the protocol's version byte first): the same message and node, or the
/// same error, for every row a controller receives; only the node (`ControllerOutput`), or the
/// same length error, for its own outputs. Every row must decode at least once.
#[test]
fn inbound_decode_and_outbound_encode_agree_with_the_generic_codec() {
    use firmware::protocol::spec::Endpoint;
    use firmware::protocol::{split_id, Inbound};
    use rand::SeedableRng;
    let t = Topology::DEFAULT;
    let mut rng = rand::rngs::StdRng::seed_from_u64(15);
    let mut decoded = std::collections::BTreeSet::new();
    for _ in 0..400_000 {
        let Some((f, spec)) = random_frame(&mut rng) else {
            continue;
        };
        let (node_id, cmd, len) = (
            raw_id(&f) as u16 >> 5,
            raw_id(&f) as u16 & 31,
            f.data().len(),
        );
        let generic = t.decode(&f);
        let inbound = t.decode_inbound(&f);
        let own = spec.is_some_and(|s| s.sender == Endpoint::Controller);
        match (&generic, &inbound) {
            (Ok((n, m)), Ok(Inbound::Message(n2, m2))) => {
                assert!(!own);
                assert_eq!((n, m), (n2, m2));
                decoded.insert(m.spec().name);
            }
            (Ok((n, m)), Ok(Inbound::ControllerOutput(n2))) => {
                assert!(own, "{}", m.spec().name);
                assert_eq!(n, n2);
                assert_eq!(*n2, Node::Controller);
                decoded.insert(m.spec().name);
                // the controller's encode of it is the generic one, bit for bit
                let a: CanFrame = t.encode(Node::Controller, m).unwrap();
                let b: CanFrame = t.encode_outbound(m).unwrap();
                assert_eq!((raw_id(&a), a.data()), (raw_id(&b), b.data()));
            }
            // a value the generic decode refuses in a controller output: not unpacked
            (Err(_), Ok(Inbound::ControllerOutput(n2))) => {
                assert!(own);
                assert_eq!(*n2, Node::Controller);
                assert_eq!(Some(len), spec.map(|s| usize::from(s.dlc)));
            }
            (Err(e), Err(e2)) => assert_eq!(
                e,
                e2,
                "{:?}",
                split_id(StandardId::new(node_id << 5 | cmd).unwrap())
            ),
            other => panic!("{:?} / {:?}: {other:?}", node_id, cmd),
        }
        // what the controller never sends is refused by its encode
        if let Ok((_, m)) = generic {
            if !own {
                let e = t.encode_outbound::<CanFrame>(&m).unwrap_err();
                assert_eq!(
                    e,
                    firmware::protocol::EncodeError::WrongNode {
                        message: m.spec().name
                    }
                );
            }
        }
    }
    assert_every_row_decoded(&decoded);
}

/// Fails unless every row of the table is in `decoded` (a random-frame test that never
/// reached a row proves nothing about it).
fn assert_every_row_decoded(decoded: &std::collections::BTreeSet<&str>) {
    let missing: Vec<_> = MESSAGES
        .iter()
        .filter(|m| !decoded.contains(m.name))
        .map(|m| m.name)
        .collect();
    assert!(missing.is_empty(), "never decoded: {missing:?}");
}

/// A seeded random frame over every command and node id of `Topology::DEFAULT` (and one
/// unknown id), mostly of its row's length: bytes of any value or small ones (valid
/// enumeration codes), half with the protocol's version byte first; `None` for a length CAN FD
/// has no frame of. With the row of its command, if any.
fn random_frame(
    rng: &mut rand::rngs::StdRng,
) -> Option<(CanFrame, Option<&'static firmware::protocol::MessageSpec>)> {
    use rand::Rng;
    let node_id: u16 = [1, 8, 9, 10, 16, 5][rng.random_range(0..6)];
    let cmd: u16 = rng.random_range(0..32);
    let spec = MESSAGES.iter().find(|m| u16::from(m.cmd) == cmd);
    let len = match (spec, rng.random_range(0..8)) {
        (Some(s), 0..=6) => usize::from(s.dlc),
        _ => [0, 1, 8, 12, 16, 64][rng.random_range(0..6)],
    };
    if !is_fd_length(len) {
        return None;
    }
    let small = rng.random_bool(0.5);
    let mut data: Vec<u8> = (0..len)
        .map(|_| {
            if small {
                rng.random_range(0..3)
            } else {
                rng.random()
            }
        })
        .collect();
    if len > 0 && rng.random_bool(0.5) {
        data[0] = PROTOCOL_VERSION;
    }
    Some((frame(node_id << 5 | cmd, &data), spec.copied()))
}

/// The board's codec (robot-protocol's `compact-codec`: every row through the one
/// table-walking `spec::encode_values` / `decode_values`) against the codec unrolled per row
/// (this build's `Message::decode_data` / `encode_data`), on 200 000 seeded random frames:
/// where the unrolled decode gives a message, the shared one gives its values, and packing them
/// gives the unrolled encode's bytes; where the unrolled decode refuses the frame, the shared
/// one refuses it with the same error, or (an enumeration code no variant has, which only the
/// typed message refuses) gives values. Every row must decode at least once.
#[test]
fn the_shared_codec_gives_the_unrolled_codecs_bits_and_errors() {
    use firmware::protocol::spec::{decode_values, encode_values};
    use firmware::protocol::DecodeError;
    use rand::SeedableRng;
    let mut rng = rand::rngs::StdRng::seed_from_u64(16);
    let mut decoded = std::collections::BTreeSet::new();
    for _ in 0..200_000 {
        let Some((f, Some(spec))) = random_frame(&mut rng) else {
            continue;
        };
        let unrolled = Message::decode_data(spec.cmd, f.data()).expect("a row's command");
        let shared = decode_values(spec, f.data());
        match (unrolled, shared) {
            (Ok(m), Ok(values)) => {
                decoded.insert(spec.name);
                assert_eq!(
                    encode_values(spec, &values),
                    m.encode_data(),
                    "{}",
                    spec.name
                );
            }
            (Err(e), Err(e2)) => assert_eq!(e, e2, "{}", spec.name),
            (Err(DecodeError::Value(_)), Ok(_)) => {}
            other => panic!("{}: {other:?}", spec.name),
        }
    }
    assert_every_row_decoded(&decoded);
}
