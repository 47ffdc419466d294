//! What each robot of the seed puts on the wire: its joints (number and kind, which fix the
//! units of their signals), whether it has a tip force sensor and task telemetry. The bus-load
//! schedule ([`super::bus_load::schedule`]) and the host's DBC writer read these rows.
use super::messages::MAX_JOINTS;
use super::spec::JointKind;

/// One robot's use of the message set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Profile {
    /// Short name (`rp`, `rrp`, `link`; the DBC file's suffix).
    pub name: &'static str,
    /// One line on the robot and its control law (seed exercise).
    pub title: &'static str,
    /// Joint kinds, seed joint 1 first (at most [`MAX_JOINTS`]).
    pub joints: &'static [JointKind],
    /// A tip force/torque sensor sends `ForceReading` every tick.
    pub force_sensor: bool,
    /// The node sends task-space `Telemetry` (the hybrid law's u, lambda and errors).
    pub telemetry: bool,
    /// The node sends `RrpProgress` (U, |p - p0|, distance to q_m) at the telemetry rate.
    pub progress: bool,
}

use JointKind::{Prismatic, Revolute};

/// RP arm on the guide x + y = L (seed Ex. 3, hybrid law (24)): revolute, prismatic; force
/// sensor; telemetry.
pub const RP: Profile = Profile {
    name: "rp",
    title: "RP arm on the guide (Ex. 3, hybrid law (24))",
    joints: &[Revolute, Prismatic],
    force_sensor: true,
    telemetry: true,
    progress: false,
};

/// RRP arm in a vertical plane (seed Ex. 1, gravity hold and self-motion (5)): revolute,
/// revolute, prismatic; no force sensor, no task telemetry; its progress (`RrpProgress`).
pub const RRP: Profile = Profile {
    name: "rrp",
    title: "RRP arm (Ex. 1, gravity hold, self-motion (5))",
    joints: &[Revolute, Revolute, Prismatic],
    force_sensor: false,
    telemetry: false,
    progress: true,
};

/// Single link with a tip payload (seed Ex. 2, identification): one revolute joint.
pub const LINK: Profile = Profile {
    name: "link",
    title: "single link with a payload (Ex. 2, identification)",
    joints: &[Revolute],
    force_sensor: false,
    telemetry: false,
    progress: false,
};

/// Every robot's profile.
pub const PROFILES: [&Profile; 3] = [&RP, &RRP, &LINK];

const _: () = assert!(RP.joints.len() <= MAX_JOINTS && RRP.joints.len() <= MAX_JOINTS);

impl Profile {
    /// The profile named `name`.
    pub fn by_name(name: &str) -> Option<&'static Profile> {
        PROFILES.iter().copied().find(|p| p.name == name)
    }

    /// Number of joints.
    // at most MAX_JOINTS = 3
    #[allow(clippy::cast_possible_truncation)]
    pub const fn joint_count(&self) -> u8 {
        self.joints.len() as u8
    }
}
