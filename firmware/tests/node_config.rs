//! The configuration descriptions as the node and its users see them: wire ids unique per
//! node + robot (and kept: the HIL and saved scripts use them), every row's default equal to
//! the struct's `Default`, get/set by id and by name with per-row validation, and one row
//! added through the same macro showing up in get/set, the docs table and the rows the DBC's
//! parameter-id value table is written from (the writer is host-side: host-sim's
//! `gen::dbc::tests::a_row_added_in_one_place_shows_in_the_dbc` checks the DBC text).
use firmware::config::{self, docs, Described, Error, Field, Kind};
use firmware::control::hybrid::{HybridConfig, LambdaSource, Law};
use firmware::model::link::{LinkParams, Payload};
use firmware::model::rp::RpParams;
use firmware::model::rrp::RrpParams;
use firmware::node::{NodeConfig, Robot, RpRobot, RrpRobot};
use firmware::protocol::ParamResult;

#[test]
fn wire_ids_are_unique_per_node_and_robot() {
    for r in config::ROBOTS {
        let mut ids: Vec<(u16, &str)> = config::NODE
            .fields
            .iter()
            .chain(r.sections.iter().flat_map(|s| s.fields.iter()))
            .map(|f| (f.id, f.name))
            .collect();
        ids.sort();
        for w in ids.windows(2) {
            assert_ne!(w[0].0, w[1].0, "{}: {} and {}", r.name, w[0].1, w[1].1);
        }
        // names are unique within a node + robot too (the TOML keys of one file, the names of
        // the DBC's parameter-id value table)
        let mut names: Vec<&str> = ids.iter().map(|&(_, name)| name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), ids.len(), "{}", r.name);
    }
    // the DBC writer's listing holds every row of every section once
    let total: usize = config::all_sections().map(|s| s.fields.len()).sum();
    assert_eq!(config::all_fields().count(), total);
    // each node robot serves exactly its robot's sections after the robot choice
    // (firmware/tests/node_select.rs checks the run-time choice's)
    for (name, fields) in [("rp", RpRobot::FIELDS), ("rrp", RrpRobot::FIELDS)] {
        let r = config::robot(name).unwrap();
        let (choice, own) = r.sections.split_first().unwrap();
        assert_eq!(choice.name, config::SELECT.name);
        assert_eq!(fields.len(), own.len(), "{name}");
        for (a, b) in fields.iter().zip(own) {
            assert_eq!(*a, b.fields, "{name}");
        }
    }
}

#[test]
fn the_rp_wire_ids_are_the_ones_the_hil_has_always_used() {
    // (protocol v1's parameter ids; changing one breaks saved host scripts)
    let want = [
        ("T_c", 0x0010),
        ("k_u", 0x0011),
        ("k_lambda", 0x0012),
        ("lambda_source", 0x0013),
        ("law", 0x0014),
        ("tau_max_1", 0x0015),
        ("tau_max_2", 0x0016),
        ("max_force_age", 0x0017),
    ];
    for (name, id) in want {
        assert_eq!(config::id_of(HybridConfig::FIELDS, name), id, "{name}");
    }
    for (name, id) in [
        ("I1", 0x20),
        ("I2", 0x21),
        ("m2", 0x22),
        ("d", 0x23),
        ("L", 0x24),
    ] {
        assert_eq!(config::id_of(RpParams::FIELDS, name), id, "{name}");
    }
    for (name, id) in [
        ("watchdog_periods", 1),
        ("telemetry_divider", 2),
        ("heartbeat_period_s", 3),
    ] {
        assert_eq!(config::id_of(NodeConfig::FIELDS, name), id, "{name}");
    }
    assert_eq!(config::id_of(HybridConfig::FIELDS, "no such row"), 0);
}

/// Every row's default (the table) equals the struct's `Default` read through `get`, and the
/// defaults pass their own rows.
fn defaults_agree<T: Described + Default>() {
    let d = T::default();
    for f in T::FIELDS {
        assert_eq!(d.get(f.id), Some(f.default), "{}", f.name);
        assert!(f.check(f.default).is_ok(), "{}", f.name);
        assert!(!f.doc.is_empty() && !f.name.is_empty(), "{:?}", f);
    }
    assert_eq!(d.check(), Ok(()));
}

