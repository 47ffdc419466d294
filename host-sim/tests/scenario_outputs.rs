//! The outputs of `host-sim run` as a user meets them: the columns documented in
//! docs/outputs.md, the JSON layout, the files of `--out`, the flags refused before a run and
//! the exit codes.
use std::path::PathBuf;
use std::process::Command;

use host_sim::output::columns_markdown;
use host_sim::scenario::{rp_guide, rrp, SCHEMA};

fn host_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("host-sim-{name}-{}", std::process::id()))
}

#[test]
fn docs_list_every_column_with_its_unit() {
    let docs = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/outputs.md"))
        .expect("docs/outputs.md");
    for (what, table) in [
        ("rp-guide", columns_markdown(&rp_guide::COLUMN_DOCS)),
        ("rrp", columns_markdown(&rrp::COLUMN_DOCS)),
    ] {
        assert!(
            docs.contains(&table),
            "docs/outputs.md must hold the {what} column table as the code has it:\n{table}"
        );
    }
    assert!(docs.contains(&format!("\"schema\": {SCHEMA}")));
}

#[test]
fn json_has_arrays_one_enum_casing_no_spaces_and_timing_apart() {
    for args in [
        &["run", "rp-guide", "--scenario", "static", "--json"][..],
        &[
            "run",
            "rrp",
            "--scenario",
            "gravity-hold",
            "--duration",
            "0.2",
            "--json",
        ][..],
        &["run", "rrp", "--scenario", "analysis", "--json"][..],
    ] {
        let out = host_sim().args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let m = v.as_object().unwrap();
        assert_eq!(v["schema"], SCHEMA, "{args:?}");
        for (k, x) in m {
            assert!(!k.contains(' ') && !k.contains('-'), "key {k:?}");
            // no vector flattened into _1, _2, _3 keys
            assert!(!k.ends_with("_1") && !k.ends_with("_2"), "key {k:?}");
            if let Some(t) = x.as_str() {
                assert_eq!(t, t.to_lowercase(), "{k}: {t}");
                assert!(
                    !t.contains('_') && !t.contains(' '),
                    "{k}: {t} is not kebab-case"
                );
            }
        }
        let timed = args.contains(&"analysis");
        assert_eq!(m.contains_key("timing"), !timed, "{args:?}");
        assert!(!m.contains_key("wall_time_s") && !m.contains_key("real_time_factor"));
    }
    let out = host_sim()
        .args(["run", "rp-guide", "--scenario", "static", "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["max_abs_tau"].as_array().map(Vec::len), Some(2));
    assert_eq!(v["max_drift_q"].as_array().map(Vec::len), Some(2));
    assert!(v["timing"]["wall_time_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn human_summary_has_units_and_plain_numbers() {
    let out = host_sim()
        .args(["run", "rp-guide", "--scenario", "static"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(
        text.lines()
            .any(|l| l.starts_with("rate") && l.ends_with(" 1000 Hz")),
        "{text}"
    );
    assert!(
        text.lines()
            .any(|l| l.starts_with("duration") && l.ends_with(" 1 s")),
        "{text}"
    );
    assert!(text.contains(" m/s\n") && text.contains(" N\n"), "{text}");
    assert!(!text.contains("1.000000e3"), "{text}");
}

#[test]
fn out_streams_run_csv_with_the_documented_header_and_leaves_no_temporaries() {
    let dir = temp("out");
    let out = host_sim()
        .args([
            "run",
            "rp-guide",
            "--scenario",
            "feedback",
            "--duration",
            "0.5",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(rp_guide::COLUMNS.join(",").as_str()));
    assert_eq!(lines.count(), 500, "one row per tick");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "e_lambda.png",
            "e_u.png",
            "h.png",
            "lambda.png",
            "run.csv",
            "tau.png",
            "u.png"
        ]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unwritable_out_fails_before_the_run() {
    // a regular file where the directory should be: refused at once, naming --out, exit 1
    let file = temp("not-a-dir");
    std::fs::write(&file, "x").unwrap();
    let start = std::time::Instant::now();
    let out = host_sim()
        .args(["run", "rp-guide", "--duration", "100000", "--out"])
        .arg(file.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("--out") && err.contains("not-a-dir"), "{err}");
    assert!(start.elapsed().as_secs() < 20, "the run was not skipped");
    let _ = std::fs::remove_file(&file);
}

#[test]
fn refused_flags_name_the_flag_and_exit_2() {
    for (args, flag) in [
        (&["--force-noise", "-1"][..], "--force-noise"),
        (&["--force-noise", "NaN"][..], "--force-noise"),
        (&["--mismatch", "1.5"][..], "--mismatch"),
        (&["--duration", "0.0001"][..], "--duration"),
        (&["--rate", "0"][..], "--rate"),
        (&["--substeps", "0"][..], "--substeps"),
        (&["--k-lambda", "2500"][..], "--k-lambda"),
    ] {
        let out = host_sim()
            .args(["run", "rp-guide", "--scenario", "mismatch"])
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?}: {err}");
    }
    let out = host_sim()
        .args([
            "run",
            "rrp",
            "--scenario",
            "gravity-hold",
            "--torque-noise",
            "-0.1",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--torque-noise"));
    // clap's own usage errors are 2 as well
    let out = host_sim()
        .args(["run", "rp-guide", "--no-such-flag"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn help_documents_the_exit_codes_and_the_substeps_default() {
    let out = host_sim().arg("--help").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("Exit status") && text.contains("2 on a usage error"),
        "{text}"
    );
    let out = host_sim()
        .args(["run", "rp-guide", "--help"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let default = host_sim::plant::Plant::<2>::DEFAULT_SUBSTEPS;
    assert!(text.contains(&format!("[default: {default}]")), "{text}");
}
