//! Hybrid force/velocity controller of the RP arm on the guide x + y = L (seed Ex. 3), in
//! discrete time with period T_c.
//!
//! Two laws ([`Law`]):
//! - [`Law::Feedforward`]: tau = M Gdot(q, qdot) u_d + c(q, qdot) - A^T(q) lambda_d. With
//!   lambda_d = 0 this is the nominal torque tau_d of seed eq. (19); at rest with u_d = 0 it is
//!   the static torque tau_0 = -A^T lambda_0 of seed eq. (23) (lambda_0 = lambda_d).
//! - [`Law::Feedback`]: seed eq. (24),
//!   tau = M G k_u e_u + M Gdot u + c - A^T (lambda_d + k_lambda z),
//!   e_u = u_d - u, e_lambda = lambda_d - lambda, z the integral of e_lambda with
//!   z(0) = -e_lambda(0) / k_lambda (so the first torque applies the lambda already present:
//!   no jump).
//!
//! The algebraic loop of (18)/(24) (lambda(t) needs tau(t) and vice versa) is broken by a
//! one-step delay, selectable at run time ([`LambdaSource`]):
//! - [`LambdaSource::Model`]: lambda_{k-1} = E^T (M qdd + c - tau_{k-1}) (seed (12) premultiplied
//!   by E^T), with the torque tau_{k-1} actually applied (after saturation) and the acceleration
//!   estimated by the backward difference qdd = (qdot_k - qdot_{k-1}) / T_c. The bracket is
//!   averaged between the two ends of the interval (trapezoid), so the estimate is the interval's
//!   mean lambda to O(T_c^2) (one end alone would be biased by O(T_c));
//! - [`LambdaSource::Sensor`]: lambda measured by a force/torque sensor at t_{k-1}
//!   ([`ForceSample`]).
//!
//! With the exact model, lambda during the interval k is lambda_d + k_lambda z_k, and the delay
//! gives e_lambda,{k+1} = (1 - k_lambda T_c) e_lambda,k: the loop is stable only for
//! 0 < k_lambda T_c < 2 (and likewise the u loop, e_u,{k+1} = (1 - k_u T_c) e_u,k, under a
//! zero-order-hold torque). [`HybridConfig::validate`] refuses gains outside that range.
//!
//! Torque limits: each joint is clamped to +-tau_max, which may not exceed the wire's
//! `TorqueCommand` range ([`wire_tau_max`]: one torque limit, what the law saturates to is what
//! the node sends). Anti-windup by conditional integration: z is not integrated on a step where
//! the new command would exceed a joint's limit and move further past it than the command with
//! the old z (the clamped command is sent: the torque is at the limit whenever the law is
//! limited).
//!
//! Faults ([`Fault`]) are latched: a non-finite, stale or out-of-range (|q1| > ANGLE_MAX) input,
//! a state off the guide (|h(q)| > `h_max`, seed (20)), a state where (A; D) is singular, or a
//! non-finite result gives zero torque until [`HybridController::reset`].
//!
//! One model path: every term of (19), (23), (24) and of the model-based lambda comes from one
//! [`RpTerms`] of [`crate::model::rp`] (one `sigma_delta` per step, the model's
//! cancellation-free forms); the controller keeps no formula of its own. The reduced model reads
//! the velocity through u = D qdot: c and Gdot are evaluated at qdot = G u.
use nalgebra::Vector2;

use crate::error::{finite, positive, ModelError};
use crate::math::clamp_abs;
use crate::model::rp::{RpArm, RpTerms, Q2_MIN};

crate::described_enum! {
    /// Which torque law the controller applies.
    pub enum Law (default Feedback) {
        /// Feedforward only: nominal torque (19) minus A^T lambda_d, which is the static torque
        /// (23) at rest. No integral state.
        Feedforward = 0 => "feedforward",
        /// Feedback law (24) with gains k_u, k_lambda and the integral state z.
        Feedback = 1 => "feedback",
    }
}

crate::described_enum! {
    /// Where lambda_{k-1}, the feedback value of (24), comes from (the one-step delay that
    /// breaks the algebraic loop of (18)/(24), seed Ex. 3 part c).
    pub enum LambdaSource (default Model) {
        /// From the model, (12) premultiplied by E^T, with tau_{k-1} and a backward-difference
        /// acceleration. No sensor needed; biased when the model is wrong.
        Model = 0 => "model",
        /// From the force/torque sensor sample taken at t_{k-1}.
        Sensor = 1 => "sensor",
    }
}

