//! A CAN FD-capable raw socket with receive timeouts, bounded transmit retry and statistics.
use std::io;
use std::marker::PhantomData;
use std::os::fd::AsFd;
use std::thread;
use std::time::{Duration, Instant, SystemTime};

use embedded_can::Frame;
use nix::errno::Errno;
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use socketcan::{CanFdSocket, Socket, SocketOptions};

use crate::convert::{from_socketcan, to_socketcan, TxFormat};
use crate::Error;

/// Transmit retry policy for a full queue (ENOBUFS, or EAGAIN on the non-blocking socket).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TxRetry {
    /// Extra attempts after the first (0 = no retry).
    pub retries: u32,
    /// Sleep between attempts.
    pub sleep: Duration,
}

impl Default for TxRetry {
    /// 20 retries 50 us apart: at most ~1 ms, one control tick.
    fn default() -> Self {
        Self {
            retries: 20,
            sleep: Duration::from_micros(50),
        }
    }
}

/// Counters of one bus handle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Frames written.
    pub tx_frames: u64,
    /// Write attempts that met a full queue and were retried.
    pub tx_queue_full_retries: u64,
    /// Frames given up after every retry met a full queue.
    pub tx_dropped: u64,
    /// Data or remote frames received.
    pub rx_frames: u64,
    /// Error frames received.
    pub rx_error_frames: u64,
    /// Receive calls that ended at their timeout with nothing.
    pub rx_timeouts: u64,
    /// Received frames the caller's frame type refused.
    pub rx_unconvertible: u64,
    /// Frames the kernel dropped before this socket read them (its receive queue was full:
    /// `SO_RXQ_OVFL`'s drop counter), each reported once as [`Error::RxOverrun`].
    pub rx_overruns: u64,
}

/// A received frame with its kernel arrival time (when timestamps are on).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received<F> {
    /// The frame.
    pub frame: F,
    /// Kernel receive time (`SO_TIMESTAMPNS`), `None` when timestamps are off.
    pub timestamp: Option<SystemTime>,
}

/// A SocketCAN raw socket on one interface, handing frames of type `F` (any
/// `embedded_can::Frame`, e.g. `firmware::protocol::CanFrame`). Non-blocking underneath; it
/// receives classic and CAN FD frames and writes data frames as CAN FD with bit-rate switch
/// unless told otherwise ([`CanBus::set_tx_format`]). Writing an FD frame needs an FD-capable
/// interface (a vcan has MTU 72 by default; a real one `ip link set can0 type can bitrate
/// 1000000 dbitrate 5000000 fd on`).
#[derive(Debug)]
pub struct CanBus<F> {
    socket: CanFdSocket,
    iface: String,
    format: TxFormat,
    retry: TxRetry,
    timestamps: bool,
    stats: Stats,
    /// The kernel's drop counter at the last frame read (`SO_RXQ_OVFL`).
    drops_seen: u32,
    /// Room for the control messages of a peek (the drop counter, and the timestamp when
    /// timestamps are on), made once.
    cmsg: Vec<u8>,
    _frame: PhantomData<fn() -> F>,
}

fn is_queue_full(e: &io::Error) -> bool {
    e.kind() == io::ErrorKind::WouldBlock || e.raw_os_error() == Some(Errno::ENOBUFS as i32)
}

