//! The in-process RP-guide loop: the plant ([`super::plant`]), the force sensor (the plant's
//! lambda through [`sensors::Noise`]: bias plus white Gaussian noise), the firmware's
//! [`HybridController`].
use anyhow::{bail, Context, Result};
use firmware::control::hybrid::{ForceSample, HybridController, HybridInput, HybridOutput};
use nalgebra::Vector2;

use super::analysis::COLUMNS;
use super::plant::{initial_plant, step_plant};
use super::RpGuideConfig;
use crate::plant::Plant;
use crate::scenario::ClosedLoop;
use crate::sensors::{Noise, Stage};

/// The RP loop: plant, force sensor, firmware controller.
pub(crate) struct RpLoop {
    cfg: RpGuideConfig,
    pub(crate) plant: Plant<2>,
    controller: HybridController,
    sensor: Noise,
    k: u32,
    last_meas: f32,
}

impl RpLoop {
    pub(crate) fn new(cfg: &RpGuideConfig) -> Result<Self> {
        let plant = initial_plant(cfg)?;
        let (q0, qd0) = plant.state();
        let mut controller = cfg.controller()?;
        // lambda(0^-): before the first step the drives apply no torque; what the controller's
        // model says about that state (for the model source).
        #[allow(clippy::cast_possible_truncation)]
        let (qf, qdf) = (q0.map(|x| x as f32), qd0.map(|x| x as f32));
        let lambda_prev = controller
            .arm()
            .lambda(&qf, &qdf, &Vector2::zeros())
            .context("lambda(0^-) from the controller's model")?;
        controller.set_initial_lambda(lambda_prev)?;
        let sensor = Noise::new(cfg.force_noise, cfg.force_bias, cfg.seed)
            .context("the force sensor (flags --force-noise, --force-bias)")?;
        Ok(Self {
            cfg: *cfg,
            plant,
            controller,
            sensor,
            k: 0,
            last_meas: 0.0,
        })
    }
}

impl ClosedLoop for RpLoop {
    type Sample = HybridInput;
    type Command = HybridOutput;

    fn columns(&self) -> Vec<&'static str> {
        COLUMNS.to_vec()
    }

    #[allow(clippy::cast_possible_truncation)]
    fn sense(&mut self) -> Result<HybridInput> {
        let (q, qd) = self.plant.state();
        // the force sensor reads the plant's lambda at t_k^-, produced by tau_{k-1}
        let lambda = self.plant.lambda().context("the plant has no constraint")?;
        let force = ForceSample {
            lambda: self.sensor.apply(lambda) as f32,
            seq: self.k.wrapping_add(1),
        };
        self.last_meas = force.lambda;
        Ok(HybridInput {
            q: q.map(|x| x as f32),
            qd: qd.map(|x| x as f32),
            joint_seq: self.k,
            u_d: self.cfg.u_d as f32,
            lambda_d: self.cfg.lambda_d as f32,
            force: Some(force),
        })
    }

    fn control(&mut self, sample: &HybridInput) -> Result<HybridOutput> {
        let out = self.controller.step(sample);
        match out.fault {
            Some(f) => bail!("tick {}: {f}", self.k),
            None => Ok(out),
        }
    }

    fn actuate(&mut self, out: &HybridOutput, row: &mut Vec<f64>) -> Result<()> {
        let tau = out.tau.map(f64::from);
        row.extend_from_slice(&step_plant(&mut self.plant, &self.cfg, &tau)?);
        row.extend_from_slice(&[
            f64::from(self.last_meas),
            f64::from(out.lambda_fb),
            f64::from(out.z),
            f64::from(u8::from(out.windup_hold)),
        ]);
        self.k = self.k.wrapping_add(1);
        Ok(())
    }
}
