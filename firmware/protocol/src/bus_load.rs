//! Bus load of the control schedule: worst-case bits per classic 11-bit frame and the share
//! of the bit rate the periodic frames take.
use super::messages::MAX_JOINTS;
use super::spec::MessageSpec;
use super::table::{FORCE_READING, HEARTBEAT, JOINT_STATE, TELEMETRY, TORQUE_COMMAND};

/// Bit rate of the bus, bit/s.
pub const BITRATE: f32 = 1.0e6;
/// Control tick rate, Hz.
pub const TICK_HZ: f32 = 1000.0;

/// Worst-case length in bits of a classic CAN data frame with an 11-bit id and `dlc` data
/// bytes, including the 3-bit interframe space: `47 + 8n + floor((34 + 8n - 1) / 4)`
/// (34 + 8n bits from SOF to the CRC are subject to stuffing, at most one stuff bit per four
/// after the first five; 13 bits of CRC delimiter, ACK, EOF and IFS are not).
pub const fn frame_bits(dlc: u8) -> u32 {
    let n = dlc as u32;
    47 + 8 * n + (34 + 8 * n - 1) / 4
}

/// Periodic traffic of one message: `count` frames every `message.period_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Traffic {
    /// Table row (its DLC and period are used).
    pub message: &'static MessageSpec,
    /// Frames per period (e.g. one joint state per joint).
    pub count: u32,
}

impl Traffic {
    /// Worst-case bits per second (0 for an on-event message).
    // Frame counts and bit lengths are small integers: exact in f32.
    #[allow(clippy::cast_precision_loss)]
    pub fn bits_per_second(&self) -> f32 {
        if self.message.period_s > 0.0 {
            (self.count * frame_bits(self.message.dlc)) as f32 / self.message.period_s
        } else {
            0.0
        }
    }
}

/// Fraction (0..1) of a bus of `bitrate` bit/s taken by `traffic`, worst case.
pub fn bus_load(traffic: &[Traffic], bitrate: f32) -> f32 {
    traffic.iter().map(Traffic::bits_per_second).sum::<f32>() / bitrate
}

/// The periodic traffic of a robot with `joints` joints (at most [`MAX_JOINTS`]), with or
/// without a force sensor and task telemetry: joint states, force reading and torque command
/// every tick, telemetry at 100 Hz, heartbeat at 10 Hz.
pub fn schedule(joints: u32, force_sensor: bool, telemetry: bool) -> [Traffic; 5] {
    // MAX_JOINTS is 3: the cast is exact.
    #[allow(clippy::cast_possible_truncation)]
    let joints = joints.min(MAX_JOINTS as u32);
    [
        Traffic {
            message: &JOINT_STATE,
            count: joints,
        },
        Traffic {
            message: &FORCE_READING,
            count: u32::from(force_sensor),
        },
        Traffic {
            message: &TORQUE_COMMAND,
            count: 1,
        },
        Traffic {
            message: &TELEMETRY,
            count: u32::from(telemetry),
        },
        Traffic {
            message: &HEARTBEAT,
            count: 1,
        },
    ]
}

/// RP arm on the guide (seed Ex. 3, hybrid law (24)): 2 joints, force sensor, telemetry.
pub fn rp_hybrid_schedule() -> [Traffic; 5] {
    schedule(2, true, true)
}

/// RRP arm (seed Ex. 1, self-motion (5)): 3 joints, no force sensor, no task telemetry.
pub fn rrp_schedule() -> [Traffic; 5] {
    schedule(3, false, false)
}
