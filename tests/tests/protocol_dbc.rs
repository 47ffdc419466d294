//! `docs/robot.dbc` and the generated tables of `docs/protocol.md` are outputs of the protocol's
//! message table (`host-sim gen dbc`, `host-sim gen doc-tables`). This test FAILS when a
//! committed file differs from the generated text; `UPDATE_DBC=1 cargo test -p robot-tests
//! --test protocol_dbc` rewrites them (or `cargo run -p host-sim -- gen dbc > docs/robot.dbc`).
use std::path::PathBuf;

use host_sim::gen::{dbc_text, doc_tables_text};

const BEGIN: &str =
    "<!-- BEGIN GENERATED (tests/tests/protocol_dbc.rs; UPDATE_DBC=1 to refresh) -->";
const END: &str = "<!-- END GENERATED -->";

fn docs() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../docs")
}

fn update() -> bool {
    std::env::var("UPDATE_DBC").is_ok_and(|v| v == "1")
}

fn generated_dbc() -> String {
    dbc_text().unwrap()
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
fn committed_dbc_is_the_generated_one() {
    let path = docs().join("robot.dbc");
    let gen = generated_dbc();
    if update() {
        std::fs::write(&path, &gen).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == gen,
        "{} differs from the DBC generated from the protocol's table (host-sim gen dbc) ({}); run \
         UPDATE_DBC=1 cargo test -p robot-tests --test protocol_dbc and commit it",
        path.display(),
        first_difference(&committed, &gen)
    );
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
    let dbc = generated_dbc();
    let ids: Vec<&str> = dbc
        .lines()
        .filter_map(|l| l.strip_prefix("BO_ "))
        .map(|l| l.split(' ').next().unwrap())
        .collect();
    // 10 controller messages + 3 joint states + 1 force reading.
    assert_eq!(ids.len(), 14);
    let mut sorted = ids.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), ids.len());
}
