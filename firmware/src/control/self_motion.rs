//! Self-motion of the RRP arm towards the constrained minimum of U (seed Ex. 1 d), and the
//! joint-space loop that turns the velocity command into torques.
//!
//! Seed eq. (5): qdot = -alpha (I - J^#(q) J(q)) g(q), J of eq. (6), J^# its pseudoinverse.
//!
//! Extension of the seed (stated here, not in the exam): discrete-time integration of (5) lets P
//! drift off p0 (the null space is only tangent to the self-motion manifold), so the command adds
//! a task-space correction, qdot = -alpha (I - J^# J) g + J^# k_p (p0 - k(q)), which makes
//! p - p0 decay at rate k_p. Near a singularity of J (det(J J^T) below a threshold) J^# is the
//! damped least-squares inverse J^T (J J^T + mu^2 I)^-1 with mu^2 growing as det(J J^T) falls, so
//! no vanishing determinant is ever divided by.
use nalgebra::{Vector2, Vector3};

use super::gravity::PdGains;
use super::limits::TorqueLimit;
use crate::error::{self, ModelError};
use crate::model::rrp::{RrpArm, RrpTerms};

/// Settings of [`SelfMotion`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfMotionConfig {
    /// Step size alpha > 0 of the projected anti-gradient (5), in rad/(N m s) (m/(N s) for q3).
    pub alpha: f32,
    /// Task-space correction gain k_p >= 0 (1/s); 0 gives the seed's (5) alone.
    pub k_p: f32,
    /// Below this value of det(J J^T) (m^4) the pseudoinverse is damped.
    pub det_min: f32,
    /// Largest damping mu^2 (m^2), reached when det(J J^T) = 0.
    pub mu2_max: f32,
}

impl Default for SelfMotionConfig {
    /// alpha = 2e-3, k_p = 50 1/s, det_min = 1e-4 m^4, mu2_max = 1e-2 m^2.
    fn default() -> Self {
        Self {
            alpha: 2.0e-3,
            k_p: 50.0,
            det_min: 1.0e-4,
            mu2_max: 1.0e-2,
        }
    }
}

impl SelfMotionConfig {
    /// Checks alpha, det_min, mu2_max > 0 and k_p >= 0 (finite).
    pub fn validate(&self) -> Result<(), ModelError> {
        error::positive("alpha", self.alpha)?;
        error::non_negative("k_p", self.k_p)?;
        error::positive("det_min", self.det_min)?;
        error::positive("mu2_max", self.mu2_max)?;
        Ok(())
    }
}

/// One self-motion command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfMotionOutput {
    /// Joint velocity command qdot (rad/s, rad/s, m/s).
    pub qdot: Vector3<f32>,
    /// det(J J^T) at q (m^4): the squared manipulability.
    pub det_jjt: f32,
    /// Whether the damped pseudoinverse was used (near a singularity).
    pub damped: bool,
}

/// Null-space (self-motion) velocity command of seed eq. (5) with the task-space correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfMotion {
    cfg: SelfMotionConfig,
    p0: Vector2<f32>,
}

impl SelfMotion {
    /// Validates the settings and the held position p0 (finite, m).
    pub fn new(cfg: SelfMotionConfig, p0: Vector2<f32>) -> Result<Self, ModelError> {
        cfg.validate()?;
        crate::model::check("p0", &p0)?;
        Ok(Self { cfg, p0 })
    }

    /// The held end-effector position p0.
    pub fn p0(&self) -> &Vector2<f32> {
        &self.p0
    }

    /// The velocity command at q (seed eq. (5) plus the correction, module doc).
    pub fn command(&self, arm: &RrpArm, q: &Vector3<f32>) -> Result<SelfMotionOutput, ModelError> {
        self.command_at(&arm.terms(q)?)
    }

