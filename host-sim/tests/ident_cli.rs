//! `host-sim ident` as a user runs it: the JSON keys, and the CSV/PNG written by `--out`.
use std::process::Command;

fn host_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
}

#[test]
fn json_has_the_agreed_keys() {
    let out = host_sim()
        .args([
            "ident",
            "--case",
            "all-unknown",
            "--samples",
            "6000",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "true",
        "batch",
        "rls",
        "std_err",
        "rank",
        "cond",
        "base_params",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["rank"], 2);
    assert!(v["cond"].is_null(), "rank-deficient cond is infinite");
    assert_eq!(v["base_params"].as_array().unwrap().len(), 2);
}

#[test]
fn out_writes_csv_with_header_and_png() {
    let dir = std::env::temp_dir().join(format!("ident-cli-{}", std::process::id()));
    let out = host_sim()
        .args(["ident", "--samples", "6000", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("m_p") && text.contains("rank 2 of 2"),
        "{text}"
    );
    let csv = std::fs::read_to_string(dir.join("rls.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("t,m_p_hat,I_p_hat"), "{header}");
    assert!(csv.lines().count() > 1000);
    let png = std::fs::read(dir.join("rls.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_arguments_are_refused() {
    let out = host_sim()
        .args(["ident", "--noise", "-1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
}
