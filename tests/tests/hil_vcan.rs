//! Hardware-in-the-loop over a real SocketCAN vcan0 (run through `scripts/vcan-run` by
//! `scripts/test.d/70-hil-vcan`; fails, never skips, without vcan):
//! - the `feedback` scenario in lockstep mode over the bus reproduces the in-process run: decay
//!   rates within 1 %, final errors within the hybrid-controller bounds;
//! - `candump vcan0` records the traffic of the run and cantools (an independent decoder) decodes
//!   it with docs/robot.dbc: every message kind of the run is there, and the torques it decodes
//!   are the ones the plant applied;
//! - the RRP arm's gravity hold and self-motion (5) over the bus reproduce the in-process runs
//!   within 0.1 % and cantools decodes their traffic with docs/robot-rrp.dbc.
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use host_sim::hil::session::{self, HilOptions};
use host_sim::hil::Mode;
use host_sim::scenario::rp_guide::{self, RpGuideConfig, Scenario};
use host_sim::scenario::rrp::{self, RrpConfig, Scenario as RrpScenario};
use serde_json::Value;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn iface() -> String {
    std::env::var("HIL_IFACE").unwrap_or_else(|_| "vcan0".into())
}

/// candump lines `(1700000000.123456) vcan0 125#0102...` (classic) or `... 025##1E803...`
/// (CAN FD: `##`, one hex digit of FD flags, the data) -> JSON lines `{"id", "data"}`.
fn candump_to_json(log: &str) -> (String, usize) {
    let mut out = String::new();
    let mut n = 0;
    for line in log.lines() {
        let Some(frame) = line.split_whitespace().nth(2) else {
            continue;
        };
        let Some((id, data)) = frame.split_once('#') else {
            continue;
        };
        let id = u32::from_str_radix(id, 16).expect("candump id");
        // a CAN FD frame: drop the second '#' and the flags digit (BRS, ESI)
        let data = data
            .strip_prefix('#')
            .map_or(data, |fd| fd.get(1..).unwrap_or(""));
        out.push_str(&format!("{{\"id\": {id}, \"data\": \"{data}\"}}\n"));
        n += 1;
    }
    (out, n)
}

