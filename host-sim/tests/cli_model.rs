//! `host-sim model`: the JSON has every documented key, the table prints, and bad inputs (param
//! files, NaN, wrong vector lengths, misplaced flags) exit non-zero with a clear message.
use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn host_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .output()
        .expect("host-sim runs")
}

fn json_of(args: &[&str]) -> Value {
    let out = host_sim(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// Runs with `args`, expects failure, returns stderr.
fn failure(args: &[&str]) -> String {
    let out = host_sim(args);
    assert!(!out.status.success(), "{args:?} should fail");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.trim().is_empty(), "{args:?}: no message");
    err
}

/// A parameter file with `content`, unique per test.
fn param_file(name: &str, content: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("cli_model_{}_{name}.toml", std::process::id()));
    std::fs::write(&p, content).expect("temp file");
    p
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not a list: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}")))
        .collect()
}

fn matrix(v: &Value, rows: usize, cols: usize) -> Vec<Vec<f64>> {
    let m: Vec<Vec<f64>> = v.as_array().expect("rows").iter().map(numbers).collect();
    assert_eq!(m.len(), rows, "{v}");
    assert!(m.iter().all(|r| r.len() == cols), "{v}");
    m
}

#[test]
fn rrp_json_has_all_keys() {
    let v = json_of(&[
        "model",
        "rrp",
        "--q",
        "0.3,-0.7,0.9",
        "--qd",
        "0.2,0.1,-0.4",
        "--json",
    ]);
    let m = matrix(&v["M"], 3, 3);
    for (i, row) in m.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            assert_eq!(*x, m[j][i], "M symmetric");
        }
    }
    matrix(&v["C"], 3, 3);
    matrix(&v["Yg"], 3, 3);
    matrix(&v["J"], 2, 3);
    matrix(&v["hessian_U"], 3, 3);
    assert_eq!(numbers(&v["c"]).len(), 3);
    assert_eq!(numbers(&v["g"]).len(), 3);
    assert_eq!(numbers(&v["rho_g"]).len(), 3);
    assert_eq!(numbers(&v["p"]).len(), 2);
    assert!(v["U"].is_number());
    let eqs = v["equilibria"].as_array().expect("equilibria");
    assert_eq!(eqs.len(), 4);
    for e in eqs {
        assert_eq!(numbers(&e["q"]).len(), 3);
        let ev = numbers(&e["eigenvalues"]);
        assert!(ev[0] < 0.0 && ev[2] > 0.0, "{e}");
        assert_eq!(e["kind"], "saddle");
    }
    assert_eq!(v["params"]["L"], 0.5);
    assert_eq!(v["params"]["g0"], 9.81);
    assert_eq!(v["robot"], "rrp");
}

/// q1 = 0.3 rad on the guide of the default L = 1 m: q2 = L / (sin q1 + cos q1).
const ON_GUIDE_Q: &str = "0.3,0.79945209";
/// qd = G(q) u for u = 0.1 m/s at [`ON_GUIDE_Q`]: (-(sin q1 + cos q1) / q2, cos q1 - sin q1) u.
const ON_GUIDE_QD: &str = "-0.156464247,0.0659816282";