crate::described! {
    /// Tuning and limits of [`HybridController`] (SI units; rows of the configuration
    /// description, [`crate::config`]). Defaults: 1 kHz, k_u = 10 1/s, k_lambda = 20 1/s,
    /// limits 50 N m and 200 N, feedback law with the model-based lambda, force samples valid
    /// for 3 periods.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct HybridConfig {
        /// Control period T_c (s); the watchdog counts in these periods.
        t_c: f32 = 1.0e-3, real("T_c", 0x0010, "s", 0.0 < x <= 1.0),
        /// Velocity gain k_u of (24), with 0 < k_u T_c < 2.
        k_u: f32 = 10.0, real("k_u", 0x0011, "1/s", 0.0 < x <= 1.0e6),
        /// Force gain k_lambda of (24), with 0 < k_lambda T_c < 2.
        k_lambda: f32 = 20.0, real("k_lambda", 0x0012, "1/s", 0.0 < x <= 1.0e6),
        /// Torque limit of joint 1.
        tau_max_1: f32 = 50.0, real("tau_max_1", 0x0015, "N m", 0.0 < x <= 1.0e6),
        /// Force limit of joint 2.
        tau_max_2: f32 = 200.0, real("tau_max_2", 0x0016, "N", 0.0 < x <= 1.0e6),
        /// Torque law: feedforward (19)/(23) or feedback (24).
        law: Law = Law::Feedback, choice("law", 0x0014),
        /// Source of lambda_{k-1} in (24): the model (18) with a one-step delay, or the sensor.
        lambda_source: LambdaSource = LambdaSource::Model, choice("lambda_source", 0x0013),
        /// Largest age of the force sample before the StaleForce fault (sensor source only).
        max_force_age: u32 = 3, integer("max_force_age", 0x0017, "periods", 1 <= x <= 10000),
        /// Largest constraint residual |h(q)| = |q2 (sin q1 + cos q1) - L| (seed (20)) before
        /// the OffGuide fault; at most L / 2 (so it also keeps |q2| away from 0).
        h_max: f32 = 0.05, real("h_max", 0x0018, "m", 0.0 < x <= 1.0e6),
        /// Slew limit of the set-point u_d: its change per step is at most this times T_c (the
        /// first step after Run takes the set-point as it is).
        u_d_rate_max: f32 = 10.0, real("u_d_rate_max", 0x0019, "m/s^2", 0.0 < x <= 1.0e9),
        /// Slew limit of the set-point lambda_d.
        lambda_d_rate_max: f32 = 1.0e4,
            real("lambda_d_rate_max", 0x001A, "N/s", 0.0 < x <= 1.0e9),
    }
}

/// The largest |torque| the wire's `TorqueCommand` carries for joint `i` (N m or N): the
/// actuator limit a configuration may not exceed (one torque limit: what the controller
/// saturates to is what the node sends).
pub fn wire_tau_max(i: usize) -> f32 {
    crate::protocol::table::TORQUE_COMMAND
        .signals
        .get(i)
        .map_or(0.0, |s| {
            let (lo, hi) = s.encoding.range();
            hi.min(-lo)
        })
}

/// The smallest gain accepted (1/s): a time constant of 11.6 days; smaller ones only
/// overflow z(0) = -e_lambda(0) / k_lambda.
const GAIN_MIN: f32 = 1.0e-6;

/// Accepts a gain k >= [`GAIN_MIN`] with k T_c < 2 (the discrete-time stability bound of the one-step-delay
/// loop, e_{k+1} = (1 - k T_c) e_k).
fn stable_gain(name: &'static str, k: f32, t_c: f32) -> Result<f32, ModelError> {
    positive(name, k)?;
    if k < GAIN_MIN {
        // z(0) = -e_lambda(0) / k_lambda overflows for a denormal gain (found by node_fuzz)
        return Err(ModelError::InvalidParameter {
            name,
            value: k,
            expected: "a gain of at least 1e-6 1/s",
        });
    }
    if k * t_c < 2.0 {
        Ok(k)
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value: k,
            expected: "k * T_c < 2 (the one-step-delay loop diverges beyond)",
        })
    }
}

impl HybridConfig {
    /// The set-point (u_d, lambda_d) one step after `current` towards `target`, each moved by
    /// at most its slew limit times `periods` T_c; `true` when it reached `target`. A
    /// non-finite target is taken at once (the law then refuses it).
    pub fn slew(
        &self,
        current: (f32, f32),
        target: (f32, f32),
        periods: u32,
    ) -> ((f32, f32), bool) {
        if !(target.0.is_finite() && target.1.is_finite()) {
            return (target, true);
        }
        #[allow(clippy::cast_precision_loss)] // sample gaps are small integers
        let dt = self.t_c * periods.max(1) as f32;
        let next = (
            current.0 + clamp_abs(target.0 - current.0, self.u_d_rate_max * dt),
            current.1 + clamp_abs(target.1 - current.1, self.lambda_d_rate_max * dt),
        );
        (next, next == target)
    }

