//! Tests that need no CAN interface: frame conversion, the oversize refusal, the transmit
//! retry policy, and a clear error for a missing interface.
use std::cell::Cell;
use std::io;
use std::time::Duration;

use embedded_can::{ExtendedId, Frame, Id, StandardId};
use firmware::protocol::CanFrame;
use hal_socketcan::convert::{from_socketcan, to_socketcan};
use hal_socketcan::{write_with_retry, CanBus, Error, Stats, TxRetry};

/// A frame type that allows up to 64 data bytes (as a CAN FD frame would), to provoke the
/// oversize refusal.
#[derive(Debug, Clone)]
struct BigFrame {
    id: Id,
    data: Vec<u8>,
}

impl Frame for BigFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        (data.len() <= 64).then(|| Self {
            id: id.into(),
            data: data.to_vec(),
        })
    }
    fn new_remote(_: impl Into<Id>, _: usize) -> Option<Self> {
        None
    }
    fn is_extended(&self) -> bool {
        matches!(self.id, Id::Extended(_))
    }
    fn is_remote_frame(&self) -> bool {
        false
    }
    fn id(&self) -> Id {
        self.id
    }
    fn dlc(&self) -> usize {
        self.data.len()
    }
    fn data(&self) -> &[u8] {
        &self.data
    }
}

#[test]
fn frames_convert_both_ways_unchanged() {
    let std = CanFrame::new(StandardId::new(0x123).unwrap(), &[1, 2, 3]).unwrap();
    let ext = CanFrame::new(ExtendedId::new(0x1ABC_DEF0).unwrap(), &[9; 8]).unwrap();
    let rtr = CanFrame::new_remote(StandardId::new(0x7FF).unwrap(), 4).unwrap();
    let empty = CanFrame::new(StandardId::new(0).unwrap(), &[]).unwrap();
    for f in [std, ext, rtr, empty] {
        let s = to_socketcan(&f).unwrap();
        assert_eq!(s.id(), f.id());
        assert_eq!(s.is_remote_frame(), f.is_remote_frame());
        assert_eq!(s.dlc(), f.dlc());
        let back: CanFrame = from_socketcan(s).unwrap();
        assert_eq!(back, f);
    }
}

#[test]
fn more_than_eight_bytes_is_refused_as_oversize() {
    let big = BigFrame::new(StandardId::new(1).unwrap(), &[0; 12]).unwrap();
    assert!(matches!(
        to_socketcan(&big),
        Err(Error::Oversize { len: 12 })
    ));
    let ok = BigFrame::new(StandardId::new(1).unwrap(), &[0; 8]).unwrap();
    assert!(to_socketcan(&ok).is_ok());
}

#[test]
fn a_received_error_frame_becomes_a_bus_error() {
    use socketcan::{CanError, CanErrorFrame, CanFrame as S, ErrorCause};
    let e = CanErrorFrame::from(CanError::new(ErrorCause::BusOff));
    let r: Result<CanFrame, _> = from_socketcan(S::Error(e));
    assert!(matches!(r, Err(Error::Bus(_))), "{r:?}");
}

fn enobufs() -> io::Error {
    io::Error::from_raw_os_error(105) // ENOBUFS on Linux
}

#[test]
fn a_full_queue_is_retried_a_bounded_number_of_times_and_counted() {
    let retry = TxRetry {
        retries: 3,
        sleep: Duration::from_micros(10),
    };
    // Full twice, then accepted.
    let calls = Cell::new(0);
    let mut stats = Stats::default();
    let r = write_with_retry(
        || {
            calls.set(calls.get() + 1);
            if calls.get() <= 2 {
                Err(enobufs())
            } else {
                Ok(())
            }
        },
        retry,
        &mut stats,
    );
    assert!(r.is_ok());
    assert_eq!(calls.get(), 3);
    assert_eq!(
        (
            stats.tx_frames,
            stats.tx_queue_full_retries,
            stats.tx_dropped
        ),
        (1, 2, 0)
    );

    // Always full: 1 + 3 attempts, then given up.
    let calls = Cell::new(0);
    let r = write_with_retry(
        || {
            calls.set(calls.get() + 1);
            Err(io::Error::from(io::ErrorKind::WouldBlock))
        },
        retry,
        &mut stats,
    );
    assert!(
        matches!(r, Err(Error::TxQueueFull { attempts: 4 })),
        "{r:?}"
    );
    assert_eq!(calls.get(), 4);
    assert_eq!(
        (
            stats.tx_frames,
            stats.tx_queue_full_retries,
            stats.tx_dropped
        ),
        (1, 5, 1)
    );

    // Other errors are not retried.
    let calls = Cell::new(0);
    let r = write_with_retry(
        || {
            calls.set(calls.get() + 1);
            Err(io::Error::from_raw_os_error(19)) // ENODEV
        },
        retry,
        &mut stats,
    );
    assert!(matches!(r, Err(Error::Io(_))));
    assert_eq!(calls.get(), 1);
}

#[test]
fn opening_a_missing_interface_names_it() {
    let r = CanBus::<CanFrame>::open("nosuchcan9");
    match r {
        Err(e @ Error::Open { .. }) => assert!(e.to_string().contains("nosuchcan9"), "{e}"),
        other => panic!("expected an open error, got {other:?}"),
    }
}
