//! Bus load of the control schedule on CAN FD with bit-rate switch: worst-case duration of a
//! frame (arbitration at [`NOMINAL_BITRATE`], data phase at [`DATA_BITRATE`]) and the share
//! of the bus the periodic frames of a robot's [`Profile`] take.
use super::messages::MAX_JOINTS;
use super::profile::Profile;
use super::spec::MessageSpec;
use super::table::{
    FORCE_READING, HEARTBEAT, JOINT_STATE, RRP_PROGRESS, TELEMETRY, TORQUE_COMMAND,
};

/// Arbitration-phase bit rate, bit/s (as classic CAN: the bus length limit is this one's).
pub const NOMINAL_BITRATE: f32 = 1.0e6;
/// Data-phase bit rate, bit/s (BRS; the STM32G4 FDCAN and common transceivers do 5 Mbit/s,
/// moteus' default).
pub const DATA_BITRATE: f32 = 5.0e6;
/// Control tick rate, Hz.
pub const TICK_HZ: f32 = 1000.0;

/// Bits sent at the nominal rate by a CAN FD data frame with an 11-bit id, worst case: SOF, id,
/// RRS, IDE, FDF, res, BRS (17 bits) with up to 4 stuff bits, then CRC delimiter, ACK slot, ACK
/// delimiter, 7 EOF bits and the 3-bit interframe space (13 bits; the CRC delimiter, where the
/// rate switches back, counted whole at the slow rate).
pub const fn nominal_bits(_dlc: u8) -> u32 {
    17 + 4 + 13
}

/// Bits sent at the data rate by a CAN FD data frame of `dlc` bytes, worst case: ESI and the
/// 4-bit DLC, the data, the dynamic stuff bits of SOF..data (`floor((22 + 8n - 1) / 4)` at
/// most, 4 of them counted in [`nominal_bits`]), the 4-bit stuff count, the CRC (17 bits up to
/// 16 bytes, else 21) and its fixed stuff bits (one per 4 bits: 6, else 7).
pub const fn data_bits(dlc: u8) -> u32 {
    let n = dlc as u32;
    let stuff = (22 + 8 * n - 1) / 4 - 4;
    let (crc, fixed) = if n <= 16 { (17, 6) } else { (21, 7) };
    5 + 8 * n + stuff + 4 + crc + fixed
}

/// Worst-case duration of a CAN FD frame of `dlc` bytes with bit-rate switch, s.
// bit counts are small integers: exact in f32
#[allow(clippy::cast_precision_loss)]
pub fn frame_time_s(dlc: u8) -> f32 {
    nominal_bits(dlc) as f32 / NOMINAL_BITRATE + data_bits(dlc) as f32 / DATA_BITRATE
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
    /// Worst-case bus time per second, s/s (0 for an on-event message).
    // frame counts are small integers: exact in f32
    #[allow(clippy::cast_precision_loss)]
    pub fn busy_fraction(&self) -> f32 {
        if self.message.period_s > 0.0 {
            self.count as f32 * frame_time_s(self.message.dlc) / self.message.period_s
        } else {
            0.0
        }
    }

    /// Frames per second (0 for an on-event message).
    // frame counts are small integers: exact in f32
    #[allow(clippy::cast_precision_loss)]
    pub fn frames_per_second(&self) -> f32 {
        if self.message.period_s > 0.0 {
            self.count as f32 / self.message.period_s
        } else {
            0.0
        }
    }
}

/// Fraction (0..1) of the bus's time taken by `traffic`, worst case.
pub fn bus_load(traffic: &[Traffic]) -> f32 {
    traffic.iter().map(Traffic::busy_fraction).sum::<f32>()
}

/// The periodic traffic of a robot: one joint state per joint, the force reading (if it has
/// a sensor) and the torque command every tick, telemetry and the RRP arm's progress at
/// 100 Hz (if it sends them), the heartbeat at 10 Hz.
pub fn schedule(robot: &Profile) -> [Traffic; 6] {
    // at most MAX_JOINTS = 3 joints: the cast is exact
    #[allow(clippy::cast_possible_truncation)]
    let joints = robot.joints.len().min(MAX_JOINTS) as u32;
    [
        Traffic {
            message: &JOINT_STATE,
            count: joints,
        },
        Traffic {
            message: &FORCE_READING,
            count: u32::from(robot.force_sensor),
        },
        Traffic {
            message: &TORQUE_COMMAND,
            count: 1,
        },
        Traffic {
            message: &TELEMETRY,
            count: u32::from(robot.telemetry),
        },
        Traffic {
            message: &RRP_PROGRESS,
            count: u32::from(robot.progress),
        },
        Traffic {
            message: &HEARTBEAT,
            count: 1,
        },
    ]
}
