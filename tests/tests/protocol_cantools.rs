//! Cross-check of the firmware's CAN encoding with an independent decoder: frames encoded by
//! `firmware::protocol` from random values are decoded by cantools (PyPI) with
//! `docs/robot.dbc`; every signal must match the value that was sent within the documented
//! quantum, and cantools' reading of the DBC must match the Rust table; a parameter id decodes
//! to the name of its row in the configuration description. FAILS (never skips) when python3
//! or cantools is missing: run `scripts/setup`.
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::Command;

use firmware::config::{self, Field};
use firmware::protocol::embedded_can::{Frame, Id};
use firmware::protocol::profile::RP;
use firmware::protocol::spec::Encoding;
use firmware::protocol::{
    CanFrame, ErrorCounters, FaultCode, ForceReading, ForceStatus, Gains, Heartbeat, JointState,
    LambdaSourceCode, LambdaSourceSelect, LinkCommand, LinkCommandCode, LinkIdent, LinkIdentReason,
    LinkIdentState, Message, ModeCommand, ModeRequest, Node, NodeState, ParamAck, ParamGet,
    ParamResult, ParamSet, RrpMotion, RrpMotionCode, RrpPoseCommand, RrpPoseCommandCode,
    RrpPoseReason, RrpPoseReport, RrpPoseState, RrpProgress, Setpoint, Telemetry, Topology,
    TorqueCommand, MESSAGES, PROTOCOL_VERSION,
};
use serde_json::Value;

/// splitmix64: a small deterministic generator (no dependency).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi] (f32).
    fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        let u = (self.next() >> 40) as f32 / (1u64 << 24) as f32;
        (lo + (hi - lo) * u).clamp(lo, hi)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len() as u64) as usize]
    }
}

