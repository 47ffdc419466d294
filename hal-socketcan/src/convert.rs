//! Conversion between socketcan's frames and any `embedded_can::Frame` (e.g. the firmware
//! protocol's `CanFrame`): identifier, remote flag and data carried over unchanged.
use embedded_can::Frame;
use socketcan::{CanDataFrame, CanFrame as SocketFrame, CanRemoteFrame};

use crate::Error;

/// A caller frame -> a socketcan frame to write. Refuses more than 8 data bytes.
pub fn to_socketcan<F: Frame>(frame: &F) -> Result<SocketFrame, Error> {
    if frame.is_remote_frame() {
        return CanRemoteFrame::new_remote(frame.id(), frame.dlc())
            .map(SocketFrame::Remote)
            .ok_or(Error::Oversize { len: frame.dlc() });
    }
    let data = frame.data();
    CanDataFrame::new(frame.id(), data)
        .map(SocketFrame::Data)
        .ok_or(Error::Oversize { len: data.len() })
}

/// A received socketcan frame -> the caller's frame type. An error frame becomes
/// [`Error::Bus`]; a frame the caller's type refuses becomes [`Error::Unconvertible`].
pub fn from_socketcan<F: Frame>(frame: SocketFrame) -> Result<F, Error> {
    match frame {
        SocketFrame::Data(d) => F::new(d.id(), d.data()).ok_or(Error::Unconvertible),
        SocketFrame::Remote(r) => F::new_remote(r.id(), r.dlc()).ok_or(Error::Unconvertible),
        SocketFrame::Error(e) => Err(Error::Bus(e.into_error())),
    }
}
