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
//!
//! rho_g identified on the node from static poses (`RrpPoseCommand`, answered by
//! `RrpPoseReport`; [`RrpRobot::pose_command`]): while holding in Run, `Goto` ramps the hold
//! set-point to a pose (at `v_pose`), `Capture` averages q and the node's own torque over
//! `capture_periods` of the settled pose (at rest tau = g(q) = Y_g(q) rho_g, seed (4); refused
//! when a |qdot_i| exceeds `qd_static` or a torque is at its limit) and adds the pose to
//! [`RhoGIdentifier`]; `Solve` gives the estimate or refuses a rank-deficient set with its
//! rank; `Apply` writes the estimate into the rows rho_g_1..3 with rho_g_source = identified
//! (the hold's feedforward from then on; `ParamGet` reads them, `ConfigSave` stores them);
//! `Reset` forgets the poses and goes back to the model's rho_g. Writing any row forgets the
//! poses (the model they were taken with may have changed).
use nalgebra::{Vector2, Vector3};

use super::robot::{write_rows, Robot, RobotInput, RobotOutput, TelemetryFrame};
use crate::config::{Described, Field};
use crate::control::gravity::{GravityHold, PdGains, RhoGEstimate, RhoGIdentifier};
use crate::control::limits::TorqueLimit;
use crate::control::self_motion::{
    HeldCommand, SelfMotion, SelfMotionConfig, TrackerConfig, TrackerState, COMMAND_DIVIDER,
};
use crate::error::ModelError;
use crate::math::clamp_abs;
use crate::model::rrp::{RrpArm, RrpParams};
use crate::protocol::{
    EncodeError, Message, NodeState, ParamResult, RrpMotionCode, RrpPoseCommand,
    RrpPoseCommandCode, RrpPoseReason, RrpPoseReport, RrpPoseState, RrpProgress, Topology,
    MAX_JOINTS,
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
        /// Gain k_p of the task-space correction of (5); 0 gives the seed's (5) alone. The
        /// command is held for 4 periods, so k_p 4 T_c < 2 (500 1/s at 1 kHz): a larger one
        /// diverges and is refused.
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

crate::described_enum! {
    /// Where the RRP arm's gravity feedforward takes rho_g (seed (4)) from.
    pub enum RhoGSource (default Model) {
        /// The model's rho_g, from the rows of [`RrpParams`] ([`RrpArm::rho_g`]).
        Model = 0 => "model",
        /// The rows rho_g_1..3 (written by the node's `Apply` of the rho_g it identified).
        Identified = 1 => "identified",
    }
}

crate::described! {
    /// The RRP arm's static-pose identification of rho_g (seed (4)) on the node and the rho_g
    /// its feedforward uses: the ramp of a `Goto`, the length and rest test of a capture, the
    /// source of rho_g and the identified coefficients (`RrpPoseCommand`, docs/hil.md).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct RrpPoseRows {
        /// Rate of the hold set-point's ramp to a `Goto` pose, every joint (m/s for q3).
        v_pose: f32 = 1.0, real("v_pose", 0x005d, "rad/s", 0.0 < x <= 100.0),
        /// Control periods a capture averages q and tau over (the integer part).
        capture_periods: f32 = 100.0, real("capture_periods", 0x005e, "", 1.0 <= x <= 10000.0),
        /// Largest |qdot_i| during a capture (m/s for q3): above it the pose is not static.
        qd_static: f32 = 2.0e-3, real("qd_static", 0x005f, "rad/s", 0.0 < x <= 1.0e3),
        /// Where the feedforward Y_g rho_g of the hold and the self-motion takes rho_g from.
        rho_g_source: RhoGSource = RhoGSource::Model, choice("rho_g_source", 0x0090),
        /// Identified rho_g1 = m3 (in force with rho_g_source = identified).
        rho_g_1: f32 = 0.0, real("rho_g_1", 0x0091, "kg", -1.0e6 <= x <= 1.0e6),
        /// Identified rho_g2 = m2 dc2 + m3 dc3.
        rho_g_2: f32 = 0.0, real("rho_g_2", 0x0092, "kg m", -1.0e6 <= x <= 1.0e6),
        /// Identified rho_g3 = m1 dc1 + (m2 + m3) L.
        rho_g_3: f32 = 0.0, real("rho_g_3", 0x0093, "kg m", -1.0e6 <= x <= 1.0e6),
    }
}

