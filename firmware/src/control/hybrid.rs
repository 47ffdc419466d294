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
//! Torque limits: each joint is clamped to +-tau_max. Anti-windup by conditional integration:
//! z is not integrated on a step where the new command would exceed a joint's limit and move
//! further past it than the command with the old z.
//!
//! Faults ([`Fault`]) are latched: a non-finite or stale input, a state where (A; D) is
//! singular, or a non-finite result gives zero torque until [`HybridController::reset`].
//!
//! Cost: one [`sin_cos`] per step; every term of (19), (23), (24) and of the model-based lambda is
//! built from it once (see `Frame`).
use nalgebra::Vector2;

use crate::error::{finite, positive, ModelError};
use crate::math::{clamp_abs, sin_cos};
use crate::model::rp::{RpArm, RpParams, Q2_MIN};

/// Which torque law the controller applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Law {
    /// Feedforward only: nominal torque (19) minus A^T lambda_d, which is the static torque (23)
    /// at rest. No integral state.
    Feedforward,
    /// Feedback law (24) with gains k_u, k_lambda and the integral state z.
    #[default]
    Feedback,
}

/// Where lambda_{k-1}, the feedback value of (24), comes from (the one-step delay that breaks
/// the algebraic loop of (18)/(24), seed Ex. 3 part c).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LambdaSource {
    /// From the model, (12) premultiplied by E^T, with tau_{k-1} and a backward-difference
    /// acceleration. No sensor needed; biased when the model is wrong.
    #[default]
    Model,
    /// From the force/torque sensor sample taken at t_{k-1}.
    Sensor,
}

/// Tuning and limits of [`HybridController`] (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridConfig {
    /// Control period T_c (s), in (0, 1].
    pub t_c: f32,
    /// Velocity gain k_u of (24) (1/s), with 0 < k_u T_c < 2.
    pub k_u: f32,
    /// Force gain k_lambda of (24) (1/s), with 0 < k_lambda T_c < 2.
    pub k_lambda: f32,
    /// Torque limit of joint 1 (N m), > 0.
    pub tau_max_1: f32,
    /// Force limit of joint 2 (N), > 0.
    pub tau_max_2: f32,
    /// Which torque law is applied.
    pub law: Law,
    /// Where lambda_{k-1} comes from.
    pub lambda_source: LambdaSource,
    /// Largest age (in control periods) of the force sample before [`Fault::StaleForce`]
    /// (Sensor source only), >= 1.
    pub max_force_age: u32,
}

impl Default for HybridConfig {
    /// T_c = 1 ms (1 kHz), k_u = 10 1/s, k_lambda = 20 1/s, limits 50 N m and 200 N, feedback law
    /// with the model-based lambda, force samples valid for 3 periods.
    fn default() -> Self {
        Self {
            t_c: 1.0e-3,
            k_u: 10.0,
            k_lambda: 20.0,
            tau_max_1: 50.0,
            tau_max_2: 200.0,
            law: Law::Feedback,
            lambda_source: LambdaSource::Model,
            max_force_age: 3,
        }
    }
}

/// Accepts a gain k > 0 with k T_c < 2 (the discrete-time stability bound of the one-step-delay
/// loop, e_{k+1} = (1 - k T_c) e_k).
fn stable_gain(name: &'static str, k: f32, t_c: f32) -> Result<f32, ModelError> {
    positive(name, k)?;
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
        positive("tau_max_1", self.tau_max_1)?;
        positive("tau_max_2", self.tau_max_2)?;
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
    /// q, qdot, u_d, lambda_d or the force sample is NaN or infinite.
    NonFiniteInput = 1,
    /// The joint sample's sequence number did not advance.
    StaleJoints = 2,
    /// No new force sample for more than `max_force_age` periods (or none at all).
    StaleForce = 3,
    /// |q2| < [`Q2_MIN`]: (A; D) is singular, the reduced model is undefined.
    Singular = 4,
    /// A finite input overflowed into a non-finite torque.
    NonFiniteOutput = 5,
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
        };
        write!(f, "hybrid controller fault {}: {s}", self.code())
    }
}

