//! LocalForceBus: local ADS1220 readings reach the node's receive path as protocol
//! `ForceReading` frames of the force-sensor id, ahead of the bus's frames.
use embedded_can::nb::Can;
use firmware::io::ads1220::{Ads1220ErrorKind, LoadCellReading as AdcReading};
use firmware::io::LocalForceBus;
use firmware::node::MemBus;
use firmware::protocol::{CanFrame, ForceStatus, JointState, Message, Node as BusNode, Topology};

fn reading(newtons: f32, seq: u32, fresh: bool) -> AdcReading {
    AdcReading {
        newtons,
        code: 0,
        seq,
        age_us: 0,
        fresh,
    }
}

fn decode(t: &Topology, f: &CanFrame) -> (BusNode, Message) {
    t.decode(f).expect("a valid frame")
}

#[test]
fn fresh_reading_comes_first_as_a_force_frame() {
    let t = Topology::DEFAULT;
    let mut inner = MemBus::<8>::new();
    let js = JointState {
        q: 0.5,
        qdot: 0.0,
        seq: 3,
    };
    let joint: CanFrame = t
        .encode(BusNode::Joint(0), &Message::JointState(js))
        .unwrap();
    assert!(inner.inject(joint));
    let mut bus = LocalForceBus::new(inner, t);

    // seq 21 -> 21 mod 16 = 5 on the wire.
    bus.publish(Ok(Some(reading(12.345, 21, true))), 0).unwrap();
    assert!(bus.has_pending());
    let (node, msg) = decode(&t, &bus.receive().unwrap());
    assert_eq!(node, BusNode::ForceSensor);
    match msg {
        Message::Force(f) => {
            assert_eq!(f.status, ForceStatus::Ok);
            assert_eq!(f.seq, 5);
            // 1 mN quantum on the wire.
            assert!((f.lambda_meas - 12.345).abs() <= 0.5e-3 + 1e-5);
        }
        other => panic!("expected a force reading, got {other:?}"),
    }
    // Then the bus's own frame, then nothing.
    assert_eq!(decode(&t, &bus.receive().unwrap()).0, BusNode::Joint(0));
    assert!(matches!(bus.receive(), Err(nb::Error::WouldBlock)));
}

#[test]
fn old_or_missing_readings_queue_nothing_and_errors_are_flagged() {
    let t = Topology::DEFAULT;
    let mut bus = LocalForceBus::new(MemBus::<4>::new(), t);
    bus.publish(Ok(Some(reading(1.0, 2, false))), 0).unwrap();
    bus.publish(Ok(None), 0).unwrap();
    assert!(!bus.has_pending());
    assert!(matches!(bus.receive(), Err(nb::Error::WouldBlock)));

    for (kind, status) in [
        (Ads1220ErrorKind::Saturated, ForceStatus::Saturated),
        (Ads1220ErrorKind::OutOfRange, ForceStatus::Saturated),
        (Ads1220ErrorKind::Stale, ForceStatus::Fault),
        (Ads1220ErrorKind::Spi, ForceStatus::Fault),
    ] {
        bus.publish(Err(kind), 7).unwrap();
        match decode(&t, &bus.receive().unwrap()).1 {
            Message::Force(f) => {
                assert_eq!(f.status, status, "{kind:?}");
                assert_eq!(f.lambda_meas, 0.0);
                assert_eq!(f.seq, 7);
            }
            other => panic!("expected a force reading, got {other:?}"),
        }
    }
}

#[test]
fn a_newer_reading_replaces_an_untaken_one_and_transmit_passes_through() {
    let t = Topology::DEFAULT;
    let mut bus = LocalForceBus::new(MemBus::<4>::new(), t);
    bus.publish(Ok(Some(reading(1.0, 1, true))), 0).unwrap();
    bus.publish(Ok(Some(reading(2.0, 2, true))), 0).unwrap();
    match decode(&t, &bus.receive().unwrap()).1 {
        Message::Force(f) => assert_eq!((f.seq, f.lambda_meas), (2, 2.0)),
        other => panic!("expected a force reading, got {other:?}"),
    }
    assert!(matches!(bus.receive(), Err(nb::Error::WouldBlock)));

    // A frame the node sends goes to the wrapped bus unchanged; nothing local is sent.
    let js = JointState {
        q: 0.1,
        qdot: 0.2,
        seq: 1,
    };
    let f: CanFrame = t
        .encode(BusNode::Joint(1), &Message::JointState(js))
        .unwrap();
    bus.transmit(&f).unwrap();
    assert_eq!(bus.inner_mut().pop_sent(), Some(f));
    assert_eq!(bus.inner_mut().pop_sent(), None);
}