/// One test message: its node, the message, and the signal values it must decode to
/// (written from the documented layout, independently of `Payload::to_values`).
type Case = (Node, Message, Vec<(&'static str, f64)>);

fn f<T: Into<f64>>(x: T) -> f64 {
    x.into()
}

fn random_case(r: &mut Rng) -> Case {
    let c = Node::Controller;
    match r.below(21) {
        // the store commands (persist): the version byte only
        12 => (
            c,
            Message::ConfigSave(firmware::protocol::ConfigSave),
            vec![("version", f(PROTOCOL_VERSION))],
        ),
        13 => (
            c,
            Message::ConfigErase(firmware::protocol::ConfigErase),
            vec![("version", f(PROTOCOL_VERSION))],
        ),
        14 => {
            let motion = r.pick(RrpMotionCode::ALL);
            let v = vec![("motion", f(motion as u8))];
            (c, Message::RrpMotion(RrpMotion { motion }), v)
        }
        15 => {
            let (u, p_err) = (r.uniform(-1e6, 1e6), r.uniform(0.0, 1e6));
            let dist_q_m = r.uniform(-83.886_07, 83.886_07);
            let motion = r.pick(RrpMotionCode::ALL);
            let v = vec![
                ("U", f(u)),
                ("p_err", f(p_err)),
                ("dist_q_m", f(dist_q_m)),
                ("motion", f(motion as u8)),
            ];
            let p = RrpProgress {
                u,
                p_err,
                dist_q_m,
                motion,
            };
            (c, Message::RrpProgress(p), v)
        }
        17 => {
            let command = r.pick(LinkCommandCode::ALL);
            let v = vec![("command", f(command as u8))];
            (c, Message::LinkCommand(LinkCommand { command }), v)
        }
        18 => {
            let (theta_1, theta_2) = (r.uniform(-1e6, 1e6), r.uniform(-1e6, 1e6));
            let (se_1, se_2) = (r.uniform(0.0, 0.040_95), r.uniform(0.0, 0.004_095));
            let (state, reason) = (r.pick(LinkIdentState::ALL), r.pick(LinkIdentReason::ALL));
            let (horizontal, applied) = (r.pick(&[false, true]), r.pick(&[false, true]));
            let v = vec![
                ("theta_1", f(theta_1)),
                ("theta_2", f(theta_2)),
                ("se_1", f(se_1)),
                ("se_2", f(se_2)),
                ("state", f(state as u8)),
                ("reason", f(reason as u8)),
                ("horizontal", f(u8::from(horizontal))),
                ("applied", f(u8::from(applied))),
            ];
            let p = LinkIdent {
                theta_1,
                theta_2,
                se_1,
                se_2,
                state,
                reason,
                horizontal,
                applied,
            };
            (c, Message::LinkIdent(p), v)
        }
        19 => {
            let command = r.pick(RrpPoseCommandCode::ALL);
            let q = [0; 3].map(|_| r.uniform(-134.217_73, 134.217_73));
            let v = vec![
                ("command", f(command as u8)),
                ("q_1", f(q[0])),
                ("q_2", f(q[1])),
                ("q_3", f(q[2])),
            ];
            (c, Message::RrpPoseCommand(RrpPoseCommand { command, q }), v)
        }
        20 => {
            let rho_g = [0; 3].map(|_| r.uniform(-335.544_3, 335.544_3));
            let (command, reason) = (r.pick(RrpPoseCommandCode::ALL), r.pick(RrpPoseReason::ALL));
            let state = r.pick(RrpPoseState::ALL);
            let (rank, poses) = (r.below(4) as u8, r.below(64) as u8);
            let applied = r.pick(&[false, true]);
            let v = vec![
                ("rho_g_1", f(rho_g[0])),
                ("rho_g_2", f(rho_g[1])),
                ("rho_g_3", f(rho_g[2])),
                ("command", f(command as u8)),
                ("reason", f(reason as u8)),
                ("state", f(state as u8)),
                ("rank", f(rank)),
                ("applied", f(u8::from(applied))),
                ("poses", f(poses)),
            ];
            let p = RrpPoseReport {
                rho_g,
                command,
                reason,
                state,
                rank,
                applied,
                poses,
            };
            (c, Message::RrpPoseReport(p), v)
        }
        0 => {
            let (state, fault) = (r.pick(NodeState::ALL), r.pick(FaultCode::ALL));
            let e = [
                r.next() as u8,
                r.next() as u8,
                r.next() as u8,
                r.next() as u8,
            ];
            let seq = r.next() as u8;
            let hb = Heartbeat {
                state,
                fault,
                errors: ErrorCounters {
                    length: e[0],
                    unknown_id: e[1],
                    version: e[2],
                    value: e[3],
                },
                seq,
                arm_token: r.next() as u16,
                warnings: r.next() as u8 & 0x0F,
                ident_state: r.pick(LinkIdentState::ALL),
            };
            let v = vec![
                ("version", f(PROTOCOL_VERSION)),
                ("state", f(state as u8)),
                ("fault", f(fault as u8)),
                ("err_length", f(e[0])),
                ("err_unknown_id", f(e[1])),
                ("err_version", f(e[2])),
                ("err_value", f(e[3])),
                ("seq", f(seq)),
                ("arm_token", f(hb.arm_token)),
                ("warnings", f(hb.warnings)),
                ("ident_state", f(hb.ident_state as u8)),
            ];
            (c, Message::Heartbeat(hb), v)
        }
        1 => {
            let request = r.pick(ModeRequest::ALL);
            let v = vec![
                ("version", f(PROTOCOL_VERSION)),
                ("request", f(request as u8)),
            ];
            (c, Message::Mode(ModeCommand { request }), v)
        }
        2 => {
            let (u_d, lambda_d) = (r.uniform(-10.0, 10.0), r.uniform(-1000.0, 1000.0));
            let v = vec![("u_d", f(u_d)), ("lambda_d", f(lambda_d))];
            (c, Message::Setpoint(Setpoint { u_d, lambda_d }), v)
        }
        3 => {
            let (k_u, k_lambda) = (r.uniform(0.0, 1e4), r.uniform(0.0, 1e4));
            let v = vec![("k_u", f(k_u)), ("k_lambda", f(k_lambda))];
            (c, Message::Gains(Gains { k_u, k_lambda }), v)
        }
        4 => {
            let source = r.pick(LambdaSourceCode::ALL);
            let v = vec![("source", f(source as u8))];
            (c, Message::LambdaSource(LambdaSourceSelect { source }), v)
        }
        5 => {
            let tau = [0; 3].map(|_| r.uniform(-8388.607, 8388.607));
            let seq = r.below(16) as u8;
            let v = vec![
                ("tau_1", f(tau[0])),
                ("tau_2", f(tau[1])),
                ("tau_3", f(tau[2])),
                ("seq", f(seq)),
            ];
            (c, Message::Torque(TorqueCommand { tau, seq }), v)
        }
        6 => {
            let (u, e_u) = (
                r.uniform(-20.97151, 20.97151),
                r.uniform(-20.97151, 20.97151),
            );
            let (lambda, e_lambda) = (
                r.uniform(-8388.607, 8388.607),
                r.uniform(-8388.607, 8388.607),
            );
            let saturated = r.below(16) as u8;
            let v = vec![
                ("u", f(u)),
                ("e_u", f(e_u)),
                ("lambda", f(lambda)),
                ("e_lambda", f(e_lambda)),
                ("saturated", f(saturated)),
            ];
            let t = Telemetry {
                u,
                e_u,
                lambda,
                e_lambda,
                saturated,
            };
            (c, Message::Telemetry(t), v)
        }
        7 => {
            let (param_id, value) = (r.next() as u16, r.uniform(-1e6, 1e6));
            let v = vec![("param_id", f(param_id)), ("value", f(value))];
            (c, Message::ParamSet(ParamSet { param_id, value }), v)
        }
        8 => {
            let param_id = r.next() as u16;
            (
                c,
                Message::ParamGet(ParamGet { param_id }),
                vec![("param_id", f(param_id))],
            )
        }
        9 => {
            let (param_id, value, result) = (
                r.next() as u16,
                r.uniform(-1e6, 1e6),
                r.pick(ParamResult::ALL),
            );
            let v = vec![
                ("param_id", f(param_id)),
                ("value", f(value)),
                ("result", f(result as u8)),
            ];
            let a = ParamAck {
                param_id,
                value,
                result,
            };
            (c, Message::ParamAck(a), v)
        }
        10 => {
            // the RP arm's DBC: joints 1 and 2
            let joint = r.below(2) as u8;
            let (q, qdot) = (
                r.uniform(-134.217_73, 134.217_73),
                r.uniform(-838.8607, 838.8607),
            );
            let seq = r.below(16) as u8;
            let v = vec![("q", f(q)), ("qdot", f(qdot)), ("seq", f(seq))];
            (
                Node::Joint(joint),
                Message::JointState(JointState { q, qdot, seq }),
                v,
            )
        }
        16 => {
            let arm_token = r.next() as u16;
            let v = vec![
                ("version", f(PROTOCOL_VERSION)),
                ("arm_token", f(arm_token)),
            ];
            (
                c,
                Message::HostHeartbeat(firmware::protocol::HostHeartbeat { arm_token }),
                v,
            )
        }
        _ => {
            let lambda_meas = r.uniform(-8388.607, 8388.607);
            let (status, seq) = (r.pick(ForceStatus::ALL), r.below(16) as u8);
            let v = vec![
                ("lambda_meas", f(lambda_meas)),
                ("status", f(status as u8)),
                ("seq", f(seq)),
            ];
            let fr = ForceReading {
                lambda_meas,
                status,
                seq,
            };
            (Node::ForceSensor, Message::Force(fr), v)
        }
    }
}

/// The rows a node of the RP arm serves (the node's section, then the robot's): the names the
/// DBC's parameter-id value tables must give, straight from the description.
fn rp_rows() -> Vec<&'static Field> {
    let rp = config::robot("rp").expect("the RP arm's description");
    config::NODE
        .fields
        .iter()
        .chain(rp.sections.iter().flat_map(|s| s.fields.iter()))
        .collect()
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn frame_id(f: &CanFrame) -> u16 {
    match f.id() {
        Id::Standard(s) => s.as_raw(),
        Id::Extended(_) => unreachable!("the protocol sends 11-bit ids only"),
    }
}

/// Runs the cantools script; panics (test failure) with a setup hint when it cannot run.
fn cantools(tag: &str, frames: &str) -> Value {
    let path = std::env::temp_dir().join(format!(
        "robot-can-frames-{}-{tag}.jsonl",
        std::process::id()
    ));
    std::fs::File::create(&path)
        .and_then(|mut f| f.write_all(frames.as_bytes()))
        .unwrap();
    let out = Command::new("python3")
        .arg(repo().join("tests/python/cantools_decode.py"))
        .arg(repo().join("docs/robot.dbc"))
        .arg(&path)
        .output();
    let _ = std::fs::remove_file(&path);
    let out = out.unwrap_or_else(|e| panic!("cannot run python3 ({e}): run scripts/setup"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() != Some(3),
        "cantools is missing: run scripts/setup (pip installs scripts/requirements.txt). {stderr}"
    );
    assert!(out.status.success(), "cantools_decode.py failed: {stderr}");
    serde_json::from_slice(&out.stdout).expect("JSON from cantools_decode.py")
}

#[test]
fn cantools_decodes_what_the_firmware_encodes() {
    let t = Topology::DEFAULT;
    let mut rng = Rng(0x5EED_CA27);
    let mut cases = Vec::new();
    let mut frames = String::new();
    // Every message type at least once, then random ones.
    while cases.len() < 600 {
        let case = random_case(&mut rng);
        let f: CanFrame = t.encode(case.0, &case.1).unwrap();
        let hex: String = f.data().iter().map(|b| format!("{b:02x}")).collect();
        frames.push_str(&format!(
            "{{\"id\": {}, \"data\": \"{hex}\"}}\n",
            frame_id(&f)
        ));
        cases.push((case, f));
    }
    let out = cantools("frames", &frames);
    let decoded = out["decoded"].as_array().unwrap();
    assert_eq!(decoded.len(), cases.len());
    assert!(
        decoded.iter().all(|d| d.get("refused").is_none()),
        "{decoded:?}"
    );
    let mut seen = BTreeMap::new();
    for (((_, msg, expected), frame), got) in cases.iter().zip(decoded) {
        let spec = msg.spec();
        let signals = got["signals"].as_object().unwrap();
        assert_eq!(signals.len(), expected.len(), "{}: {got}", spec.name);
        // The Rust decoder's reading of the same frame.
        let (_, rust) = t.decode(frame).unwrap();
        assert_eq!(rust.spec().name, spec.name);
        for (name, sent) in expected {
            let sig = spec.signals.iter().find(|s| s.name == *name).unwrap();
            let theirs = signals[*name].as_f64().unwrap();
            // An f32 signal is carried bit for bit: cantools' value is that f32 exactly (the
            // JSON float parse may be 1 ulp of f64 off, which rounding to f32 removes).
            if matches!(sig.encoding, Encoding::F32 { .. }) {
                assert_eq!(theirs as f32, *sent as f32, "{} {name}", got["name"]);
                continue;
            }
            let tol = match sig.encoding {
                Encoding::F32 { .. } => 0.0,
                Encoding::Int { scale, .. } => {
                    0.5 * f64::from(scale) + 2.0 * f64::from(f32::EPSILON) * sent.abs() + 1e-12
                }
            };
            assert!(
                (theirs - sent).abs() <= tol,
                "{} {}: sent {sent}, cantools {theirs} (tol {tol})",
                got["name"],
                name
            );
        }
        *seen.entry(spec.name).or_insert(0) += 1;
    }
    assert_eq!(
        seen.len(),
        MESSAGES.len(),
        "every message covered: {seen:?}"
    );
    println!("cantools agreed on {} frames: {seen:?}", cases.len());
}

#[test]
fn cantools_reads_the_dbc_as_the_rust_table() {
    let out = cantools("defs", "");
    let messages = out["messages"].as_array().unwrap();
    // the RP arm's bus: 19 controller messages (ConfigSave, ConfigErase, the RRP arm's four,
    // the host heartbeat, the link's two included), 2 joint states, the force reading
    assert_eq!(messages.len(), 22);
    for m in messages {
        let name = m["name"].as_str().unwrap();
        let id = m["id"].as_u64().unwrap();
        let cmd = (id & 0x1F) as u8;
        let spec = MESSAGES.iter().find(|s| s.cmd == cmd).unwrap();
        assert!(name.starts_with(spec.name), "{name} vs {}", spec.name);
        assert_eq!(m["length"].as_u64(), Some(u64::from(spec.dlc)), "{name}");
        // every message a standard-id CAN FD frame
        assert_eq!(m["is_fd"], true, "{name}");
        assert_eq!(m["is_extended_frame"], false, "{name}");
        let cycle = m["cycle_time"].as_f64().unwrap_or(0.0);
        assert!(
            (cycle - f64::from(spec.period_s) * 1000.0).abs() < 1e-3,
            "{name}"
        );
        let sigs = m["signals"].as_array().unwrap();
        assert_eq!(sigs.len(), spec.signals.len(), "{name}");
        // (cantools lists the signals by start bit; the table in field order)
        for s in sigs {
            let sn = s["name"].as_str().unwrap();
            let want = spec
                .signals
                .iter()
                .find(|w| w.name == sn)
                .unwrap_or_else(|| panic!("{name}.{sn} is not in the table"));
            assert_eq!(
                s["start"].as_u64(),
                Some(u64::from(want.start)),
                "{name}.{sn}"
            );
            assert_eq!(
                s["length"].as_u64(),
                Some(u64::from(want.len)),
                "{name}.{sn}"
            );
            assert_eq!(s["byte_order"], "little_endian", "{name}.{sn}");
            let unit = s["unit"].as_str().unwrap_or("");
            // JointState_<k>: joint k - 1 of the RP arm (revolute, prismatic)
            let sender = name
                .strip_prefix("JointState_")
                .map(|k| k.parse::<u8>().unwrap() - 1);
            let want_unit = want.unit.resolve(RP.joints, sender).unwrap_or("");
            assert_eq!(unit, want_unit, "{name}.{sn}");
            let (lo, hi) = want.encoding.range();
            let close =
                |a: f64, b: f32| (a - f64::from(b)).abs() <= 1e-6 * f64::from(b).abs().max(1.0);
            assert!(
                close(s["minimum"].as_f64().unwrap(), lo),
                "{name}.{sn} min {}",
                s["minimum"]
            );
            assert!(
                close(s["maximum"].as_f64().unwrap(), hi),
                "{name}.{sn} max {}",
                s["maximum"]
            );
            match want.encoding {
                Encoding::F32 { .. } => {
                    assert_eq!(s["is_float"], true, "{name}.{sn}");
                }
                Encoding::Int {
                    signed,
                    scale,
                    offset,
                    ..
                } => {
                    assert_eq!(s["is_float"], false, "{name}.{sn}");
                    assert_eq!(s["is_signed"].as_bool(), Some(signed), "{name}.{sn}");
                    let sc = s["scale"].as_f64().unwrap();
                    assert!(
                        (sc - f64::from(scale)).abs() <= 1e-7 * sc,
                        "{name}.{sn} scale {sc}"
                    );
                    assert_eq!(s["offset"].as_f64(), Some(f64::from(offset)), "{name}.{sn}");
                }
            }
            let choices = s["choices"].as_object().unwrap();
            let want_choices: Vec<(u16, &str)> = if sn == "param_id" {
                rp_rows().iter().map(|f| (f.id, f.name)).collect()
            } else {
                want.choices
                    .iter()
                    .map(|&(c, l)| (u16::from(c), l))
                    .collect()
            };
            assert_eq!(choices.len(), want_choices.len(), "{name}.{sn}");
            for (code, label) in want_choices {
                assert_eq!(choices[&code.to_string()], label, "{name}.{sn}");
            }
        }
    }
}

/// A `ParamSet`, `ParamGet` or `ParamAck` frame from the firmware's encoder decodes, through
/// cantools and the DBC, to the TOML name of the parameter (the description's row); an id no
/// row has stays a number.
#[test]
fn cantools_names_the_parameter_of_a_param_frame() {
    let t = Topology::DEFAULT;
    let rows = rp_rows();
    let unknown = 0x0999;
    assert!(rows.iter().all(|f| f.id != unknown));
    let mut frames = String::new();
    let mut want = Vec::new();
    for (param_id, name) in rows
        .iter()
        .map(|f| (f.id, Some(f.name)))
        .chain([(unknown, None)])
    {
        for msg in [
            Message::ParamSet(ParamSet {
                param_id,
                value: 0.25,
            }),
            Message::ParamGet(ParamGet { param_id }),
            Message::ParamAck(ParamAck {
                param_id,
                value: 0.25,
                result: ParamResult::Ok,
            }),
        ] {
            let f: CanFrame = t.encode(Node::Controller, &msg).unwrap();
            let hex: String = f.data().iter().map(|b| format!("{b:02x}")).collect();
            frames.push_str(&format!(
                "{{\"id\": {}, \"data\": \"{hex}\"}}\n",
                frame_id(&f)
            ));
            want.push((msg.spec().name, param_id, name));
        }
    }
    let out = cantools("params", &frames);
    let decoded = out["decoded"].as_array().unwrap();
    assert_eq!(decoded.len(), want.len());
    for (got, (msg, id, name)) in decoded.iter().zip(want) {
        assert_eq!(got["name"], msg, "{got}");
        let label = got["labels"].get("param_id").and_then(Value::as_str);
        assert_eq!(label, name, "{msg} param_id {id:#06x}: {got}");
        assert_eq!(got["signals"]["param_id"].as_f64(), Some(f64::from(id)));
    }
}

/// A 29-bit id with a DBC message's number (0x110, JointState_1's) is no message of the DBC
/// for the reader, as it is none for the node (`DecodeError::ExtendedId`); the 11-bit one is.
#[test]
fn cantools_with_the_dbc_refuses_what_the_node_refuses() {
    use firmware::protocol::embedded_can::ExtendedId;
    let t = Topology::DEFAULT;
    let js = JointState {
        q: 0.5,
        qdot: -1.0,
        seq: 3,
    };
    let good: CanFrame = t.encode(Node::Joint(0), &Message::JointState(js)).unwrap();
    let hex: String = good.data().iter().map(|b| format!("{b:02x}")).collect();
    let ext = CanFrame::new(ExtendedId::new(0x110).unwrap(), good.data()).unwrap();
    assert!(t.decode(&ext).is_err());
    let frames = format!(
        "{{\"id\": 272, \"data\": \"{hex}\", \"extended\": true}}\n\
         {{\"id\": 272, \"data\": \"{hex}\"}}\n"
    );
    let out = cantools("extended", &frames);
    let decoded = out["decoded"].as_array().unwrap();
    assert!(decoded[0]["refused"].is_string(), "{decoded:?}");
    assert_eq!(decoded[1]["name"], "JointState_1");
}