/// Wire ids of the rows rho_g_1..3.
const RHO_G_ROWS: [u16; 3] = [
    crate::config::id_of(RrpPoseRows::FIELDS, "rho_g_1"),
    crate::config::id_of(RrpPoseRows::FIELDS, "rho_g_2"),
    crate::config::id_of(RrpPoseRows::FIELDS, "rho_g_3"),
];

impl RrpPoseRows {
    /// The rho_g in force for the model `arm` (seed (4)): the model's or the rows'.
    pub fn rho_g(&self, arm: &RrpArm) -> Vector3<f32> {
        match self.rho_g_source {
            RhoGSource::Model => arm.rho_g(),
            RhoGSource::Identified => Vector3::new(self.rho_g_1, self.rho_g_2, self.rho_g_3),
        }
    }

    /// Periods of one capture (at least 1).
    // a validated row: 1 <= x <= 10000
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    fn periods(&self) -> u32 {
        (self.capture_periods as u32).max(1)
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
        self.held_gain()?;
        let cfg = SelfMotionConfig {
            alpha: self.alpha,
            k_p: self.k_p,
            ..SelfMotionConfig::default()
        };
        SelfMotion::new(cfg, p0)
    }

    /// k_p [`COMMAND_DIVIDER`] T_c < 2: the task-space correction of (5), held for
    /// [`COMMAND_DIVIDER`] periods ([`HeldCommand`]), moves p by k_p COMMAND_DIVIDER T_c of
    /// its error per sample, which diverges beyond 2 (refused when the rows are set).
    pub fn held_gain(&self) -> Result<(), ModelError> {
        if self.k_p * f32::from(COMMAND_DIVIDER) * self.t_c < 2.0 {
            Ok(())
        } else {
            Err(ModelError::InvalidParameter {
                name: "k_p",
                value: self.k_p,
                expected: "k_p * 4 T_c < 2 (the held command (5) diverges beyond)",
            })
        }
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

// `RrpControl::held_gain`'s refusal names the divider
const _: () = assert!(COMMAND_DIVIDER == 4);

/// The validated pieces of one configuration.
#[derive(Debug, Clone, Copy)]
struct Laws {
    arm: RrpArm,
    hold: GravityHold,
    tracker: TrackerConfig,
}

impl Laws {
    fn new(params: RrpParams, cfg: &RrpControl, rows: &RrpPoseRows) -> Result<Self, ModelError> {
        let arm = RrpArm::new(params)?;
        cfg.held_gain()?;
        let rho_g = rows.rho_g(&arm);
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
        /// The [`HeldCommand`] by its fields: as a field of the variant the counter packs
        /// beside the tag (the phase stays 64 bytes; a `HeldCommand` field made it 68, which
        /// moved the node's fields behind the robot and cost ~5 instructions on every robot's
        /// tick).
        qd_held: Vector3<f32>,
        left: u8,
    },
    /// Gravity hold during the static-pose identification (module doc).
    Pose(PoseHold),
}

/// The hold of the static-pose identification: at q_d, ramping to `target`, a capture under
/// way when `capture.left > 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PoseHold {
    q_d: Vector3<f32>,
    target: Vector3<f32>,
    capture: Capture,
}

/// Sums of one capture: periods left and taken, sum of q and of tau.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Capture {
    left: u32,
    n: u32,
    q_sum: Vector3<f32>,
    tau_sum: Vector3<f32>,
}

impl Capture {
    const NONE: Self = Self::start(0);

    const fn start(periods: u32) -> Self {
        Self {
            left: periods,
            n: 0,
            q_sum: Vector3::new(0.0, 0.0, 0.0),
            tau_sum: Vector3::new(0.0, 0.0, 0.0),
        }
    }
}

