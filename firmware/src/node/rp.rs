//! The RP arm on the guide (seed Ex. 3) as a node [`Robot`]: the hybrid force/velocity
//! controller ([`HybridController`]: nominal torque (19), static torque (23), feedback law (24))
//! with its parameters behind the wire ids of its description ([`HybridConfig`], [`RpParams`]
//! rows; docs/parameters.md).
//!
//! lambda(0^-) for the first step of the model source: the drives apply no torque before Run,
//! so it is the model's lambda (18) at the first sample with tau = 0 (what the in-process
//! scenario sets too).
use nalgebra::Vector2;

use super::robot::{write_rows, ParamWrites, Robot, RobotInput, RobotOutput, TaskTelemetry};
use crate::config::{self, Described, Field};
use crate::control::hybrid::{Fault, ForceSample, HybridConfig, HybridController, HybridInput};
use crate::error::ModelError;
use crate::model::rp::{RpArm, RpParams};
use crate::protocol::{FaultCode, Message, ParamResult, Setpoint, MAX_JOINTS};

/// Wire id of k_u (the `Gains` message's first value), from the description.
const K_U: u16 = config::id_of(HybridConfig::FIELDS, "k_u");
/// Wire id of k_lambda (the `Gains` message's second value).
const K_LAMBDA: u16 = config::id_of(HybridConfig::FIELDS, "k_lambda");
/// Wire id of the lambda source (the `LambdaSourceSelect` message).
const LAMBDA_SOURCE: u16 = config::id_of(HybridConfig::FIELDS, "lambda_source");

/// The RP hybrid controller behind the node's parameter interface.
#[derive(Debug, Clone)]
pub struct RpRobot {
    params: RpParams,
    cfg: HybridConfig,
    ctl: HybridController,
    first: bool,
    /// (u, e_u, lambda, e_lambda) of the last step.
    telemetry: [f32; 4],
}

impl RpRobot {
    /// A robot with model `params` and controller settings `cfg` (both validated).
    pub fn new(params: RpParams, cfg: HybridConfig) -> Result<Self, ModelError> {
        let ctl = HybridController::new(RpArm::new(params)?, cfg)?;
        Ok(Self {
            params,
            cfg,
            ctl,
            first: true,
            telemetry: [0.0; 4],
        })
    }

    /// The controller settings in force.
    pub fn config(&self) -> &HybridConfig {
        &self.cfg
    }

    /// The model parameters in force.
    pub fn params(&self) -> &RpParams {
        &self.params
    }
}

fn fault_code(f: Fault) -> FaultCode {
    match f {
        Fault::NonFiniteInput | Fault::NonFiniteOutput => FaultCode::NonFinite,
        Fault::StaleJoints => FaultCode::Watchdog,
        Fault::StaleForce => FaultCode::ForceStale,
        Fault::Singular | Fault::AngleOutOfRange => FaultCode::Model,
        Fault::OffGuide => FaultCode::ConstraintResidual,
    }
}

impl Robot for RpRobot {
    const JOINTS: usize = 2;
    const FIELDS: &'static [&'static [Field]] = &[HybridConfig::FIELDS, RpParams::FIELDS];
    type Setpoint = Setpoint;
    const NO_SETPOINT: Setpoint = Setpoint {
        u_d: 0.0,
        lambda_d: 0.0,
    };
    type Telemetry = TaskTelemetry;

    #[inline(always)]
    fn setpoint_of(msg: &Message) -> Option<Setpoint> {
        match msg {
            Message::Setpoint(sp) => Some(*sp),
            _ => None,
        }
    }

    fn param_writes(msg: &Message) -> Option<ParamWrites> {
        let items: &[(u16, f32)] = match msg {
            Message::Gains(g) => &[(K_U, g.k_u), (K_LAMBDA, g.k_lambda)],
            Message::LambdaSource(s) => &[(LAMBDA_SOURCE, f32::from(s.source.code()))],
            _ => return None,
        };
        ParamWrites::from_slice(items).ok()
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
        // the checks that combine fields: k T_c < 2 and the model's constructor
        let first = items.first().map_or(0, |i| i.0);
        let ctl = RpArm::new(p)
            .and_then(|arm| HybridController::new(arm, c))
            .map_err(|_| (first, ParamResult::OutOfRange))?;
        *self = Self {
            params: p,
            cfg: c,
            ctl,
            first: true,
            telemetry: [0.0; 4],
        };
        Ok(())
    }

    fn start(&mut self) {
        self.ctl.reset();
        self.first = true;
    }

    /// Inlined into the node tick (with the law, [`HybridController::step_inlined`]).
    #[inline(always)]
    fn step(&mut self, input: &RobotInput<Setpoint>) -> RobotOutput {
        self.step_on(input, &input.setpoint)
    }

    #[inline(always)]
    fn telemetry(&self) -> Option<TaskTelemetry> {
        Some(TaskTelemetry(self.telemetry))
    }

    fn tau_max(&self) -> [f32; MAX_JOINTS] {
        [self.cfg.tau_max_1, self.cfg.tau_max_2, 0.0]
    }

    /// The slew limits of [`HybridConfig`] (`u_d_rate_max`, `lambda_d_rate_max`).
    fn slew(&self, current: &Setpoint, target: &Setpoint, periods: u32) -> (Setpoint, bool) {
        let ((u_d, lambda_d), done) = self.cfg.slew(
            (current.u_d, current.lambda_d),
            (target.u_d, target.lambda_d),
            periods,
        );
        (Setpoint { u_d, lambda_d }, done)
    }
}

impl RpRobot {
    /// One step on set-point `sp`, for any input type (the run-time robot choice,
    /// [`super::select`], passes its own); inlined into the node tick.
    #[inline(always)]
    pub(crate) fn step_on<S>(&mut self, input: &RobotInput<S>, sp: &Setpoint) -> RobotOutput {
        let [q1, q2, _] = input.q;
        let [qd1, qd2, _] = input.qd;
        let (q, qd) = (Vector2::new(q1, q2), Vector2::new(qd1, qd2));
        if self.first {
            // lambda(0^-): no torque before Run. A refused state faults in `step` below.
            if let Ok(l0) = self.ctl.arm().lambda(&q, &qd, &Vector2::zeros()) {
                // finite by construction of `lambda`
                let _ = self.ctl.set_initial_lambda(l0);
            }
            self.first = false;
        }
        let out = self.ctl.step_inlined(&HybridInput {
            q,
            qd,
            joint_seq: input.sample,
            u_d: sp.u_d,
            lambda_d: sp.lambda_d,
            force: input.force.map(|(lambda, seq)| ForceSample { lambda, seq }),
        });
        self.telemetry = [out.u, out.e_u, out.lambda_fb, out.e_lambda];
        RobotOutput {
            tau: [out.tau.x, out.tau.y, 0.0],
            fault: out.fault.map(fault_code),
        }
    }
}
