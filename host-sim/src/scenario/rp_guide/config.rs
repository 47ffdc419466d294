//! The settings of an RP-guide run: the scenarios, the lambda source, [`RpGuideConfig`] with each
//! scenario's defaults, and their validation (each error names the setting, its CLI flag and
//! the value).
use anyhow::{bail, Context, Result};
use firmware::control::hybrid::{HybridConfig, HybridController, LambdaSource, Law};
use firmware::model::rp::{RpArm, RpParams};

use crate::plant::robots::{self, RpDescription};
use crate::plant::Plant;

/// The four scenarios of the RP arm on the guide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Scenario {
    /// Feedforward (19) from a consistent state (20)-(22).
    Nominal,
    /// Static push (23) at rest.
    Static,
    /// Feedback law (24) from initial errors on u and lambda.
    Feedback,
    /// Feedback law (24) on a plant whose parameters are off.
    Mismatch,
}

impl Scenario {
    /// The scenario's CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Nominal => "nominal",
            Self::Static => "static",
            Self::Feedback => "feedback",
            Self::Mismatch => "mismatch",
        }
    }
}

/// Where the controller's lambda_{k-1} comes from (CLI form of [`LambdaSource`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Source {
    /// The model, (12) premultiplied by E^T, with a backward-difference acceleration.
    Model,
    /// The force/torque sensor.
    Sensor,
}

impl Source {
    pub(crate) fn firmware(self) -> LambdaSource {
        match self {
            Self::Model => LambdaSource::Model,
            Self::Sensor => LambdaSource::Sensor,
        }
    }

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Model => "model",
            Self::Sensor => "sensor",
        }
    }
}

/// Settings of one run (SI units). [`RpGuideConfig::new`] gives each scenario's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RpGuideConfig {
    /// Which scenario.
    pub scenario: Scenario,
    /// Desired tangent velocity u_d (m/s).
    pub u_d: f64,
    /// Desired normal force lambda_d (N); lambda_0 of (23) in `static`.
    pub lambda_d: f64,
    /// Simulated time (s).
    pub duration: f64,
    /// Control rate 1 / T_c (Hz).
    pub rate: f64,
    /// Gain k_u (1/s).
    pub k_u: f64,
    /// Gain k_lambda (1/s).
    pub k_lambda: f64,
    /// Lambda feedback source.
    pub source: Source,
    /// Initial joint angle q1(0) (rad); q2(0) = L / (sin q1 + cos q1).
    pub q1_0: f64,
    /// Initial tangent velocity u(0) (m/s).
    pub u_0: f64,
    /// Relative parameter error f of the plant (I1, m2 times 1 + f; I2, d times 1 - f).
    pub mismatch: f64,
    /// Force sensor noise, standard deviation (N).
    pub force_noise: f64,
    /// Force sensor bias (N).
    pub force_bias: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// RK4 sub-steps of the plant per control period.
    pub substeps: usize,
    /// The controller's parameters (the plant's before the mismatch).
    pub params: RpDescription,
}

impl RpGuideConfig {
    /// Defaults of `scenario`: u_d = 0.2 m/s (0 in `static`), lambda_d = 0 N in `nominal` and
    /// 10 N otherwise, 2 s (1 s in `static`) at 1 kHz, k_u = 10 1/s, k_lambda = 20 1/s,
    /// q1(0) = pi/4, [`Plant::DEFAULT_SUBSTEPS`] RK4 sub-steps; `feedback` and `mismatch` start
    /// at rest (e_u(0) = 0.2 m/s) without pushing (e_lambda(0) = 10 N); `mismatch` has f = 20 %
    /// and the force sensor (noise 0.02 N).
    pub fn new(scenario: Scenario) -> Self {
        let base = Self {
            scenario,
            u_d: 0.2,
            lambda_d: 10.0,
            duration: 2.0,
            rate: 1000.0,
            k_u: 10.0,
            k_lambda: 20.0,
            source: Source::Model,
            q1_0: core::f64::consts::FRAC_PI_4,
            u_0: 0.0,
            mismatch: 0.0,
            force_noise: 0.0,
            force_bias: 0.0,
            seed: 1,
            substeps: Plant::<2>::DEFAULT_SUBSTEPS,
            params: RpDescription::default(),
        };
        match scenario {
            Scenario::Nominal => Self {
                lambda_d: 0.0,
                u_0: 0.2,
                ..base
            },
            Scenario::Static => Self {
                u_d: 0.0,
                duration: 1.0,
                ..base
            },
            Scenario::Feedback => base,
            Scenario::Mismatch => Self {
                mismatch: 0.2,
                source: Source::Sensor,
                force_noise: 0.02,
                ..base
            },
        }
    }

