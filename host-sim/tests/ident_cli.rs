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

fn json_of(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn input_reads_back_the_samples_a_run_wrote_and_gives_the_same_estimates() {
    let dir = std::env::temp_dir().join(format!("ident-input-{}", std::process::id()));
    for case in ["gravity", "horizontal"] {
        let sim = json_of(
            &host_sim()
                .args([
                    "ident",
                    "--case",
                    case,
                    "--samples",
                    "6000",
                    "--json",
                    "--out",
                ])
                .arg(&dir)
                .output()
                .unwrap(),
        );
        let csv = dir.join("samples.csv");
        let header = std::fs::read_to_string(&csv).unwrap();
        assert_eq!(header.lines().next(), Some("t,q,tau"));
        assert_eq!(header.lines().count(), 6001);
        let logged = json_of(
            &host_sim()
                .args(["ident", "--case", case, "--json", "--input"])
                .arg(&csv)
                .output()
                .unwrap(),
        );
        assert_eq!(logged["schema"], sim["schema"]);
        assert_eq!(logged["input"], csv.display().to_string());
        assert!(logged["true"].as_object().unwrap().is_empty());
        assert!(logged["trajectory"].is_null());
        assert_eq!(logged["rank"], sim["rank"]);
        // the same samples through the same estimators: the same estimates (the CSV keeps every
        // f64 digit)
        for map in ["batch", "rls"] {
            let (a, b) = (
                sim[map].as_object().unwrap(),
                logged[map].as_object().unwrap(),
            );
            assert_eq!(a.len(), b.len());
            for (k, v) in a {
                assert!(!k.contains(' '), "key {k:?}");
                let (x, y) = (v.as_f64().unwrap(), b[k].as_f64().unwrap());
                assert!(
                    (x - y).abs() <= 1e-12 * x.abs(),
                    "{case} {map} {k}: {x} vs {y}"
                );
            }
        }
        // and they are right: within 2 % of the truth of the simulated run
        for (k, v) in sim["true"].as_object().unwrap() {
            if let Some(b) = logged["batch"][k].as_f64() {
                let t = v.as_f64().unwrap();
                assert!((b - t).abs() <= 0.02 * t.abs(), "{case} {k}: {b} vs {t}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn input_with_a_logged_qdd_uses_it() {
    // a smooth motion with its exact qdd and tau = Y_p rho of (8) for m_p = 1, I_p = 0.05 on the
    // default link: the estimate recovers the payload without any filtering
    let dir = std::env::temp_dir().join(format!("ident-qdd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (i, m_dc, l, g) = (2.0 * 0.5 * 0.5 / 3.0, 2.0 * 0.25, 0.5, 9.81);
    let (m_p, i_p) = (1.0, 0.05);
    let mut text = String::from("t,qdd,q,qd,tau\n");
    for k in 0..3000 {
        let t = f64::from(k) * 1e-3;
        let (q, qd, qdd) = (
            (3.0 * t).sin() + 0.4 * (7.0 * t).cos(),
            3.0 * (3.0 * t).cos() - 2.8 * (7.0 * t).sin(),
            -9.0 * (3.0 * t).sin() - 19.6 * (7.0 * t).cos(),
        );
        // link dynamics with a tip payload: (I + I_p + m_p l^2) qdd + (m dc + m_p l) g sin q
        let tau = (i + i_p + m_p * l * l) * qdd + (m_dc + m_p * l) * g * q.sin();
        text.push_str(&format!("{t},{qdd},{q},{qd},{tau}\n"));
    }
    let csv = dir.join("log.csv");
    std::fs::write(&csv, text).unwrap();
    let v = json_of(
        &host_sim()
            .args(["ident", "--json", "--input"])
            .arg(&csv)
            .output()
            .unwrap(),
    );
    assert_eq!(v["accel"], "logged");
    let (m, ip) = (
        v["batch"]["m_p"].as_f64().unwrap(),
        v["batch"]["I_p"].as_f64().unwrap(),
    );
    assert!(
        (m - m_p).abs() < 1e-6 && (ip - i_p).abs() < 1e-6,
        "{m} {ip}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_files_are_refused_naming_file_line_and_column() {
    let dir = std::env::temp_dir().join(format!("ident-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rows = |n: usize, bad: Option<usize>| -> String {
        let mut s = String::from("t,q,tau\n");
        for k in 0..n {
            let tau = if Some(k) == bad {
                "NaN".to_owned()
            } else {
                "0.5".to_owned()
            };
            s.push_str(&format!(
                "{},{},{tau}\n",
                k as f64 * 1e-3,
                (k as f64 * 1e-2).sin()
            ));
        }
        s
    };
    for (name, text, expect) in [
        (
            "no-tau.csv",
            "t,q\n0,1\n".to_owned(),
            vec!["no-tau.csv", "line 1", "`tau`"],
        ),
        (
            "nan.csv",
            rows(2000, Some(41)),
            vec!["nan.csv", "line 43", "`tau`", "NaN"],
        ),
        (
            "short.csv",
            rows(300, None),
            vec!["short.csv", "300 samples", "1100"],
        ),
        (
            "word.csv",
            "t,q,tau\n0,1,x\n".to_owned(),
            vec!["word.csv", "line 2", "`tau`", "not a number"],
        ),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let out = host_sim()
            .args(["ident", "--input"])
            .arg(&p)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        for e in expect {
            assert!(err.contains(e), "{name}: {err:?} lacks {e:?}");
        }
    }
    // simulation flags make no sense with logged data: a usage error
    let out = host_sim()
        .args(["ident", "--noise", "0.1", "--input"])
        .arg(dir.join("nan.csv"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn params_set_the_known_link_of_a_run_and_of_logged_data() {
    let dir = std::env::temp_dir().join(format!("ident-params-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // a user's link, unlike the default one (l = 0.5, m_dc = 0.5, I = 1/6), and its payload
    let file = dir.join("my_link.toml");
    std::fs::write(
        &file,
        "I = 0.4\nm_dc = 1.2\nl = 0.8\nm_p = 2.0\nI_p = 0.03\n",
    )
    .unwrap();
    let sim = json_of(
        &host_sim()
            .args(["ident", "--samples", "6000", "--json", "--params"])
            .arg(&file)
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap(),
    );
    assert_eq!(sim["true"]["m_p"].as_f64(), Some(2.0), "{sim}");
    assert!((sim["true"]["I_p"].as_f64().unwrap() - 0.03).abs() < 1e-8);
    let batch = |v: &serde_json::Value, k: &str| v["batch"][k].as_f64().unwrap();
    assert!((batch(&sim, "m_p") - 2.0).abs() <= 0.01 * 2.0, "{sim}");

    // the recorded data of that link: with the same file the estimates are right, with the
    // default link they are not (the known part of the torque is the file's)
    let csv = dir.join("samples.csv");
    let with = json_of(
        &host_sim()
            .args(["ident", "--json", "--params"])
            .arg(&file)
            .arg("--input")
            .arg(&csv)
            .output()
            .unwrap(),
    );
    let without = json_of(
        &host_sim()
            .args(["ident", "--json", "--input"])
            .arg(&csv)
            .output()
            .unwrap(),
    );
    assert!((batch(&with, "m_p") - 2.0).abs() <= 0.01 * 2.0, "{with}");
    assert!((batch(&without, "m_p") - 2.0).abs() > 0.1, "{without}");

    // --m-p overrides the file's payload; a typo in the file is a usage error naming the key
    let over = json_of(
        &host_sim()
            .args([
                "ident",
                "--samples",
                "6000",
                "--json",
                "--m-p",
                "1.5",
                "--params",
            ])
            .arg(&file)
            .output()
            .unwrap(),
    );
    assert_eq!(over["true"]["m_p"].as_f64(), Some(1.5));
    let typo = dir.join("typo.toml");
    std::fs::write(&typo, "mp = 2\n").unwrap();
    let out = host_sim()
        .args(["ident", "--params"])
        .arg(&typo)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("unknown key `mp`") && err.contains("typo.toml"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