    /// [`SelfMotion::command`] at the terms of q (one evaluation of the sines and cosines for
    /// J, g and k, shared with the caller's other terms).
    #[inline]
    pub fn command_at(&self, terms: &RrpTerms<'_>) -> Result<SelfMotionOutput, ModelError> {
        let out = self.command_unchecked(terms, &terms.g_k_j().0)?;
        if crate::model::all_finite(out.qdot.as_slice()) {
            return Ok(out);
        }
        Err(refused_command(terms, &out.qdot))
    }

    /// [`SelfMotion::command_at`] with the gravity vector `g` given (the model's g(q) (3), or
    /// the joint loop's Y_g(q) rho_g_hat (4), equal to it for the exact rho_g), without the
    /// finiteness test of qdot (the singularity test stays): for a caller that tests what it
    /// builds from qdot (the joint loop's torque is non-finite whenever qdot is,
    /// [`TrackerConfig::torque_unchecked`]).
    #[inline(always)]
    pub(crate) fn command_unchecked(
        &self,
        terms: &RrpTerms<'_>,
        g: &Vector3<f32>,
    ) -> Result<SelfMotionOutput, ModelError> {
        let (_, p, j) = terms.g_k_j();
        // J J^T (symmetric: three products of rows)
        let (r1, r2) = (j.row(0), j.row(1));
        let (a11, a12, a22) = (r1.dot(&r1), r1.dot(&r2), r2.dot(&r2));
        let det = a11 * a22 - a12 * a12;
        // one comparison, a NaN det counted as damped (is_nan() || < costs 4 more instructions
        // on the M4's step)
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let damped = !(det >= self.cfg.det_min);
        let (a11, a22, det_a) = if damped {
            let ratio = (det / self.cfg.det_min).clamp(0.0, 1.0);
            let mu2 = self.cfg.mu2_max * (1.0 - ratio);
            let (a11, a22) = (a11 + mu2, a22 + mu2);
            (a11, a22, a11 * a22 - a12 * a12)
        } else {
            // mu^2 = 0: det(J J^T) >= det_min > 0
            (a11, a22, det)
        };
        if !positive_finite(det_a) {
            return Err(singular(det_a));
        }
        // Closed-form 2x2 inverse: no pivoting needed for a symmetric positive definite matrix.
        // With J+ = J^T inv: -alpha (I - J+ J) g + J+ k_p (p0 - p)
        //   = J^T inv (alpha J g + k_p (p0 - p)) - alpha g  (no 3x3 product formed).
        let w = (j * g) * self.cfg.alpha + (self.p0 - p) * self.cfg.k_p;
        let x = Vector2::new(a22 * w.x - a12 * w.y, a11 * w.y - a12 * w.x) / det_a;
        let qdot = j.tr_mul(&x) - g * self.cfg.alpha;
        Ok(SelfMotionOutput {
            qdot,
            det_jjt: det,
            damped,
        })
    }
}

/// 0 < x < inf (NaN excluded), from the bits: positive finite floats other than +0 are the
/// patterns 0x0000_0001..=0x7f7f_ffff, so x's bits minus one (wrapping: +0 becomes u32::MAX)
/// fall below 0x7f7f_ffff exactly then (one integer comparison; LLVM turns the two float
/// comparisons into a five-way class test, 24 instructions on the M4's tick).
#[inline(always)]
pub(crate) fn positive_finite(x: f32) -> bool {
    x.to_bits().wrapping_sub(1) < 0x7f7f_ffff
}

/// The error of a damped J J^T that is not positive definite (off the nominal path).
#[cold]
#[inline(never)]
fn singular(det_a: f32) -> ModelError {
    ModelError::Singular {
        what: "J J^T + mu^2 I",
        value: det_a,
    }
}

/// Why the command came out non-finite (off the nominal path).
#[cold]
#[inline(never)]
fn refused_command(terms: &RrpTerms<'_>, qdot: &Vector3<f32>) -> ModelError {
    let (g, p, j) = terms.g_k_j();
    for (name, v) in [
        ("g(q)", g.as_slice()),
        ("k(q)", p.as_slice()),
        ("J(q)", j.as_slice()),
    ] {
        if !crate::model::all_finite(v) {
            return terms.diagnose(name, v);
        }
    }
    terms.diagnose("qdot", qdot.as_slice())
}

