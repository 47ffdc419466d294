//! Closed-loop scenarios of the RP arm on the guide x + y = L (seed Ex. 3): the firmware's
//! `f32` [`HybridController`] against the independent `f64` plant ([`crate::plant`]: rigid-body
//! chain, guide through the KKT system, RK4 sub-steps, projection |h| <= 1e-9 m).
//!
//! Scenarios ([`Scenario`]):
//! - `nominal`: consistent initial state (20)-(22), feedforward torque tau_d of (19): u stays at
//!   u_d, lambda at 0;
//! - `static`: at rest, tau_0 of (23) with lambda_0 = lambda_d: the arm stays put, lambda = lambda_0;
//! - `feedback`: initial errors on u and lambda, law (24): both errors decay, at rates compared
//!   with k_u, k_lambda and the discrete-time factor (1 - k T_c) per step;
//! - `mismatch`: the plant's I1, m2 off by +f and I2, d by -f (default f = 20 %): with the force
//!   sensor lambda still reaches lambda_d (integral action); with the model-based lambda a bias
//!   remains.
//!
//! Quantities computed on the plant side never use the firmware's closed forms: the tangent
//! velocity is u = (xdot - ydot) / 2 (which equals D(q) qdot of (14)) from the plant's tool
//! Jacobian, lambda and h(q) are the plant's own.
use std::time::Instant;

use anyhow::{bail, Context, Result};
use firmware::control::hybrid::{
    ForceSample, HybridConfig, HybridController, HybridInput, HybridOutput, LambdaSource, Law,
};
use firmware::model::rp::{RpArm, RpParams};
use nalgebra::{Matrix2, Vector2, Vector3};
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use super::{fit_decay, run, ClosedLoop, Summary};
use crate::output::{PlotSpec, Table};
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
    fn firmware(self) -> LambdaSource {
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
    /// q1(0) = pi/4; `feedback` and `mismatch` start at rest (e_u(0) = 0.2 m/s) without pushing
    /// (e_lambda(0) = 10 N); `mismatch` has f = 20 % and the force sensor (noise 0.02 N).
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

    /// In `nominal` and `static` the initial state matches the reference; in `static` the
    /// velocity is zero.
    fn initial_u(&self) -> f64 {
        match self.scenario {
            Scenario::Nominal => self.u_d,
            Scenario::Static => 0.0,
            Scenario::Feedback | Scenario::Mismatch => self.u_0,
        }
    }

    fn law(&self) -> Law {
        match self.scenario {
            Scenario::Nominal | Scenario::Static => Law::Feedforward,
            Scenario::Feedback | Scenario::Mismatch => Law::Feedback,
        }
    }

    /// The plant's description: the controller's, with the mismatch applied.
    pub fn plant_params(&self) -> Result<RpDescription> {
        let f = self.mismatch;
        Ok(robots::scale(
            &self.params,
            &[
                ("I1", 1.0 + f),
                ("I2", 1.0 - f),
                ("m2", 1.0 + f),
                ("d", 1.0 - f),
            ],
        )?)
    }

    /// The firmware controller of this run (its model and settings; the HIL writes them into the
    /// node).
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
        Ok(HybridController::new(arm, cfg)?)
    }
}

/// Names of the run table's columns (lambda is the plant's true multiplier at t_k under the
/// torque applied from t_k; `lambda_end` the plant's at t_{k+1}^- under the same torque).
pub const COLUMNS: [&str; 17] = [
    "t",
    "q1",
    "q2",
    "qd1",
    "qd2",
    "u",
    "lambda",
    "lambda_end",
    "e_u",
    "e_lambda",
    "tau1",
    "tau2",
    "h",
    "lambda_meas",
    "lambda_fb",
    "z",
    "windup_hold",
];

