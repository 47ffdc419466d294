//! The RRP arm in the vertical plane (seed Ex. 1) as a node [`Robot`]: gravity hold
//! tau = Y_g(q) rho_g + PD (seed (4), [`GravityHold`]) at the configured pose q_hold, and the
//! self-motion (5) towards the constrained minimum of U with p held ([`SelfMotion`] followed
//! by the joint loop [`TrackerConfig`]), started and stopped over CAN by the `RrpMotion`
//! set-point; its progress (U, |p - p0|, distance to the seed's q_m) goes out as
//! `RrpProgress` at the telemetry rate.
//!
//! rho_g is the exact one of the configured model ([`RrpArm::rho_g`], seed (4)). The control
//! laws are the ones the in-process scenario (`host-sim run rrp`) calls, built from the rows of
//! [`RrpControl`] and [`RrpParams`] (docs/parameters.md).
//!
//! Motions (`RrpMotionCode`): `Hold` holds q_hold; `SelfMotion` starts (5) from the pose
//! where the set-point finds the arm, p0 = k(q) there; `Stop` ends it and holds the joint
//! reference reached (a `Stop` while holding keeps the pose held).
use nalgebra::{Vector2, Vector3};

use super::robot::{write_rows, Robot, RobotInput, RobotOutput, TelemetryFrame};
use crate::config::{Described, Field};
use crate::control::gravity::{GravityHold, PdGains};
use crate::control::limits::TorqueLimit;
use crate::control::self_motion::{SelfMotion, SelfMotionConfig, TrackerConfig, TrackerState};
use crate::error::ModelError;
use crate::math::clamp_abs;
use crate::model::rrp::{RrpArm, RrpParams};
use crate::protocol::{
    EncodeError, Message, ParamResult, RrpMotionCode, RrpProgress, Topology, MAX_JOINTS,
};

crate::described! {
    /// Settings of the RRP arm's controllers on the node (seed Ex. 1): the gravity hold's PD,
    /// the self-motion's step size and task-space correction, the joint loop's gains, the torque
    /// limits and the hold pose. Defaults: those of `host-sim run rrp`.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct RrpControl {
        /// Control period T_c.
        t_c: f32 = 1.0e-3, real("T_c", 0x0050, "s", 0.0 < x <= 1.0),
        /// Proportional gain K_p of the gravity hold, every joint (N/m for q3).
        kp_hold: f32 = 200.0, real("kp_hold", 0x0051, "N m/rad", 0.0 <= x <= 1.0e6),
        /// Derivative gain K_d of the gravity hold, every joint (N s/m for q3).
        kd_hold: f32 = 20.0, real("kd_hold", 0x0052, "N m s/rad", 0.0 <= x <= 1.0e6),
        /// Proportional gain of the self-motion's joint loop (times M(q)).
        kp_track: f32 = 400.0, real("kp_track", 0x0053, "1/s^2", 0.0 <= x <= 1.0e6),
        /// Derivative gain of the self-motion's joint loop (times M(q)).
        kd_track: f32 = 40.0, real("kd_track", 0x0054, "1/s", 0.0 <= x <= 1.0e6),
        /// Step size alpha of the projected anti-gradient (5) (m/(N s) for q3).
        alpha: f32 = 8.0e-3, real("alpha", 0x0055, "rad/(N m s)", 0.0 < x <= 1.0e3),
        /// Gain k_p of the task-space correction of (5); 0 gives the seed's (5) alone.
        k_p: f32 = 150.0, real("k_p", 0x0056, "1/s", 0.0 <= x <= 1.0e6),
        /// Torque limit of joint 1.
        tau_max_1: f32 = 2000.0, real("tau_max_1", 0x0057, "N m", 0.0 < x <= 1.0e6),
        /// Torque limit of joint 2.
        tau_max_2: f32 = 1000.0, real("tau_max_2", 0x0058, "N m", 0.0 < x <= 1.0e6),
        /// Force limit of joint 3.
        tau_max_3: f32 = 500.0, real("tau_max_3", 0x0059, "N", 0.0 < x <= 1.0e6),
        /// Hold pose q1 of the `Hold` motion.
        q_hold_1: f32 = 0.4, real("q_hold_1", 0x005a, "rad", -100.0 <= x <= 100.0),
        /// Hold pose q2.
        q_hold_2: f32 = -0.9, real("q_hold_2", 0x005b, "rad", -100.0 <= x <= 100.0),
        /// Hold pose q3.
        q_hold_3: f32 = 1.2, real("q_hold_3", 0x005c, "m", -100.0 <= x <= 100.0),
    }
}

