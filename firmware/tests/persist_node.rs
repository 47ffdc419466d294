//! The node and its configuration store over CAN (in-memory bus, RAM model of the G4 flash):
//! `ConfigSave` / `ConfigErase` are refused outside Config (and on a node without a store)
//! with a reason and answered with a `ParamAck` in Config; the configuration set over CAN
//! survives a simulated reset (a new node on the same flash); a save cut by a power loss at
//! every write leaves the old or the new configuration, never a mix; a stored record that the
//! node's set path refuses (a value out of range, the combined check k T_c < 2, another
//! robot's ids) leaves every default in force and latches `StoredConfig`.
#[path = "node_support/mod.rs"]
mod node_support;

use firmware::config::{id_of, Described};
use firmware::control::hybrid::HybridConfig;
use firmware::model::rp::RpParams;
use firmware::model::rrp::RrpParams;
use firmware::node::{ManualClock, NodeConfig, StoreRequest};
use firmware::persist::ram::RamFlash;
use firmware::persist::{self, ConfigStore, Error, Loaded, Record};
use firmware::protocol::table::ack_id;
use firmware::protocol::{
    ConfigErase, ConfigSave, FaultCode, Message, ModeRequest, NodeState, ParamAck, ParamGet,
    ParamResult, ParamSet,
};
use node_support::{acks, host, inject, mode, node, sent, TestNode};

type Flash = RamFlash<8192, 2048, 8>;

fn store(flash: Flash) -> ConfigStore<Flash> {
    ConfigStore::new(flash, 0..8192).unwrap()
}

/// One tick with `frames` in, then the store serviced; the acks the node sent.
fn step(
    n: &mut TestNode<'_>,
    s: &mut ConfigStore<Flash>,
    frames: &[firmware::protocol::CanFrame],
) -> Vec<ParamAck> {
    inject(n, frames);
    n.tick();
    persist::service(n, s);
    acks(&sent(n))
}

fn save() -> firmware::protocol::CanFrame {
    host(Message::ConfigSave(ConfigSave))
}

fn erase() -> firmware::protocol::CanFrame {
    host(Message::ConfigErase(ConfigErase))
}

fn set(id: u16, value: f32) -> firmware::protocol::CanFrame {
    host(Message::ParamSet(ParamSet {
        param_id: id,
        value,
    }))
}

/// The values a user sets (none is a default; k_u T_c = 0.04 < 2).
fn user_values() -> Vec<(u16, f32)> {
    vec![
        (id_of(NodeConfig::FIELDS, "watchdog_periods"), 7.0),
        (id_of(NodeConfig::FIELDS, "telemetry_divider"), 4.0),
        (id_of(HybridConfig::FIELDS, "k_u"), 40.0),
        (id_of(HybridConfig::FIELDS, "k_lambda"), 12.5),
        (id_of(HybridConfig::FIELDS, "T_c"), 0.002),
        (id_of(RpParams::FIELDS, "m2"), 1.75),
        (id_of(RpParams::FIELDS, "L"), 1.2),
    ]
}

/// Every parameter of the node as ParamGet over CAN answers it.
fn read_all(n: &mut TestNode<'_>, s: &mut ConfigStore<Flash>) -> Vec<(u16, f32)> {
    let ids: Vec<u16> = NodeConfig::FIELDS
        .iter()
        .chain(HybridConfig::FIELDS)
        .chain(RpParams::FIELDS)
        .map(|f| f.id)
        .collect();
    ids.iter()
        .map(|&id| {
            let a = step(n, s, &[host(Message::ParamGet(ParamGet { param_id: id }))]);
            assert_eq!(a.len(), 1);
            assert_eq!(a[0].result, ParamResult::Ok, "{id:#x}");
            (id, a[0].value)
        })
        .collect()
}