/// The plots written by `--out`.
pub fn plots() -> Vec<PlotSpec> {
    vec![
        PlotSpec::over_time("u.png", "tangent velocity u", &["u"], "u [m/s]"),
        PlotSpec::over_time(
            "lambda.png",
            "normal force lambda (plant)",
            &["lambda"],
            "lambda [N]",
        ),
        PlotSpec::over_time(
            "e_u.png",
            "velocity error e_u = u_d - u",
            &["e_u"],
            "e_u [m/s]",
        )
        .log_abs(),
        PlotSpec::over_time(
            "e_lambda.png",
            "force error e_lambda = lambda_d - lambda",
            &["e_lambda"],
            "e_lambda [N]",
        )
        .log_abs(),
        PlotSpec::over_time(
            "tau.png",
            "joint torque / force",
            &["tau1", "tau2"],
            "tau [N m, N]",
        ),
        PlotSpec::over_time("h.png", "constraint h(q) = x + y - L", &["h"], "h [m]"),
    ]
}

/// The plant of `cfg` (its parameters with the mismatch, the guide as constraint, its
/// substeps) at q1(0) on the guide, q2(0) = L / (sin q1 + cos q1), moving with the scenario's
/// initial tangent velocity (qdot(0) with A qdot = 0 and u = u(0), (21), (22), from the plant's
/// own Jacobian). Shared by the in-process loop and the HIL plant device.
pub(crate) fn initial_plant(cfg: &RpGuideConfig) -> Result<Plant<2>> {
    let pp = cfg.plant_params()?;
    let chain = robots::rp(&pp)?;
    let guide = robots::rp_guide(&pp)?;
    let sigma = cfg.q1_0.sin() + cfg.q1_0.cos();
    if sigma.is_nan() || sigma <= 1e-3 {
        bail!("q1(0) = {} rad has no point on the guide", cfg.q1_0);
    }
    let q0 = Vector2::new(cfg.q1_0, pp.l / sigma);
    // build once at rest to get the Jacobian, then set the guide velocity
    let mut plant =
        Plant::new(chain, Some(guide), (q0, Vector2::zeros()))?.with_substeps(cfg.substeps)?;
    let qd0 = guide_velocity(&plant, &q0, cfg.initial_u())?;
    plant.set_state(q0, qd0)?;
    Ok(plant)
}

/// Advances the plant by one control period under `tau` (zero-order hold) and returns the
/// plant's columns of that period (the first 13 of [`COLUMNS`], t to h, at its start; lambda
/// also at its end). Shared by the in-process loop and the HIL plant device, which add the
/// controller's 4 columns.
pub(crate) fn step_plant(
    plant: &mut Plant<2>,
    cfg: &RpGuideConfig,
    tau: &Vector2<f64>,
) -> Result<[f64; 13]> {
    let (q, qd) = plant.state();
    let lambda = plant
        .accel(tau)?
        .lambda
        .context("the plant has no constraint")?;
    let (_, u) = guide_rates(plant);
    let h = plant.h().unwrap_or(f64::NAN);
    let t = plant.time();
    plant.step(tau, cfg.t_c())?;
    let lambda_end = plant.lambda().unwrap_or(f64::NAN);
    Ok([
        t,
        q.x,
        q.y,
        qd.x,
        qd.y,
        u,
        lambda,
        lambda_end,
        cfg.u_d - u,
        cfg.lambda_d - lambda,
        tau.x,
        tau.y,
        h,
    ])
}

/// The tool's velocity decomposed along the guide at the plant's current state: returns
/// (A qdot, u) with A qdot = xdot + ydot (normal) and u = (xdot - ydot) / 2 (= D(q) qdot of
/// (14)), from the plant's tool Jacobian (already evaluated at the end of the last step).
fn guide_rates(plant: &Plant<2>) -> (f64, f64) {
    let (_, qd) = plant.state();
    let pd: Vector3<f64> = plant.dynamics().tool_jacobian() * qd;
    (pd.x + pd.y, 0.5 * (pd.x - pd.y))
}