/// Joint-space loop that follows a velocity command (the seed commands the joint velocity (5);
/// this loop, an extension of the seed, realises it on the torque-driven arm): it integrates the
/// reference q_ref += qdot_ref T_c and applies the computed torque
/// tau = M(q) (K_p (q_ref - q) + K_d (qdot_ref - qdot)) + c(q, qdot) + Y_g(q) rho_g_hat,
/// M and c of the RRP model (seed Ex. 1 a)) and Y_g of (4).
///
/// No acceleration feedforward: the computed-torque form M (qddot_ref + ...) would need
/// qddot_ref = d/dt qdot_ref, and of (5) only its backward difference
/// (qdot_ref,k - qdot_ref,k-1) / T_c is at hand, which divides the command's sensor noise (q
/// enters J(q) and g(q)) by T_c. (5) varies slowly (on the time scale of the descent of U,
/// seconds, against the loop's 1/K_d = 25 ms by default), so the feedforward removes only a
/// tracking error of about qddot_ref / K_p while the arm moves, and it is 0 where the motion
/// ends: the self-motion reaches the same constrained minimum (the endpoint tests of
/// `host-sim`, `self_motion_grid` and `scenario_rrp`, in their tolerances). The price is that
/// tracking error on the way: the largest |p - p0| of `scenario_rrp`'s runs is 7.7e-5 m
/// without the feedforward against 3.2e-5 m with it (its bound 1e-4 m). Left out for the M4's
/// tick (issue 15: one difference, one division and the previous command's state per joint;
/// docs/m4.md).
///
/// The self-motion's callers ([`SelfMotionLoop`], the node's RRP robot, host-sim's in-process
/// loop) give it (5) sampled every [`COMMAND_DIVIDER`]-th step and held in between
/// ([`HeldCommand`]); the reference is integrated every step.
/// A [`TrackerConfig`] and its [`TrackerState`] together.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTracker {
    cfg: TrackerConfig,
    state: TrackerState,
}

/// The validated settings of the joint loop: T_c, gains, limits, rho_g_hat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    t_c: f32,
    gains: PdGains<3>,
    limit: TorqueLimit<3>,
    rho_g_hat: Vector3<f32>,
}

/// Steps of the joint loop per evaluation of the self-motion command (5) ([`HeldCommand`]):
/// (5) is evaluated on one step in four and held for the next three, i.e. at 1 / (4 T_c),
/// 250 Hz at the default 1 kHz.
///
/// Why: (5) changes on the time scale of the descent of U (seconds), and its task-space
/// correction k_p (p0 - k(q)) is slower than the joint loop it drives; a correction sampled
/// every 4 T_c converges for k_p 4 T_c < 2 (0.6 at the defaults k_p = 150 1/s, T_c = 1 ms; the
/// command of every step needed k_p T_c < 2). The held command does not change where the
/// motion ends (the constrained minimum: `host-sim`'s `self_motion_grid` and `scenario_rrp`,
/// whose in-process loop holds it the same way) and little of its course (the largest
/// |p - p0| of `scenario_rrp` 7.7e-5 -> 8.4e-5 m), and the M4's node tick saves the command's
/// ~70 instructions (J, k, J J^T and its inverse) on three steps of four (issue 15's bound of
/// 800 per tick, averaged over the steps as the telemetry and heartbeat are; docs/m4.md).
pub const COMMAND_DIVIDER: u8 = 4;

/// The velocity command a joint loop follows: sampled every [`COMMAND_DIVIDER`]-th step (the
/// first step of a motion samples it) and held in between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldCommand {
    /// The command held.
    pub(crate) qd_ref: Vector3<f32>,
    /// Steps it stays in force (0: the next step samples a new one).
    pub(crate) left: u8,
}

impl HeldCommand {
    /// No command yet: the next step samples one.
    pub const NONE: Self = Self {
        qd_ref: Vector3::new(0.0, 0.0, 0.0),
        left: 0,
    };