#[test]
fn row_defaults_are_the_struct_defaults() {
    defaults_agree::<NodeConfig>();
    defaults_agree::<HybridConfig>();
    defaults_agree::<RpParams>();
    defaults_agree::<RrpParams>();
    defaults_agree::<LinkParams>();
    defaults_agree::<Payload>();
    // the enum codes are the rows' choices, in order
    let law = HybridConfig::field_named("law").unwrap();
    assert_eq!(law.kind, Kind::Choice(&["feedforward", "feedback"]));
    assert_eq!(law.choice_code("feedback"), Some(1.0));
    let c = HybridConfig {
        law: Law::Feedforward,
        lambda_source: LambdaSource::Sensor,
        ..HybridConfig::default()
    };
    assert_eq!(c.get_named("law"), Some(0.0));
    assert_eq!(c.get_named("lambda_source"), Some(1.0));
}

/// The wire's `LambdaSourceCode` (protocol crate, which cannot see the firmware) and the
/// configuration's `LambdaSource` choice agree code by code, so the node's mapping of a
/// `LambdaSourceSelect` through the `lambda_source` row picks the source it names.
#[test]
fn the_wire_lambda_source_codes_are_the_configuration_choices() {
    use firmware::config::Choice;
    use firmware::protocol::LambdaSourceCode;
    assert_eq!(LambdaSourceCode::ALL.len(), LambdaSource::CHOICES.len());
    let row = HybridConfig::field_named("lambda_source").unwrap();
    for &(code, name) in LambdaSourceCode::CHOICES {
        let choice = LambdaSource::from_code(code).unwrap();
        assert_eq!(choice.code(), code);
        assert_eq!(
            LambdaSource::CHOICES[usize::from(code)],
            name.to_lowercase(),
            "{name}"
        );
        let mut c = HybridConfig::default();
        c.set(row.id, f32::from(code)).unwrap();
        assert_eq!(c.lambda_source, choice);
    }
}

#[test]
fn set_validates_each_row_and_names_field_and_value() {
    let mut c = HybridConfig::default();
    c.set_named("k_u", 25.0).unwrap();
    assert_eq!(c.k_u, 25.0);
    c.set_named("law", 0.0).unwrap();
    assert_eq!(c.law, Law::Feedforward);
    c.set_named("max_force_age", 7.0).unwrap();
    assert_eq!(c.max_force_age, 7);
    let before = c;
    for (name, bad) in [
        ("T_c", 0.0),           // open lower bound
        ("T_c", 1.5),           // above the row's max
        ("k_lambda", f32::NAN), // not finite
        ("law", 2.0),           // no such choice
        ("law", 0.5),           // not a code
        ("max_force_age", 2.5), // not whole
        ("max_force_age", 0.0), // below 1
    ] {
        match c.set_named(name, bad) {
            Err(Error::OutOfRange { field, value }) => {
                assert_eq!(field.name, name);
                assert!(value == bad || (value.is_nan() && bad.is_nan()));
                let text = Error::OutOfRange { field, value }.to_string();
                assert!(text.contains(name), "{text}");
            }
            other => panic!("{name} = {bad}: {other:?}"),
        }
        assert_eq!(c, before, "{name} = {bad} changed the config");
    }
    assert_eq!(c.set(0x0999, 1.0), Err(Error::UnknownId(0x0999)));
    assert_eq!(c.set_named("K_u", 1.0), Err(Error::UnknownName));
    assert_eq!(
        ParamResult::from(Error::UnknownId(1)),
        ParamResult::UnknownParam
    );
    // the signed offset d takes negative values, the masses do not
    let mut p = RpParams::default();
    p.set_named("d", -0.3).unwrap();
    assert!(p.set_named("m2", -0.3).is_err());
    assert!(p.set_named("m2", 0.0).is_err());
}

#[test]
fn the_robot_serves_its_rows_through_the_node_interface() {
    let mut r = RpRobot::new(RpParams::default(), HybridConfig::default()).unwrap();
    let id = |name| config::id_of(HybridConfig::FIELDS, name);
    let m2 = config::id_of(RpParams::FIELDS, "m2");
    r.set_params(&[(id("k_u"), 12.0), (m2, 3.0)]).unwrap();
    assert_eq!(r.param(id("k_u")), Some(12.0));
    assert_eq!(r.config().k_u, 12.0);
    assert_eq!(r.params().m2, 3.0);
    // all or none: the second item is out of its row's range
    assert_eq!(
        r.set_params(&[(id("k_u"), 5.0), (m2, -1.0)]),
        Err((m2, ParamResult::OutOfRange))
    );
    assert_eq!(r.config().k_u, 12.0);
    // the cross-field check stays with the owner: k_lambda T_c = 2.5 passes the row, not validate
    assert_eq!(
        r.set_params(&[(id("k_lambda"), 2500.0)]),
        Err((id("k_lambda"), ParamResult::OutOfRange))
    );
    assert_eq!(r.param(0x0999), None);
}

