//! Records the payload link's parity trace (`firmware/m4/data/link_ident.trace`,
//! docs/parity.md "The payload link"): the in-process identification of
//! `host_sim::ident::node_run` (the node's `LinkRobot` against the f64 link plant with the
//! `ident` scenario's noise), 2.5 s of `Identify` then 0.5 s of `Apply`, every input the robot
//! saw and the torque it returned. The recording must equal the committed file byte for byte
//! (`UPDATE_TRACE=1` writes it), and the encoded trace, replayed through a fresh robot (the
//! replay of `firmware/m4/src/parity/link.rs`, which the M4 image and its build script compile
//! too), gives every recorded torque back bit for bit: the trace holds everything the robot
//! used.
use firmware::model::link::Payload;
use firmware::node::{LinkRobot, Robot};
use firmware::protocol::LinkCommandCode;
use host_sim::ident::node_run::{self, LinkPlantSim, NodeRunSetup};

#[path = "../../firmware/m4/src/parity/link.rs"]
#[allow(dead_code)]
mod format;

fn record() -> Vec<u8> {
    let s = NodeRunSetup {
        identify_s: 2.5,
        apply_s: 0.5,
        ..NodeRunSetup::default()
    };
    let sigma = s.noise * node_run::tau_rms(&s).unwrap();
    let mut plant = LinkPlantSim::new(&s, sigma).unwrap();
    let payload = Payload::default();
    let params = s.link_params().unwrap();
    let mut robot = LinkRobot::new(params, payload, s.control).unwrap();
    robot.start();
    let (n_ident, n_all) = node_run::periods(&s);
    let mut bytes = Vec::new();
    format::write_header(&mut bytes, n_all, &(s.control, params, payload));
    for k in 0..n_all {
        let (q, qd) = plant.sample();
        let command = if k < n_ident {
            LinkCommandCode::Identify
        } else {
            LinkCommandCode::Apply
        };
        let mut tick = format::LinkTick {
            q,
            qd,
            sample: k,
            command,
            tau: 0.0,
        };
        let out = format::step(&mut robot, &tick);
        assert_eq!(out.flags & 0xFF, 0xFF, "fault at tick {k}");
        tick.tau = f32::from_bits(out.values[0]);
        format::write_tick(&mut bytes, &tick);
        plant.advance(f64::from(tick.tau)).unwrap();
    }
    bytes
}

#[test]
fn the_link_trace_is_the_recorded_run_and_replays_to_its_torques() {
    let bytes = record();
    let t = format::LinkTrace::parse(&bytes).unwrap();
    assert_eq!(t.ticks, 3000);
    let mut same = 0;
    t.replay(|k, tick, sig| {
        assert_eq!(tick.tau.to_bits(), sig.values[0], "tick {k}");
        same += 1;
    })
    .unwrap();
    assert_eq!(same, 3000);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../firmware/m4/data/link_ident.trace");
    if std::env::var_os("UPDATE_TRACE").is_some() {
        std::fs::write(&path, &bytes).unwrap();
    }
    let committed = std::fs::read(&path).expect("the committed link trace");
    assert!(
        committed == bytes,
        "the recording differs from {}: re-record with UPDATE_TRACE=1 after an intended change",
        path.display()
    );
}

/// One ulp of kp in the header changes the replayed torques: the replay reads the header.
#[test]
fn one_ulp_of_a_gain_changes_the_replay() {
    let mut bytes = record();
    // header: magic, version, n, then the rows in FIELDS order (kp is LinkControl's second)
    bytes[format::MAGIC.len() + 4 * 3] ^= 1;
    let t = format::LinkTrace::parse(&bytes).unwrap();
    let mut differ = 0;
    t.replay(|_, tick, sig| differ += usize::from(tick.tau.to_bits() != sig.values[0]))
        .unwrap();
    assert!(differ > 0);
}