/// The defaults of every row, from the descriptions' `Default`s.
fn defaults() -> Vec<(u16, f32)> {
    let (nc, hc, rp) = (
        NodeConfig::default(),
        HybridConfig::default(),
        RpParams::default(),
    );
    NodeConfig::FIELDS
        .iter()
        .map(|f| (f.id, nc.get(f.id).unwrap()))
        .chain(
            HybridConfig::FIELDS
                .iter()
                .map(|f| (f.id, hc.get(f.id).unwrap())),
        )
        .chain(
            RpParams::FIELDS
                .iter()
                .map(|f| (f.id, rp.get(f.id).unwrap())),
        )
        .collect()
}

/// `base` with `changes` applied.
fn with(base: &[(u16, f32)], changes: &[(u16, f32)]) -> Vec<(u16, f32)> {
    base.iter()
        .map(|&(id, v)| (id, changes.iter().find(|c| c.0 == id).map_or(v, |c| c.1)))
        .collect()
}

/// A node booted on `flash`: (node, store, what boot found).
fn boot(
    clock: &ManualClock,
    flash: Flash,
) -> (TestNode<'_>, ConfigStore<Flash>, Result<Loaded, Error>) {
    let mut n = node(clock);
    let mut s = store(flash);
    let r = persist::boot(&mut n, &mut s);
    (n, s, r)
}

fn configure(n: &mut TestNode<'_>, s: &mut ConfigStore<Flash>, values: &[(u16, f32)]) {
    step(n, s, &[mode(ModeRequest::Config)]);
    assert_eq!(n.state(), NodeState::Config);
    for &(id, v) in values {
        let a = step(n, s, &[set(id, v)]);
        assert_eq!(a[0].result, ParamResult::Ok, "{id:#x} = {v}");
    }
}

#[test]
fn the_configuration_survives_a_reset() {
    let clock = ManualClock::default();
    let (mut n, mut s, loaded) = boot(&clock, Flash::new());
    assert_eq!(loaded, Ok(Loaded::Defaults));
    assert_eq!(n.fault(), FaultCode::None);
    configure(&mut n, &mut s, &user_values());
    let a = step(&mut n, &mut s, &[save()]);
    let stored = defaults().len();
    assert_eq!(
        a,
        vec![ParamAck {
            param_id: ack_id::CONFIG_SAVE,
            value: stored as f32,
            result: ParamResult::Ok
        }]
    );
    // reset: a new node on the same flash
    let mut flash = s.release();
    flash.power_on();
    let (mut n, mut s, loaded) = boot(&clock, flash);
    assert_eq!(loaded, Ok(Loaded::Stored(stored)));
    assert_eq!(n.state(), NodeState::Init);
    assert_eq!(read_all(&mut n, &mut s), with(&defaults(), &user_values()));
    // erase: the defaults at the next boot
    step(&mut n, &mut s, &[mode(ModeRequest::Config)]);
    let a = step(&mut n, &mut s, &[erase()]);
    assert_eq!(
        a,
        vec![ParamAck {
            param_id: ack_id::CONFIG_ERASE,
            value: 0.0,
            result: ParamResult::Ok
        }]
    );
    let mut flash = s.release();
    flash.power_on();
    let (mut n, mut s, loaded) = boot(&clock, flash);
    assert_eq!(loaded, Ok(Loaded::Defaults));
    assert_eq!(read_all(&mut n, &mut s), defaults());
}

#[test]
fn save_and_erase_are_refused_outside_config_with_a_reason() {
    let clock = ManualClock::default();
    let (mut n, mut s, _) = boot(&clock, Flash::new());
    let refused = |id| {
        vec![ParamAck {
            param_id: id,
            value: 0.0,
            result: ParamResult::WrongState,
        }]
    };
    // Init
    assert_eq!(
        step(&mut n, &mut s, &[save()]),
        refused(ack_id::CONFIG_SAVE)
    );
    assert_eq!(
        step(&mut n, &mut s, &[erase()]),
        refused(ack_id::CONFIG_ERASE)
    );
    // Stopped
    step(&mut n, &mut s, &[mode(ModeRequest::Stop)]);
    assert_eq!(n.state(), NodeState::Stopped);
    assert_eq!(
        step(&mut n, &mut s, &[save()]),
        refused(ack_id::CONFIG_SAVE)
    );
    assert_eq!(n.take_store_request(), None);
    // nothing was written
    assert_eq!(s.load(), Ok(None));
    let flash = s.release();
    assert_eq!(flash.ops(), 0);
}