    /// Whether this step samples a new command (else it follows [`HeldCommand::command`]).
    #[inline(always)]
    pub fn samples(&self) -> bool {
        self.left == 0
    }

    /// The command held (the last one sampled; 0 before the first).
    #[inline(always)]
    pub fn command(&self) -> &Vector3<f32> {
        &self.qd_ref
    }

    /// What to hold after a step that sampled `qd_ref`.
    #[inline(always)]
    pub fn sampled(qd_ref: Vector3<f32>) -> Self {
        Self {
            qd_ref,
            left: COMMAND_DIVIDER - 1,
        }
    }

    /// What to hold after a step that followed the held command (one step of it used).
    #[inline(always)]
    pub fn followed(&self) -> Self {
        Self {
            qd_ref: self.qd_ref,
            left: self.left.saturating_sub(1),
        }
    }

    /// The command in force this step, `sample()` on a step that takes a new one, and what to
    /// hold after it (the caller keeps it when the step succeeds).
    #[inline(always)]
    pub fn next<E>(
        &self,
        sample: impl FnOnce() -> Result<Vector3<f32>, E>,
    ) -> Result<(Vector3<f32>, Self), E> {
        if self.samples() {
            let qd_ref = sample()?;
            Ok((qd_ref, Self::sampled(qd_ref)))
        } else {
            Ok((self.qd_ref, self.followed()))
        }
    }
}

/// The joint loop's state: the reference q_ref, integrated with compensated (Fast2Sum)
/// summation.
///
/// Why compensated: near the minimum the steps qdot_ref T_c fall below half an ulp of q_ref
/// (1.2e-7 rad at q = 2 rad; 2.4e-8 rad per tick is 2.4e-5 rad/s at 1 kHz), and a plain f32
/// `q_ref + qdot_ref T_c` drops them, so the reference (and the arm) stalls short of the
/// minimum, the earlier the higher the rate. The low part `lo` keeps what the f32 sum lost
/// (q_ref + lo is the reference to ~1e-14 rad) and enters the position error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerState {
    q_ref: Vector3<f32>,
    lo: Vector3<f32>,
}

impl TrackerState {
    /// The reference starting at q0 (finite).
    pub fn at(q0: &Vector3<f32>) -> Result<Self, ModelError> {
        crate::model::check("q0", q0)?;
        Ok(Self {
            q_ref: *q0,
            lo: Vector3::zeros(),
        })
    }

    /// The joint reference q_ref (its f32 rounding).
    pub fn q_ref(&self) -> &Vector3<f32> {
        &self.q_ref
    }
}

impl TrackerConfig {
    /// Validates the period T_c > 0 (s), the gains and rho_g_hat.
    pub fn new(
        t_c: f32,
        gains: PdGains<3>,
        limit: TorqueLimit<3>,
        rho_g_hat: Vector3<f32>,
    ) -> Result<Self, ModelError> {
        error::positive("t_c", t_c)?;
        gains.validate()?;
        rho_g_hat
            .iter()
            .try_for_each(|&r| error::finite("rho_g", r).map(|_| ()))?;
        Ok(Self {
            t_c,
            gains,
            limit,
            rho_g_hat,
        })
    }

    /// One tick: advances `state`'s reference by `qd_ref` and returns the (limited) torque and
    /// which joints saturated. On an error nothing is advanced; the caller applies zero torque.
    pub fn track(
        &self,
        state: &mut TrackerState,
        arm: &RrpArm,
        q: &Vector3<f32>,
        qd: &Vector3<f32>,
        qd_ref: &Vector3<f32>,
    ) -> Result<(Vector3<f32>, [bool; 3]), ModelError> {
        self.track_at(state, &arm.terms(q)?, qd, qd_ref)
    }

    /// [`TrackerConfig::track`] at the terms of the measured q (M, c and Y_g from one
    /// evaluation of the sines and cosines, shared with the caller's other terms).
    #[inline]
    pub fn track_at(
        &self,
        state: &mut TrackerState,
        t: &RrpTerms<'_>,
        qd: &Vector3<f32>,
        qd_ref: &Vector3<f32>,
    ) -> Result<(Vector3<f32>, [bool; 3]), ModelError> {
        crate::model::check("qd_ref", qd_ref)?;
        let tau = self.torque(state, t, qd, qd_ref)?;
        Ok(self.limit.clamp(&tau))
    }