/// Joint velocity with A qdot = 0 and u = u0 at q, from the plant's Jacobian ((21), (22)).
fn guide_velocity(plant: &Plant<2>, q: &Vector2<f64>, u0: f64) -> Result<Vector2<f64>> {
    let j = plant.chain().at(q)?.tool_jacobian();
    let rows = Matrix2::new(
        j[(0, 0)] + j[(1, 0)],
        j[(0, 1)] + j[(1, 1)],
        j[(0, 0)] - j[(1, 0)],
        j[(0, 1)] - j[(1, 1)],
    );
    rows.lu()
        .solve(&Vector2::new(0.0, 2.0 * u0))
        .context("the guide's velocity map is singular at q(0)")
}

/// Force sensor: the plant's lambda plus a bias and white Gaussian noise.
struct ForceSensor {
    bias: f64,
    noise: Option<Normal<f64>>,
    rng: StdRng,
    seq: u32,
}

impl ForceSensor {
    fn new(cfg: &RpGuideConfig) -> Result<Self> {
        let noise = if cfg.force_noise > 0.0 {
            Some(Normal::new(0.0, cfg.force_noise).context("force noise")?)
        } else {
            None
        };
        Ok(Self {
            bias: cfg.force_bias,
            noise,
            rng: StdRng::seed_from_u64(cfg.seed),
            seq: 0,
        })
    }

    #[allow(clippy::cast_possible_truncation)]
    fn read(&mut self, lambda: f64) -> ForceSample {
        let n = self.noise.map_or(0.0, |d| d.sample(&mut self.rng));
        self.seq = self.seq.wrapping_add(1);
        ForceSample {
            lambda: (lambda + self.bias + n) as f32,
            seq: self.seq,
        }
    }
}

/// The RP loop: plant, sensors, firmware controller.
struct RpLoop {
    cfg: RpGuideConfig,
    plant: Plant<2>,
    controller: HybridController,
    sensor: ForceSensor,
    k: u32,
    last_meas: f32,
}