#[test]
fn a_second_request_before_the_store_served_the_first_is_refused_as_busy() {
    let clock = ManualClock::default();
    let (mut n, mut s, _) = boot(&clock, Flash::new());
    step(&mut n, &mut s, &[mode(ModeRequest::Config)]);
    inject(&mut n, &[save(), erase()]);
    n.tick();
    let busy = ParamAck {
        param_id: ack_id::CONFIG_ERASE,
        value: 0.0,
        result: ParamResult::StoreBusy,
    };
    assert_eq!(acks(&sent(&mut n)), vec![busy]);
    // the first is served and answered; the store holds the save, not the erase
    persist::service(&mut n, &mut s);
    let a = acks(&sent(&mut n));
    assert_eq!(a.len(), 1);
    assert_eq!(
        (a[0].param_id, a[0].result),
        (ack_id::CONFIG_SAVE, ParamResult::Ok)
    );
    assert!(s.load().unwrap().is_some());
}

#[test]
fn a_node_without_a_store_answers_no_store() {
    let clock = ManualClock::default();
    let mut n = node(&clock);
    inject(&mut n, &[mode(ModeRequest::Config), save(), erase()]);
    n.tick();
    let a = acks(&sent(&mut n));
    let no = |id| ParamAck {
        param_id: id,
        value: 0.0,
        result: ParamResult::NoStore,
    };
    assert_eq!(a, vec![no(ack_id::CONFIG_SAVE), no(ack_id::CONFIG_ERASE)]);
    assert_eq!(n.take_store_request(), None);
}

#[test]
fn a_save_cut_at_every_write_leaves_the_old_or_the_new_configuration() {
    let clock = ManualClock::default();
    let old = with(&defaults(), &user_values());
    let changes = [
        (id_of(HybridConfig::FIELDS, "k_u"), 55.0),
        (id_of(RpParams::FIELDS, "m2"), 2.5),
        (id_of(NodeConfig::FIELDS, "heartbeat_period_s"), 0.5),
    ];
    let new = with(&old, &changes);
    // flash states from the first save to ones where the save rotates a page
    for earlier in [1, 10, 17, 18, 19, 40] {
        let (mut n, mut s, _) = boot(&clock, Flash::new());
        configure(&mut n, &mut s, &user_values());
        for _ in 0..earlier {
            assert_eq!(step(&mut n, &mut s, &[save()])[0].result, ParamResult::Ok);
        }
        configure(&mut n, &mut s, &changes);
        let flash = s.release();
        // the clean save's writes and erases
        let mut probe = flash.clone();
        probe.cut_power_at(u32::MAX);
        let mut s = store(probe);
        inject(&mut n, &[save()]);
        n.tick();
        assert_eq!(n.take_store_request(), Some(StoreRequest::Save));
        let record = persist::record_of(&n).unwrap();
        s.save(&record).unwrap();
        let ops = s.release().ops();
        for k in 0..ops {
            let mut f = flash.clone();
            f.cut_power_at(k);
            let mut s = store(f);
            inject(&mut n, &[save()]);
            n.tick();
            persist::service(&mut n, &mut s);
            let a = acks(&sent(&mut n));
            assert_eq!(a[0].result, ParamResult::StoreFailed, "cut at {k}");
            let mut f = s.release();
            f.power_on();
            let (mut m, mut s, loaded) = boot(&clock, f);
            assert!(
                matches!(loaded, Ok(Loaded::Stored(_))),
                "{earlier}, cut at {k}: {loaded:?}"
            );
            let got = read_all(&mut m, &mut s);
            assert!(
                got == old || got == new,
                "{earlier} saves, cut at {k} of {ops}: a mix {got:?}"
            );
        }
    }
}