/// Output of one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridOutput {
    /// Joint torque/force to apply (N m, N): saturated, finite; zero under a fault.
    pub tau: Vector2<f32>,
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

impl HybridOutput {
    fn zero(fault: Fault) -> Self {
        Self {
            tau: Vector2::zeros(),
            e_u: 0.0,
            e_lambda: 0.0,
            lambda_fb: 0.0,
            z: 0.0,
            saturated: [false; 2],
            windup_hold: false,
            fault: Some(fault),
        }
    }
}

/// Every term the laws need at one state, from one [`sin_cos`] (seed Ex. 3 a), (13)-(16)).
///
/// Written out here because the model's per-quantity methods ([`RpArm::a`], [`RpArm::e`],
/// [`RpArm::g`], [`RpArm::gdot_u`], ...) each evaluate sin/cos again; the controller tests check
/// the laws built from it against those methods.
#[derive(Debug, Clone, Copy)]
struct Frame {
    /// A(q) = (q2 delta, sigma).
    a: Vector2<f32>,
    /// E(q) = (delta / (2 q2), sigma / 2).
    e: Vector2<f32>,
    /// G(q) = (-sigma / q2, delta).
    g: Vector2<f32>,
    /// M11 = I1 + I2 + m2 (q2 - d)^2 (M22 = m2).
    m11: f32,
    /// c(q, qdot).
    c: Vector2<f32>,
    /// u = D(q) qdot, (14).
    u: f32,
    /// Gdot(q, qdot) per unit u, (16): Gdot u = gdot * u.
    gdot: Vector2<f32>,
}

impl Frame {
    #[inline(always)]
    fn new(p: &RpParams, q: &Vector2<f32>, qd: &Vector2<f32>) -> Self {
        let (s, c) = sin_cos(q.x);
        let sigma = s + c;
        let delta = c - s;
        let q2 = q.y;
        let inv = 1.0 / q2;
        let r = q2 - p.d;
        let mr = p.m2 * r;
        Self {
            a: Vector2::new(q2 * delta, sigma),
            e: Vector2::new(0.5 * delta * inv, 0.5 * sigma),
            g: Vector2::new(-sigma * inv, delta),
            m11: p.i1 + p.i2 + mr * r,
            c: Vector2::new(2.0 * mr * qd.x * qd.y, -mr * qd.x * qd.x),
            u: 0.5 * (delta * qd.y - q2 * sigma * qd.x),
            gdot: Vector2::new((sigma * qd.y * inv - delta * qd.x) * inv, -sigma * qd.x),
        }
    }

    /// M v for M = diag(M11, m2).
    #[inline(always)]
    fn m_times(&self, m2: f32, v: Vector2<f32>) -> Vector2<f32> {
        Vector2::new(self.m11 * v.x, m2 * v.y)
    }

    /// E^T (M qdd + c - tau) = k . qdd + k0 as a linear function of qdd: seed (12)
    /// premultiplied by E^T, with k = (E1 M11, E2 m2) and k0 = E^T (c - tau).
    #[inline(always)]
    fn lambda_form(&self, m2: f32, tau: &Vector2<f32>) -> LambdaForm {
        LambdaForm {
            k: Vector2::new(self.e.x * self.m11, self.e.y * m2),
            k0: self.e.dot(&(self.c - tau)),
        }
    }
}

/// lambda = k . qdd + k0: seed (12) premultiplied by E^T at one state and torque, as a linear
/// function of the acceleration (see [`Frame::lambda_form`]).
#[derive(Debug, Clone, Copy)]
struct LambdaForm {
    k: Vector2<f32>,
    k0: f32,
}

impl LambdaForm {
    #[inline(always)]
    fn at(&self, qdd: &Vector2<f32>) -> f32 {
        self.k.dot(qdd) + self.k0
    }
}