#[test]
fn rp_refuses_states_off_the_guide_naming_the_residual() {
    // h(q) = 1.2 (sin 0.3 + cos 0.3) - 1 = 0.501 m
    let err = failure(&["model", "rp", "--q", "0.3,1.2"]);
    assert!(
        err.contains("off the guide") && err.contains("h(q)"),
        "{err}"
    );
    assert!(err.contains("5.01"), "names the residual: {err}");
    // on the guide, but qd has a normal part: A qdot = q2 (cos - sin) qd1 + (sin + cos) qd2
    let err = failure(&["model", "rp", "--q", ON_GUIDE_Q, "--qd", "0.1,0.3"]);
    let expected =
        0.79945209f64 * (0.3f64.cos() - 0.3f64.sin()) * 0.1 + (0.3f64.sin() + 0.3f64.cos()) * 0.3;
    assert!(err.contains("A qdot"), "{err}");
    assert!(
        err.contains(&format!("{expected:e}")[..4]),
        "names {expected}: {err}"
    );
    // the raw formulas on request
    let v = json_of(&["model", "rp", "--q", "0.3,1.2", "--unconstrained", "--json"]);
    let h = v["h"].as_f64().unwrap();
    assert!(
        (h - (1.2 * (0.3f64.sin() + 0.3f64.cos()) - 1.0)).abs() < 1e-6,
        "{h}"
    );
    // flags of rp only
    let err = failure(&["model", "rrp", "--q", "0,0,0", "--lambda0", "1"]);
    assert!(err.contains("--lambda0"), "{err}");
}

#[test]
fn rp_tau_0_is_minus_a_transpose_lambda0_and_the_state_is_on_the_guide() {
    let v = json_of(&[
        "model",
        "rp",
        "--q",
        ON_GUIDE_Q,
        "--qd",
        ON_GUIDE_QD,
        "--lambda0",
        "-3.5",
        "--json",
    ]);
    let (q1, q2) = (0.3f64, 0.79945209f64);
    // A = dh/dq of h = q2 (cos q1 + sin q1) - L, written out here
    let a = [q2 * (q1.cos() - q1.sin()), q1.sin() + q1.cos()];
    let tau_0 = numbers(&v["tau_0"]);
    for i in 0..2 {
        assert!(
            (tau_0[i] - 3.5 * a[i]).abs() < 1e-5,
            "tau_0 {tau_0:?} vs {a:?}"
        );
    }
    assert!(v["h"].as_f64().unwrap().abs() < 1e-6);
    assert!(v["A_qdot"].as_f64().unwrap().abs() < 1e-6);
    assert!((v["u"].as_f64().unwrap() - 0.1).abs() < 1e-6);
}

#[test]
fn rp_json_has_all_keys() {
    let v = json_of(&[
        "model",
        "rp",
        "--q",
        ON_GUIDE_Q,
        "--qd",
        ON_GUIDE_QD,
        "--tau",
        "1,-1",
        "--u-d",
        "0.5",
        "--lambda0",
        "2",
        "--json",
    ]);
    matrix(&v["M"], 2, 2);
    for key in ["c", "A", "D", "E", "G", "Gdot_u", "tau", "tau_d", "tau_0"] {
        assert_eq!(numbers(&v[key]).len(), 2, "{key}");
    }
    for key in [
        "h",
        "A_qdot",
        "u",
        "reduced_inertia",
        "lambda",
        "udot",
        "u_d",
        "lambda0",
    ] {
        assert!(v[key].is_number(), "{key}: {}", v[key]);
    }
    assert_eq!(numbers(&v["tau"]), vec![1.0, -1.0]);
    // Without --tau the torque defaults to 0; without --u-d there is no tau_d.
    let v0 = json_of(&["model", "rp", "--q", ON_GUIDE_Q, "--json"]);
    assert_eq!(numbers(&v0["tau"]), vec![0.0, 0.0]);
    assert!(v0.get("tau_d").is_none());
}

#[test]
fn link_json_has_all_keys() {
    let f = param_file("link", "m_p = 0.3\nI_p = 0.01\n");
    let v = json_of(&[
        "model",
        "link",
        "--params",
        f.to_str().unwrap(),
        "--q",
        "0.5",
        "--qdd",
        "1.5",
        "--tau",
        "2",
        "--json",
    ]);
    for key in [
        "inertia",
        "mass_moment",
        "gravity",
        "tau_id",
        "qdd_fd",
        "energy",
        "tau_p",
        "tau_p0",
        "rho_p0",
    ] {
        assert!(v[key].is_number(), "{key}");
    }
    for (key, n) in [
        ("Y_p", 2),
        ("Y_p0", 2),
        ("Y", 2),
        ("rho", 2),
        ("rho_p", 2),
        ("Y_prime", 3),
        ("rho_prime", 3),
    ] {
        assert_eq!(numbers(&v[key]).len(), n, "{key}");
    }
    assert_eq!(numbers(&v["rho_p"]), vec![0.3, 0.01]); // shortest decimals of the f32 values
}

