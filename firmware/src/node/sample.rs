//! Assembly of one sample set from the per-joint state frames and the force reading.
//!
//! Each joint device sends its own `JointState` every sensor period with a 4-bit sequence
//! number; a set is complete when every joint's latest frame carries the same sequence number
//! and that number has not been used yet. Gaps in the numbers are lost samples: the running
//! sample number advances by the gap, so the law's backward differences use the right time.
//! Each joint frame keeps its receive time (the node's clock): a set with a frame older than
//! the node's bound is not used. Force readings are judged for plausibility (saturation,
//! range) before they are kept.
use crate::protocol::{ForceReading, ForceStatus, JointState, MAX_JOINTS};

/// Width of the joint-state and force sequence numbers (bits).
const SEQ_MASK: u8 = 0x0F;

/// `seq` of a slot that holds no frame yet, and of `used` before the first set (a wire
/// sequence number is 0..=15).
const NONE: u8 = 0xFF;

#[derive(Debug, Clone, Copy)]
struct Slot {
    q: f32,
    qd: f32,
    /// Sequence number of the latest frame, or [`NONE`].
    seq: u8,
    /// When the latest frame was received (node clock, us, the low 32 bits: ages are
    /// compared modulo 2^32 us = 71 min, and no slot older than the watchdog time is ever
    /// judged in Run, where a silent joint trips the watchdog within ms).
    rx_us: u32,
}

/// No joint frame yet.
const EMPTY: Slot = Slot {
    q: 0.0,
    qd: 0.0,
    seq: NONE,
    rx_us: 0,
};

/// What became of a force reading offered to [`Sampler::force`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceVerdict {
    /// Kept (a new sequence number) or a repeat (dropped).
    Kept,
    /// Flagged `Fault` by the sensor: dropped, not a value (the law's stale check sees it).
    Dropped,
    /// Saturated, non-finite or beyond the bound: not kept, a fault in Run.
    Implausible,
    /// Kept, but the same value as in more than the allowed number of samples in a row while
    /// the seq advanced (a frozen sensor): a fault in Run.
    Frozen,
}

/// The per-sample plausibility bounds [`Sampler::take`] applies to a sample set (the node's
/// rows `joint_jump_max`, `q_min_i`, `q_max_i`, `qd_max_i`), in the form one comparison per
/// bound needs: position limits as a center and a half-width.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointBounds {
    /// Largest |q_k - q_(k-1)| per sample period (infinite: no check).
    pub jump: f32,
    /// (q_min + q_max) / 2 per joint.
    pub q_mid: [f32; MAX_JOINTS],
    /// (q_max - q_min) / 2 per joint (q is inside when |q - q_mid| <= it).
    pub q_half: [f32; MAX_JOINTS],
    /// Speed limits |qdot|.
    pub qd_max: [f32; MAX_JOINTS],
}

impl JointBounds {
    /// Whether a joint of the first `joints` of `q`, `qd` is beyond its position limits
    /// (first) or its speed limit (second).
    pub fn outside(
        &self,
        joints: usize,
        q: &[f32; MAX_JOINTS],
        qd: &[f32; MAX_JOINTS],
    ) -> (bool, bool) {
        let joint = |i: usize| {
            let (q, qd) = (q.get(i).copied()?, qd.get(i).copied()?);
            let (m, h) = (self.q_mid.get(i).copied()?, self.q_half.get(i).copied()?);
            let v = self.qd_max.get(i).copied()?;
            Some(((q - m).abs() > h, qd.abs() > v))
        };
        (0..joints)
            .filter_map(joint)
            .fold((false, false), |(p, v), (pi, vi)| (p | pi, v | vi))
    }

    /// The bounds of the limits `q_min`, `q_max`, `qd_max` and the jump bound `jump` (0: none).
    pub fn new(
        jump: f32,
        q_min: [f32; MAX_JOINTS],
        q_max: [f32; MAX_JOINTS],
        qd_max: [f32; MAX_JOINTS],
    ) -> Self {
        let mut q_mid = [0.0; MAX_JOINTS];
        let mut q_half = [0.0; MAX_JOINTS];
        for (((m, h), lo), hi) in q_mid
            .iter_mut()
            .zip(q_half.iter_mut())
            .zip(q_min)
            .zip(q_max)
        {
            *m = 0.5 * (lo + hi);
            *h = 0.5 * (hi - lo);
        }
        Self {
            jump: if jump > 0.0 { jump } else { f32::INFINITY },
            q_mid,
            q_half,
            qd_max,
        }
    }
}