/// What the previous step left for this one.
#[derive(Debug, Clone, Copy)]
struct Previous {
    joint_seq: u32,
    qd: Vector2<f32>,
    /// Torque applied over the last period (after saturation).
    tau: Vector2<f32>,
    /// lambda at the previous state under that torque, as a function of the acceleration.
    lambda: LambdaForm,
}

/// The hybrid force/velocity controller (seed (19), (23), (24)); see the module docs.
#[derive(Debug, Clone)]
pub struct HybridController {
    arm: RpArm,
    cfg: HybridConfig,
    /// 1 / T_c (s^-1), for the backward difference of qdot.
    inv_t_c: f32,
    /// lambda(0^-) for the first step with the model source (default: lambda_d).
    lambda_init: Option<f32>,
    prev: Option<Previous>,
    z: f32,
    force_seq: Option<u32>,
    force_lambda: f32,
    force_age: u32,
    fault: Option<Fault>,
}

impl HybridController {
    /// A controller for `arm` with a validated `cfg` (see [`HybridConfig::validate`]).
    pub fn new(arm: RpArm, cfg: HybridConfig) -> Result<Self, ModelError> {
        cfg.validate()?;
        Ok(Self {
            arm,
            cfg,
            inv_t_c: 1.0 / cfg.t_c,
            lambda_init: None,
            prev: None,
            z: 0.0,
            force_seq: None,
            force_lambda: 0.0,
            force_age: 0,
            fault: None,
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

    /// Selects the lambda source at run time (takes effect at the next step; a switch to the
    /// sensor needs a fresh sample).
    pub fn set_lambda_source(&mut self, source: LambdaSource) {
        if source != self.cfg.lambda_source {
            self.cfg.lambda_source = source;
            self.force_seq = None;
            self.force_age = 0;
        }
    }

    /// Sets lambda(0^-) (N), the multiplier before the first step, used by the model source at
    /// the first step (no previous torque exists yet), so that z(0) = -e_lambda(0)/k_lambda makes
    /// the first torque continue it. Default: lambda_d (z(0) = 0). Non-finite values are refused.
    pub fn set_initial_lambda(&mut self, lambda0: f32) -> Result<(), ModelError> {
        self.lambda_init = Some(finite("lambda0", lambda0)?);
        Ok(())
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<Fault> {
        self.fault
    }

    /// The integral state z (N s).
    pub fn z(&self) -> f32 {
        self.z
    }

    /// Clears the fault and the history: the next step is a first step again.
    pub fn reset(&mut self) {
        self.prev = None;
        self.z = 0.0;
        self.force_seq = None;
        self.force_age = 0;
        self.fault = None;
    }

    fn trip(&mut self, fault: Fault) -> HybridOutput {
        self.fault = Some(fault);
        HybridOutput::zero(fault)
    }

    /// Tracks the force samples; returns the latest lambda or the stale fault.
    fn force_feedback(&mut self, force: Option<ForceSample>) -> Result<f32, Fault> {
        match force {
            Some(f) if self.force_seq != Some(f.seq) => {
                self.force_seq = Some(f.seq);
                self.force_lambda = f.lambda;
                self.force_age = 0;
            }
            _ => self.force_age = self.force_age.saturating_add(1),
        }
        if self.force_seq.is_none() || self.force_age > self.cfg.max_force_age {
            Err(Fault::StaleForce)
        } else {
            Ok(self.force_lambda)
        }
    }

    /// One control step at t_k: returns the saturated torque to hold over [t_k, t_k + T_c).
    pub fn step(&mut self, input: &HybridInput) -> HybridOutput {
        if let Some(f) = self.fault {
            return HybridOutput::zero(f);
        }
        let finite_in = crate::model::all_finite(&[
            input.q.x,
            input.q.y,
            input.qd.x,
            input.qd.y,
            input.u_d,
            input.lambda_d,
            input.force.map_or(0.0, |f| f.lambda),
        ]);
        if !finite_in {
            return self.trip(Fault::NonFiniteInput);
        }
        let dt_samples = match &self.prev {
            Some(p) => match input.joint_seq.wrapping_sub(p.joint_seq) {
                0 => return self.trip(Fault::StaleJoints),
                n => n,
            },
            None => 1,
        };
        let sensor_lambda = match self.cfg.lambda_source {
            LambdaSource::Sensor => match self.force_feedback(input.force) {
                Ok(l) => Some(l),
                Err(f) => return self.trip(f),
            },
            LambdaSource::Model => None,
        };
        if input.q.y.abs() < Q2_MIN {
            return self.trip(Fault::Singular);
        }

        let p = self.arm.params();
        let fr = Frame::new(p, &input.q, &input.qd);
        // lambda_{k-1}: the one-step delay that breaks the algebraic loop.
        let lambda_fb = match (sensor_lambda, &self.prev) {
            (Some(l), _) => l,
            (None, Some(prev)) => {
                let inv_dt = if dt_samples == 1 {
                    self.inv_t_c
                } else {
                    #[allow(clippy::cast_precision_loss)] // sample gaps are small integers
                    let dt = self.cfg.t_c * dt_samples as f32;
                    1.0 / dt
                };
                let qdd = (input.qd - prev.qd) * inv_dt;
                let now = fr.lambda_form(p.m2, &prev.tau);
                0.5 * (prev.lambda.at(&qdd) + now.at(&qdd))
            }
            (None, None) => self.lambda_init.unwrap_or(input.lambda_d),
        };
        let e_u = input.u_d - fr.u;
        let e_lambda = input.lambda_d - lambda_fb;

        let (tau, z, windup_hold) = match self.cfg.law {
            Law::Feedforward => {
                // (19) - A^T lambda_d; (23) at rest.
                let tau = fr.m_times(p.m2, fr.gdot * input.u_d) + fr.c - fr.a * input.lambda_d;
                (tau, 0.0, false)
            }
            Law::Feedback => {
                // (24) without the integral term.
                let base = fr.m_times(p.m2, fr.g * (self.cfg.k_u * e_u) + fr.gdot * fr.u) + fr.c
                    - fr.a * input.lambda_d;
                let ka = fr.a * self.cfg.k_lambda;
                let (z, hold) = if self.prev.is_none() {
                    // z(0) = -e_lambda(0) / k_lambda: the first torque applies lambda_fb.
                    (-e_lambda / self.cfg.k_lambda, false)
                } else {
                    let z_new = self.z + self.cfg.t_c * e_lambda;
                    if self.worsens(&(base - ka * self.z), &(base - ka * z_new)) {
                        (self.z, true)
                    } else {
                        (z_new, false)
                    }
                };
                (base - ka * z, z, hold)
            }
        };
        let (tau, saturated) = self.clamp(tau);
        if !crate::model::all_finite(&[tau.x, tau.y, z]) {
            return self.trip(Fault::NonFiniteOutput);
        }
        self.z = z;
        self.prev = Some(Previous {
            joint_seq: input.joint_seq,
            qd: input.qd,
            tau,
            lambda: fr.lambda_form(p.m2, &tau),
        });
        HybridOutput {
            tau,
            e_u,
            e_lambda,
            lambda_fb,
            z,
            saturated,
            windup_hold,
            fault: None,
        }
    }

    /// True when `new` exceeds a joint's limit and lies further past it than `old`
    /// (conditional-integration anti-windup).
    #[inline]
    fn worsens(&self, old: &Vector2<f32>, new: &Vector2<f32>) -> bool {
        let past = |n: f32, o: f32, max: f32| n.abs() > max && n.abs() > o.abs();
        past(new.x, old.x, self.cfg.tau_max_1) || past(new.y, old.y, self.cfg.tau_max_2)
    }

    /// Clamps each joint to its limit; reports which were clamped.
    #[inline]
    fn clamp(&self, tau: Vector2<f32>) -> (Vector2<f32>, [bool; 2]) {
        let (m1, m2) = (self.cfg.tau_max_1, self.cfg.tau_max_2);
        let t = Vector2::new(clamp_abs(tau.x, m1), clamp_abs(tau.y, m2));
        (t, [t.x != tau.x, t.y != tau.y])
    }
}