impl RpLoop {
    fn new(cfg: &RpGuideConfig) -> Result<Self> {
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
        Ok(Self {
            cfg: *cfg,
            plant,
            controller,
            sensor: ForceSensor::new(cfg)?,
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
        let force = self.sensor.read(lambda);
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

/// One run: the table of every tick and its summary.
#[derive(Debug, Clone)]
pub struct RpGuideRun {
    /// Every tick (columns [`COLUMNS`]).
    pub table: Table,
    /// Scalar results (see [`simulate`]).
    pub summary: Summary,
    /// |h(q)| after the last plant step (m) (the table holds h at the start of each tick).
    pub h_final: f64,
}

#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
fn ticks(cfg: &RpGuideConfig) -> Result<usize> {
    if !(cfg.rate.is_finite() && cfg.rate > 0.0 && cfg.duration.is_finite() && cfg.duration > 0.0) {
        bail!(
            "rate ({} Hz) and duration ({} s) must be > 0",
            cfg.rate,
            cfg.duration
        );
    }
    let n = (cfg.duration * cfg.rate).round();
    if n > 1e8 {
        bail!("{n} ticks is too many");
    }
    Ok(n as usize)
}

/// Largest |x| of `col` over the rows with `t >= t0`.
fn max_abs_after(table: &Table, col: &str, t0: f64) -> Result<f64> {
    let t = table.require("t")?;
    Ok(table
        .require(col)?
        .iter()
        .zip(t)
        .filter(|(_, &ti)| ti >= t0)
        .fold(0.0_f64, |m, (v, _)| m.max(v.abs())))
}

/// Mean of `col` over the rows with `t >= t0`.
fn mean_after(table: &Table, col: &str, t0: f64) -> Result<f64> {
    let t = table.require("t")?;
    let (s, n) = table
        .require(col)?
        .iter()
        .zip(t)
        .filter(|(_, &ti)| ti >= t0)
        .fold((0.0, 0.0), |(s, n), (v, _)| (s + v, n + 1.0));
    Ok(if n > 0.0 { s / n } else { f64::NAN })
}

/// Runs one scenario. The summary holds: `scenario`, `lambda_source`, `rate_hz`, `duration_s`,
/// `mismatch`, `final_e_u`, `final_e_lambda`, `max_abs_e_u`, `max_abs_e_lambda` (over lambda and
/// lambda_end), `max_abs_h`, `max_abs_tau1`, `max_abs_tau2`; for `static` `max_drift_q1`,
/// `max_drift_q2`, `max_rel_lambda_error`; for `feedback`/`mismatch` the fitted decay rates
/// `rate_u`, `rate_lambda` (1/s) with `k_u`, `k_lambda`, the per-step factors `step_factor_u`,
/// `step_factor_lambda` (= exp(-rate T_c)) against `1 - k T_c`, the tail means
/// `bias_e_u`, `bias_e_lambda` and `max_abs_e_lambda_after_1s`. Last come the speed of the
/// closed loop (set-up and ticks, not this summary): `wall_time_s`, `real_time_factor`
/// (simulated s per wall-clock s) and `real_time`, the same as text
/// ("1234x (1 s simulated in 0.81 ms)").
pub fn simulate(cfg: &RpGuideConfig) -> Result<RpGuideRun> {
    let n = ticks(cfg)?;
    let start = Instant::now();
    let mut lp = RpLoop::new(cfg)?;
    let table = run(&mut lp, n)?;
    let wall = start.elapsed().as_secs_f64();
    let h_final = lp.plant.h().unwrap_or(f64::NAN).abs();
    let mut summary = summarize(cfg, &table, h_final)?;
    let factor = cfg.duration / wall;
    summary
        .num("wall_time_s", wall)
        .num("real_time_factor", factor)
        .text("real_time", &real_time_text(factor));
    Ok(RpGuideRun {
        table,
        summary,
        h_final,
    })
}

/// "1234x (1 s simulated in 0.81 ms)" for a real-time factor (simulated s per wall-clock s).
pub fn real_time_text(factor: f64) -> String {
    format!("{factor:.0}x (1 s simulated in {:.3} ms)", 1e3 / factor)
}

fn last(table: &Table, col: &str) -> Result<f64> {
    Ok(table.require(col)?.last().copied().unwrap_or(f64::NAN))
}

/// The summary of a run's table (the keys listed at [`simulate`]); `h_final` is |h| after the
/// last plant step. Shared by the in-process run and the HIL run over SocketCAN.
pub fn summarize(cfg: &RpGuideConfig, table: &Table, h_final: f64) -> Result<Summary> {
    let mut s = Summary::new();
    let t_c = cfg.t_c();
    s.text("scenario", cfg.scenario.name())
        .text("lambda_source", cfg.source.name())
        .num("rate_hz", cfg.rate)
        .num("duration_s", cfg.duration)
        .num("u_d", cfg.u_d)
        .num("lambda_d", cfg.lambda_d)
        .num("mismatch", cfg.mismatch)
        .num("final_e_u", last(table, "e_u")?)
        .num("final_e_lambda", last(table, "e_lambda")?)
        .num("max_abs_e_u", table.max_abs("e_u")?);
    let end_err = table
        .require("lambda_end")?
        .iter()
        .fold(0.0_f64, |m, l| m.max((cfg.lambda_d - l).abs()));
    s.num("max_abs_e_lambda", table.max_abs("e_lambda")?.max(end_err))
        .num("max_abs_h", table.max_abs("h")?.max(h_final))
        .num("max_abs_tau1", table.max_abs("tau1")?)
        .num("max_abs_tau2", table.max_abs("tau2")?);
    match cfg.scenario {
        Scenario::Nominal => {}
        Scenario::Static => {
            let drift = |col: &str| -> Result<f64> {
                let c = table.require(col)?;
                let c0 = c.first().copied().unwrap_or(f64::NAN);
                Ok(c.iter().fold(0.0_f64, |m, v| m.max((v - c0).abs())))
            };
            let rel = s.get("max_abs_e_lambda").unwrap_or(f64::NAN) / cfg.lambda_d.abs();
            s.num("max_drift_q1", drift("q1")?)
                .num("max_drift_q2", drift("q2")?)
                .num("max_rel_lambda_error", rel);
        }
        Scenario::Feedback | Scenario::Mismatch => {
            let t = table.require("t")?;
            let fit = |col: &str, rel_floor: f64, abs_floor: f64| -> Result<Option<f64>> {
                let e = table.require(col)?;
                let e0 = e.first().copied().unwrap_or(0.0).abs();
                let floor = (rel_floor * e0).max(abs_floor);
                Ok(fit_decay(t, e, 0.0, cfg.duration, floor).map(|f| f.rate))
            };
            // Floors: above the controller's f32 rounding (~1e-7 m/s, ~1e-4 N) and above the
            // steady e_u bias of the zero-order hold: -A(q_k)^T lambda held over a period has a
            // mean tangential component O(T_c lambda |Adot|) (~1e-4 m/s at 1 kHz, 10 N); with a
            // mismatch, above the remaining model bias.
            let (fu, fl) = if cfg.scenario == Scenario::Mismatch {
                (0.1, 0.05)
            } else {
                (1e-2, 1e-3)
            };
            let rate_u = fit("e_u", fu, 1e-6)?.unwrap_or(f64::NAN);
            let rate_l = fit("e_lambda", fl, 1e-3)?.unwrap_or(f64::NAN);
            let tail = 0.8 * cfg.duration;
            s.num("k_u", cfg.k_u)
                .num("rate_u", rate_u)
                .num("k_lambda", cfg.k_lambda)
                .num("rate_lambda", rate_l)
                .num("step_factor_u", (-rate_u * t_c).exp())
                .num("one_minus_k_u_t_c", 1.0 - cfg.k_u * t_c)
                .num("step_factor_lambda", (-rate_l * t_c).exp())
                .num("one_minus_k_lambda_t_c", 1.0 - cfg.k_lambda * t_c)
                .num("bias_e_u", mean_after(table, "e_u", tail)?)
                .num("bias_e_lambda", mean_after(table, "e_lambda", tail)?)
                .num(
                    "max_abs_e_lambda_after_1s",
                    max_abs_after(table, "e_lambda", 1.0)?,
                );
        }
    }
    Ok(s)
}

/// One row of [`sweep`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepRow {
    /// k_lambda T_c.
    pub k_lambda_t_c: f64,
    /// Fitted |e_{k+1} / e_k| per step, or `None` when the controller refused the gain or the
    /// error vanished within a step.
    pub factor: Option<f64>,
    /// |1 - k_lambda T_c|, the prediction of the one-step-delay loop.
    pub predicted: f64,
    /// Whether the controller accepted the gain (it refuses k_lambda T_c >= 2).
    pub accepted: bool,
}

/// The k_lambda T_c values of `--sweep`.
pub const SWEEP_KT: [f64; 12] = [
    0.01, 0.05, 0.1, 0.3, 0.5, 0.8, 1.2, 1.5, 1.8, 1.95, 2.0, 2.2,
];

/// Sweeps k_lambda T_c on the `feedback` scenario of `base` (no initial error on u), fitting the
/// per-step decay factor of e_lambda over at most 400 ticks.
pub fn sweep(base: &RpGuideConfig, kts: &[f64]) -> Result<Vec<SweepRow>> {
    let mut rows = Vec::with_capacity(kts.len());
    for &kt in kts {
        let cfg = RpGuideConfig {
            scenario: Scenario::Feedback,
            k_lambda: kt * base.rate,
            u_0: base.u_d,
            duration: base.duration.min(400.0 / base.rate),
            ..*base
        };
        let predicted = (1.0 - kt).abs();
        if cfg.controller().is_err() {
            rows.push(SweepRow {
                k_lambda_t_c: kt,
                factor: None,
                predicted,
                accepted: false,
            });
            continue;
        }
        let run = simulate(&cfg)?;
        let t = run.table.require("t")?;
        let e = run.table.require("e_lambda")?;
        let e0 = e.first().copied().unwrap_or(0.0).abs();
        let factor = fit_decay(t, e, 0.0, cfg.duration, (1e-4 * e0).max(1e-3))
            .map(|f| (-f.rate * cfg.t_c()).exp());
        rows.push(SweepRow {
            k_lambda_t_c: kt,
            factor,
            predicted,
            accepted: true,
        });
    }
    Ok(rows)
}