impl PoseHold {
    /// Holding `q_d`, nothing under way.
    fn at(q_d: Vector3<f32>) -> Self {
        Self {
            q_d,
            target: q_d,
            capture: Capture::NONE,
        }
    }

    /// q_d one period further towards the target: each joint by at most `step`.
    fn ramp(&mut self, step: f32) {
        for (d, &t) in self.q_d.iter_mut().zip(self.target.iter()) {
            let e = t - *d;
            // mutant: `e > 0.0` -> `>=` is equivalent (e = 0 is taken by the first branch)
            *d = if e.abs() <= step {
                t
            } else if e > 0.0 {
                *d + step
            } else {
                *d - step
            };
        }
    }

    fn state(&self) -> RrpPoseState {
        if self.capture.left > 0 {
            RrpPoseState::Capturing
        } else if self.q_d != self.target {
            RrpPoseState::Ramping
        } else {
            RrpPoseState::Idle
        }
    }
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
#[derive(Debug, Clone)]
pub struct RrpRobot {
    params: RrpParams,
    cfg: RrpControl,
    /// The identification's rows and the rho_g in force.
    rows: RrpPoseRows,
    /// The static poses taken ([`RrpRobot::pose_command`]).
    ident: RhoGIdentifier,
    /// The last pose command and why it (or its capture) ended as it did.
    last: (RrpPoseCommandCode, RrpPoseReason),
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
    /// A robot with model `params` and controller settings `cfg` (both validated), the model's
    /// rho_g in force.
    pub fn new(params: RrpParams, cfg: RrpControl) -> Result<Self, ModelError> {
        Self::with_rows(params, cfg, RrpPoseRows::default())
    }