/// Top bit set iff |x| > w, for a bound `w_bits` = the bits of a w in [0, inf] (a NaN x is
/// beyond every bound): the magnitudes' bit patterns order as the magnitudes do and stay below
/// 2^31, so w - |x| as i32 is negative exactly when |x| > w.
#[inline(always)]
pub(crate) fn beyond(x: f32, w_bits: u32) -> u32 {
    w_bits.wrapping_sub(x.to_bits() & 0x7FFF_FFFF)
}

/// What [`Sampler::take`] reports of the sample set it completed (its positions and
/// velocities go straight into the caller's arrays).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sample {
    /// Wire sequence number (0..=15).
    pub seq: u8,
    /// Running sample number.
    pub count: u32,
    /// Samples lost just before this one.
    pub missed: u32,
    /// The set broke a bound of [`JointBounds`] (jump, position or speed; which one is the
    /// caller's to tell, [`JointBounds::outside`]).
    pub broken: bool,
}

/// Collects joint states and force readings. The number of joints is the robot's constant
/// ([`super::Robot::JOINTS`]), passed to [`Sampler::joint`] and [`Sampler::take`] so that the
/// loops over joints unroll.
#[derive(Debug, Clone, Copy)]
pub struct Sampler {
    slots: [Slot; MAX_JOINTS],
    /// Sequence number of the last set taken, or [`NONE`].
    used: u8,
    count: u32,
    force: Option<(f32, u32)>,
    force_seq: Option<u8>,
    /// Force samples in a row with the value of the latest one.
    force_same: u32,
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
            slots: [EMPTY; MAX_JOINTS],
            used: NONE,
            count: 0,
            force: None,
            force_seq: None,
            force_same: 0,
        }
    }

    /// Forgets the joint frames (and which set was used last): the next set is made of frames
    /// received from now on. The force reading is kept (its age is the law's to judge).
    pub fn clear_joints(&mut self) {
        self.slots = [EMPTY; MAX_JOINTS];
        self.used = NONE;
    }

    /// Stores joint `i`'s state received at `now_us`; `false` if `i >= joints` (the robot has
    /// no joint `i`).
    #[inline]
    pub fn joint(&mut self, i: usize, s: &JointState, joints: usize, now_us: u64) -> bool {
        if i >= joints {
            return false;
        }
        match self.slots.get_mut(i) {
            Some(slot) => {
                *slot = Slot {
                    q: s.q,
                    qd: s.qdot,
                    seq: s.seq & SEQ_MASK,
                    #[allow(clippy::cast_possible_truncation)] // the low 32 bits, see `Slot`
                    rx_us: now_us as u32,
                };
                true
            }
            None => false,
        }
    }

    /// Stores a force reading if it is plausible: a `Fault` reading is dropped (its value
    /// must not be used); a `Saturated` one, a non-finite one or one with |lambda_meas| >
    /// `max_abs` (N) is refused as [`ForceVerdict::Implausible`] (the real force may be anything
    /// beyond the sensor's range: never taken as a value). A new sample with the same value
    /// as the previous one in more than `frozen_max` samples in a row (0: no check) is
    /// [`ForceVerdict::Frozen`].
    pub fn force(&mut self, f: &ForceReading, max_abs: f32, frozen_max: u32) -> ForceVerdict {
        match f.status {
            ForceStatus::Fault => return ForceVerdict::Dropped,
            ForceStatus::Saturated => return ForceVerdict::Implausible,
            ForceStatus::Ok => {}
        }
        if f.lambda_meas.is_nan() || f.lambda_meas.abs() > max_abs {
            return ForceVerdict::Implausible;
        }
        let seq = f.seq & SEQ_MASK;
        if self.force_seq == Some(seq) {
            return ForceVerdict::Kept;
        }
        let gap = self
            .force_seq
            .map_or(1, |p| u32::from(seq.wrapping_sub(p) & SEQ_MASK));
        let (last, n) = self.force.map_or((f32::NAN, 0), |x| x);
        // the same bits (a NaN `last` before the first sample never equals)
        self.force_same = if last.to_bits() == f.lambda_meas.to_bits() {
            self.force_same.saturating_add(1)
        } else {
            1
        };
        self.force = Some((f.lambda_meas, n.wrapping_add(gap)));
        self.force_seq = Some(seq);
        if frozen_max > 0 && self.force_same > frozen_max {
            return ForceVerdict::Frozen;
        }
        ForceVerdict::Kept
    }

    /// The latest frame of each of the first `joints` joints, if every one has one: (q, qdot).
    pub fn latest(&self, joints: usize) -> Option<([f32; MAX_JOINTS], [f32; MAX_JOINTS])> {
        let (mut q, mut qd) = ([0.0; MAX_JOINTS], [0.0; MAX_JOINTS]);
        for ((s, qk), qdk) in self
            .slots
            .iter()
            .zip(q.iter_mut())
            .zip(qd.iter_mut())
            .take(joints)
        {
            if s.seq == NONE {
                return None;
            }
            *qk = s.q;
            *qdk = s.qd;
        }
        Some((q, qd))
    }

    /// The latest force reading and its running number.
    pub fn latest_force(&self) -> Option<(f32, u32)> {
        self.force
    }

    /// The complete, not yet used sample set of the first `joints` joints (1..=`MAX_JOINTS`),
    /// if there is one whose frames were all received within `max_age_us` before `now_us`
    /// (then marked used): its positions and velocities are written to `q` and `qd` (the other
    /// entries are left as they are; `q` must hold the previous set's positions, the jump's
    /// reference), and [`Sample::flags`] tells which of `bounds` it broke (the jump is not
    /// judged on the first set after [`Sampler::clear_joints`]).
    #[inline]
    pub fn take(
        &mut self,
        joints: usize,
        q: &mut [f32; MAX_JOINTS],
        qd: &mut [f32; MAX_JOINTS],
        now_us: u64,
        max_age_us: u32,
        bounds: &JointBounds,
    ) -> Option<Sample> {
        let [first, ..] = &self.slots;
        let seq = first.seq;
        if seq == NONE || seq == self.used {
            return None;
        }
        // every joint's latest frame must carry `seq` (unrolled over the constant `joints`)
        // and be young enough (ages modulo 2^32 us, see `Slot`)
        #[allow(clippy::cast_possible_truncation)]
        let now = now_us as u32;
        for s in self.slots.iter().take(joints) {
            if s.seq != seq || now.wrapping_sub(s.rx_us) > max_age_us {
                return None;
            }
        }
        let gap = u32::from(seq.wrapping_sub(self.used) & SEQ_MASK);
        let (gap, jump) = if self.used == NONE {
            // no previous set: no jump bound
            (1, f32::INFINITY)
        } else if gap == 1 {
            (1, bounds.jump)
        } else {
            #[allow(clippy::cast_precision_loss)] // gap <= 15
            (gap, bounds.jump * gap as f32)
        };
        // the bounds, without branches or FPU flag transfers per joint: |x| > w as
        // `beyond(x, w)` on the bits (a NaN is beyond every bound), ORed
        let jump = jump.to_bits();
        let mut broken = 0_u32;
        for (((((s, qk), qdk), mid), half), vmax) in self
            .slots
            .iter()
            .zip(q.iter_mut())
            .zip(qd.iter_mut())
            .zip(&bounds.q_mid)
            .zip(&bounds.q_half)
            .zip(&bounds.qd_max)
            .take(joints)
        {
            broken |= beyond(s.q - *qk, jump)
                | beyond(s.q - *mid, half.to_bits())
                | beyond(s.qd, vmax.to_bits());
            *qk = s.q;
            *qdk = s.qd;
        }
        self.count = self.count.wrapping_add(gap);
        self.used = seq;
        Some(Sample {
            seq,
            count: self.count,
            missed: gap.saturating_sub(1),
            broken: broken >> 31 != 0,
        })
    }
}