    /// Checks every field: T_c in (0, 1] s, gains > 0 with k T_c < 2, limits finite > 0,
    /// `max_force_age` >= 1. The error names the field and the value seen.
    pub fn validate(&self) -> Result<(), ModelError> {
        positive("T_c", self.t_c)?;
        if self.t_c > 1.0 {
            return Err(ModelError::InvalidParameter {
                name: "T_c",
                value: self.t_c,
                expected: "a period in (0, 1] s",
            });
        }
        stable_gain("k_u", self.k_u, self.t_c)?;
        stable_gain("k_lambda", self.k_lambda, self.t_c)?;
        for (name, t, i) in [
            ("tau_max_1", self.tau_max_1, 0),
            ("tau_max_2", self.tau_max_2, 1),
        ] {
            positive(name, t)?;
            if t > wire_tau_max(i) {
                return Err(ModelError::InvalidParameter {
                    name,
                    value: t,
                    expected: "at most the wire's TorqueCommand range (the actuator limit)",
                });
            }
        }
        positive("h_max", self.h_max)?;
        positive("u_d_rate_max", self.u_d_rate_max)?;
        positive("lambda_d_rate_max", self.lambda_d_rate_max)?;
        if self.max_force_age == 0 {
            return Err(ModelError::InvalidParameter {
                name: "max_force_age",
                value: 0.0,
                expected: "at least 1 control period",
            });
        }
        Ok(())
    }
}

/// One force/torque sensor sample: the normal force lambda (N, sign of seed (12)) and the
/// sensor's sample counter (must advance when a new sample arrives).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceSample {
    /// Measured multiplier lambda (N).
    pub lambda: f32,
    /// Sequence number of the sample (wrapping).
    pub seq: u32,
}

/// Input of one control step, sampled at t_k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridInput {
    /// Joint positions q = (q1 rad, q2 m).
    pub q: Vector2<f32>,
    /// Joint velocities qdot = (rad/s, m/s).
    pub qd: Vector2<f32>,
    /// Sequence number of the joint sample (wrapping); must advance every step.
    pub joint_seq: u32,
    /// Desired tangent velocity u_d (m/s).
    pub u_d: f32,
    /// Desired normal force lambda_d (N).
    pub lambda_d: f32,
    /// Latest force/torque sensor sample, if any (needed with [`LambdaSource::Sensor`]).
    pub force: Option<ForceSample>,
}

/// A latched fault: the controller outputs zero torque until [`HybridController::reset`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Fault {
    /// q, qdot, u_d, lambda_d or (with [`LambdaSource::Sensor`]) the force sample is NaN or
    /// infinite. With the model source the force sample is not an input and is ignored.
    NonFiniteInput = 1,
    /// The joint sample's sequence number did not advance.
    StaleJoints = 2,
    /// No new force sample for more than `max_force_age` periods (or none at all).
    StaleForce = 3,
    /// |q2| < [`Q2_MIN`]: (A; D) is singular, the reduced model is undefined.
    Singular = 4,
    /// A finite input overflowed into a non-finite torque.
    NonFiniteOutput = 5,
    /// |q1| > [`crate::math::ANGLE_MAX`]: its sine and cosine are not exact in f32 (the model's
    /// `AngleOutOfRange`).
    AngleOutOfRange = 6,
    /// |h(q)| > `h_max`: the arm is off the guide (seed (20)), a sensor or the state is wrong.
    OffGuide = 7,
}

impl Fault {
    /// Numeric fault code (stable; for telemetry and the CAN protocol).
    pub fn code(self) -> u8 {
        self as u8
    }
}

impl core::fmt::Display for Fault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = match self {
            Self::NonFiniteInput => "non-finite input",
            Self::StaleJoints => "joint sample sequence did not advance",
            Self::StaleForce => "force sample too old",
            Self::Singular => "(A; D) singular (|q2| too small)",
            Self::NonFiniteOutput => "non-finite torque",
            Self::AngleOutOfRange => "|q1| beyond the exact range of sin/cos",
            Self::OffGuide => "constraint residual |h(q)| beyond h_max (off the guide)",
        };
        write!(f, "hybrid controller fault {}: {s}", self.code())
    }
}

/// Output of one control step.
///
/// `repr(C)`: the four flag bytes sit together at the end, so the nominal step writes them with
/// one store.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct HybridOutput {
    /// Joint torque/force to apply (N m, N): saturated, finite; zero under a fault.
    pub tau: Vector2<f32>,
    /// Reduced velocity u = D qdot (m/s) at t_k, (14).
    pub u: f32,
    /// Tangent velocity error e_u = u_d - u (m/s) at t_k.
    pub e_u: f32,
    /// Force error e_lambda = lambda_d - lambda_{k-1} (N) used this step.
    pub e_lambda: f32,
    /// lambda_{k-1} used this step (N): model estimate or sensor sample.
    pub lambda_fb: f32,
    /// Integral state z of (24) after this step (N s).
    pub z: f32,
    /// Per joint: the command was clamped to its limit.
    pub saturated: [bool; 2],
    /// The integral was frozen this step by the anti-windup.
    pub windup_hold: bool,
    /// The latched fault, if any.
    pub fault: Option<Fault>,
}