    /// [`RrpRobot::new`] with the identification's rows `rows` (the rho_g in force), no poses
    /// taken.
    pub fn with_rows(
        params: RrpParams,
        cfg: RrpControl,
        rows: RrpPoseRows,
    ) -> Result<Self, ModelError> {
        let laws = Laws::new(params, &cfg, &rows)?;
        let q = cfg.q_hold();
        Ok(Self {
            params,
            cfg,
            rows,
            ident: fresh_identifier()?,
            last: (RrpPoseCommandCode::Report, RrpPoseReason::None),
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

    /// The identification's rows (the rho_g in force: [`RrpPoseRows::rho_g`]).
    pub fn pose_rows(&self) -> &RrpPoseRows {
        &self.rows
    }

    /// The static poses taken.
    pub fn identifier(&self) -> &RhoGIdentifier {
        &self.ident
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
                    qd_held: HeldCommand::NONE.qd_ref,
                    left: HeldCommand::NONE.left,
                };
                self.p0 = p0;
                self.q_m = arm.q_m(p0.x)?;
                self.motion = Some(motion);
                return Ok(());
            }
            (RrpMotionCode::Stop, Phase::Moving { state, .. }) => *state.q_ref(),
            (RrpMotionCode::Stop, Phase::Hold { q_d }) => *q_d,
            (RrpMotionCode::Stop, Phase::Pose(p)) => p.q_d,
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
    /// non-finite one makes the torque non-finite, whose error [`RrpRobot::refusal`] then
    /// names. `raw` is the node's input q, qdot that `q`, `qd` were built
    /// from: the off-nominal calls take theirs from it (a reference to the node's memory), so
    /// the nominal step keeps q and qdot in registers (a copy for those calls was stored on
    /// the stack on every step).
    #[inline(always)]
    fn law(
        &mut self,
        q: &Vector3<f32>,
        qd: &Vector3<f32>,
        raw: (&[f32; MAX_JOINTS], &[f32; MAX_JOINTS]),
    ) -> Result<Vector3<f32>, ModelError> {
        let refusal = |robot: &Self| robot.refusal(Vector3::from(*raw.0), Vector3::from(*raw.1));
        let Laws { arm, hold, tracker } = &self.laws;
        let t = arm.terms_unchecked(q);
        let tau = match &mut self.phase {
            Phase::Hold { q_d } => {
                let tau = hold.torque_unchecked(&t, qd, q_d, &Vector3::zeros());
                if !crate::model::all_finite(tau.as_slice()) {
                    return Err(refusal(self));
                }
                tau
            }
            Phase::Moving {
                command,
                state,
                qd_held,
                left,
            } => {
                let held = HeldCommand {
                    qd_ref: *qd_held,
                    left: *left,
                };
                // one gravity term for (5) and the joint loop: Y_g rho_g_hat (4)
                let g_hat = tracker.g_hat(&t);
                // (5) on the steps that sample it (`COMMAND_DIVIDER`), else the one held
                let (qd_ref, next_held) = if held.samples() {
                    let qd_ref = command.command_unchecked(&t, &g_hat)?.qdot;
                    (qd_ref, HeldCommand::sampled(qd_ref))
                } else {
                    (*held.command(), held.followed())
                };
                let (tau, next) = tracker.torque_unchecked(state, &t, qd, &qd_ref, &g_hat);
                if !crate::model::all_finite(tau.as_slice()) {
                    return Err(refusal(self));
                }
                *state = next;
                // the held command is written only when sampled (on the other steps it is
                // the same)
                // (by component: a copy of the vector was a memmove on the board's opt-level
                // "z", which linked compiler-builtins' 1.5 KB memmove)
                if held.samples() {
                    (qd_held.x, qd_held.y, qd_held.z) = (qd_ref.x, qd_ref.y, qd_ref.z);
                }
                *left = next_held.left;
                tau
            }
            Phase::Pose(_) => return self.pose_law(&Vector3::from(*raw.0), &Vector3::from(*raw.1)),
        };
        // not clamped here: the node clamps into the least of `tau_max` and the wire's range
        // and counts the saturation (`RobotOutput`), one test on the nominal path
        Ok(tau)
    }

    /// Why the law's torque at (q, qdot) came out non-finite, in every phase: qdot or q not
    /// finite (`NonFiniteState`, whichever is named), else an angle beyond
    /// [`crate::math::ANGLE_MAX`] (`AngleOutOfRange`), else the torque itself (an overflow,
    /// `NonFiniteState`): the fault the checked laws ([`GravityHold::step`],
    /// [`SelfMotion::command`], [`TrackerConfig::track`]) give on the same input
    /// ([`super::robot::model_fault`]), without running them again (their copy here was 2 KB
    /// of the board's flash). The singular J J^T + mu^2 I is named by the law itself. Off the
    /// nominal path.
    #[cold]
    #[inline(never)]
    fn refusal(&self, q: Vector3<f32>, qd: Vector3<f32>) -> ModelError {
        match crate::model::check("qdot", &qd) {
            Err(e) => e,
            Ok(()) => self
                .laws
                .arm
                .terms_unchecked(&q)
                .diagnose("tau", &[f32::NAN]),
        }
    }
}

/// A fresh identifier of rho_g (its fixed RLS settings are valid: an error here is a bug,
/// reported as a model error, never a panic).
fn fresh_identifier() -> Result<RhoGIdentifier, ModelError> {
    RhoGIdentifier::new().map_err(|_| ModelError::InvalidParameter {
        name: "rho_g identifier",
        value: 0.0,
        expected: "valid RLS settings",
    })
}

/// `x` within the `RrpPoseReport` rho_g signals' range (+-335.54431), a non-finite one 0.
fn wire_rho(x: f32) -> f32 {
    if x.is_finite() {
        clamp_abs(x, 335.5)
    } else {
        0.0
    }
}

impl RrpRobot {
    /// The hold of the static-pose identification, one step at the measured (q, qdot): the
    /// set-point ramped, the hold's torque (not limited), a capture's sums (off the nominal
    /// path: only while identifying).
    #[inline(never)]
    fn pose_law(
        &mut self,
        q: &Vector3<f32>,
        qd: &Vector3<f32>,
    ) -> Result<Vector3<f32>, ModelError> {
        let mut pose = match self.phase {
            Phase::Pose(p) => p,
            _ => PoseHold::at(self.cfg.q_hold()),
        };
        pose.ramp(self.rows.v_pose * self.cfg.t_c);
        let t = self.laws.arm.terms_unchecked(q);
        let tau = self
            .laws
            .hold
            .torque_unchecked(&t, qd, &pose.q_d, &Vector3::zeros());
        if !crate::model::all_finite(tau.as_slice()) {
            return Err(self.refusal(*q, *qd));
        }
        if pose.capture.left > 0 {
            self.capture(&mut pose.capture, q, qd, &tau);
        }
        self.phase = Phase::Pose(pose);
        Ok(tau)
    }

    /// One period of a capture: q and tau summed while the arm is at rest (every |qdot_i| <=
    /// `qd_static`) and no torque is at its limit, else the capture ends refused; after
    /// `capture_periods` the means go to the identifier as one static pose (tau = g(q), seed
    /// (4)).
    fn capture(
        &mut self,
        c: &mut Capture,
        q: &Vector3<f32>,
        qd: &Vector3<f32>,
        tau: &Vector3<f32>,
    ) {
        let still = qd.iter().all(|v| v.abs() <= self.rows.qd_static);
        // mutant: `<` -> `<=` is equivalent for the estimate: a torque exactly at its limit
        // is not clamped (the node sends it as it is), so it is the hold's torque either way
        let inside = tau.iter().zip(self.tau_max()).all(|(t, l)| t.abs() < l);
        if !(still && inside) {
            *c = Capture::NONE;
            self.last.1 = if still {
                RrpPoseReason::Saturated
            } else {
                RrpPoseReason::NotStatic
            };
            return;
        }
        c.q_sum += q;
        c.tau_sum += tau;
        c.n = c.n.saturating_add(1);
        c.left -= 1;
        if c.left == 0 {
            #[allow(clippy::cast_precision_loss)] // n <= 10000
            let n = c.n as f32;
            let added = self
                .ident
                .add_pose(&self.laws.arm, &(c.q_sum / n), &(c.tau_sum / n));
            self.last.1 = match added {
                Ok(()) => RrpPoseReason::None,
                Err(_) => RrpPoseReason::Rejected,
            };
            *c = Capture::NONE;
        }
    }

    /// Answers a pose command (module doc) taken with the node in Run (`running`) or not:
    /// what it did, or why not, in the report; nothing changes on a refusal.
    pub fn pose_command(&mut self, c: &RrpPoseCommand, running: bool) -> RrpPoseReport {
        let reason = self.pose_action(c, running);
        self.last = (c.command, reason);
        self.pose_report()
    }

    fn pose_action(&mut self, c: &RrpPoseCommand, running: bool) -> RrpPoseReason {
        use RrpPoseCommandCode as C;
        use RrpPoseReason as R;
        let pose = match self.phase {
            Phase::Pose(p) => Some(p),
            Phase::Hold { q_d } => Some(PoseHold::at(q_d)),
            Phase::Moving { .. } => None,
        };
        let capturing = pose.is_some_and(|p| p.capture.left > 0);
        match (c.command, pose) {
            // the previous outcome (a capture's) stays the reason
            (C::Report, _) => self.last.1,
            (C::Goto | C::Capture, _) if !running || self.motion.is_none() => R::NotRunning,
            (C::Goto | C::Capture, None) => R::NotHolding,
            (C::Goto | C::Capture | C::Apply, _) if capturing => R::Busy,
            (C::Goto, Some(p)) => {
                let target = Vector3::from(c.q);
                if self.laws.arm.y_g(&target).is_err() {
                    return R::BadPose;
                }
                self.phase = Phase::Pose(PoseHold { target, ..p });
                R::None
            }
            (C::Capture, Some(p)) if p.q_d != p.target => R::Busy,
            (C::Capture, Some(p)) => {
                self.phase = Phase::Pose(PoseHold {
                    capture: Capture::start(self.rows.periods()),
                    ..p
                });
                R::None
            }
            (C::Solve, _) => match self.ident.estimate() {
                RhoGEstimate::Ready(_) => R::None,
                RhoGEstimate::RankDeficient { .. } => R::RankDeficient,
            },
            (C::Apply, _) => match self.ident.estimate() {
                RhoGEstimate::Ready(r) => self.apply_rho_g(RhoGSource::Identified, r),
                RhoGEstimate::RankDeficient { .. } => R::RankDeficient,
            },
            (C::Reset, _) => {
                let Ok(fresh) = fresh_identifier() else {
                    return R::Rejected;
                };
                self.ident = fresh;
                if let Phase::Pose(p) = &mut self.phase {
                    p.capture = Capture::NONE;
                }
                self.apply_rho_g(RhoGSource::Model, Vector3::zeros())
            }
        }
    }

    /// The feedforward's rho_g from `source` (the rows rho_g_1..3 = `rho_g` for
    /// `Identified`), the laws rebuilt with it; a value the rows refuse changes nothing.
    fn apply_rho_g(&mut self, source: RhoGSource, rho_g: Vector3<f32>) -> RrpPoseReason {
        let mut rows = self.rows;
        rows.rho_g_source = source;
        if source == RhoGSource::Identified {
            for (&id, &v) in RHO_G_ROWS.iter().zip(rho_g.iter()) {
                if rows.set(id, v).is_err() {
                    return RrpPoseReason::Rejected;
                }
            }
        }
        match Laws::new(self.params, &self.cfg, &rows) {
            Ok(laws) => {
                self.laws = laws;
                self.rows = rows;
                RrpPoseReason::None
            }
            Err(_) => RrpPoseReason::Rejected,
        }
    }

    /// The identification as `RrpPoseReport` carries it: the estimate when the poses
    /// determine rho_g (else 0) with their rank, the last command and its reason, the state.
    pub fn pose_report(&self) -> RrpPoseReport {
        let (rank, rho) = match self.ident.estimate() {
            RhoGEstimate::Ready(r) => (3, r),
            // rank <= 2
            #[allow(clippy::cast_possible_truncation)]
            RhoGEstimate::RankDeficient { rank, .. } => (rank.min(2) as u8, Vector3::zeros()),
        };
        let state = match &self.phase {
            Phase::Pose(p) => p.state(),
            _ => RrpPoseState::Idle,
        };
        RrpPoseReport {
            rho_g: [wire_rho(rho.x), wire_rho(rho.y), wire_rho(rho.z)],
            command: self.last.0,
            reason: self.last.1,
            state,
            rank,
            applied: self.rows.rho_g_source == RhoGSource::Identified,
            // at most 63
            #[allow(clippy::cast_possible_truncation)]
            poses: self.ident.poses().min(63) as u8,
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
    // mutant: `>` -> `>=` in either maximum is equivalent (at a tie both are the same value)
    let m = if d1 > d2 { d1 } else { d2 };
    if m > d3 {
        m
    } else {
        d3
    }
}

impl Robot for RrpRobot {
    const JOINTS: usize = 3;
    const FIELDS: &'static [&'static [Field]] =
        &[RrpControl::FIELDS, RrpParams::FIELDS, RrpPoseRows::FIELDS];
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
        self.cfg
            .get(id)
            .or_else(|| self.params.get(id))
            .or_else(|| self.rows.get(id))
    }

    /// All or none; the poses taken are forgotten (module doc).
    fn set_params(&mut self, items: &[(u16, f32)]) -> Result<(), (u16, ParamResult)> {
        let (mut p, mut c, mut r) = (self.params, self.cfg, self.rows);
        for &(id, v) in items {
            if RrpPoseRows::field(id).is_some() {
                r.set(id, v).map_err(|e| (id, e.into()))?;
            } else {
                write_rows(&mut c, &mut p, &[(id, v)])?;
            }
        }
        let first = items.first().map_or(0, |i| i.0);
        *self = Self::with_rows(p, c, r).map_err(|_| (first, ParamResult::OutOfRange))?;
        Ok(())
    }

    fn command(&mut self, msg: &Message, state: NodeState) -> Option<Message> {
        match msg {
            Message::RrpPoseCommand(c) => Some(Message::RrpPoseReport(
                self.pose_command(c, state == NodeState::Run),
            )),
            _ => None,
        }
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
            self.enter(motion, Vector3::from(input.q))
        }
        .and_then(|()| self.law(&q, &qd, (&input.q, &input.qd)));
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