/// A node booted on a flash holding `record`: it must refuse it with `why`, keep every
/// default and latch `StoredConfig`.
fn refused(record: &Record, why: Error) {
    let clock = ManualClock::default();
    let mut s = store(Flash::new());
    s.save(record).unwrap();
    let (mut n, mut s, loaded) = boot(&clock, s.release());
    assert_eq!(loaded, Err(why));
    assert_eq!(n.state(), NodeState::Fault);
    assert_eq!(n.fault(), FaultCode::StoredConfig);
    assert_eq!(read_all(&mut n, &mut s), defaults());
    // the heartbeat says why; ClearFault, Config: the defaults, writable
    clock.advance(1_000_000);
    inject(&mut n, &[]);
    n.tick();
    let hb = sent(&mut n).into_iter().find_map(|m| match m {
        Message::Heartbeat(h) => Some(h),
        _ => None,
    });
    assert_eq!(hb.map(|h| h.fault), Some(FaultCode::StoredConfig));
    step(&mut n, &mut s, &[mode(ModeRequest::ClearFault)]);
    configure(&mut n, &mut s, &user_values());
}

fn record(values: &[(u16, f32)]) -> Record {
    let mut r = Record::default();
    for &v in values {
        r.values.push(v).unwrap();
    }
    r
}

#[test]
fn a_stored_value_the_set_path_refuses_leaves_the_defaults() {
    let k_u = id_of(HybridConfig::FIELDS, "k_u");
    let t_c = id_of(HybridConfig::FIELDS, "T_c");
    let wd = id_of(NodeConfig::FIELDS, "watchdog_periods");
    // a value outside its row (after valid ones: nothing of them stays)
    let mut bad = user_values();
    bad.push((k_u, -1.0));
    refused(
        &record(&bad),
        Error::Refused {
            id: k_u,
            result: ParamResult::OutOfRange,
        },
    );
    // a node row outside its range
    let mut bad = user_values();
    bad.insert(0, (wd, 1.0));
    refused(
        &record(&bad),
        Error::Refused {
            id: wd,
            result: ParamResult::OutOfRange,
        },
    );
    // each value in range, together beyond the stability bound k_u T_c < 2 of seed (24)
    refused(
        &record(&[(t_c, 0.1), (k_u, 25.0)]),
        Error::Refused {
            id: t_c,
            result: ParamResult::OutOfRange,
        },
    );
    // the watchdog time T_c * periods beyond 1 s (T_c raised by the same record): the robot's
    // values go back too
    let k_l = id_of(HybridConfig::FIELDS, "k_lambda");
    let r = record(&[(k_u, 1.0), (k_l, 1.0), (t_c, 0.5), (wd, 10.0)]);
    refused(
        &r,
        Error::Refused {
            id: wd,
            result: ParamResult::OutOfRange,
        },
    );
    // a non-finite value
    refused(
        &record(&[(k_u, f32::NAN)]),
        Error::Refused {
            id: k_u,
            result: ParamResult::OutOfRange,
        },
    );
}

#[test]
fn an_unreadable_flash_at_boot_latches_storage_and_keeps_the_defaults() {
    use embedded_storage::nor_flash::NorFlash;
    let mut f = Flash::new();
    f.cut_power_at(0);
    // the power goes during this erase: every later read fails
    assert!(f.erase(0, 2048).is_err());
    let clock = ManualClock::default();
    let (mut n, mut s, loaded) = boot(&clock, f);
    assert!(matches!(loaded, Err(Error::Flash(_))), "{loaded:?}");
    assert_eq!(
        (n.state(), n.fault()),
        (NodeState::Fault, FaultCode::Storage)
    );
    assert_eq!(read_all(&mut n, &mut s), defaults());
}

#[test]
fn another_robots_record_is_refused() {
    // the RRP arm's model rows on the RP node
    let rrp = RrpParams::default();
    let values: Vec<(u16, f32)> = RrpParams::FIELDS
        .iter()
        .map(|f| (f.id, rrp.get(f.id).unwrap()))
        .collect();
    let first = values[0].0;
    refused(
        &record(&values),
        Error::Refused {
            id: first,
            result: ParamResult::UnknownParam,
        },
    );
}