firmware::described! {
    /// A test-only configuration: the RP arm's model with one more row (a viscous friction).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Extended {
        /// Offset d of the link-2 COM.
        d: f32 = 0.2, real("d", 0x0023, "m", -1.0e6 <= x <= 1.0e6),
        /// Viscous friction b of joint 1 (the added row).
        b: f32 = 0.05, real("b", 0x0025, "N m s", 0.0 <= x <= 100.0),
    }
}

#[test]
fn a_row_added_in_one_place_shows_everywhere() {
    let b: &Field = Extended::field_named("b").unwrap();
    assert_eq!((b.id, b.unit, b.default), (0x0025, "N m s", 0.05));
    // get / set by id and by name, validated by its row
    let mut e = Extended::default();
    assert_eq!(e.get(0x0025), Some(0.05));
    e.set(0x0025, 0.5).unwrap();
    assert_eq!(e.b, 0.5);
    assert!(e.set_named("b", 101.0).is_err());
    assert_eq!(e.b, 0.5);
    // the docs table
    let section = config::Section {
        name: "test.extended",
        title: "Test",
        fields: Extended::FIELDS,
    };
    let mut text = String::new();
    docs::write_section(&mut text, &section).unwrap();
    assert!(
        text.contains("| `b` | 0x0025 | N m s | [0, 100] | 0.05 | Viscous friction b of joint 1 (the added row). |"),
        "{text}"
    );
    // what the DBC's parameter-id value table is written from: (id, name) of every row
    let listed: Vec<(u16, &str)> = section.fields.iter().map(|f| (f.id, f.name)).collect();
    assert!(listed.contains(&(0x0025, "b")));
}

/// With the `serde` feature (host-sim enables it; `cargo test -p firmware --features serde`):
/// the TOML keys are the row names, missing keys default, unknown keys are refused.
#[cfg(feature = "serde")]
mod serde_form {
    use super::*;

    #[test]
    fn the_added_row_round_trips_through_toml() {
        let e = Extended { d: -0.1, b: 0.25 };
        let text = toml::to_string(&e).unwrap();
        assert!(text.contains("b = 0.25"), "{text}");
        assert_eq!(toml::from_str::<Extended>(&text).unwrap(), e);
        let partial: Extended = toml::from_str("b = 1").unwrap();
        assert_eq!(
            partial,
            Extended {
                b: 1.0,
                ..Extended::default()
            }
        );
        assert!(toml::from_str::<Extended>("B = 1").is_err());
    }

    /// TOML text and back give the same value, and the text's keys are the row names.
    fn round_trip<T>(v: &T)
    where
        T: Described + serde::Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug,
    {
        let text = toml::to_string(v).unwrap();
        assert_eq!(&toml::from_str::<T>(&text).unwrap(), v);
        let t: toml::Table = toml::from_str(&text).unwrap();
        let mut keys: Vec<&str> = t.keys().map(String::as_str).collect();
        let mut names: Vec<&str> = T::FIELDS.iter().map(|f| f.name).collect();
        keys.sort();
        names.sort();
        assert_eq!(keys, names);
    }

    #[test]
    fn the_firmware_configurations_use_the_seed_names() {
        let c: HybridConfig =
            toml::from_str("T_c = 0.002\nlaw = \"feedforward\"\nlambda_source = \"sensor\"")
                .unwrap();
        assert_eq!(c.t_c, 0.002);
        assert_eq!(
            (c.law, c.lambda_source),
            (Law::Feedforward, LambdaSource::Sensor)
        );
        assert_eq!(c.k_u, HybridConfig::default().k_u);
        assert!(toml::from_str::<HybridConfig>("law = \"both\"").is_err());
        let p: RrpParams = toml::from_str("L = 0.75\nIc1 = 0.5").unwrap();
        assert_eq!((p.l, p.ic1, p.m1), (0.75, 0.5, RrpParams::default().m1));
        round_trip(&RrpParams {
            m1: 12.5,
            ..RrpParams::default()
        });
        round_trip(&HybridConfig {
            law: Law::Feedforward,
            ..HybridConfig::default()
        });
        round_trip(&RpParams::default());
        round_trip(&LinkParams::default());
        round_trip(&Payload {
            m_p: 0.5,
            i_p: 0.01,
        });
        round_trip(&NodeConfig::default());
        let n: NodeConfig = toml::from_str("watchdog_periods = 7").unwrap();
        assert_eq!(n.watchdog_periods, 7);
    }
}