impl RrpControl {
    /// The hold pose q_hold.
    pub fn q_hold(&self) -> Vector3<f32> {
        Vector3::new(self.q_hold_1, self.q_hold_2, self.q_hold_3)
    }

    /// The torque limits.
    pub fn limit(&self) -> Result<TorqueLimit<3>, ModelError> {
        TorqueLimit::new(
            "tau_max",
            Vector3::new(self.tau_max_1, self.tau_max_2, self.tau_max_3),
        )
    }

    /// The gravity hold Y_g rho_g (4) + PD with coefficients `rho_g`.
    pub fn hold(&self, rho_g: Vector3<f32>) -> Result<GravityHold, ModelError> {
        let gains = PdGains {
            kp: Vector3::repeat(self.kp_hold),
            kd: Vector3::repeat(self.kd_hold),
        };
        GravityHold::new(rho_g, gains, self.limit()?)
    }

    /// The self-motion command (5) holding `p0` (the damping settings at their defaults).
    pub fn self_motion(&self, p0: Vector2<f32>) -> Result<SelfMotion, ModelError> {
        let cfg = SelfMotionConfig {
            alpha: self.alpha,
            k_p: self.k_p,
            ..SelfMotionConfig::default()
        };
        SelfMotion::new(cfg, p0)
    }

    /// The joint loop that follows (5), with coefficients `rho_g`.
    pub fn tracker(&self, rho_g: Vector3<f32>) -> Result<TrackerConfig, ModelError> {
        let gains = PdGains {
            kp: Vector3::repeat(self.kp_track),
            kd: Vector3::repeat(self.kd_track),
        };
        TrackerConfig::new(self.t_c, gains, self.limit()?, rho_g)
    }
}

/// The validated pieces of one configuration.
#[derive(Debug, Clone, Copy)]
struct Laws {
    arm: RrpArm,
    hold: GravityHold,
    tracker: TrackerConfig,
}

impl Laws {
    fn new(params: RrpParams, cfg: &RrpControl) -> Result<Self, ModelError> {
        let arm = RrpArm::new(params)?;
        let rho_g = arm.rho_g();
        Ok(Self {
            arm,
            hold: cfg.hold(rho_g)?,
            tracker: cfg.tracker(rho_g)?,
        })
    }
}

/// What the arm is doing.
#[derive(Debug, Clone, Copy)]
enum Phase {
    /// Gravity hold at q_d.
    Hold { q_d: Vector3<f32> },
    /// Self-motion (5) with the joint loop's state.
    Moving {
        command: SelfMotion,
        state: TrackerState,
    },
}

/// Progress of the last step ([`RrpRobot::telemetry`]), as `RrpProgress` sends it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrpTelemetry(pub RrpProgress);

impl TelemetryFrame for RrpTelemetry {
    fn frame<F: embedded_can::Frame>(&self, topology: &Topology) -> Result<F, EncodeError> {
        topology.encode_rrp_progress(&self.0)
    }
}

/// The RRP arm's controllers behind the node's parameter interface.
#[derive(Debug, Clone, Copy)]
pub struct RrpRobot {
    params: RrpParams,
    cfg: RrpControl,
    laws: Laws,
    phase: Phase,
    /// The motion in force (`None` before the first step of a run).
    motion: Option<RrpMotionCode>,
    /// p0 held (m) and the seed's q_m for p0's x.
    p0: Vector2<f32>,
    q_m: Vector3<f32>,
    /// q of the last step.
    q: Vector3<f32>,
}

