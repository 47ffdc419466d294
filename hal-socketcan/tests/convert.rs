//! Tests that need no CAN interface: frame conversion, the oversize refusal, the transmit
//! retry policy, and a clear error for a missing interface.
use std::cell::Cell;
use std::io;
use std::time::Duration;

use embedded_can::{ExtendedId, Frame, Id, StandardId};
use firmware::protocol::CanFrame;
use hal_socketcan::convert::{from_socketcan, to_socketcan};
use hal_socketcan::{write_with_retry, CanBus, Error, Stats, TxFormat, TxRetry};
use socketcan::CanAnyFrame;

/// A frame type that allows any number of data bytes, to provoke the oversize refusal.
#[derive(Debug, Clone)]
struct BigFrame {
    id: Id,
    data: Vec<u8>,
}

impl Frame for BigFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        (data.len() <= 100).then(|| Self {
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

const FD_BRS: TxFormat = TxFormat::Fd { brs: true };

#[test]
fn frames_convert_both_ways_unchanged() {
    let std = CanFrame::new(StandardId::new(0x123).unwrap(), &[1, 2, 3]).unwrap();
    let ext = CanFrame::new(ExtendedId::new(0x1ABC_DEF0).unwrap(), &[9; 8]).unwrap();
    let fd = CanFrame::new(StandardId::new(0x25).unwrap(), &[7; 12]).unwrap();
    let rtr = CanFrame::new_remote(StandardId::new(0x7FF).unwrap(), 4).unwrap();
    let empty = CanFrame::new(StandardId::new(0).unwrap(), &[]).unwrap();
    for format in [FD_BRS, TxFormat::Fd { brs: false }, TxFormat::Classic] {
        for f in [std, ext, fd, rtr, empty] {
            let Ok(s) = to_socketcan(&f, format) else {
                // only the 12-byte frame has no classic form
                assert!(format == TxFormat::Classic && f.dlc() == 12);
                continue;
            };
            assert_eq!(s.id(), f.id());
            assert_eq!(s.is_remote_frame(), f.is_remote_frame());
            // (socketcan's `dlc()` of an FD frame is the DLC code: 9 for 12 bytes)
            assert_eq!(s.data().len(), f.data().len());
            match (&s, format) {
                (CanAnyFrame::Remote(_), _) => assert!(f.is_remote_frame()),
                (CanAnyFrame::Fd(x), TxFormat::Fd { brs }) => assert_eq!(x.is_brs(), brs),
                (CanAnyFrame::Normal(_), TxFormat::Classic) => {}
                other => panic!("{other:?} for {format:?}"),
            }
            let back: CanFrame = from_socketcan(s).unwrap();
            assert_eq!(back, f);
        }
    }
}

#[test]
fn lengths_no_frame_format_has_are_refused_as_oversize() {
    let frame = |n: usize| BigFrame::new(StandardId::new(1).unwrap(), &vec![0; n]).unwrap();
    assert!(matches!(
        to_socketcan(&frame(12), TxFormat::Classic),
        Err(Error::Oversize { len: 12 })
    ));
    assert!(to_socketcan(&frame(8), TxFormat::Classic).is_ok());
    for n in [12, 16, 20, 24, 32, 48, 64] {
        assert!(to_socketcan(&frame(n), FD_BRS).is_ok(), "{n}");
    }
    for n in [9, 10, 11, 13, 63, 65] {
        assert!(
            matches!(to_socketcan(&frame(n), FD_BRS), Err(Error::Oversize { len }) if len == n),
            "{n}"
        );
    }
}

#[test]
fn a_received_error_frame_becomes_a_bus_error() {
    use socketcan::{CanError, CanErrorFrame, CanFrame as S, ErrorCause};
    let e = CanErrorFrame::from(CanError::new(ErrorCause::BusOff));
    let r: Result<CanFrame, _> = from_socketcan(CanAnyFrame::from(S::Error(e)));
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