#[test]
fn table_output_is_readable() {
    for args in [
        &["model", "rrp", "--q", "0,0,0"][..],
        &["model", "rp", "--q", "0,1"][..],
        &["model", "link", "--q", "0.1"][..],
    ] {
        let out = host_sim(args);
        assert!(out.status.success(), "{args:?}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("M:") || text.contains("inertia:"), "{text}");
        assert!(serde_json::from_str::<Value>(&text).is_err());
    }
}

#[test]
fn params_file_overrides_only_its_keys() {
    let f = param_file("partial", "m1 = 12\nIc3 = 0.5\n");
    let v = json_of(&[
        "model",
        "rrp",
        "--params",
        f.to_str().unwrap(),
        "--q",
        "0,0,0",
        "--json",
    ]);
    assert_eq!(v["params"]["m1"], 12.0);
    assert_eq!(v["params"]["Ic3"], 0.5);
    assert_eq!(v["params"]["m2"], 2.0);
    // rho_g3 = m1 dc1 + (m2 + m3) L = 12 * 0.25 + 3 * 0.5.
    assert!((numbers(&v["rho_g"])[2] - 4.5).abs() < 1e-6);
}

#[test]
fn bad_param_files_fail_with_the_key_in_the_message() {
    let cases = [
        ("nan", "m1 = nan\n", "m1"),
        ("neg", "L = -0.5\n", "L"),
        ("zero_inertia", "Ic2 = 0\n", "Ic2"),
        ("unknown", "m4 = 1.0\n", "m4"),
        ("wrong_type", "m1 = \"heavy\"\n", "m1"),
        ("syntax", "m1 = = 3\n", "parameter file"),
    ];
    for (name, content, needle) in cases {
        let f = param_file(name, content);
        let err = failure(&[
            "model",
            "rrp",
            "--params",
            f.to_str().unwrap(),
            "--q",
            "0,0,0",
        ]);
        assert!(err.contains(needle), "{name}: {err}");
    }
    let f = param_file("rp_bad", "I1 = -1\n");
    let err = failure(&["model", "rp", "--params", f.to_str().unwrap(), "--q", "0,1"]);
    assert!(err.contains("I1"), "{err}");
    let err = failure(&[
        "model",
        "rrp",
        "--params",
        "/nonexistent/p.toml",
        "--q",
        "0,0,0",
    ]);
    assert!(err.contains("cannot read"), "{err}");
}

#[test]
fn bad_states_fail_with_a_message() {
    let err = failure(&["model", "rrp", "--q", "nan,0,0"]);
    assert!(err.contains("non-finite"), "{err}");
    let err = failure(&["model", "rp", "--q", "0,1", "--qd", "inf,0"]);
    assert!(err.contains("non-finite"), "{err}");
    let err = failure(&["model", "rrp", "--q", "0,0"]);
    assert!(err.contains("expected 3"), "{err}");
    let err = failure(&["model", "rp", "--q", "0,1,2"]);
    assert!(err.contains("expected 2"), "{err}");
    let err = failure(&["model", "rp", "--q", "0,1", "--tau", "1"]);
    assert!(err.contains("--tau"), "{err}");
    let err = failure(&["model", "rrp", "--q", "0,x,0"]);
    assert!(err.contains("not a number"), "{err}");
    let err = failure(&["model", "rp", "--q", "0,0", "--unconstrained"]);
    assert!(err.contains("singular"), "{err}");
    let err = failure(&["model", "rrp", "--q", "0,0,0", "--u-d", "1"]);
    assert!(err.contains("--u-d"), "{err}");
}
