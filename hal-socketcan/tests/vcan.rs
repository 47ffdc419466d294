//! Tests on a real `vcan0` (feature `vcan-tests`; they FAIL when there is none). Run them with
//! `scripts/test.d/60-hal-socketcan-vcan`, which builds this binary and runs it through
//! `scripts/vcan-run` (a VM with vcan0 when this kernel has no CAN).
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant, SystemTime};

use embedded_can::{Frame, StandardId};
use firmware::protocol::{
    CanFrame, DecodeError, ForceReading, ForceStatus, JointState, Message, ModeCommand,
    ModeRequest, Node, Setpoint, Topology, TorqueCommand,
};
use hal_socketcan::{CanBus, Error, TxFormat};

const IFACE: &str = "vcan0";

/// One test at a time: all sockets on vcan0 see every frame.
fn bus_lock() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

fn open() -> CanBus<CanFrame> {
    CanBus::open(IFACE).unwrap_or_else(|e| panic!("{e} (run through scripts/vcan-run)"))
}

/// Reads what is queued until the bus is quiet.
fn drain(bus: &mut CanBus<CanFrame>) {
    while let Ok(Some(_)) | Err(_) = bus.receive_timeout(Duration::from_millis(20)) {}
}

#[test]
fn protocol_frames_round_trip_between_two_sockets() {
    let _g = bus_lock();
    let (mut tx, mut rx) = (open(), open());
    drain(&mut rx);
    let t = Topology::DEFAULT;
    let msgs = [
        (
            Node::Joint(1),
            Message::JointState(JointState {
                q: -1.234_567,
                qdot: 3.5,
                seq: 11,
            }),
        ),
        (
            Node::ForceSensor,
            Message::Force(ForceReading {
                lambda_meas: 12.345,
                status: ForceStatus::Ok,
                seq: 2,
            }),
        ),
        (
            Node::Controller,
            Message::Torque(TorqueCommand {
                tau: [0.5, -420.25, 1000.0],
                seq: 9,
            }),
        ),
        (
            Node::Controller,
            Message::Setpoint(Setpoint {
                u_d: 0.1,
                lambda_d: 5.0,
            }),
        ),
        (
            Node::Controller,
            Message::Mode(ModeCommand {
                request: ModeRequest::Run,
            }),
        ),
    ];
    for (node, msg) in &msgs {
        let f: CanFrame = t.encode(*node, msg).unwrap();
        tx.transmit(&f).unwrap();
        let got = rx
            .receive_timeout(Duration::from_secs(2))
            .unwrap()
            .expect("the frame arrives");
        assert_eq!(got.frame, f, "bytes and id unchanged");
        let (n2, m2) = t.decode(&got.frame).unwrap();
        assert_eq!(n2, *node);
        assert_eq!(m2.spec().name, msg.spec().name);
        // Same frame bytes => same decoded message as decoding the sent frame locally.
        assert_eq!(Ok((n2, m2)), t.decode(&f));
    }
    assert_eq!(tx.stats().tx_frames, msgs.len() as u64);
    assert_eq!(rx.stats().rx_frames, msgs.len() as u64);
    // The sender does not hear itself by default.
    assert!(tx
        .receive_timeout(Duration::from_millis(50))
        .unwrap()
        .is_none());
}

#[test]
fn receive_timeout_is_honoured() {
    let _g = bus_lock();
    let mut rx = open();
    drain(&mut rx);
    let before = rx.stats().rx_timeouts;
    for ms in [0u64, 50, 300] {
        let t0 = Instant::now();
        let r = rx.receive_timeout(Duration::from_millis(ms)).unwrap();
        let dt = t0.elapsed();
        assert!(r.is_none());
        assert!(
            dt >= Duration::from_millis(ms),
            "{ms} ms asked, {dt:?} waited"
        );
        // Generous upper bound: the VM emulates the CPU.
        assert!(
            dt < Duration::from_millis(ms + 1500),
            "{ms} ms asked, {dt:?} waited"
        );
    }
    assert_eq!(rx.stats().rx_timeouts, before + 3);
    // A frame sent while waiting ends the wait early.
    let mut tx = open();
    let f = CanFrame::new(StandardId::new(0x7F0).unwrap(), &[1]).unwrap();
    let sender = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(100));
        tx.transmit(&f).unwrap();
    });
    let t0 = Instant::now();
    let r = rx.receive_timeout(Duration::from_secs(10)).unwrap();
    assert!(r.is_some() && t0.elapsed() < Duration::from_secs(5));
    sender.join().unwrap();
}