/// [`HybridState::phase`]: a previous step exists and no fault is latched (the nominal step).
const RUNNING: u8 = 0;
/// [`HybridState::phase`]: the next step is a first step (no previous sample or torque).
const FIRST: u8 = 1;
/// [`HybridState::phase`]: a fault is latched ([`HybridState::fault`]).
const FAULTED: u8 = 2;

impl HybridOutput {
    /// All zero, no fault (the initial value of [`HybridState::cold_out`]).
    const NONE: Self = Self {
        tau: Vector2::new(0.0, 0.0),
        u: 0.0,
        e_u: 0.0,
        e_lambda: 0.0,
        lambda_fb: 0.0,
        z: 0.0,
        saturated: [false; 2],
        windup_hold: false,
        fault: None,
    };

    #[inline(always)]
    fn zero(fault: Fault) -> Self {
        Self {
            fault: Some(fault),
            ..Self::NONE
        }
    }
}

/// The gains one step reads, copied out of [`HybridConfig`] once (with 1 / (4 T_c)
/// precomputed) so that the step loads them from one place.
#[derive(Debug, Clone, Copy)]
struct Consts {
    /// k_u (1/s).
    k_u: f32,
    /// k_lambda (1/s).
    k_lambda: f32,
    /// T_c (s).
    t_c: f32,
    /// 1 / (4 T_c) (1/s): the backward difference, the trapezoid's 1/2 and the 1/2 of E (the
    /// lambda form uses 2 E) in one factor.
    quarter_inv_t_c: f32,
    /// Per-joint limits (N m, N).
    tau_max: Vector2<f32>,
    /// L (m) and the residual bound h_max (m).
    l: f32,
    h_max: f32,
}

impl Consts {
    fn new(cfg: &HybridConfig, l: f32) -> Self {
        Self {
            k_u: cfg.k_u,
            k_lambda: cfg.k_lambda,
            t_c: cfg.t_c,
            quarter_inv_t_c: 0.25 / cfg.t_c,
            tau_max: Vector2::new(cfg.tau_max_1, cfg.tau_max_2),
            l,
            h_max: cfg.h_max,
        }
    }
}

/// 2 lambda = 2 E^T (M qdd + c - tau) = kk . qdd + kk0: seed (12) premultiplied by 2 E^T
/// ([`RpTerms::lambda_from_accel`]) as a linear function of the acceleration: kk = 2 M E (M is
/// diagonal) and kk0 = 2 E^T c - 2 E^T tau ([`kk0`], with `ec` = 2 E^T c, `e` = 2 E).
#[inline(always)]
fn kk(t: &RpTerms, e: &Vector2<f32>) -> Vector2<f32> {
    t.m_diag().component_mul(e)
}

/// kk0 = 2 E^T c - 2 E^T tau, with `ec` = 2 E^T c and `e` = 2 E.
#[inline(always)]
fn kk0(ec: f32, e: &Vector2<f32>, tau: &Vector2<f32>) -> f32 {
    ec - e.dot(tau)
}

/// [`HybridState::step_outside_limits`]'s flags: joint 1 clamped, joint 2 clamped, integral
/// held by the anti-windup.
const SAT_1: u8 = 1;
const SAT_2: u8 = 2;
const HOLD: u8 = 4;

/// The lambda form of one step, handed to the off-nominal end of the step (see
/// [`HybridState::commit`]).
#[derive(Debug, Clone, Copy)]
struct Lambda {
    kk: Vector2<f32>,
    e: Vector2<f32>,
    ec: f32,
}

/// What the previous step left for this one (meaningful in [`RUNNING`]).
#[derive(Debug, Clone, Copy)]
struct Previous {
    joint_seq: u32,
    qd: Vector2<f32>,
    /// Torque applied over the last period (after saturation).
    tau: Vector2<f32>,
    /// lambda at the previous state under that torque as kk . qdd + kk0 ([`kk`]).
    kk: Vector2<f32>,
    kk0: f32,
}

impl Previous {
    const NONE: Self = Self {
        joint_seq: 0,
        qd: Vector2::new(0.0, 0.0),
        tau: Vector2::new(0.0, 0.0),
        kk: Vector2::new(0.0, 0.0),
        kk0: 0.0,
    };
}