impl RrpRobot {
    /// A robot with model `params` and controller settings `cfg` (both validated).
    pub fn new(params: RrpParams, cfg: RrpControl) -> Result<Self, ModelError> {
        let laws = Laws::new(params, &cfg)?;
        let q = cfg.q_hold();
        Ok(Self {
            params,
            cfg,
            laws,
            phase: Phase::Hold { q_d: q },
            motion: None,
            p0: Vector2::zeros(),
            q_m: Vector3::zeros(),
            q,
        })
    }

    /// The controller settings in force.
    pub fn config(&self) -> &RrpControl {
        &self.cfg
    }

    /// The model parameters in force.
    pub fn params(&self) -> &RrpParams {
        &self.params
    }

    /// Enters `motion` at the measured `q` (module doc).
    fn enter(&mut self, motion: RrpMotionCode, q: Vector3<f32>) -> Result<(), ModelError> {
        let arm = &self.laws.arm;
        let q_d = match (motion, &self.phase) {
            (RrpMotionCode::Hold, _) => self.cfg.q_hold(),
            (RrpMotionCode::SelfMotion, _) => {
                let p0 = arm.k(&q)?;
                self.phase = Phase::Moving {
                    command: self.cfg.self_motion(p0)?,
                    state: TrackerState::at(&q)?,
                };
                self.p0 = p0;
                self.q_m = arm.q_m(p0.x)?;
                self.motion = Some(motion);
                return Ok(());
            }
            (RrpMotionCode::Stop, Phase::Moving { state, .. }) => *state.q_ref(),
            (RrpMotionCode::Stop, Phase::Hold { q_d }) => *q_d,
        };
        self.p0 = arm.k(&q_d)?;
        self.q_m = arm.q_m(self.p0.x)?;
        self.phase = Phase::Hold { q_d };
        self.motion = Some(motion);
        Ok(())
    }

    /// The torque of the phase in force at the measured (q, qdot) (not limited), from one
    /// evaluation of the sines and cosines and one finiteness test of the torque: the node's q
    /// and qdot come from fixed-point wire signals (finite, |q| within the angle range), and a
    /// non-finite one makes the torque non-finite, whose error the checked laws then name
    /// ([`RrpRobot::refusal`]).
    #[inline(always)]
    fn law(&mut self, q: &Vector3<f32>, qd: &Vector3<f32>) -> Result<Vector3<f32>, ModelError> {
        let Laws { arm, hold, tracker } = &self.laws;
        let t = arm.terms_unchecked(q);
        let tau = match &mut self.phase {
            Phase::Hold { q_d } => {
                let tau = hold.torque_unchecked(&t, qd, q_d, &Vector3::zeros());
                if !crate::model::all_finite(tau.as_slice()) {
                    return Err(self.refusal(*q, *qd));
                }
                tau
            }
            Phase::Moving { command, state } => {
                // one gravity term for (5) and the joint loop: Y_g rho_g_hat (4)
                let g_hat = tracker.g_hat(&t);
                let qd_ref = command.command_unchecked(&t, &g_hat)?.qdot;
                let (tau, next) = tracker.torque_unchecked(state, &t, qd, &qd_ref, &g_hat);
                if !crate::model::all_finite(tau.as_slice()) {
                    return Err(self.refusal(*q, *qd));
                }
                *state = next;
                tau
            }
        };
        // not clamped here: the node clamps into the least of `tau_max` and the wire's range
        // and counts the saturation (`RobotOutput`), one test on the nominal path
        Ok(tau)
    }