#[test]
fn non_blocking_receive_would_block_on_an_empty_bus() {
    let _g = bus_lock();
    let mut rx = open();
    drain(&mut rx);
    let r = embedded_can::nb::Can::receive(&mut rx);
    assert!(matches!(r, Err(nb::Error::WouldBlock)), "{r:?}");
}

#[test]
fn error_frames_are_reported_and_counted() {
    use socketcan::{CanError, CanErrorFrame, CanFrame as S, CanSocket, ErrorCause, Socket};
    let _g = bus_lock();
    let mut rx = open();
    drain(&mut rx);
    let raw = CanSocket::open(IFACE).unwrap();
    let e = CanErrorFrame::from(CanError::new(ErrorCause::BusOff));
    raw.write_frame(&S::Error(e)).unwrap();
    let r = rx.receive_timeout(Duration::from_secs(2));
    assert!(matches!(r, Err(Error::Bus(_))), "{r:?}");
    assert_eq!(rx.stats().rx_error_frames, 1);
    // And the bus still works afterwards.
    let f = CanFrame::new(StandardId::new(0x10).unwrap(), &[7]).unwrap();
    raw.write_frame(&S::Data(
        socketcan::CanDataFrame::new(f.id(), f.data()).unwrap(),
    ))
    .unwrap();
    let got = rx.receive_timeout(Duration::from_secs(2)).unwrap().unwrap();
    assert_eq!(got.frame, f);
}

/// A socket that does not read while frames arrive loses some when its receive queue is full
/// (SO_RCVBUF at the kernel's minimum). The kernel stamps its drop counter on the frames queued
/// after a loss (`SO_RXQ_OVFL`): once the queue is read empty, the first frame sent after the
/// burst reports the loss once (`RxOverrun`, an `embedded_can` Overrun), then is read itself;
/// read + lost = sent.
#[test]
fn receive_overruns_are_reported_once_and_reading_goes_on() {
    let _g = bus_lock();
    let mut rx = open();
    drain(&mut rx);
    // the kernel doubles and floors it (SOCK_MIN_RCVBUF, ~2.3 KiB): a few frames fit
    nix::sys::socket::setsockopt(rx.socket(), nix::sys::socket::sockopt::RcvBuf, &1).unwrap();
    let mut tx = open();
    let sent: u32 = 500;
    let frame =
        |id: u16, k: u32| CanFrame::new(StandardId::new(id).unwrap(), &k.to_le_bytes()).unwrap();
    for k in 0..sent {
        tx.transmit(&frame(0x11, k)).unwrap();
    }
    std::thread::sleep(Duration::from_millis(100));
    let (mut read, mut lost, mut reports, mut marker) = (0u32, 0u32, 0u32, false);
    let mut last = None;
    let mut read_all = |rx: &mut CanBus<CanFrame>| loop {
        match rx.try_receive() {
            Ok(Some(r)) if r.frame.id() == frame(0x12, 0).id() => marker = true,
            Ok(Some(r)) => {
                let k = u32::from_le_bytes(r.frame.data().try_into().unwrap());
                assert!(last.is_none_or(|l| k > l), "frames in order");
                last = Some(k);
                read += 1;
            }
            Ok(None) => break,
            Err(e @ Error::RxOverrun { lost: n }) => {
                assert!(
                    n > 0 && !marker,
                    "one report, before the frame after the loss"
                );
                assert_eq!(
                    embedded_can::Error::kind(&e),
                    embedded_can::ErrorKind::Overrun
                );
                lost += n;
                reports += 1;
            }
            Err(e) => panic!("{e}"),
        }
    };
    // the frames the queue held
    read_all(&mut rx);
    // room again: the next frame is queued, stamped with the drops
    tx.transmit(&frame(0x12, 0)).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    read_all(&mut rx);
    println!("{sent} frames sent to a full socket: {read} read, {lost} lost ({reports} report)");
    assert!(marker, "the frame after the loss is read");
    assert_eq!(reports, 1);
    assert!(read > 0, "{read} read, {lost} lost");
    assert_eq!(read + lost, sent);
    assert_eq!(rx.stats().rx_overruns, u64::from(lost));
}