    /// One tick of [`TrackerConfig::track_at`] before the limits, with one finiteness test for
    /// the lot: on a non-finite torque nothing is advanced and the error names the first of q,
    /// qdot, qdot_ref, the angle range, tau.
    #[inline(always)]
    fn torque(
        &self,
        state: &mut TrackerState,
        t: &RrpTerms<'_>,
        qd: &Vector3<f32>,
        qd_ref: &Vector3<f32>,
    ) -> Result<Vector3<f32>, ModelError> {
        let g_hat = self.g_hat(t);
        let (tau, next) = self.torque_unchecked(state, t, qd, qd_ref, &g_hat);
        if !crate::model::all_finite(tau.as_slice()) {
            return Err(refused_track(t, qd, qd_ref, &tau));
        }
        *state = next;
        Ok(tau)
    }

    /// Y_g(q) rho_g_hat (4), the loop's gravity term.
    #[inline(always)]
    pub(crate) fn g_hat(&self, t: &RrpTerms<'_>) -> Vector3<f32> {
        t.y_g_rho(&self.rho_g_hat)
    }

    /// [`TrackerConfig::torque`] without the test, with the loop's gravity term `g_hat`
    /// ([`TrackerConfig::g_hat`]) given: the torque and the state after the tick, which the
    /// caller keeps only when the torque is finite. A non-finite q, qdot or qdot_ref makes the
    /// torque non-finite (through the position error: NaN times any gain is NaN, and M has a
    /// positive diagonal).
    #[inline(always)]
    pub(crate) fn torque_unchecked(
        &self,
        state: &TrackerState,
        t: &RrpTerms<'_>,
        qd: &Vector3<f32>,
        qd_ref: &Vector3<f32>,
        g_hat: &Vector3<f32>,
    ) -> (Vector3<f32>, TrackerState) {
        let q = t.q();
        // Fast2Sum per joint (|q_ref| >= |y| for every joint that moves): t + lo' = q_ref + y
        // exactly.
        let y = qd_ref * self.t_c + state.lo;
        let q_ref = state.q_ref + y;
        let lo = y - (q_ref - state.q_ref);
        let e = (q_ref - q) + lo;
        // no acceleration feedforward ([`JointTracker`])
        let v = self.gains.kp.component_mul(&e) + self.gains.kd.component_mul(&(qd_ref - qd));
        (t.m_v_c(&v, qd, g_hat), TrackerState { q_ref, lo })
    }
}

/// Why the joint loop's torque came out non-finite (off the nominal path).
#[cold]
#[inline(never)]
fn refused_track(
    t: &RrpTerms<'_>,
    qd: &Vector3<f32>,
    qd_ref: &Vector3<f32>,
    tau: &Vector3<f32>,
) -> ModelError {
    if let Err(e) = crate::model::check("q", t.q())
        .and(crate::model::check("qdot", qd))
        .and(crate::model::check("qd_ref", qd_ref))
    {
        return e;
    }
    t.diagnose("tau", tau.as_slice())
}

impl JointTracker {
    /// Validates the period T_c > 0 (s), the gains and rho_g_hat, and starts the reference at q0.
    pub fn new(
        t_c: f32,
        gains: PdGains<3>,
        limit: TorqueLimit<3>,
        rho_g_hat: Vector3<f32>,
        q0: &Vector3<f32>,
    ) -> Result<Self, ModelError> {
        Ok(Self {
            cfg: TrackerConfig::new(t_c, gains, limit, rho_g_hat)?,
            state: TrackerState::at(q0)?,
        })
    }

    /// The current joint reference q_ref.
    pub fn q_ref(&self) -> &Vector3<f32> {
        self.state.q_ref()
    }

