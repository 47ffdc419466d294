//! `host-sim model rrp --json` against Pinocchio reference values (`tests/reference/
//! rrp_pinocchio.json`, key `cli_cases`, written by `tests/reference/gen_pinocchio.py`): the
//! firmware's default parameters and three random TOML parameter sets, all at
//! q = (0.3, -0.7, 0.9), qd = (0.2, 0.1, -0.4). No Python at run time.
//!
//! Acceptance: ||X_cli - X_ref|| / max(||X_ref||, 1e-3) <= 1e-5 for X = M, c, g, p, J (the
//! CLI prints f32 results), and |U_cli - U_ref| / ((m1 + m2 + m3) g0 L) <= 1e-5.
//! (This crate cannot use the `robot-tests` helpers, which depend on host-sim, so the few
//! lines of JSON access are repeated here.)
use std::path::PathBuf;
use std::process::Command;

use firmware::model::rrp::RrpParams;
use serde_json::Value;

const TOL: f64 = 1e-5;
const FLOOR: f64 = 1e-3;
const Q: &str = "0.3,-0.7,0.9";
const QD: &str = "0.2,0.1,-0.4";
/// TOML keys of the RRP parameters, in the firmware's order.
const KEYS: [&str; 11] = [
    "L", "m1", "m2", "m3", "dc1", "dc2", "dc3", "Ic1", "Ic2", "Ic3", "g0",
];

fn reference() -> Value {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/reference/rrp_pinocchio.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("bad JSON {}: {e}", path.display()))
}

/// Numbers of a JSON scalar, list or list of rows, flattened row-major.
fn numbers(v: &Value, what: &str) -> Vec<f64> {
    match v {
        Value::Number(n) => vec![n.as_f64().unwrap_or(f64::NAN)],
        Value::Array(items) => items.iter().flat_map(|x| numbers(x, what)).collect(),
        other => panic!("{what}: expected numbers, got {other}"),
    }
}

fn field(v: &Value, key: &str, what: &str) -> Vec<f64> {
    numbers(
        v.get(key)
            .unwrap_or_else(|| panic!("{what}: no key `{key}`")),
        &format!("{what}.{key}"),
    )
}

fn rel_err(actual: &[f64], expected: &[f64]) -> f64 {
    if actual.len() != expected.len() {
        return f64::INFINITY;
    }
    let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
    let e = norm(&mut actual.iter().zip(expected).map(|(a, b)| a - b))
        / norm(&mut expected.iter().copied()).max(FLOOR);
    if e.is_nan() {
        f64::INFINITY
    } else {
        e
    }
}

/// Runs the CLI and parses its JSON output.
fn run_cli(params: Option<&PathBuf>) -> Value {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_host-sim"));
    cmd.args(["model", "rrp", "--q", Q, "--qd", QD, "--json"]);
    if let Some(p) = params {
        cmd.arg("--params").arg(p);
    }
    let out = cmd.output().expect("host-sim runs");
    assert!(
        out.status.success(),
        "host-sim model rrp failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "host-sim printed no JSON ({e}):\n{}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

fn param(case: &Value, key: &str) -> f64 {
    case.get("params")
        .and_then(|p| p.get(key))
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("reference case without param {key}"))
}

/// Writes the case's params as a TOML file for `--params`.
fn write_toml(name: &str, case: &Value) -> PathBuf {
    let path =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_model_refs_{name}.toml"));
    let text: String = KEYS
        .iter()
        .map(|k| format!("{k} = {:?}\n", param(case, k)))
        .collect();
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    path
}

/// The firmware's defaults as (TOML key, value), to check the reference was made for them.
fn firmware_defaults() -> [(&'static str, f32); 11] {
    let p = RrpParams::default();
    [
        ("L", p.l),
        ("m1", p.m1),
        ("m2", p.m2),
        ("m3", p.m3),
        ("dc1", p.dc1),
        ("dc2", p.dc2),
        ("dc3", p.dc3),
        ("Ic1", p.ic1),
        ("Ic2", p.ic2),
        ("Ic3", p.ic3),
        ("g0", p.g0),
    ]
}

#[test]
fn cli_model_rrp_matches_pinocchio() {
    let reference = reference();
    let cases = reference
        .get("cli_cases")
        .and_then(Value::as_array)
        .expect("cli_cases in the reference");
    assert!(cases.len() >= 4, "expected the defaults and 3 TOML cases");
    let mut report = String::from("host-sim model rrp vs Pinocchio: worst relative errors\n");
    let mut worst = 0.0f64;
    for case in cases {
        let name = case.get("name").and_then(Value::as_str).expect("case name");
        assert_eq!(field(case, "q", name), vec![0.3, -0.7, 0.9], "{name}: q");
        assert_eq!(field(case, "qd", name), vec![0.2, 0.1, -0.4], "{name}: qd");
        let out = if name == "defaults" {
            for (k, v) in firmware_defaults() {
                assert_eq!(
                    param(case, k) as f32,
                    v,
                    "reference `defaults` case was made for another {k}: update \
                     FIRMWARE_RRP_DEFAULTS in tests/reference/gen_pinocchio.py and re-run it"
                );
            }
            run_cli(None)
        } else {
            run_cli(Some(&write_toml(name, case)))
        };
        // The CLI echoes the params it used: they must be the case's (in f32).
        for k in KEYS {
            let echoed = out
                .get("params")
                .and_then(|p| p.get(k))
                .and_then(Value::as_f64)
                .unwrap_or_else(|| panic!("{name}: the CLI's params lack {k}"));
            assert_eq!(echoed as f32, param(case, k) as f32, "{name}: param {k}");
        }
        let mut line = format!("  {name:<9}");
        for key in ["M", "c", "g", "p", "J"] {
            let e = rel_err(&field(&out, key, name), &field(case, key, name));
            line += &format!(" {key} {e:.2e}");
            assert!(e <= TOL, "{name}: {key} relative error {e:e} > {TOL:e}");
            worst = worst.max(e);
        }
        let u_scale = (param(case, "m1") + param(case, "m2") + param(case, "m3"))
            * param(case, "g0")
            * param(case, "L");
        let u_cli = field(&out, "U", name);
        let u_ref = field(case, "U", name);
        assert_eq!(u_cli.len(), 1, "{name}: U is a scalar");
        let e_u = (u_cli[0] - u_ref[0]).abs() / u_scale;
        line += &format!(" U {e_u:.2e}\n");
        assert!(e_u <= TOL, "{name}: U error {e_u:e} > {TOL:e}");
        worst = worst.max(e_u);
        report += &line;
    }
    println!("{report}  overall worst {worst:.2e}");
}

/// The comparison can fail: the CLI run on params 1 % off must be caught.
#[test]
fn cli_comparison_detects_wrong_params() {
    let reference = reference();
    let case = reference
        .get("cli_cases")
        .and_then(Value::as_array)
        .and_then(|c| c.get(1))
        .expect("a TOML case");
    let mut wrong = case.clone();
    if let Some(m3) = wrong.pointer_mut("/params/m3") {
        *m3 = Value::from(param(case, "m3") * 1.01);
    }
    let out = run_cli(Some(&write_toml("perturbed", &wrong)));
    let e = rel_err(
        &field(&out, "g", "perturbed"),
        &field(case, "g", "reference"),
    );
    assert!(e > TOL, "a 1 % error in m3 went unnoticed (g error {e:e})");
}
