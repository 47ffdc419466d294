//! Hardware-in-the-loop over a real SocketCAN vcan0 (run through `scripts/vcan-run` by
//! `scripts/test.d/70-hil-vcan`; fails, never skips, without vcan):
//! - the `feedback` scenario in lockstep mode over the bus reproduces the in-process run: decay
//!   rates within 1 %, final errors within the hybrid-controller bounds;
//! - `candump vcan0` records the traffic of the run and cantools (an independent decoder) decodes
//!   it with docs/robot.dbc: every message kind of the run is there, and the torques it decodes
//!   are the ones the plant applied.
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use host_sim::hil::session::{self, HilOptions};
use host_sim::hil::Mode;
use host_sim::scenario::rp_guide::{self, RpGuideConfig, Scenario};
use serde_json::Value;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn iface() -> String {
    std::env::var("HIL_IFACE").unwrap_or_else(|_| "vcan0".into())
}

/// The probe frame that tells a started candump is listening (id 0x7FF: no node's, skipped by
/// [`candump_to_json`]).
const PROBE: &str = "7FF#";

/// `candump -L` of the bus into a file, running.
struct Candump {
    child: std::process::Child,
}

impl Candump {
    /// Starts candump and returns once it records: a fixed wait was too short on a loaded
    /// machine (candump came up halfway through a run and the log held 3572 of 8000 frames), so
    /// a probe frame is sent until it shows in the log (line-buffered by stdbuf).
    fn start(log_path: &Path) -> Self {
        let log = std::fs::File::create(log_path).unwrap();
        let child = Command::new("stdbuf")
            // a 4 MiB receive buffer: CAN FD frames take 72-byte socket buffers, and under the
            // VM's emulated CPU the default one overflowed (candump missed ~8 % of the frames)
            .args(["-oL", "candump", "-L", "-r", "4194304", &iface()])
            .stdout(Stdio::from(log))
            .spawn()
            .expect("candump (can-utils) and stdbuf (coreutils) must be installed: scripts/setup");
        let t0 = std::time::Instant::now();
        loop {
            let sent = Command::new("cansend")
                .args([iface().as_str(), PROBE])
                .status()
                .expect("cansend (can-utils) must be installed: scripts/setup");
            assert!(sent.success(), "cansend {PROBE} failed");
            std::thread::sleep(Duration::from_millis(100));
            if std::fs::read_to_string(log_path).is_ok_and(|l| l.contains(" 7FF#")) {
                return Self { child };
            }
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "candump did not record a probe frame within 30 s"
            );
        }
    }

    /// Stops candump with SIGINT (it flushes and exits) after the bus has drained.
    fn stop(mut self) {
        std::thread::sleep(Duration::from_millis(300));
        let _ = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status();
        let t0 = std::time::Instant::now();
        while t0.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        self.child.kill().ok();
        self.child.wait().ok();
    }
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
        if frame == PROBE {
            continue;
        }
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

#[test]
fn feedback_lockstep_over_vcan_matches_in_process_and_cantools_decodes_the_traffic() {
    let cfg = RpGuideConfig::new(Scenario::Feedback);
    let local = rp_guide::simulate(&cfg).expect("in-process run");

    let dir = std::env::temp_dir().join(format!("hil-vcan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log_path = dir.join("candump.log");
    let candump = Candump::start(&log_path);

    let opt = HilOptions {
        iface: iface(),
        mode: Mode::Lockstep,
        node_id: 1,
        watchdog_periods: None,
        timeout: Duration::from_secs(20),
        spawn_controller: true,
    };
    let hil = session::run(&cfg, &opt);
    candump.stop();
    let hil = hil.expect("HIL run over vcan");
    let local = local.report();
    println!("in-process: {}", local.to_json());
    println!("HIL:        {}", hil.summary.to_json());

    let get =
        |s: &host_sim::scenario::Summary, k: &str| s.get(k).unwrap_or_else(|| panic!("no {k}"));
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
    let (jsonl, frames) = candump_to_json(&std::fs::read_to_string(&log_path).unwrap());
    assert!(frames >= 4 * 2000, "candump recorded only {frames} frames");
    let frames_path = dir.join("frames.jsonl");
    std::fs::File::create(&frames_path)
        .unwrap()
        .write_all(jsonl.as_bytes())
        .unwrap();
    let py = std::env::var("HIL_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = Command::new(&py)
        .arg(repo().join("tests/python/cantools_decode.py"))
        .arg(repo().join("docs/robot.dbc"))
        .arg(&frames_path)
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "cantools: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let decoded = v["decoded"].as_array().unwrap();
    assert_eq!(decoded.len(), frames);
    let names: std::collections::BTreeSet<&str> = decoded
        .iter()
        .map(|d| d["name"].as_str().unwrap())
        .collect();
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
    let torques: Vec<(f64, f64)> = decoded
        .iter()
        .filter(|d| d["name"] == "TorqueCommand")
        .map(|d| {
            (
                d["signals"]["tau_1"].as_f64().unwrap(),
                d["signals"]["tau_2"].as_f64().unwrap(),
            )
        })
        .collect();
    let tau1 = hil.table.require("tau1").unwrap();
    let tau2 = hil.table.require("tau2").unwrap();
    assert!(
        torques.len() >= tau1.len(),
        "{} torque frames for {} ticks",
        torques.len(),
        tau1.len()
    );
    for (k, ((a1, a2), (b1, b2))) in tau1.iter().zip(tau2).zip(&torques).enumerate() {
        assert!(
            (a1 - b1).abs() <= 1e-5 && (a2 - b2).abs() <= 1e-5,
            "tick {k}: plant ({a1}, {a2}) vs cantools ({b1}, {b2})"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
