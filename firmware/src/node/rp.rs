//! The RP arm on the guide (seed Ex. 3) as a node [`Robot`]: the hybrid force/velocity
//! controller ([`HybridController`]: nominal torque (19), static torque (23), feedback law (24))
//! with its parameters behind ids.
//!
//! lambda(0^-) for the first step of the model source: the drives apply no torque before Run,
//! so it is the model's lambda (18) at the first sample with tau = 0 (what the in-process
//! scenario sets too).
use nalgebra::Vector2;

use super::params::{integer, real};
use super::robot::{Robot, RobotInput, RobotOutput};
use crate::control::hybrid::{
    Fault, ForceSample, HybridConfig, HybridController, HybridInput, LambdaSource, Law,
};
use crate::error::ModelError;
use crate::model::rp::{RpArm, RpParams};
use crate::protocol::{FaultCode, ParamResult, MAX_JOINTS};

/// Parameter ids of the RP robot (values in SI units).
pub mod param {
    /// Control period T_c (s), (0, 1].
    pub const T_C: u16 = 0x0010;
    /// Velocity gain k_u (1/s) of (24), 0 < k_u T_c < 2.
    pub const K_U: u16 = 0x0011;
    /// Force gain k_lambda (1/s) of (24), 0 < k_lambda T_c < 2.
    pub const K_LAMBDA: u16 = 0x0012;
    /// Lambda source: 0 model (18) with one-step delay, 1 force sensor.
    pub const LAMBDA_SOURCE: u16 = 0x0013;
    /// Law: 0 feedforward (19)/(23), 1 feedback (24).
    pub const LAW: u16 = 0x0014;
    /// Torque limit of joint 1 (N m), > 0.
    pub const TAU_MAX_1: u16 = 0x0015;
    /// Force limit of joint 2 (N), > 0.
    pub const TAU_MAX_2: u16 = 0x0016;
    /// Largest force-sample age in periods (sensor source), integer >= 1.
    pub const MAX_FORCE_AGE: u16 = 0x0017;
    /// I1 (kg m^2) of the model.
    pub const I1: u16 = 0x0020;
    /// I2 (kg m^2).
    pub const I2: u16 = 0x0021;
    /// m2 (kg).
    pub const M2: u16 = 0x0022;
    /// d (m).
    pub const D: u16 = 0x0023;
    /// L (m), the guide x + y = L.
    pub const L: u16 = 0x0024;
}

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

fn source_code(s: LambdaSource) -> f32 {
    match s {
        LambdaSource::Model => 0.0,
        LambdaSource::Sensor => 1.0,
    }
}

fn law_code(l: Law) -> f32 {
    match l {
        Law::Feedforward => 0.0,
        Law::Feedback => 1.0,
    }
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

    /// Writes one item into candidate copies (range checks of single values only; the
    /// combined checks are `HybridConfig::validate` and `RpArm::new`).
    fn apply(p: &mut RpParams, c: &mut HybridConfig, id: u16, v: f32) -> Result<(), ParamResult> {
        let any = |v: f32| real(v, -1.0e6, 1.0e6);
        match id {
            param::T_C => c.t_c = any(v)?,
            param::K_U => c.k_u = any(v)?,
            param::K_LAMBDA => c.k_lambda = any(v)?,
            param::LAMBDA_SOURCE => {
                c.lambda_source = match integer(v, 0, 1)? {
                    0 => LambdaSource::Model,
                    _ => LambdaSource::Sensor,
                }
            }
            param::LAW => {
                c.law = match integer(v, 0, 1)? {
                    0 => Law::Feedforward,
                    _ => Law::Feedback,
                }
            }
            param::TAU_MAX_1 => c.tau_max_1 = any(v)?,
            param::TAU_MAX_2 => c.tau_max_2 = any(v)?,
            param::MAX_FORCE_AGE => c.max_force_age = integer(v, 1, 10_000)?,
            param::I1 => p.i1 = any(v)?,
            param::I2 => p.i2 = any(v)?,
            param::M2 => p.m2 = any(v)?,
            param::D => p.d = any(v)?,
            param::L => p.l = any(v)?,
            _ => return Err(ParamResult::UnknownParam),
        }
        Ok(())
    }
}

fn fault_code(f: Fault) -> FaultCode {
    match f {
        Fault::NonFiniteInput | Fault::NonFiniteOutput => FaultCode::NonFinite,
        Fault::StaleJoints | Fault::StaleForce => FaultCode::Watchdog,
        Fault::Singular | Fault::AngleOutOfRange => FaultCode::Model,
    }
}

impl Robot for RpRobot {
    const JOINTS: usize = 2;
    const GAIN_IDS: Option<[u16; 2]> = Some([param::K_U, param::K_LAMBDA]);
    const LAMBDA_SOURCE_ID: Option<u16> = Some(param::LAMBDA_SOURCE);

    fn period_s(&self) -> f32 {
        self.cfg.t_c
    }

    fn param(&self, id: u16) -> Option<f32> {
        let (p, c) = (&self.params, &self.cfg);
        #[allow(clippy::cast_precision_loss)] // max_force_age <= 10000
        Some(match id {
            param::T_C => c.t_c,
            param::K_U => c.k_u,
            param::K_LAMBDA => c.k_lambda,
            param::LAMBDA_SOURCE => source_code(c.lambda_source),
            param::LAW => law_code(c.law),
            param::TAU_MAX_1 => c.tau_max_1,
            param::TAU_MAX_2 => c.tau_max_2,
            param::MAX_FORCE_AGE => c.max_force_age as f32,
            param::I1 => p.i1,
            param::I2 => p.i2,
            param::M2 => p.m2,
            param::D => p.d,
            param::L => p.l,
            _ => return None,
        })
    }

    fn set_params(&mut self, items: &[(u16, f32)]) -> Result<(), (u16, ParamResult)> {
        let (mut p, mut c) = (self.params, self.cfg);
        for &(id, v) in items {
            Self::apply(&mut p, &mut c, id, v).map_err(|e| (id, e))?;
        }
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
    fn step(&mut self, input: &RobotInput) -> RobotOutput {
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
            u_d: input.setpoint.u_d,
            lambda_d: input.setpoint.lambda_d,
            force: input.force.map(|(lambda, seq)| ForceSample { lambda, seq }),
        });
        self.telemetry = [
            input.setpoint.u_d - out.e_u,
            out.e_u,
            out.lambda_fb,
            out.e_lambda,
        ];
        RobotOutput {
            tau: [out.tau.x, out.tau.y, 0.0],
            fault: out.fault.map(fault_code),
        }
    }

    fn telemetry(&self) -> Option<[f32; 4]> {
        Some(self.telemetry)
    }

    fn tau_max(&self) -> [f32; MAX_JOINTS] {
        [self.cfg.tau_max_1, self.cfg.tau_max_2, 0.0]
    }
}