/// The hybrid controller's validated configuration (the immutable half of the split, see
/// [`super::Controller`]): the model, the settings, and the gains copied for the step.
#[derive(Debug, Clone, Copy)]
pub struct Hybrid {
    arm: RpArm,
    cfg: HybridConfig,
    k: Consts,
}

impl Hybrid {
    /// Validates `cfg` (see [`HybridConfig::validate`]) for the model `arm`; `h_max` must be
    /// at most L / 2 (then |h| <= h_max keeps |q2| >= L / (2 sqrt 2), far from [`Q2_MIN`]).
    pub fn new(arm: RpArm, cfg: HybridConfig) -> Result<Self, ModelError> {
        cfg.validate()?;
        let l = arm.params().l;
        if cfg.h_max > 0.5 * l {
            return Err(ModelError::InvalidParameter {
                name: "h_max",
                value: cfg.h_max,
                expected: "at most L / 2",
            });
        }
        Ok(Self {
            k: Consts::new(&cfg, l),
            arm,
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &HybridConfig {
        &self.cfg
    }

    /// The model used by the laws.
    pub fn arm(&self) -> &RpArm {
        &self.arm
    }

    /// 1 / (4 n T_c) for a gap of `n` > 1 sample periods (lost samples); see
    /// `Consts::quarter_inv_t_c`.
    #[cold]
    #[inline(never)]
    fn quarter_inv_gap(&self, n: u32) -> f32 {
        #[allow(clippy::cast_precision_loss)] // sample gaps are small integers
        let dt = self.k.t_c * n as f32;
        0.25 / dt
    }

    /// A command `new` (integral z_new) outside a limit: conditional-integration anti-windup
    /// (keep z_old when `new` lies further past a limit than `old`, the command with z_old),
    /// then each joint of `new` clamped to its limit (the torque sent is at the limit whenever
    /// the law is limited: what the node's saturation time counts). Returns the torque, z,
    /// which joints were clamped and whether z was held.
    #[cold]
    #[inline(never)]
    fn saturate(
        &self,
        old: Vector2<f32>,
        new: Vector2<f32>,
        z_old: f32,
        z_new: f32,
    ) -> (Vector2<f32>, f32, [bool; 2], bool) {
        let max = self.k.tau_max;
        let past = |n: f32, o: f32, max: f32| n.abs() > max && n.abs() > o.abs();
        let hold = past(new.x, old.x, max.x) || past(new.y, old.y, max.y);
        let z = if hold { z_old } else { z_new };
        let t = Vector2::new(clamp_abs(new.x, max.x), clamp_abs(new.y, max.y));
        (t, z, [t.x != new.x, t.y != new.y], hold)
    }
}

impl super::Controller for Hybrid {
    type State = HybridState;
    type Input = HybridInput;
    type Output = HybridOutput;

    /// One step of (19) - A^T lambda_d or (24) ([`HybridState::step`]).
    #[inline(always)]
    fn step(&self, state: &mut HybridState, input: &HybridInput) -> HybridOutput {
        state.step(self, input)
    }
}

/// The hybrid controller's state (the mutable half): the integral z, the previous sample and
/// torque, the force-sample tracking and the latched fault.
#[derive(Debug, Clone)]
pub struct HybridState {
    /// [`RUNNING`], [`FIRST`] or [`FAULTED`]: the nominal step tests this one byte; a first
    /// step and a latched fault take [`HybridState::step_cold`].
    phase: u8,
    /// lambda(0^-) for the first step with the model source (default: lambda_d).
    lambda_init: Option<f32>,
    prev: Previous,
    z: f32,
    force_seq: Option<u32>,
    force_lambda: f32,
    force_age: u32,
    fault: Option<Fault>,
    /// The output of the last [`HybridState::step_cold`] (read once, right after it).
    cold_out: HybridOutput,
}

impl Default for HybridState {
    /// A first step next, no fault, z = 0.
    fn default() -> Self {
        Self {
            phase: FIRST,
            lambda_init: None,
            prev: Previous::NONE,
            z: 0.0,
            force_seq: None,
            force_lambda: 0.0,
            force_age: 0,
            fault: None,
            cold_out: HybridOutput::NONE,
        }
    }
}

/// The hybrid force/velocity controller (seed (19), (23), (24)); see the module docs: a
/// [`Hybrid`] configuration and its [`HybridState`] together.
#[derive(Debug, Clone)]
pub struct HybridController {
    law: Hybrid,
    state: HybridState,
}

impl HybridController {
    /// A controller for `arm` with a validated `cfg` (see [`HybridConfig::validate`]).
    pub fn new(arm: RpArm, cfg: HybridConfig) -> Result<Self, ModelError> {
        Ok(Self {
            law: Hybrid::new(arm, cfg)?,
            state: HybridState::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &HybridConfig {
        self.law.config()
    }

    /// The model used by the laws.
    pub fn arm(&self) -> &RpArm {
        self.law.arm()
    }

    /// Selects the lambda source at run time (takes effect at the next step; a switch to the
    /// sensor needs a fresh sample).
    pub fn set_lambda_source(&mut self, source: LambdaSource) {
        if source != self.law.cfg.lambda_source {
            self.law.cfg.lambda_source = source;
            self.state.force_seq = None;
            self.state.force_age = 0;
        }
    }

    /// Sets lambda(0^-) (N), the multiplier before the first step, used by the model source at
    /// the first step (no previous torque exists yet), so that z(0) = -e_lambda(0)/k_lambda makes
    /// the first torque continue it. Default: lambda_d (z(0) = 0). Non-finite values are refused.
    pub fn set_initial_lambda(&mut self, lambda0: f32) -> Result<(), ModelError> {
        self.state.lambda_init = Some(finite("lambda0", lambda0)?);
        Ok(())
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<Fault> {
        self.state.fault
    }

    /// The integral state z (N s).
    pub fn z(&self) -> f32 {
        self.state.z
    }

    /// Clears the fault and the history: the next step is a first step again (lambda(0^-) is
    /// kept).
    pub fn reset(&mut self) {
        self.state = HybridState {
            lambda_init: self.state.lambda_init,
            ..HybridState::default()
        };
    }

    /// One control step at t_k: returns the saturated torque to hold over [t_k, t_k + T_c)
    /// ([`HybridState::step`]).
    pub fn step(&mut self, input: &HybridInput) -> HybridOutput {
        self.state.step_returning(&self.law, input)
    }

    /// [`HybridController::step`], always inlined into the caller: the node's robot
    /// ([`crate::node::RpRobot`]) calls it so that the step's input never goes through memory
    /// and the board image has one copy of the law inside the node tick.
    #[inline(always)]
    pub fn step_inlined(&mut self, input: &HybridInput) -> HybridOutput {
        self.state.step_on(&self.law, *input)
    }
}

impl HybridState {
    /// Latches `fault` and returns it; the step returns [`HybridOutput::zero`] of it, built
    /// in place (an output returned from a call would keep the step's output in memory).
    #[cold]
    #[inline(never)]
    fn trip(&mut self, fault: Fault) -> Fault {
        self.fault = Some(fault);
        self.phase = FAULTED;
        fault
    }

    /// Tracks the force samples; returns the latest lambda, or the stale or non-finite fault.
    #[inline(never)]
    fn force_feedback(&mut self, c: &Hybrid, force: Option<ForceSample>) -> Result<f32, Fault> {
        match force {
            Some(f) if !f.lambda.is_finite() => return Err(Fault::NonFiniteInput),
            Some(f) if self.force_seq != Some(f.seq) => {
                self.force_seq = Some(f.seq);
                self.force_lambda = f.lambda;
                self.force_age = 0;
            }
            _ => self.force_age = self.force_age.saturating_add(1),
        }
        if self.force_seq.is_none() || self.force_age > c.cfg.max_force_age {
            Err(Fault::StaleForce)
        } else {
            Ok(self.force_lambda)
        }
    }

    /// The state broke the residual bound: a non-finite input (an infinite q2), singular
    /// (|q2| < [`Q2_MIN`]) or off the guide; the fault latched.
    #[cold]
    #[inline(never)]
    fn off_guide(&mut self, input: HybridInput) -> Fault {
        if !Self::finite_input(&input) {
            self.trip(Fault::NonFiniteInput)
        } else if input.q.y.abs() < Q2_MIN {
            self.trip(Fault::Singular)
        } else {
            self.trip(Fault::OffGuide)
        }
    }

    /// Whether q, qdot, u_d and lambda_d are all finite.
    #[cold]
    #[inline(never)]
    fn finite_input(input: &HybridInput) -> bool {
        crate::model::all_finite(&[
            input.q.x,
            input.q.y,
            input.qd.x,
            input.qd.y,
            input.u_d,
            input.lambda_d,
        ])
    }

    /// One control step at t_k: returns the saturated torque to hold over [t_k, t_k + T_c).
    ///
    /// Implements (19) - A^T lambda_d ([`Law::Feedforward`]; (23) at rest) or (24)
    /// ([`Law::Feedback`]), with lambda_{k-1} from the model ((12) premultiplied by E^T,
    /// trapezoid over the last interval) or the sensor (see the module docs).
    #[inline(always)]
    pub fn step(&mut self, c: &Hybrid, input: &HybridInput) -> HybridOutput {
        self.step_on(c, *input)
    }

    /// [`HybridState::step`] on the input by value: the node's robot builds it in registers
    /// ([`HybridController::step_inlined`]), and no reference keeps it in memory. The nominal
    /// step (a previous step, no fault: one byte tested) is inlined; a first step or a latched
    /// fault goes out of line ([`HybridState::step_cold`]), so the nominal one carries no test
    /// of its own for either.
    #[inline(always)]
    fn step_on(&mut self, c: &Hybrid, input: HybridInput) -> HybridOutput {
        if self.phase != RUNNING {
            self.step_cold(c, input);
            return self.cold_out;
        }
        self.step_body::<false>(c, input)
    }

    /// A step in [`FIRST`] or [`FAULTED`]: the zero output of the latched fault, or the first
    /// step; the output in `cold_out` (a returned one would share the nominal step's return
    /// slot and keep its output in memory).
    #[cold]
    #[inline(never)]
    fn step_cold(&mut self, c: &Hybrid, input: HybridInput) {
        self.cold_out = self.step_first_or_faulted(c, &input);
    }

    /// [`HybridState::step_on`] for a caller that returns the output at once (the non-inlined
    /// [`HybridController::step`]): the out-of-line step is a tail call that writes the
    /// caller's return slot.
    #[inline(always)]
    fn step_returning(&mut self, c: &Hybrid, input: &HybridInput) -> HybridOutput {
        if self.phase != RUNNING {
            return self.step_first_or_faulted(c, input);
        }
        self.step_body::<false>(c, *input)
    }

    /// The step in [`FIRST`] or [`FAULTED`] (see [`HybridState::step_cold`]).
    #[cold]
    #[inline(never)]
    fn step_first_or_faulted(&mut self, c: &Hybrid, input: &HybridInput) -> HybridOutput {
        match self.fault {
            Some(f) => HybridOutput::zero(f),
            None => self.step_body::<true>(c, *input),
        }
    }

    /// The step without a latched fault; `FIRST_STEP`: no previous sample or torque (lambda(0^-)
    /// and z(0) below), and the phase becomes [`RUNNING`] unless the step faults.
    #[inline(always)]
    fn step_body<const FIRST_STEP: bool>(
        &mut self,
        c: &Hybrid,
        input: HybridInput,
    ) -> HybridOutput {
        let (q, qd) = (input.q, input.qd);
        let first = FIRST_STEP;
        let gap = input.joint_seq.wrapping_sub(self.prev.joint_seq);
        if !first && gap == 0 {
            return HybridOutput::zero(self.trip(Fault::StaleJoints));
        }

        let k = &c.k;
        let t = RpTerms::new_unchecked(&c.arm, &q, &qd);
        // |h(q)| <= h_max <= L / 2 also keeps q2 away from the singularity (a NaN passes here
        // and is refused off the nominal path)
        if t.h(k.l).abs() > k.h_max {
            return HybridOutput::zero(self.off_guide(input));
        }
        let (u_d, lambda_d) = (input.u_d, input.lambda_d);
        let e = t.e2();
        let kk = kk(&t, &e);
        let ec = t.e2_t_c();
        // lambda_{k-1}: the one-step delay that breaks the algebraic loop.
        let lambda_fb = match c.cfg.lambda_source {
            LambdaSource::Sensor => match self.force_feedback(c, input.force) {
                Ok(l) => l,
                Err(f) => return HybridOutput::zero(self.trip(f)),
            },
            LambdaSource::Model if first => self.lambda_init.unwrap_or(lambda_d),
            LambdaSource::Model => {
                // mean of lambda at both ends of the interval under the same torque p.tau, with
                // qdd = (qdot_k - qdot_{k-1}) / T_c: (kk_p + kk) . qdd / 4 + (kk0_p + kk0) / 4
                let p = &self.prev;
                let f = if gap == 1 {
                    k.quarter_inv_t_c
                } else {
                    c.quarter_inv_gap(gap)
                };
                let dqd = qd - p.qd;
                (p.kk + kk).dot(&dqd) * f + 0.25 * (p.kk0 + kk0(ec, &e, &p.tau))
            }
        };
        let u = t.u();
        let e_u = u_d - u;
        let e_lambda = lambda_d - lambda_fb;

        // tau = M G w + M Gdot v + c - A^T (lambda_d + k_lambda z): (24) with w = k_u e_u and
        // v = u; (19) - A^T lambda_d with w = 0, v = u_d and z = 0.
        // The torques come from the model's cancellation-free forms (RpTerms::tau_19, tau_24).
        let (tau_new, z_old, z_new) = match c.cfg.law {
            Law::Feedforward => (t.tau_19(u_d, lambda_d), 0.0, 0.0),
            Law::Feedback => {
                let (z_old, z_new) = if first {
                    // z(0) = -e_lambda(0) / k_lambda: the first torque applies lambda_fb.
                    let z0 = -e_lambda / k.k_lambda;
                    (z0, z0)
                } else {
                    (self.z, self.z + k.t_c * e_lambda)
                };
                let big_lambda = lambda_d + k.k_lambda * z_new;
                (t.tau_24(k.k_u * e_u, big_lambda), z_old, z_new)
            }
        };
        if tau_new.x.abs() <= k.tau_max.x && tau_new.y.abs() <= k.tau_max.y {
            // inside both limits: finite, nothing to clamp, nothing to hold
            self.commit(&input, tau_new, z_new, kk, e, ec);
            if FIRST_STEP {
                self.phase = RUNNING;
            }
            return HybridOutput {
                tau: tau_new,
                u,
                e_u,
                e_lambda,
                lambda_fb,
                z: z_new,
                saturated: [false; 2],
                windup_hold: false,
                fault: None,
            };
        }
        // Off the nominal path: the limited torque and z come back in the state (committed),
        // the flags as bits, so that no output goes through memory on the nominal one.
        let flags = self.step_outside_limits(
            c,
            input,
            tau_new,
            z_old,
            z_new,
            t.a_t(),
            Lambda { kk, e, ec },
        );
        match self.fault {
            Some(f) => HybridOutput::zero(f),
            None => {
                if FIRST_STEP {
                    self.phase = RUNNING;
                }
                HybridOutput {
                    tau: self.prev.tau,
                    u,
                    e_u,
                    e_lambda,
                    lambda_fb,
                    z: self.z,
                    saturated: [flags & SAT_1 != 0, flags & SAT_2 != 0],
                    windup_hold: flags & HOLD != 0,
                    fault: None,
                }
            }
        }
    }

    /// The end of a step whose command `tau` (integral `z_new`) lies outside a limit (or is
    /// not finite): the input check, the anti-windup and the clamp ([`Hybrid::saturate`]), the
    /// output check, then [`HybridState::commit`] (the torque and z sent are the state's
    /// `prev.tau` and `z` after it). Returns the flags [`SAT_1`], [`SAT_2`], [`HOLD`]; a fault
    /// is latched in the state (0 then). The input by value: the caller's copy is made on this
    /// cold path only (a reference would keep the input in memory on the nominal one).
    #[cold]
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn step_outside_limits(
        &mut self,
        c: &Hybrid,
        input: HybridInput,
        tau: Vector2<f32>,
        z_old: f32,
        z_new: f32,
        a: Vector2<f32>,
        l: Lambda,
    ) -> u8 {
        // A non-finite q, qdot, u_d or lambda_d always reaches the torque (through sin_cos, c,
        // u or A^T lambda_d), so it is classified here, off the nominal path.
        if !Self::finite_input(&input) {
            self.trip(Fault::NonFiniteInput);
            return 0;
        }
        // An angle beyond ANGLE_MAX makes sin_cos_pi_4, and so the torque, NaN: also here.
        if crate::error::angle_in_range("q1", input.q.x).is_err() {
            self.trip(Fault::AngleOutOfRange);
            return 0;
        }
        // An overflow (inf) would be clamped to a finite limit below: refuse it here.
        if !crate::model::all_finite(&[tau.x, tau.y, z_new]) {
            self.trip(Fault::NonFiniteOutput);
            return 0;
        }
        // the command with the previous integral: tau_new + A^T k_lambda (z_new - z_old)
        let tau_old = tau + a * (c.k.k_lambda * (z_new - z_old));
        let (tau, z, saturated, hold) = c.saturate(tau_old, tau, z_old, z_new);
        if !crate::model::all_finite(&[tau.x, tau.y, z]) {
            self.trip(Fault::NonFiniteOutput);
            return 0;
        }
        self.commit(&input, tau, z, l.kk, l.e, l.ec);
        let [s1, s2] = saturated;
        // mutant: `|` -> `^` is equivalent (the three bits are disjoint), and so is
        // `u8::from(s1) * SAT_1` -> `/ SAT_1` (SAT_1 = 1)
        (u8::from(s1) * SAT_1) | (u8::from(s2) * SAT_2) | (u8::from(hold) * HOLD)
    }

    /// Keeps what the next step needs: z, and the sample, the torque `tau` sent and the lambda
    /// form kk . qdd + kk0 of this one (kk0 = E^T c - E^T tau, with `ec` = E^T c).
    #[inline(always)]
    fn commit(
        &mut self,
        input: &HybridInput,
        tau: Vector2<f32>,
        z: f32,
        kk: Vector2<f32>,
        e: Vector2<f32>,
        ec: f32,
    ) {
        self.z = z;
        self.prev.joint_seq = input.joint_seq;
        self.prev.qd = input.qd;
        self.prev.tau = tau;
        self.prev.kk = kk;
        self.prev.kk0 = kk0(ec, &e, &tau);
    }
}
