//! Errors of the SocketCAN transport.
use std::fmt;
use std::io;

use nix::errno::Errno;

/// What went wrong opening, reading or writing a CAN socket.
#[derive(Debug)]
pub enum Error {
    /// The interface could not be opened (missing, down, no permission). Its message carries
    /// the OS error and, when the interface does not exist or the kernel has no SocketCAN, how to
    /// get one; the OS error is in `source` too, but not repeated as
    /// [`std::error::Error::source`] (so an error chain prints it once).
    Open {
        /// Interface name asked for.
        iface: String,
        /// The OS error.
        source: io::Error,
    },
    /// A socket read, write or option failed.
    Io(io::Error),
    /// The kernel delivered a CAN error frame (bus-off, error passive, protocol error, ...).
    Bus(socketcan::CanError),
    /// The transmit queue stayed full (ENOBUFS / EAGAIN) through every retry; the frame was
    /// not sent.
    TxQueueFull {
        /// Write attempts made.
        attempts: u32,
    },
    /// A frame has a data length no frame of the transmit format has (classic: more than 8
    /// bytes; CAN FD: more than 64 or between the FD lengths).
    Oversize {
        /// Its data length.
        len: usize,
    },
    /// The caller's frame type refused a received identifier or data length.
    Unconvertible,
    /// The kernel dropped `lost` received frames because this socket's receive queue was
    /// full (`SO_RXQ_OVFL`); the frames after them are read as usual. An `Overrun` for
    /// `embedded_can`.
    RxOverrun {
        /// Frames lost since the previous read.
        lost: u32,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Open { iface, source } => {
                write!(f, "cannot open CAN interface {iface}: {source}")?;
                match open_hint(iface, source) {
                    Some(hint) => write!(f, ". {hint}"),
                    None => Ok(()),
                }
            }
            Self::Io(e) => write!(f, "CAN socket: {e}"),
            Self::Bus(e) => write!(f, "CAN error frame: {e}"),
            Self::TxQueueFull { attempts } => {
                write!(f, "CAN transmit queue full after {attempts} attempts")
            }
            Self::Oversize { len } => write!(f, "{len} data bytes fit no frame of the transmit format (classic: 0..=8; CAN FD: 0..=8, 12, 16, 20, 24, 32, 48, 64)"),
            Self::Unconvertible => f.write_str("the frame type refused a received frame"),
            Self::RxOverrun { lost } => {
                write!(f, "CAN receive queue overrun: {lost} frames dropped by the kernel")
            }
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io(e) => Some(e),
            Self::Bus(e) => Some(e),
            _ => None,
        }
    }
}

/// How to get a CAN interface named `iface` when opening it failed with `err`: `None` unless the
/// interface does not exist (ENODEV, from the name lookup) or this kernel has no SocketCAN
/// (EAFNOSUPPORT). `scripts/vcan-run` provides vcan interfaces natively or in a small QEMU VM
/// (docs/vcan-vm.md); `ip link` makes a vcan interface on a kernel with the vcan module.
fn open_hint(iface: &str, err: &io::Error) -> Option<String> {
    const ENODEV: i32 = Errno::ENODEV as i32;
    const EAFNOSUPPORT: i32 = Errno::EAFNOSUPPORT as i32;
    let vcan_run = if iface == "vcan0" {
        "scripts/vcan-run".to_owned()
    } else {
        format!("VCAN_IFACES={iface} scripts/vcan-run")
    };
    match err.raw_os_error()? {
        ENODEV if iface.starts_with("vcan") => Some(format!(
            "There is no interface {iface} here: prefix the command with `{vcan_run}` (it \
             provides {iface}, natively or in a small QEMU VM; docs/vcan-vm.md), or create it \
             with `sudo ip link add dev {iface} type vcan && sudo ip link set up {iface}`"
        )),
        ENODEV => Some(format!(
            "There is no interface {iface} here (`ip link show` lists them); for a virtual bus \
             use a vcan interface, e.g. `--can vcan0` with the command prefixed by `scripts/vcan-run` (docs/vcan-vm.md)"
        )),
        EAFNOSUPPORT => Some(format!(
            "This kernel has no SocketCAN: prefix the command with `{vcan_run}`, which boots \
             a small QEMU VM with one (docs/vcan-vm.md)"
        )),
        _ => None,
    }
}

impl From<io::Error> for Error {
    fn from(e: io::Error) -> Self {
        Self::Io(e)
    }
}

impl embedded_can::Error for Error {
    fn kind(&self) -> embedded_can::ErrorKind {
        use embedded_can::ErrorKind;
        match self {
            Self::Bus(e) => embedded_can::Error::kind(e),
            Self::TxQueueFull { .. } | Self::RxOverrun { .. } => ErrorKind::Overrun,
            _ => ErrorKind::Other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open_error(iface: &str, errno: i32) -> String {
        Error::Open {
            iface: iface.to_owned(),
            source: io::Error::from_raw_os_error(errno),
        }
        .to_string()
    }

    #[test]
    fn a_missing_vcan_interface_says_how_to_get_one() {
        let msg = open_error("vcan0", Errno::ENODEV as i32);
        assert!(
            msg.starts_with("cannot open CAN interface vcan0: "),
            "{msg}"
        );
        assert!(
            msg.contains("prefix the command with `scripts/vcan-run`"),
            "{msg}"
        );
        assert!(msg.contains("sudo ip link add dev vcan0 type vcan && sudo ip link set up vcan0"));
        assert!(!msg.contains("VCAN_IFACES"), "{msg}");
        let other = open_error("vcan1", Errno::ENODEV as i32);
        assert!(
            other.contains("`VCAN_IFACES=vcan1 scripts/vcan-run`"),
            "{other}"
        );
        assert!(other.contains("ip link add dev vcan1 type vcan"), "{other}");
    }

    #[test]
    fn a_missing_hardware_interface_points_to_vcan() {
        let msg = open_error("can0", Errno::ENODEV as i32);
        assert!(msg.contains("no interface can0 here"), "{msg}");
        assert!(msg.contains("scripts/vcan-run"), "{msg}");
        assert!(
            !msg.contains("type vcan"),
            "a hardware interface is not made with ip link: {msg}"
        );
    }

    #[test]
    fn a_kernel_without_socketcan_points_to_the_vm() {
        let msg = open_error("vcan0", Errno::EAFNOSUPPORT as i32);
        assert!(msg.contains("no SocketCAN"), "{msg}");
        assert!(msg.contains("scripts/vcan-run"), "{msg}");
    }

    #[test]
    fn other_open_errors_carry_no_hint() {
        let eacces = Errno::EACCES as i32;
        let msg = open_error("vcan0", eacces);
        let os = io::Error::from_raw_os_error(eacces);
        assert_eq!(msg, format!("cannot open CAN interface vcan0: {os}"));
    }

    #[test]
    fn the_os_error_is_not_repeated_as_the_source() {
        let e = Error::Open {
            iface: "vcan0".to_owned(),
            source: io::Error::from_raw_os_error(Errno::ENODEV as i32),
        };
        assert!(std::error::Error::source(&e).is_none());
    }
}