    /// Why the law's torque at (q, qdot) came out non-finite: the error of the checked laws
    /// ([`GravityHold::step`], [`SelfMotion::command`], [`TrackerConfig::track`]) on the same
    /// input, nothing advanced (off the nominal path).
    #[cold]
    #[inline(never)]
    fn refusal(&self, q: Vector3<f32>, qd: Vector3<f32>) -> ModelError {
        let (q, qd) = (&q, &qd);
        let Laws { arm, hold, tracker } = &self.laws;
        let result = match &self.phase {
            Phase::Hold { q_d } => hold.step(arm, q, qd, q_d, &Vector3::zeros()).map(|_| ()),
            Phase::Moving { command, state } => {
                let mut state = *state;
                command
                    .command(arm, q)
                    .and_then(|c| tracker.track(&mut state, arm, q, qd, &c.qdot))
                    .map(|_| ())
            }
        };
        match result {
            Err(e) => e,
            // the checked laws compute (5) with the model's g: a torque that overflowed only
            // with Y_g rho_g_hat in (5)
            Ok(()) => ModelError::NonFiniteState {
                name: "tau",
                value: f32::NAN,
            },
        }
    }
}

/// |v| of a 2-vector (m): Newton's iteration for the square root from an estimate of the
/// exponent's half (three steps from within 6 %: to the f32 rounding), four divisions instead
/// of libm's bitwise `sqrtf` (the Cortex-M4F's VSQRT is not reachable without `unsafe`).
fn norm2(v: &Vector2<f32>) -> f32 {
    let x = v.x * v.x + v.y * v.y;
    // 0 < x < inf as one integer comparison (the two float comparisons were a class test of
    // ~20 instructions)
    if !crate::control::self_motion::positive_finite(x) {
        // 0, or overflow/NaN (the telemetry's finiteness test refuses it)
        return x;
    }
    let mut y = f32::from_bits((x.to_bits() >> 1) + 0x1fbd_1df5);
    for _ in 0..3 {
        y = 0.5 * (y + x / y);
    }
    y
}

/// Largest of |wrapped angle difference| (q1, q2) and |q3 difference|, as the host's
/// `config_distance` (rad or m).
fn distance(a: &Vector3<f32>, b: &Vector3<f32>) -> f32 {
    // |x| wrapped into [0, pi] (x within a few turns: the model's angles are bounded)
    // (round to nearest by the 1.5 2^23 trick, exact for |x / 2 pi| < 2^22; a tie, |r| = pi,
    // is pi either way)
    const MAGIC: f32 = 12_582_912.0;
    const INV_TAU: f32 = 1.0 / core::f32::consts::TAU;
    let wrap = |x: f32| {
        let turns = (x * INV_TAU + MAGIC) - MAGIC;
        (x - core::f32::consts::TAU * turns).abs()
    };
    let (d1, d2, d3) = (wrap(a.x - b.x), wrap(a.y - b.y), (a.z - b.z).abs());
    let m = if d1 > d2 { d1 } else { d2 };
    if m > d3 {
        m
    } else {
        d3
    }
}

impl Robot for RrpRobot {
    const JOINTS: usize = 3;
    const FIELDS: &'static [&'static [Field]] = &[RrpControl::FIELDS, RrpParams::FIELDS];
    type Setpoint = RrpMotionCode;
    const NO_SETPOINT: RrpMotionCode = RrpMotionCode::Hold;
    type Telemetry = RrpTelemetry;

    fn setpoint_of(msg: &Message) -> Option<RrpMotionCode> {
        match msg {
            Message::RrpMotion(m) => Some(m.motion),
            _ => None,
        }
    }

    fn period_s(&self) -> f32 {
        self.cfg.t_c
    }

    fn param(&self, id: u16) -> Option<f32> {
        self.cfg.get(id).or_else(|| self.params.get(id))
    }

    fn set_params(&mut self, items: &[(u16, f32)]) -> Result<(), (u16, ParamResult)> {
        let (mut p, mut c) = (self.params, self.cfg);
        write_rows(&mut c, &mut p, items)?;
        let first = items.first().map_or(0, |i| i.0);
        *self = Self::new(p, c).map_err(|_| (first, ParamResult::OutOfRange))?;
        Ok(())
    }

    fn start(&mut self) {
        self.motion = None;
    }

    fn step(&mut self, input: &RobotInput<RrpMotionCode>) -> RobotOutput {
        self.step_on(input, input.setpoint)
    }

    fn telemetry(&self) -> Option<RrpTelemetry> {
        let (u, p) = self.laws.arm.terms_unchecked(&self.q).u_k();
        if !crate::model::all_finite(&[u, p.x, p.y]) {
            return None;
        }
        Some(RrpTelemetry(RrpProgress {
            u,
            p_err: norm2(&(p - self.p0)),
            // within the signal's range (+-83.9): a distance of angles wrapped to pi and a q3
            // difference within the model's bounds
            dist_q_m: clamp_abs(distance(&self.q, &self.q_m), 83.0),
            motion: self.motion.unwrap_or(RrpMotionCode::Hold),
        }))
    }

    fn tau_max(&self) -> [f32; MAX_JOINTS] {
        [self.cfg.tau_max_1, self.cfg.tau_max_2, self.cfg.tau_max_3]
    }
}