#[test]
fn oversize_frames_are_refused_before_the_bus() {
    #[derive(Debug)]
    struct Big([u8; 13]);
    impl Frame for Big {
        fn new(_: impl Into<embedded_can::Id>, _: &[u8]) -> Option<Self> {
            None
        }
        fn new_remote(_: impl Into<embedded_can::Id>, _: usize) -> Option<Self> {
            None
        }
        fn is_extended(&self) -> bool {
            false
        }
        fn is_remote_frame(&self) -> bool {
            false
        }
        fn id(&self) -> embedded_can::Id {
            StandardId::new(0x55).unwrap().into()
        }
        fn dlc(&self) -> usize {
            13
        }
        fn data(&self) -> &[u8] {
            &self.0
        }
    }
    let _g = bus_lock();
    let mut rx = open();
    drain(&mut rx);
    let mut tx: CanBus<Big> = CanBus::open(IFACE).unwrap();
    let r = tx.transmit(&Big([0; 13]));
    assert!(matches!(r, Err(Error::Oversize { len: 13 })), "{r:?}");
    // a 12-byte frame is an FD frame: refused in classic format
    let mut classic: CanBus<CanFrame> = open();
    classic.set_tx_format(TxFormat::Classic);
    let fd = CanFrame::new(StandardId::new(0x25).unwrap(), &[1; 12]).unwrap();
    let r = classic.transmit(&fd);
    assert!(matches!(r, Err(Error::Oversize { len: 12 })), "{r:?}");
    assert_eq!(tx.stats().tx_frames, 0);
    assert!(rx
        .receive_timeout(Duration::from_millis(100))
        .unwrap()
        .is_none());
}

#[test]
fn remote_frames_arrive_and_the_protocol_refuses_them() {
    let _g = bus_lock();
    let (mut tx, mut rx) = (open(), open());
    drain(&mut rx);
    let f = CanFrame::new_remote(StandardId::new(0x110).unwrap(), 6).unwrap();
    tx.transmit(&f).unwrap();
    let got = rx.receive_timeout(Duration::from_secs(2)).unwrap().unwrap();
    assert!(got.frame.is_remote_frame());
    assert_eq!(got.frame.dlc(), 6);
    assert_eq!(
        Topology::DEFAULT.decode(&got.frame),
        Err(DecodeError::RemoteFrame { id: 0x110 })
    );
}

#[test]
fn kernel_timestamps_are_reported_when_enabled() {
    let _g = bus_lock();
    let (mut tx, mut rx) = (open(), open());
    drain(&mut rx);
    rx.set_rx_timestamps(true).unwrap();
    let before = SystemTime::now();
    let f = CanFrame::new(StandardId::new(0x7A).unwrap(), &[1, 2]).unwrap();
    tx.transmit(&f).unwrap();
    let got = rx.receive_timeout(Duration::from_secs(2)).unwrap().unwrap();
    let after = SystemTime::now();
    let ts = got.timestamp.expect("a kernel timestamp");
    let slack = Duration::from_millis(50);
    assert!(
        ts + slack >= before && ts <= after + slack,
        "{ts:?} not in [{before:?}, {after:?}]"
    );
    assert_eq!(got.frame, f);
}

/// The protocol's 12-byte frames cross vcan0 as CAN FD frames with bit-rate switch; a classic
/// frame from another tool still arrives.
#[test]
fn fd_frames_cross_the_bus_with_the_bit_rate_switch() {
    use socketcan::{CanAnyFrame, CanFdSocket, Socket};
    let _g = bus_lock();
    let mut tx = open();
    let raw = CanFdSocket::open(IFACE).unwrap();
    raw.set_nonblocking(false).unwrap();
    raw.set_read_timeout(Duration::from_secs(2)).unwrap();
    let t = Topology::DEFAULT;
    let cmd = TorqueCommand {
        tau: [272.0, -1000.0, 0.001],
        seq: 15,
    };
    let f: CanFrame = t.encode_torque(&cmd).unwrap();
    assert_eq!(f.dlc(), 12);
    tx.transmit(&f).unwrap();
    match raw.read_frame().unwrap() {
        CanAnyFrame::Fd(got) => {
            assert!(got.is_brs());
            assert_eq!(got.data(), f.data());
        }
        other => panic!("not an FD frame: {other:?}"),
    }
    let mut rx = open();
    drain(&mut rx);
    let classic = socketcan::CanDataFrame::new(StandardId::new(0x7B).unwrap(), &[1, 2, 3]).unwrap();
    raw.write_frame(&classic).unwrap();
    let got = rx.receive_timeout(Duration::from_secs(2)).unwrap().unwrap();
    assert_eq!(got.frame.data(), &[1, 2, 3]);
}
