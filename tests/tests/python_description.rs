//! `python/robotnode/description.json`: what the Python client (`pip install ./python`) knows
//! of the configuration descriptions beyond the DBC's parameter-id value table (which it reads
//! names and ids from): each row's section, kind (real, integer, choice and its names), unit,
//! range and default, and each robot's sections and parameter-file sections. Generated from
//! `firmware::config`; this test FAILS when the committed file differs, `UPDATE_PY=1 cargo
//! test -p robot-tests --test python_description` rewrites it.
use std::path::PathBuf;

use firmware::config::{self, Field, Kind};
use serde_json::{json, Value};

fn field(f: &Field) -> Value {
    let (kind, choices) = match f.kind {
        Kind::Real => ("real", vec![]),
        Kind::Integer => ("integer", vec![]),
        Kind::Choice(names) => ("choice", names.to_vec()),
    };
    json!({
        "name": f.name,
        "id": f.id,
        "unit": f.unit,
        "kind": kind,
        "choices": choices,
        "min": f.min,
        "min_open": f.min_open,
        "max": f.max,
        "default": f.default,
    })
}

fn description() -> String {
    let sections: Vec<Value> = config::all_sections()
        .map(|s| {
            json!({
                "name": s.name,
                "title": s.title,
                "fields": s.fields.iter().map(field).collect::<Vec<_>>(),
            })
        })
        .collect();
    let robots: Vec<Value> = config::ROBOTS
        .iter()
        .map(|r| {
            json!({
                "name": r.name,
                "sections": r.sections.iter().map(|s| s.name).collect::<Vec<_>>(),
                "file": r.file,
            })
        })
        .collect();
    let doc = json!({
        "generated_by": "tests/tests/python_description.rs (UPDATE_PY=1 to refresh)",
        "node_section": config::NODE.name,
        "sections": sections,
        "robots": robots,
    });
    serde_json::to_string_pretty(&doc).unwrap() + "\n"
}

#[test]
fn committed_python_description_is_the_generated_one() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../python/robotnode/description.json");
    let gen = description();
    if std::env::var("UPDATE_PY").is_ok_and(|v| v == "1") {
        std::fs::write(&path, &gen).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == gen,
        "{} differs from the configuration descriptions; UPDATE_PY=1 cargo test -p robot-tests \
         --test python_description",
        path.display()
    );
}