impl RrpRobot {
    /// One step with the motion `motion` (the set-point), for any input type (the run-time
    /// robot choice, [`super::select`], passes its own).
    #[inline(always)]
    pub(crate) fn step_on<S>(
        &mut self,
        input: &RobotInput<S>,
        motion: RrpMotionCode,
    ) -> RobotOutput {
        let [q1, q2, q3] = input.q;
        let [qd1, qd2, qd3] = input.qd;
        let (q, qd) = (Vector3::new(q1, q2, q3), Vector3::new(qd1, qd2, qd3));
        // by component: a copy of `q` went through the stack
        (self.q.x, self.q.y, self.q.z) = (q1, q2, q3);
        let result = if self.motion == Some(motion) {
            Ok(())
        } else {
            self.enter(motion, q)
        }
        .and_then(|()| self.law(&q, &qd));
        match result {
            Ok(tau) => RobotOutput {
                tau: [tau.x, tau.y, tau.z],
                fault: None,
            },
            Err(e) => RobotOutput {
                tau: [0.0; MAX_JOINTS],
                fault: Some(super::robot::model_fault(e)),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::{distance, norm2};
    use nalgebra::{Vector2, Vector3};

    /// Newton's square root against the f64 hypotenuse, over 13 decades and both signs.
    #[test]
    fn norm2_is_the_f64_hypotenuse_to_the_f32_rounding() {
        assert_eq!(norm2(&Vector2::zeros()), 0.0);
        assert!(norm2(&Vector2::new(f32::NAN, 0.0)).is_nan());
        let mut worst = 0.0_f64;
        for k in -60..=70 {
            let r = 10.0_f64.powf(f64::from(k) / 10.0);
            for (a, b) in [(0.6, 0.8), (-1.0, 1e-3), (0.3, -0.95), (1.0, 0.0)] {
                let v = Vector2::new((a * r) as f32, (b * r) as f32);
                let exact = f64::from(v.x).hypot(f64::from(v.y));
                let err = (f64::from(norm2(&v)) - exact).abs() / exact;
                worst = worst.max(err);
            }
        }
        assert!(worst < 2.5e-7, "worst relative error {worst}");
    }

    /// The wrapped distance against the f64 remainder, across turns and at the tie.
    #[test]
    fn distance_wraps_angles_as_the_f64_remainder() {
        let tau = std::f64::consts::TAU;
        for k in -40..=40 {
            let x = f64::from(k) * 0.77;
            let a = Vector3::new(x as f32, 0.0, 0.5);
            let b = Vector3::new(0.0, (-x / 3.0) as f32, 0.5);
            let wrap = |d: f64| (d - tau * (d / tau).round()).abs();
            let expected = wrap(f64::from(a.x)).max(wrap(f64::from(-b.y)));
            let got = f64::from(distance(&a, &b));
            assert!((got - expected).abs() < 2e-6, "{x}: {got} vs {expected}");
        }
        let tie = distance(
            &Vector3::new(std::f32::consts::PI, 0.0, 0.0),
            &Vector3::zeros(),
        );
        assert!((tie - std::f32::consts::PI).abs() < 1e-6);
    }
}