/// Runs `write` until it succeeds, retrying a full queue `retry.retries` times with a sleep;
/// counts retries and drops in `stats`.
pub fn write_with_retry(
    mut write: impl FnMut() -> io::Result<()>,
    retry: TxRetry,
    stats: &mut Stats,
) -> Result<(), Error> {
    let mut attempts = 0;
    loop {
        attempts += 1;
        match write() {
            Ok(()) => {
                stats.tx_frames += 1;
                return Ok(());
            }
            Err(e) if is_queue_full(&e) => {
                if attempts > retry.retries {
                    stats.tx_dropped += 1;
                    return Err(Error::TxQueueFull { attempts });
                }
                stats.tx_queue_full_retries += 1;
                thread::sleep(retry.sleep);
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(Error::Io(e)),
        }
    }
}

impl<F: Frame> CanBus<F> {
    /// Opens `iface` (e.g. "vcan0", "can0") with CAN FD frames on, non-blocking, error frames
    /// delivered, the kernel's drop counter on (`SO_RXQ_OVFL`: receive overruns are reported,
    /// [`Error::RxOverrun`]), FD with bit-rate switch, default transmit retry, timestamps off.
    pub fn open(iface: &str) -> Result<Self, Error> {
        let open_err = |source| Error::Open {
            iface: iface.to_owned(),
            source,
        };
        let socket = CanFdSocket::open(iface).map_err(open_err)?;
        socket.set_nonblocking(true).map_err(open_err)?;
        socket.set_error_filter_accept_all().map_err(open_err)?;
        nix::sys::socket::setsockopt(&socket, nix::sys::socket::sockopt::RxqOvfl, &1)
            .map_err(|e| open_err(e.into()))?;
        Ok(Self {
            socket,
            iface: iface.to_owned(),
            format: TxFormat::default(),
            retry: TxRetry::default(),
            timestamps: false,
            stats: Stats::default(),
            drops_seen: 0,
            cmsg: vec![0; 256],
            _frame: PhantomData,
        })
    }

    /// The interface name.
    pub fn iface(&self) -> &str {
        &self.iface
    }

    /// Sets how data frames are written (CAN FD with or without bit-rate switch, or classic).
    pub fn set_tx_format(&mut self, format: TxFormat) {
        self.format = format;
    }

    /// How data frames are written.
    pub fn tx_format(&self) -> TxFormat {
        self.format
    }

    /// Sets the transmit retry policy.
    pub fn set_tx_retry(&mut self, retry: TxRetry) {
        self.retry = retry;
    }

    /// Turns kernel receive timestamps (`SO_TIMESTAMPNS`) on or off.
    pub fn set_rx_timestamps(&mut self, on: bool) -> Result<(), Error> {
        self.socket.set_recv_timestamp(on)?;
        self.timestamps = on;
        Ok(())
    }

    /// Also receive the frames this socket sends (off by default).
    pub fn set_receive_own(&self, on: bool) -> Result<(), Error> {
        Ok(self.socket.set_recv_own_msgs(on)?)
    }

    /// The counters so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// The underlying socket, for options this type does not wrap (filters, ...).
    pub fn socket(&self) -> &CanFdSocket {
        &self.socket
    }

    /// Writes one frame; a full queue is retried per [`TxRetry`] and counted in [`Stats`].
    pub fn transmit(&mut self, frame: &F) -> Result<(), Error> {
        let raw = to_socketcan(frame, self.format)?;
        let socket = &self.socket;
        write_with_retry(|| socket.write_frame(&raw), self.retry, &mut self.stats)
    }

    /// The kernel's drop counter carried by the next queued frame (`SO_RXQ_OVFL`), without
    /// taking the frame; `None` when nothing is queued.
    fn peek_drops(&mut self) -> Result<Option<u32>, Error> {
        use nix::sys::socket::{recvmsg, ControlMessageOwned, MsgFlags};
        use std::os::fd::AsRawFd;
        let mut buf = [0u8; 1];
        let mut iov = [io::IoSliceMut::new(&mut buf)];
        let flags = MsgFlags::MSG_PEEK | MsgFlags::MSG_DONTWAIT | MsgFlags::MSG_TRUNC;
        let fd = self.socket.as_raw_fd();
        match recvmsg::<()>(fd, &mut iov, Some(&mut self.cmsg[..]), flags) {
            // (a truncated control buffer, which 256 bytes rule out, would read as no drops)
            Ok(msg) => Ok(Some(
                msg.cmsgs()
                    .ok()
                    .and_then(|mut c| {
                        c.find_map(|c| match c {
                            ControlMessageOwned::RxqOvfl(n) => Some(n),
                            _ => None,
                        })
                    })
                    .unwrap_or(self.drops_seen),
            )),
            Err(Errno::EAGAIN | Errno::EINTR) => Ok(None),
            Err(e) => Err(Error::Io(e.into())),
        }
    }

    /// Reads one frame if one is queued, without waiting. When the kernel dropped frames
    /// since the last read (the socket's receive queue overflowed), the call returns
    /// [`Error::RxOverrun`] with their number instead, once, and leaves the frame queued for
    /// the next call: the loss is reported and reading goes on.
    pub fn try_receive(&mut self) -> Result<Option<Received<F>>, Error> {
        let Some(drops) = self.peek_drops()? else {
            return Ok(None);
        };
        let lost = drops.wrapping_sub(self.drops_seen);
        self.drops_seen = drops;
        if lost > 0 {
            self.stats.rx_overruns += u64::from(lost);
            return Err(Error::RxOverrun { lost });
        }
        let read = if self.timestamps {
            self.socket
                .read_frame_with_timestamp()
                .map(|(f, t)| (f, Some(t)))
        } else {
            self.socket.read_frame().map(|f| (f, None))
        };
        let (raw, timestamp) = match read {
            Ok(x) => x,
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(None),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => return Ok(None),
            Err(e) => return Err(Error::Io(e)),
        };
        match from_socketcan(raw) {
            Ok(frame) => {
                self.stats.rx_frames += 1;
                Ok(Some(Received { frame, timestamp }))
            }
            Err(e) => {
                match e {
                    Error::Bus(_) => self.stats.rx_error_frames += 1,
                    _ => self.stats.rx_unconvertible += 1,
                }
                Err(e)
            }
        }
    }

    /// Waits up to `timeout` for a frame: `Ok(None)` when none came (counted as a timeout).
    /// An error frame returns [`Error::Bus`] at once; a receive overrun is only counted
    /// ([`Stats::rx_overruns`]) and the frames after it are read.
    pub fn receive_timeout(&mut self, timeout: Duration) -> Result<Option<Received<F>>, Error> {
        let deadline = Instant::now() + timeout;
        loop {
            match self.try_receive() {
                Ok(Some(r)) => return Ok(Some(r)),
                Ok(None) | Err(Error::RxOverrun { .. }) => {}
                Err(e) => return Err(e),
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                self.stats.rx_timeouts += 1;
                return Ok(None);
            }
            self.wait_readable(left)?;
        }
    }

    /// Blocks in poll(2) until the socket is readable or `left` has passed.
    fn wait_readable(&self, left: Duration) -> Result<(), Error> {
        // Round up to whole milliseconds so a sub-millisecond rest does not spin.
        let ms = left.as_micros().div_ceil(1000);
        let ms = u16::try_from(ms).unwrap_or(u16::MAX);
        let mut fds = [PollFd::new(self.socket.as_fd(), PollFlags::POLLIN)];
        match poll(&mut fds, PollTimeout::from(ms)) {
            Ok(_) | Err(Errno::EINTR) => Ok(()),
            Err(e) => Err(Error::Io(e.into())),
        }
    }
}

impl<F: Frame> embedded_can::nb::Can for CanBus<F> {
    type Frame = F;
    type Error = Error;

    fn transmit(&mut self, frame: &F) -> nb::Result<Option<F>, Error> {
        CanBus::transmit(self, frame)
            .map(|()| None)
            .map_err(nb::Error::Other)
    }

    fn receive(&mut self) -> nb::Result<F, Error> {
        match self.try_receive() {
            Ok(Some(r)) => Ok(r.frame),
            Ok(None) => Err(nb::Error::WouldBlock),
            Err(e) => Err(nb::Error::Other(e)),
        }
    }
}

impl<F: Frame> embedded_can::blocking::Can for CanBus<F> {
    type Frame = F;
    type Error = Error;

    fn transmit(&mut self, frame: &F) -> Result<(), Error> {
        CanBus::transmit(self, frame)
    }

    fn receive(&mut self) -> Result<F, Error> {
        loop {
            if let Some(r) = self.receive_timeout(Duration::from_secs(3600))? {
                return Ok(r.frame);
            }
        }
    }
}
