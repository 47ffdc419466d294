//! `docs/robot.dbc` (RP arm), `docs/robot-rrp.dbc`, `docs/robot-link.dbc` and the generated
//! tables of `docs/protocol.md` are outputs of the protocol's message table (`host-sim gen dbc
//! --robot NAME`, `host-sim gen doc-tables`). This test FAILS when a committed file differs
//! from the generated text; `UPDATE_DBC=1 cargo test -p robot-tests --test protocol_dbc`
//! rewrites them (or `cargo run -p host-sim -- gen dbc > docs/robot.dbc`).
use std::path::PathBuf;

use firmware::protocol::{Profile, PROFILES};
use host_sim::gen::{dbc_path, dbc_text, doc_tables_text};

const BEGIN: &str =
    "<!-- BEGIN GENERATED (tests/tests/protocol_dbc.rs; UPDATE_DBC=1 to refresh) -->";
const END: &str = "<!-- END GENERATED -->";

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn docs() -> PathBuf {
    repo().join("docs")
}

fn update() -> bool {
    std::env::var("UPDATE_DBC").is_ok_and(|v| v == "1")
}

fn generated_dbc(robot: &Profile) -> String {
    dbc_text(robot).unwrap()
}

fn generated_tables() -> String {
    doc_tables_text().unwrap()
}

/// First line where `a` and `b` differ, for the failure message.
fn first_difference(a: &str, b: &str) -> String {
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            return format!("line {}:\n  committed: {x}\n  generated: {y}", i + 1);
        }
    }
    format!(
        "one is a prefix of the other ({} vs {} lines)",
        a.lines().count(),
        b.lines().count()
    )
}

#[test]
fn committed_dbcs_are_the_generated_ones() {
    for robot in PROFILES {
        let path = repo().join(dbc_path(robot));
        let gen = generated_dbc(robot);
        if update() {
            std::fs::write(&path, &gen).unwrap();
            continue;
        }
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            committed == gen,
            "{} differs from the DBC generated from the protocol's table (host-sim gen dbc \
             --robot {}) ({}); run UPDATE_DBC=1 cargo test -p robot-tests --test protocol_dbc \
             and commit it",
            path.display(),
            robot.name,
            first_difference(&committed, &gen)
        );
    }
}

#[test]
fn protocol_doc_tables_are_the_generated_ones() {
    let path = docs().join("protocol.md");
    let doc = std::fs::read_to_string(&path).expect("docs/protocol.md");
    let (Some(b), Some(e)) = (doc.find(BEGIN), doc.find(END)) else {
        panic!("{} lacks the generated-section markers", path.display());
    };
    let body_start = b + BEGIN.len() + 1;
    let committed = &doc[body_start.min(e)..e];
    let gen = generated_tables();
    if update() {
        let new = format!("{}{}\n{gen}{}", &doc[..b], BEGIN, &doc[e..]);
        std::fs::write(&path, new).unwrap();
        return;
    }
    assert!(
        committed == gen,
        "the generated tables of {} are stale ({}); run UPDATE_DBC=1 cargo test -p robot-tests \
         --test protocol_dbc and commit it",
        path.display(),
        first_difference(committed, &gen)
    );
}

#[test]
fn generated_dbc_has_every_frame_once() {
    // 18 controller messages (ConfigSave, ConfigErase, the RRP arm's RrpMotion, RrpProgress,
    // RrpPoseCommand, RrpPoseReport, HostHeartbeat, the link's LinkCommand, LinkIdent
    // included) + telemetry (if sent) + one joint state per joint + force reading
    for (robot, expected) in PROFILES.iter().zip([22, 21, 19]) {
        let dbc = generated_dbc(robot);
        let ids: Vec<&str> = dbc
            .lines()
            .filter_map(|l| l.strip_prefix("BO_ "))
            .map(|l| l.split(' ').next().unwrap())
            .collect();
        assert_eq!(ids.len(), expected, "{}", robot.name);
        let mut sorted = ids.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), ids.len());
    }
}

/// One unit per signal: no `rad|m` or `Nm|N` (v1 wrote those), and the joints' units follow
/// their kinds (the RP arm's joint 2 and the RRP arm's joint 3 are prismatic).
#[test]
fn every_signal_has_one_unit() {
    for robot in PROFILES {
        let dbc = generated_dbc(robot);
        for line in dbc.lines().filter(|l| l.starts_with(" SG_ ")) {
            let unit = line.split('"').nth(1).unwrap();
            assert!(!unit.contains('|'), "{}: {line}", robot.name);
        }
    }
    let unit = |robot: &Profile, message: &str, signal: &str| {
        let dbc = generated_dbc(robot);
        let mut in_message = false;
        for line in dbc.lines() {
            if let Some(rest) = line.strip_prefix("BO_ ") {
                in_message = rest.split(' ').nth(1) == Some(&format!("{message}:"));
            } else if in_message && line.starts_with(&format!(" SG_ {signal} ")) {
                return line.split('"').nth(1).unwrap().to_owned();
            }
        }
        panic!("{message}.{signal} not in the {} DBC", robot.name)
    };
    let [rp, rrp, link] = PROFILES;
    assert_eq!(unit(rp, "JointState_1", "q"), "rad");
    assert_eq!(unit(rp, "JointState_2", "q"), "m");
    assert_eq!(unit(rp, "JointState_2", "qdot"), "m/s");
    assert_eq!(unit(rp, "TorqueCommand", "tau_1"), "Nm");
    assert_eq!(unit(rp, "TorqueCommand", "tau_2"), "N");
    assert_eq!(unit(rp, "TorqueCommand", "tau_3"), "");
    assert_eq!(unit(rrp, "JointState_2", "q"), "rad");
    assert_eq!(unit(rrp, "TorqueCommand", "tau_3"), "N");
    assert_eq!(unit(link, "TorqueCommand", "tau_1"), "Nm");
}