/// `candump` of the interface into `dir/candump.log` while `f` runs.
fn with_candump<T>(dir: &Path, f: impl FnOnce() -> T) -> T {
    let log = std::fs::File::create(dir.join("candump.log")).unwrap();
    // line-buffered (stdbuf): the log shows the probe at once, and nothing waits in a buffer
    let mut candump = Command::new("stdbuf")
        // a 4 MiB receive buffer: CAN FD frames take 72-byte socket buffers, and under the VM's
        // emulated CPU the default one overflowed (candump missed ~8 % of the frames)
        .args(["-oL", "candump", "-L", "-r", "4194304", &iface()])
        .stdout(Stdio::from(log))
        .spawn()
        .expect("candump (can-utils) and stdbuf (coreutils) must be installed: scripts/setup");
    // candump is listening once it logs a frame: a ParamGet (the node is not up yet; cantools
    // decodes it with every DBC) every 100 ms until one is in the log (a fixed wait missed the
    // configuration frames on a loaded machine)
    let mut probe = host_sim::hil::open(&iface()).expect("open the interface");
    let get: firmware::protocol::CanFrame = firmware::protocol::Topology::DEFAULT
        .encode(
            firmware::protocol::Node::Controller,
            &firmware::protocol::Message::ParamGet(firmware::protocol::ParamGet { param_id: 0 }),
        )
        .unwrap();
    let log_path = dir.join("candump.log");
    let started = std::time::Instant::now();
    while std::fs::metadata(&log_path).map_or(0, |m| m.len()) == 0 {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "candump logs nothing"
        );
        probe.transmit(&get).expect("probe frame");
        std::thread::sleep(Duration::from_millis(100));
    }
    drop(probe);
    let out = f();
    std::thread::sleep(Duration::from_millis(300));
    // SIGINT: candump closes its log and exits (SIGKILL could cut the last line)
    let _ = Command::new("kill")
        .args(["-INT", &candump.id().to_string()])
        .status();
    let stopped = std::time::Instant::now();
    while stopped.elapsed() < Duration::from_secs(5) {
        if let Ok(Some(_)) = candump.try_wait() {
            return out;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    candump.kill().ok();
    candump.wait().ok();
    out
}

/// The frames of `dir/candump.log` decoded by cantools with `dbc` (every one decoded), and the
/// set of message names seen.
fn cantools_decode(dir: &Path, dbc: &str) -> (Vec<Value>, std::collections::BTreeSet<String>) {
    let (jsonl, frames) =
        candump_to_json(&std::fs::read_to_string(dir.join("candump.log")).unwrap());
    let frames_path = dir.join("frames.jsonl");
    std::fs::File::create(&frames_path)
        .unwrap()
        .write_all(jsonl.as_bytes())
        .unwrap();
    let py = std::env::var("HIL_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = Command::new(&py)
        .arg(repo().join("tests/python/cantools_decode.py"))
        .arg(repo().join(dbc))
        .arg(&frames_path)
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "cantools: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let decoded = v["decoded"].as_array().unwrap().clone();
    assert_eq!(decoded.len(), frames);
    let names = decoded
        .iter()
        .map(|d| {
            d["name"]
                .as_str()
                .unwrap_or_else(|| panic!("a frame {dbc} does not describe: {d}"))
                .to_string()
        })
        .collect();
    (decoded, names)
}

fn lockstep() -> HilOptions {
    HilOptions {
        iface: iface(),
        mode: Mode::Lockstep,
        node_id: 1,
        watchdog_periods: None,
        timeout: Duration::from_secs(20),
        spawn_controller: true,
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hil-vcan-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn get(s: &host_sim::scenario::Summary, k: &str) -> f64 {
    s.get(k).unwrap_or_else(|| panic!("no {k}"))
}

/// The torques of `names` in the decoded `TorqueCommand`s are the plant's columns `cols`,
/// tick by tick.
fn torques_match(decoded: &[Value], table: &host_sim::output::Table, cols: &[(&str, &str)]) {
    let plant: Vec<&[f64]> = cols
        .iter()
        .map(|(c, _)| table.require(c).unwrap())
        .collect();
    let sent: Vec<Vec<f64>> = decoded
        .iter()
        .filter(|d| d["name"] == "TorqueCommand")
        .map(|d| {
            cols.iter()
                .map(|(_, s)| d["signals"][s].as_f64().unwrap())
                .collect()
        })
        .collect();
    let n = plant[0].len();
    assert!(
        sent.len() >= n,
        "{} torque frames for {n} ticks",
        sent.len()
    );
    for (k, wire) in sent.iter().take(n).enumerate() {
        for (col, w) in plant.iter().zip(wire) {
            // the plant holds the f32 the node sent, cantools the decimal of the 1 mN m quantum
            let tol = 1e-5_f64.max(2.0 * f64::from(f32::EPSILON) * w.abs());
            assert!(
                (col[k] - w).abs() <= tol,
                "tick {k}: plant {} vs cantools {w}",
                col[k]
            );
        }
    }
}

#[test]
fn feedback_lockstep_over_vcan_matches_in_process_and_cantools_decodes_the_traffic() {
    let cfg = RpGuideConfig::new(Scenario::Feedback);
    let local = rp_guide::simulate(&cfg).expect("in-process run");
    let dir = scratch("rp");
    let hil = with_candump(&dir, || session::run(&cfg, &lockstep()));
    let hil = hil.expect("HIL run over vcan");
    let local = local.report();
    println!("in-process: {}", local.to_json());
    println!("HIL:        {}", hil.summary.to_json());

    for k in ["rate_u", "rate_lambda"] {
        let (a, b) = (get(&local, k), get(&hil.summary, k));
        assert!(
            ((b - a) / a).abs() <= 0.01,
            "{k}: HIL {b} vs in-process {a}"
        );
    }
    // the bounds of the hybrid-controller acceptance (host-sim/tests/scenario_rp_guide.rs)
    assert!(get(&hil.summary, "final_e_u").abs() < 1e-3);
    assert!(get(&hil.summary, "final_e_lambda").abs() < 1e-2);
    assert!(get(&hil.summary, "max_abs_h") <= 1e-9);
    assert_eq!(get(&hil.summary, "node_steps"), get(&hil.summary, "ticks"));
    assert_eq!(get(&hil.summary, "node_refused_frames"), 0.0);

    // the recorded traffic, decoded by cantools with the DBC
    let (decoded, names) = cantools_decode(&dir, "docs/robot.dbc");
    assert!(
        decoded.len() >= 4 * 2000,
        "candump recorded only {} frames",
        decoded.len()
    );
    for want in [
        "Heartbeat",
        "ModeCommand",
        "Setpoint",
        "ParamSet",
        "ParamAck",
        "TorqueCommand",
        "Telemetry",
        "JointState_1",
        "JointState_2",
        "ForceReading",
    ] {
        assert!(
            names.contains(want),
            "{want} missing from the traffic: {names:?}"
        );
    }
    // the torques cantools decodes are those the plant applied, in order
    torques_match(
        &decoded,
        &hil.table,
        &[("tau1", "tau_1"), ("tau2", "tau_2")],
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// |b - a| within 0.1 % of |a|, or within `floor` (a figure whose in-process value is at the
/// level of the wire's quantisation: 1 urad, 0.1 mrad/s).
fn within_0_1_percent(what: &str, a: f64, b: f64, floor: f64) {
    assert!(
        (b - a).abs() <= (1e-3 * a.abs()).max(floor),
        "{what}: HIL {b} vs in-process {a}"
    );
}

/// The RRP arm (seed Ex. 1) on the node over vcan: the node is switched to it with its `robot`
/// row, configured with the scenario's rows, held (gravity hold, exact rho_g) or sent into the
/// self-motion (5) by `RrpMotion`; the run matches the in-process one (drift, self-motion
/// endpoint, U, |p - p0|) and cantools decodes the traffic with docs/robot-rrp.dbc, including
/// the node's `RrpProgress`.
#[test]
fn rrp_hold_and_self_motion_over_vcan_match_in_process_and_cantools_decodes_them() {
    for (scenario, duration) in [
        (RrpScenario::GravityHold, 1.0),
        (RrpScenario::SelfMotion, 3.0),
    ] {
        let cfg = RrpConfig {
            duration,
            ..RrpConfig::new(scenario)
        };
        let local = rrp::simulate(&cfg).expect("in-process run").report();
        let dir = scratch(scenario.name());
        let hil = with_candump(&dir, || session::run(&cfg, &lockstep()));
        let hil = hil.expect("RRP HIL run over vcan");
        println!("{} in-process: {}", scenario.name(), local.to_json());
        println!("{} HIL:        {}", scenario.name(), hil.summary.to_json());
        assert_eq!(get(&hil.summary, "node_steps"), get(&hil.summary, "ticks"));
        assert_eq!(get(&hil.summary, "node_refused_frames"), 0.0);
        let vec = |s: &host_sim::scenario::Summary, k: &str| {
            s.get_vector(k).unwrap_or_else(|| panic!("no {k}")).to_vec()
        };
        match scenario {
            RrpScenario::GravityHold => {
                for (i, (a, b)) in vec(&local, "max_drift_q")
                    .iter()
                    .zip(vec(&hil.summary, "max_drift_q"))
                    .enumerate()
                {
                    within_0_1_percent(&format!("max_drift_q{}", i + 1), *a, b, 1e-5);
                }
                for (a, b) in vec(&local, "max_abs_tau")
                    .iter()
                    .zip(vec(&hil.summary, "max_abs_tau"))
                {
                    within_0_1_percent("max_abs_tau", *a, b, 1e-3);
                }
            }
            _ => {
                for (i, (a, b)) in vec(&local, "final_q")
                    .iter()
                    .zip(vec(&hil.summary, "final_q"))
                    .enumerate()
                {
                    within_0_1_percent(&format!("final_q{}", i + 1), *a, b, 1e-5);
                }
                for k in ["U_final", "dist_to_numeric_q_m"] {
                    within_0_1_percent(k, get(&local, k), get(&hil.summary, k), 1e-5);
                }
                within_0_1_percent(
                    "max_p_err",
                    get(&local, "max_p_err"),
                    get(&hil.summary, "max_p_err"),
                    1e-5,
                );
                // U fell on the way to the minimum, p held
                assert!(get(&hil.summary, "U_final") < get(&hil.summary, "U_start"));
            }
        }
        let (decoded, names) = cantools_decode(&dir, "docs/robot-rrp.dbc");
        for want in [
            "Heartbeat",
            "ModeCommand",
            "RrpMotion",
            "ParamSet",
            "ParamAck",
            "TorqueCommand",
            "RrpProgress",
            "JointState_1",
            "JointState_2",
            "JointState_3",
        ] {
            assert!(names.contains(want), "{want} missing: {names:?}");
        }
        torques_match(
            &decoded,
            &hil.table,
            &[("tau1", "tau_1"), ("tau2", "tau_2"), ("tau3", "tau_3")],
        );
        // the progress the node reports: U of its model at the plant's state (100 Hz)
        let u_plant = hil.table.require("U").unwrap();
        let u_node: Vec<f64> = decoded
            .iter()
            .filter(|d| d["name"] == "RrpProgress")
            .map(|d| d["signals"]["U"].as_f64().unwrap())
            .collect();
        assert!(
            u_node.len() >= u_plant.len() / 10 - 1,
            "{} RrpProgress frames",
            u_node.len()
        );
        for (k, u) in u_node.iter().enumerate() {
            // the node's k-th report follows step 10 (k + 1): the plant's row 10 k + 9
            let p = u_plant[10 * k + 9];
            assert!(
                (u - p).abs() <= 1e-4 * p.abs().max(1.0),
                "report {k}: node U {u} vs plant {p}"
            );
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