    /// Control period T_c (s).
    pub fn t_c(&self) -> f64 {
        1.0 / self.rate
    }

    /// Control periods of the run ([`super::super::ticks`]).
    pub fn ticks(&self) -> Result<usize> {
        super::super::ticks(self.rate, self.duration)
    }

    /// Checks every setting before a run: finite values, noise >= 0, |mismatch| < 1 with a
    /// valid plant, at least one tick, a controller that accepts the gains. Errors name the
    /// setting, its CLI flag and the value.
    pub fn check(&self) -> Result<()> {
        let finite = [
            ("u_d", "--u-d", self.u_d),
            ("lambda_d", "--lambda-d", self.lambda_d),
            ("k_u", "--k-u", self.k_u),
            ("k_lambda", "--k-lambda", self.k_lambda),
            ("q1_0", "--q1", self.q1_0),
            ("u_0", "--u0", self.u_0),
            ("force_bias", "--force-bias", self.force_bias),
        ];
        for (name, flag, v) in finite {
            if !v.is_finite() {
                bail!("{name} = {v} (flag {flag}): must be finite");
            }
        }
        if !(self.force_noise.is_finite() && self.force_noise >= 0.0) {
            bail!(
                "force_noise = {} N (flag --force-noise): must be finite and >= 0",
                self.force_noise
            );
        }
        if !(self.mismatch.is_finite() && self.mismatch.abs() < 1.0) {
            bail!(
                "mismatch = {} (flag --mismatch): the relative error must lie in (-1, 1)",
                self.mismatch
            );
        }
        if self.substeps == 0 {
            bail!("substeps = 0 (flag --substeps): must be >= 1");
        }
        self.ticks()?;
        robots::rp(&self.plant_params()?).with_context(|| {
            format!(
                "mismatch = {} (flag --mismatch) gives a plant that is not physical",
                self.mismatch
            )
        })?;
        self.controller()?;
        Ok(())
    }

    /// In `nominal` and `static` the initial state matches the reference; in `static` the
    /// velocity is zero.
    pub(crate) fn initial_u(&self) -> f64 {
        match self.scenario {
            Scenario::Nominal => self.u_d,
            Scenario::Static => 0.0,
            Scenario::Feedback | Scenario::Mismatch => self.u_0,
        }
    }

    pub(crate) fn law(&self) -> Law {
        match self.scenario {
            Scenario::Nominal | Scenario::Static => Law::Feedforward,
            Scenario::Feedback | Scenario::Mismatch => Law::Feedback,
        }
    }

    /// The plant's description: the controller's, with the mismatch applied.
    pub fn plant_params(&self) -> Result<RpDescription> {
        let f = self.mismatch;
        robots::scale(
            &self.params,
            &[
                ("I1", 1.0 + f),
                ("I2", 1.0 - f),
                ("m2", 1.0 + f),
                ("d", 1.0 - f),
            ],
        )
        .with_context(|| format!("mismatch = {f} (flag --mismatch)"))
    }

    /// The firmware's controller of this run (f32; the gains validated by the firmware).
    #[allow(clippy::cast_possible_truncation)] // the firmware is f32 by design
    pub fn controller(&self) -> Result<HybridController> {
        let p = &self.params;
        let arm = RpArm::new(RpParams {
            i1: p.i1 as f32,
            i2: p.i2 as f32,
            m2: p.m2 as f32,
            d: p.d as f32,
            l: p.l as f32,
        })?;
        let cfg = HybridConfig {
            t_c: self.t_c() as f32,
            k_u: self.k_u as f32,
            k_lambda: self.k_lambda as f32,
            law: self.law(),
            lambda_source: self.source.firmware(),
            ..HybridConfig::default()
        };
        HybridController::new(arm, cfg).with_context(|| {
            format!(
                "the controller refuses k_u = {} 1/s, k_lambda = {} 1/s at {} Hz (flags --k-u, \
                 --k-lambda, --rate)",
                self.k_u, self.k_lambda, self.rate
            )
        })
    }
}
