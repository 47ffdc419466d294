//! Parameter files as the CLI reads them (`--params FILE` of `model`, `run rrp`,
//! `run rp-guide`, `hil`): the examples/ files load through the commands' own argument
//! structs, a partial file changes only the keys it names, an unknown key or a missing file is
//! an error naming key and file, and `model` and `run` take the same keys.
use std::path::{Path, PathBuf};

use clap::Parser;
use host_sim::cmd::run::{RpGuideArgs, RrpArgs};
use host_sim::params;
use host_sim::scenario::rp_guide::{RpGuideConfig, Scenario as RpScenario};
use host_sim::scenario::rrp::{RrpConfig, Scenario as RrpScenario};

#[derive(Parser)]
struct Rrp {
    #[command(flatten)]
    a: RrpArgs,
}

#[derive(Parser)]
struct RpGuide {
    #[command(flatten)]
    a: RpGuideArgs,
}

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples")
        .join(name)
}

fn rrp_config(args: &[&str]) -> anyhow::Result<RrpConfig> {
    let argv = std::iter::once("run-rrp").chain(args.iter().copied());
    Rrp::try_parse_from(argv)?.a.config()
}

fn rp_config(args: &[&str]) -> anyhow::Result<RpGuideConfig> {
    let argv = std::iter::once("run-rp-guide").chain(args.iter().copied());
    RpGuide::try_parse_from(argv)?.a.config()
}

/// The file's keys and values, read independently of host-sim.
fn file_values(path: &Path) -> Vec<(String, f64)> {
    let t: toml::Table = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    t.into_iter()
        .map(|(k, v)| {
            (
                k,
                v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap(),
            )
        })
        .collect()
}

/// `value`'s TOML keys and numbers.
fn values_of<T: serde::Serialize>(value: &T) -> toml::Table {
    toml::Table::try_from(value).unwrap()
}

fn number(t: &toml::Table, k: &str) -> Option<f64> {
    t.get(k).and_then(|v| v.as_float())
}

fn temp(name: &str, text: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("cli_params_{}_{name}", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
}

/// Every key of `robot`'s example reaches `run` (the plant's f64 description, exact) when
/// given, and `model` (the firmware's f32 rows, rounded to f32) where the model has it.
fn check_example(robot: &str, run: Option<&toml::Table>, model: &toml::Table) {
    let vals = file_values(&example(&format!("{robot}.toml")));
    let keys = params::keys(robot).unwrap();
    assert_eq!(vals.len(), keys.len(), "{robot}.toml names every key");
    for (k, v) in &vals {
        if let Some(run) = run {
            assert_eq!(number(run, k), Some(*v), "run {robot}: {k}");
        }
        let plant_only = params::PLANT_KEYS.iter().any(|p| p.0 == robot && p.1 == k);
        let want = (!plant_only).then(|| f64::from(*v as f32));
        assert_eq!(number(model, k), want, "model {robot}: {k}");
    }
}

#[test]
fn every_example_loads_through_the_cli_and_every_key_arrives() {
    // rrp: `run rrp` and `model rrp`
    let path = example("rrp.toml");
    let run = values_of(
        &rrp_config(&["--params", path.to_str().unwrap()])
            .unwrap()
            .params,
    );
    check_example(
        "rrp",
        Some(&run),
        &values_of(&params::rrp_arm(Some(&path)).unwrap().0),
    );
    // rp: `run rp-guide` (and `hil`, which takes the same options) and `model rp`
    let path = example("rp.toml");
    let run = values_of(
        &rp_config(&["--params", path.to_str().unwrap()])
            .unwrap()
            .params,
    );
    check_example(
        "rp",
        Some(&run),
        &values_of(&params::rp_arm(Some(&path)).unwrap().0),
    );
    // link: `model link`
    let path = example("link.toml");
    check_example(
        "link",
        None,
        &values_of(&params::link(Some(&path)).unwrap().0),
    );
}

#[test]
fn a_partial_file_overlays_the_scenario_defaults() {
    // the case: `L = 0.5` alone must not reset the self-motion scenario's m1 = 100
    let f = temp("partial.toml", "L = 0.6\n");
    let c = rrp_config(&["--scenario", "self-motion", "--params", f.to_str().unwrap()]).unwrap();
    let want = RrpConfig::new(RrpScenario::SelfMotion);
    assert_eq!(c.params.l, 0.6);
    assert_eq!(
        c.params,
        host_sim::plant::robots::RrpDescription {
            l: 0.6,
            ..want.params
        }
    );
    let f = temp("partial-rp.toml", "m2 = 3\n");
    let c = rp_config(&["--scenario", "mismatch", "--params", f.to_str().unwrap()]).unwrap();
    let want = RpGuideConfig::new(RpScenario::Mismatch);
    assert_eq!(c.params.m2, 3.0);
    assert_eq!((c.params.i1, c.params.l), (want.params.i1, want.params.l));
    assert_eq!((c.mismatch, c.source), (want.mismatch, want.source));
}

#[test]
fn unknown_keys_and_missing_files_are_errors_naming_them() {
    let f = temp("typo.toml", "m_1 = 50\n");
    let e = format!(
        "{:#}",
        rrp_config(&["--params", f.to_str().unwrap()]).unwrap_err()
    );
    assert!(e.contains("`m_1`") && e.contains("typo.toml"), "{e}");
    let e = format!(
        "{:#}",
        rp_config(&["--params", f.to_str().unwrap()]).unwrap_err()
    );
    assert!(e.contains("`m_1`") && e.contains("typo.toml"), "{e}");
    let missing = std::env::temp_dir().join("cli_params_no_such_file.toml");
    let e = format!(
        "{:#}",
        rrp_config(&["--params", missing.to_str().unwrap()]).unwrap_err()
    );
    assert!(e.contains("cli_params_no_such_file.toml"), "{e}");
    // a value outside its row, named with the file
    let f = temp("neg.toml", "m2 = -1\n");
    let e = format!("{:#}", params::rrp_arm(Some(&f)).unwrap_err());
    assert!(e.contains("m2") && e.contains("neg.toml"), "{e}");
}

#[test]
fn model_and_run_take_the_same_keys() {
    // `q3_max` and `I_off` (the plant's) are accepted by `model rrp` too, and change nothing
    // in the firmware's model
    let f = temp("stroke.toml", "q3_max = 2.0\nI_off = 0.02\nm3 = 1.5\n");
    let (p, _) = params::rrp_arm(Some(&f)).unwrap();
    assert_eq!(
        p,
        firmware::model::rrp::RrpParams {
            m3: 1.5,
            ..Default::default()
        }
    );
    let c = rrp_config(&["--params", f.to_str().unwrap()]).unwrap();
    assert_eq!(
        (c.params.q3_max, c.params.i_off, c.params.m3),
        (2.0, 0.02, 1.5)
    );
}
