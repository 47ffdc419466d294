//! Assembly of one sample set from the per-joint state frames and the force reading.
//!
//! Each joint device sends its own `JointState` every sensor period with a 4-bit sequence
//! number; a set is complete when every joint's latest frame carries the same sequence number
//! and that number has not been used yet. Gaps in the numbers are lost samples: the running
//! sample number advances by the gap, so the law's backward differences use the right time.
use crate::protocol::{ForceReading, ForceStatus, JointState, MAX_JOINTS};

/// Width of the joint-state and force sequence numbers (bits).
const SEQ_MASK: u8 = 0x0F;

#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    q: f32,
    qd: f32,
    seq: Option<u8>,
}

/// A complete sample set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Positions.
    pub q: [f32; MAX_JOINTS],
    /// Velocities.
    pub qd: [f32; MAX_JOINTS],
    /// Wire sequence number (0..=15).
    pub seq: u8,
    /// Running sample number.
    pub count: u32,
    /// Samples lost just before this one.
    pub missed: u32,
}

/// Collects joint states and force readings. The number of joints is the robot's constant
/// ([`super::Robot::JOINTS`]), passed to [`Sampler::joint`] and [`Sampler::take`] so that the
/// loops over joints unroll.
#[derive(Debug, Clone, Copy)]
pub struct Sampler {
    slots: [Slot; MAX_JOINTS],
    used: Option<u8>,
    count: u32,
    force: Option<(f32, u32)>,
    force_seq: Option<u8>,
}

impl Default for Sampler {
    fn default() -> Self {
        Self::new()
    }
}

impl Sampler {
    /// An empty sampler.
    pub const fn new() -> Self {
        Self {
            slots: [Slot {
                q: 0.0,
                qd: 0.0,
                seq: None,
            }; MAX_JOINTS],
            used: None,
            count: 0,
            force: None,
            force_seq: None,
        }
    }

    /// Stores joint `i`'s state; `false` if `i >= joints` (the robot has no joint `i`).
    #[inline]
    pub fn joint(&mut self, i: usize, s: &JointState, joints: usize) -> bool {
        if i >= joints {
            return false;
        }
        match self.slots.get_mut(i) {
            Some(slot) => {
                *slot = Slot {
                    q: s.q,
                    qd: s.qdot,
                    seq: Some(s.seq & SEQ_MASK),
                };
                true
            }
            None => false,
        }
    }

    /// Stores a force reading (a `Fault` reading is dropped: its value must not be used).
    pub fn force(&mut self, f: &ForceReading) {
        if f.status == ForceStatus::Fault {
            return;
        }
        let seq = f.seq & SEQ_MASK;
        if self.force_seq == Some(seq) {
            return;
        }
        let gap = self
            .force_seq
            .map_or(1, |p| u32::from(seq.wrapping_sub(p) & SEQ_MASK));
        let n = self.force.map_or(0, |(_, n)| n).wrapping_add(gap);
        self.force = Some((f.lambda_meas, n));
        self.force_seq = Some(seq);
    }

    /// The latest force reading and its running number.
    pub fn latest_force(&self) -> Option<(f32, u32)> {
        self.force
    }

    /// The complete, not yet used sample set of the first `joints` joints (1..=`MAX_JOINTS`),
    /// if there is one (then marked used).
    #[inline]
    pub fn take(&mut self, joints: usize) -> Option<Sample> {
        let [first, ..] = &self.slots;
        let seq = first.seq?;
        if self.used == Some(seq) {
            return None;
        }
        let mut q = [0.0; MAX_JOINTS];
        let mut qd = [0.0; MAX_JOINTS];
        // One pass over the fixed-size slots (unrolled): every joint's latest frame must carry
        // `seq`; the unused slots stay 0.
        for (k, ((s, qk), qdk)) in self.slots.iter().zip(&mut q).zip(&mut qd).enumerate() {
            if k < joints {
                if s.seq != Some(seq) {
                    return None;
                }
                *qk = s.q;
                *qdk = s.qd;
            }
        }
        let gap = self
            .used
            .map_or(1, |u| u32::from(seq.wrapping_sub(u) & SEQ_MASK));
        self.count = self.count.wrapping_add(gap);
        self.used = Some(seq);
        Some(Sample {
            q,
            qd,
            seq,
            count: self.count,
            missed: gap.saturating_sub(1),
        })
    }
}
