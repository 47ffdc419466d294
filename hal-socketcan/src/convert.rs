//! Conversion between socketcan's frames and any `embedded_can::Frame` (e.g. the firmware
//! protocol's `CanFrame`): identifier, remote flag and data carried over unchanged; a data
//! frame goes out as CAN FD (with or without bit-rate switch) or classic per [`TxFormat`].
use embedded_can::Frame;
use socketcan::id::FdFlags;
use socketcan::{CanAnyFrame, CanDataFrame, CanFdFrame, CanRemoteFrame};

use crate::Error;

/// How data frames are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TxFormat {
    /// Every data frame as a CAN FD frame (0..=8, 12, 16, 20, 24, 32, 48 or 64 bytes), with the
    /// bit-rate switch if `brs`. Remote frames stay classic (FD has none).
    Fd {
        /// Send the data phase at the data bit rate.
        brs: bool,
    },
    /// Classic CAN 2.0 frames only (0..=8 bytes); a longer frame is refused.
    Classic,
}

impl Default for TxFormat {
    /// CAN FD with bit-rate switch.
    fn default() -> Self {
        Self::Fd { brs: true }
    }
}

/// A caller frame -> a socketcan frame to write in `format`. Refuses a data length that no
/// frame of that format has.
pub fn to_socketcan<F: Frame>(frame: &F, format: TxFormat) -> Result<CanAnyFrame, Error> {
    if frame.is_remote_frame() {
        return CanRemoteFrame::new_remote(frame.id(), frame.dlc())
            .map(CanAnyFrame::Remote)
            .ok_or(Error::Oversize { len: frame.dlc() });
    }
    let data = frame.data();
    match format {
        TxFormat::Classic => CanDataFrame::new(frame.id(), data)
            .map(CanAnyFrame::Normal)
            .ok_or(Error::Oversize { len: data.len() }),
        TxFormat::Fd { brs } => {
            if !CanFdFrame::is_valid_data_len(data.len()) {
                return Err(Error::Oversize { len: data.len() });
            }
            let flags = if brs { FdFlags::BRS } else { FdFlags::empty() };
            CanFdFrame::with_flags(frame.id(), data, flags)
                .map(CanAnyFrame::Fd)
                .ok_or(Error::Oversize { len: data.len() })
        }
    }
}

/// A received socketcan frame (classic or FD) -> the caller's frame type. An error frame
/// becomes [`Error::Bus`]; a frame the caller's type refuses becomes [`Error::Unconvertible`].
pub fn from_socketcan<F: Frame>(frame: CanAnyFrame) -> Result<F, Error> {
    match frame {
        CanAnyFrame::Normal(d) => F::new(d.id(), d.data()).ok_or(Error::Unconvertible),
        CanAnyFrame::Fd(d) => F::new(d.id(), d.data()).ok_or(Error::Unconvertible),
        CanAnyFrame::Remote(r) => F::new_remote(r.id(), r.dlc()).ok_or(Error::Unconvertible),
        CanAnyFrame::Error(e) => Err(Error::Bus(e.into_error())),
    }
}