#[test]
fn every_robots_configuration_fits_a_record() {
    for r in firmware::config::ROBOTS {
        let n = NodeConfig::FIELDS.len() + r.sections.iter().map(|s| s.fields.len()).sum::<usize>();
        assert!(n <= persist::MAX_VALUES, "{}: {n} values", r.name);
    }
}

/// The node with the run-time robot choice (`AnyRobot`, as on the board).
type AnyNode<'c> = firmware::node::ControllerNode<
    firmware::node::MemBus<{ node_support::DEPTH }>,
    &'c ManualClock,
    firmware::node::AnyRobot,
>;

fn any_node(clock: &ManualClock) -> AnyNode<'_> {
    let robot = firmware::node::AnyRobot::with_defaults(firmware::node::RobotKind::Rp).unwrap();
    firmware::node::ControllerNode::new(
        firmware::node::MemBus::new(),
        clock,
        robot,
        firmware::protocol::Topology::DEFAULT,
        NodeConfig::default(),
    )
}

/// One tick of an `AnyNode` with `frames` in, the store serviced; the acks it sent.
fn any_step(
    n: &mut AnyNode<'_>,
    s: &mut ConfigStore<Flash>,
    frames: &[firmware::protocol::CanFrame],
) -> Vec<ParamAck> {
    inject(n, frames);
    n.tick();
    persist::service(n, s);
    acks(&sent(n))
}

#[test]
fn the_robot_choice_and_its_rows_survive_a_reset() {
    let clock = ManualClock::default();
    let robot_row = firmware::node::select::ROBOT;
    let m1 = id_of(RrpParams::FIELDS, "m1");
    let mut n = any_node(&clock);
    let mut s = store(Flash::new());
    assert_eq!(persist::boot(&mut n, &mut s), Ok(Loaded::Defaults));
    any_step(&mut n, &mut s, &[mode(ModeRequest::Config)]);
    for (id, v) in [(robot_row, 1.0), (m1, 12.5)] {
        let a = any_step(&mut n, &mut s, &[set(id, v)]);
        assert_eq!(a[0].result, ParamResult::Ok, "{id:#x} = {v}");
    }
    let a = any_step(&mut n, &mut s, &[save()]);
    assert_eq!(a[0].result, ParamResult::Ok);

    // reset: the board boots on the RP arm, the store brings back the RRP arm and its m1
    let mut flash = s.release();
    flash.power_on();
    let mut n = any_node(&clock);
    let mut s = store(flash);
    assert!(matches!(
        persist::boot(&mut n, &mut s),
        Ok(Loaded::Stored(_))
    ));
    assert_eq!(n.fault(), FaultCode::None);
    assert_eq!(n.robot().kind(), firmware::node::RobotKind::Rrp);
    for (id, v) in [(robot_row, 1.0), (m1, 12.5)] {
        let a = any_step(
            &mut n,
            &mut s,
            &[host(Message::ParamGet(ParamGet { param_id: id }))],
        );
        assert_eq!((a[0].result, a[0].value), (ParamResult::Ok, v), "{id:#x}");
    }
}

/// A stored watchdog time of exactly `MAX_WATCHDOG_MS` is inside the bound (T_c = 1 ms, N =
/// 1000 periods: 1 s) and loads; one period more is refused with the defaults kept.
#[test]
fn a_stored_watchdog_time_at_the_bound_loads() {
    let wd = id_of(NodeConfig::FIELDS, "watchdog_periods");
    let n_max = u32::try_from(firmware::node::MAX_WATCHDOG_MS).unwrap();
    let clock = ManualClock::default();
    let mut s = store(Flash::new());
    #[allow(clippy::cast_precision_loss)]
    s.save(&record(&[(wd, n_max as f32)])).unwrap();
    let (n, _s, loaded) = boot(&clock, s.release());
    assert!(loaded.is_ok(), "{loaded:?}");
    assert_eq!(n.config().watchdog_periods, n_max);
    #[allow(clippy::cast_precision_loss)]
    refused(
        &record(&[(wd, (n_max + 1) as f32)]),
        Error::Refused {
            id: wd,
            result: ParamResult::OutOfRange,
        },
    );
}