    /// One tick ([`TrackerConfig::track`]).
    pub fn step(
        &mut self,
        arm: &RrpArm,
        q: &Vector3<f32>,
        qd: &Vector3<f32>,
        qd_ref: &Vector3<f32>,
    ) -> Result<(Vector3<f32>, [bool; 3]), ModelError> {
        self.cfg.track(&mut self.state, arm, q, qd, qd_ref)
    }
}

/// The self-motion controller on its arm: the command (5), held for [`COMMAND_DIVIDER`] steps,
/// and the joint loop that follows it, as one [`super::Controller`] (configuration: this;
/// state: [`SelfMotionState`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfMotionLoop {
    /// The RRP model.
    pub arm: RrpArm,
    /// The velocity command (5).
    pub command: SelfMotion,
    /// The joint loop's settings.
    pub tracker: TrackerConfig,
}

/// One input sample of [`SelfMotionLoop`]: measured (q, qdot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSample {
    /// Joint positions (rad, rad, m).
    pub q: Vector3<f32>,
    /// Joint velocities.
    pub qd: Vector3<f32>,
}

/// The state of [`SelfMotionLoop`]: the joint loop's and the command it follows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfMotionState {
    /// The joint loop's reference.
    pub tracker: TrackerState,
    /// The command (5) in force.
    pub command: HeldCommand,
}

impl super::Controller for SelfMotionLoop {
    type State = SelfMotionState;
    type Input = JointSample;
    type Output = Result<(Vector3<f32>, [bool; 3]), ModelError>;

    /// The command (5) at q (on the steps that sample it), then one tick of the joint loop
    /// towards it.
    fn step(&self, state: &mut SelfMotionState, i: &JointSample) -> Self::Output {
        let (qd_ref, held) = state
            .command
            .next(|| Ok(self.command.command(&self.arm, &i.q)?.qdot))?;
        let out = self
            .tracker
            .track(&mut state.tracker, &self.arm, &i.q, &i.qd, &qd_ref)?;
        state.command = held;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::{positive_finite, HeldCommand, COMMAND_DIVIDER};
    use nalgebra::Vector3;

    /// The command is sampled on the first step and every `COMMAND_DIVIDER`-th after it, held
    /// (the last sample's value) in between; a refused sample leaves the held state as it was.
    #[test]
    fn the_command_is_sampled_every_divider_steps_and_held_between() {
        let mut held = HeldCommand::NONE;
        let mut samples = 0_u32;
        let divider = u32::from(COMMAND_DIVIDER);
        for step in 0..(3 * divider + 1) {
            let (qd, next) = held
                .next(|| {
                    samples += 1;
                    Ok::<_, ()>(Vector3::repeat(f32::from(u8::try_from(step).unwrap())))
                })
                .unwrap();
            // the value sampled at the last multiple of the divider
            let want = f32::from(u8::try_from(step - step % divider).unwrap());
            assert_eq!(qd, Vector3::repeat(want), "step {step}");
            assert_eq!(samples, step / divider + 1, "step {step}");
            held = next;
        }
        assert!(!held.samples());
        let before = held;
        while !held.samples() {
            held = held.next(|| Err(())).unwrap().1;
        }
        assert!(held.next(|| Err::<Vector3<f32>, ()>(())).is_err());
        assert_eq!(held.command(), before.command());
    }

    /// The bit test against the two float comparisons, on the special values and on a sweep of
    /// bit patterns across every exponent and both signs.
    #[test]
    fn positive_finite_is_the_float_comparison() {
        let specials = [
            0.0,
            -0.0,
            f32::MIN_POSITIVE,
            f32::from_bits(1),
            -f32::from_bits(1),
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            1.0,
            -1.0,
        ];
        let sweep = (0..=u32::MAX / 65_521).map(|k| f32::from_bits(k.wrapping_mul(65_521)));
        for x in specials.into_iter().chain(sweep) {
            assert_eq!(
                positive_finite(x),
                x > 0.0 && x < f32::INFINITY,
                "{x:e} ({:#010x})",
                x.to_bits()
            );
        }
    }
}
