//! LocalForce: the board's ADS1220 samples enter the node through its force input port, not
//! as CAN frames: the node steps on them exactly as on a force sensor's frames from the bus.
mod node_support;

use firmware::control::hybrid::HybridConfig;
use firmware::io::ads1220::{Ads1220ErrorKind, LoadCellReading as AdcReading};
use firmware::io::LocalForce;
use firmware::model::rp::RpParams;
use firmware::node::{ControllerNode, ForceInput, ManualClock, MemBus, NodeConfig, RpRobot};
use firmware::protocol::{ForceStatus, Message, ModeRequest, NodeState, ParamSet, Topology};
use node_support::*;

fn reading(newtons: f32, seq: u32, fresh: bool) -> AdcReading {
    AdcReading {
        newtons,
        code: 0,
        seq,
        age_us: 0,
        fresh,
    }
}

#[test]
fn fresh_readings_are_kept_until_taken_old_ones_and_errors_are_flagged() {
    let mut f = LocalForce::new();
    // seq 21 -> 21 mod 16 = 5, as on the wire
    f.publish(Ok(Some(reading(12.345, 21, true))), 0);
    assert!(f.has_pending());
    let s = f.poll(0).unwrap();
    assert_eq!(
        (s.lambda_meas, s.status, s.seq),
        (12.345, ForceStatus::Ok, 5)
    );
    assert_eq!(f.poll(0), None);

    f.publish(Ok(Some(reading(1.0, 2, false))), 0);
    f.publish(Ok(None), 0);
    assert!(!f.has_pending());

    for (kind, status) in [
        (Ads1220ErrorKind::Saturated, ForceStatus::Saturated),
        (Ads1220ErrorKind::OutOfRange, ForceStatus::Saturated),
        (Ads1220ErrorKind::Stale, ForceStatus::Fault),
        (Ads1220ErrorKind::Spi, ForceStatus::Fault),
    ] {
        f.publish(Err(kind), 7);
        let s = f.poll(0).unwrap();
        assert_eq!(
            (s.status, s.lambda_meas, s.seq),
            (status, 0.0, 7),
            "{kind:?}"
        );
    }

    // a newer reading replaces an untaken one
    f.publish(Ok(Some(reading(1.0, 1, true))), 0);
    f.publish(Ok(Some(reading(2.0, 2, true))), 0);
    assert_eq!(f.poll(0).map(|s| (s.seq, s.lambda_meas)), Some((2, 2.0)));
}

/// The sensor-source node on the local port and the same node fed force frames from the bus
/// send the same torques; the local samples are no bus frames (not counted as received).
#[test]
fn the_local_port_drives_the_sensor_law_like_a_force_sensor_on_the_bus() {
    let (c_local, c_bus) = (ManualClock::new(0), ManualClock::new(0));
    let robot = || RpRobot::new(RpParams::default(), HybridConfig::default()).unwrap();
    let mut local = ControllerNode::with_force_input(
        MemBus::<DEPTH>::new(),
        &c_local,
        robot(),
        LocalForce::new(),
        Topology::DEFAULT,
        NodeConfig::default(),
    );
    let mut remote = node(&c_bus);
    let sensor = host(Message::ParamSet(ParamSet {
        param_id: param::LAMBDA_SOURCE,
        value: 1.0,
    }));
    assert!(local.bus_mut().inject(mode(ModeRequest::Config)));
    inject(&mut remote, &[mode(ModeRequest::Config)]);
    local.tick();
    remote.tick();
    let start = [sensor, setpoint(0.1, 5.0)];
    for f in start
        .into_iter()
        .chain([arm(&local), mode(ModeRequest::Run)])
    {
        assert!(local.bus_mut().inject(f));
    }
    inject(&mut remote, &start);
    let armed = arm(&remote);
    inject(&mut remote, &[armed, mode(ModeRequest::Run)]);
    local.tick();
    remote.tick();
    assert_eq!(
        (local.state(), remote.state()),
        (NodeState::Run, NodeState::Run)
    );
    let mut n_torques = 0;
    for k in 1..=50_u32 {
        c_local.advance(T_US);
        c_bus.advance(T_US);
        let (q, qd) = on_guide(0.3 + 1e-4 * k as f32, 0.1);
        let lambda = 4.0 + 0.01 * k as f32;
        let [j0, j1, force] = sample(q, qd, k as u8, lambda);
        assert!(local.bus_mut().inject(j0) && local.bus_mut().inject(j1));
        local
            .force_input_mut()
            .publish(Ok(Some(reading(lambda, k, true))), 0);
        inject(&mut remote, &[j0, j1, force]);
        let (a, b) = (local.tick(), remote.tick());
        assert_eq!(a.received, 2, "the local sample is no bus frame");
        assert_eq!(b.received, 3);
        assert_eq!(a.tripped, None);
        // the wire quantises lambda to 1 mN: equal to well within the law's gain times that
        let (ta, tb) = (a.torque.unwrap(), b.torque.unwrap());
        for (x, y) in ta.iter().zip(&tb) {
            assert!((x - y).abs() <= 1e-3 * (1.0 + y.abs()), "{ta:?} vs {tb:?}");
        }
        n_torques += 1;
    }
    assert_eq!(n_torques, 50);
    // the start (mode, parameter, set-point, host heartbeat, Run), then two frames a sample
    assert_eq!(local.stats().rx_frames, 5 + 100);
}
