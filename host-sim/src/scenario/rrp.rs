//! Closed-loop scenarios and analysis of the RRP arm in the vertical plane (seed Ex. 1): the
//! firmware's `f32` controllers ([`GravityHold`], [`SelfMotion`] + [`JointTracker`]) against the
//! independent `f64` plant ([`crate::plant::robots::rrp`]: DH chain of Table 1, gravity
//! (0, -g0, 0), stroke of q3 enforced).
//!
//! Scenarios ([`Scenario`]):
//! - `gravity-hold`: the arm holds a pose with tau = Y_g(q) rho_g_hat + PD, rho_g_hat exact (from
//!   the controller's parameters) or identified from static poses whose torques are the plant's
//!   own gravity torques plus noise;
//! - `self-motion`: P held at p0 = (px, 0) while the self-motion (5) (with its task-space
//!   correction) lowers U towards the constrained minimum; compared with the seed's q_m and with
//!   the minimum found numerically on the plant ([`constrained_minimum`]);
//! - `analysis`: no simulation: equilibria with their Hessian eigenvalues, the seed's q_m, the
//!   numerical minimum, and how far apart they are as m2, m3 grow ([`mass_sweep`]).
//!
//! Plant-side quantities (U, P, the minimum) come from the plant's chain, never from the
//! firmware's closed forms.
use anyhow::{bail, Context, Result};
use core::f64::consts::PI;
use firmware::control::gravity::{GravityHold, PdGains, RhoGEstimate, RhoGIdentifier};
use firmware::control::limits::TorqueLimit;
use firmware::control::self_motion::{JointTracker, SelfMotion, SelfMotionConfig};
use firmware::model::rrp::{RrpArm, RrpParams};
use nalgebra::{Vector2, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

use super::{run, ClosedLoop, Summary};
use crate::output::{PlotSpec, Table};
use crate::plant::robots::{self, RrpDescription};
use crate::plant::{Chain, Plant};

/// The RRP scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Scenario {
    /// Hold a pose with gravity compensation Y_g rho_g_hat (4) plus PD.
    GravityHold,
    /// Self-motion (5) towards the constrained minimum of U with P fixed.
    SelfMotion,
    /// Equilibria, q_m and the numerical constrained minimum (no simulation).
    Analysis,
}

impl Scenario {
    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Self::GravityHold => "gravity-hold",
            Self::SelfMotion => "self-motion",
            Self::Analysis => "analysis",
        }
    }
}

/// Where gravity-hold takes rho_g_hat from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RhoSource {
    /// From the controller's parameters, rho_g of (4).
    Params,
    /// Identified from static poses measured on the plant (with torque noise).
    Identified,
}

/// Settings of one RRP run (SI units). [`RrpConfig::new`] gives each scenario's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct RrpConfig {
    /// Which scenario.
    pub scenario: Scenario,
    /// The controller's parameters (the plant's too).
    pub params: RrpDescription,
    /// Control rate 1/T_c (Hz).
    pub rate: f64,
    /// Simulated time (s).
    pub duration: f64,
    /// RK4 sub-steps of the plant per control period.
    pub substeps: usize,
    /// gravity-hold: the pose held (rad, rad, m).
    pub q_hold: [f64; 3],
    /// gravity-hold: source of rho_g_hat.
    pub rho_source: RhoSource,
    /// gravity-hold: relative standard deviation of the static torque noise (0.01 = 1 %).
    pub torque_noise: f64,
    /// gravity-hold: number of static poses for the identification.
    pub poses: usize,
    /// self-motion: x of the held point p0 = (px, 0) (m).
    pub px: f64,
    /// self-motion: q1(0) (rad); q2(0), q3(0) put P at p0.
    pub q1_0: f64,
    /// self-motion: step size alpha of (5).
    pub alpha: f64,
    /// self-motion: gain k_p of the task-space correction (1/s); 0 = the seed's (5) alone.
    pub k_p: f64,
    /// Seed of the noise and of the pose draw.
    pub seed: u64,
}

impl RrpConfig {
    /// Defaults: 1 kHz, 4 RK4 sub-steps; gravity-hold 2 s at q = (0.4, -0.9, 1.2) with exact
    /// rho_g, 1 % torque noise and 400 poses when identifying; self-motion 12 s with
    /// m1 = 100 m2 = 100 m3 (m1 = 100, m2 = m3 = 1 kg), px = 5 L, q1(0) = 0.5 rad,
    /// alpha = 8e-3, k_p = 150 1/s.
    pub fn new(scenario: Scenario) -> Self {
        let heavy = RrpDescription {
            m1: 100.0,
            m2: 1.0,
            m3: 1.0,
            ..RrpDescription::default()
        };
        let base = Self {
            scenario,
            params: RrpDescription::default(),
            rate: 1000.0,
            duration: 2.0,
            substeps: 4,
            q_hold: [0.4, -0.9, 1.2],
            rho_source: RhoSource::Params,
            torque_noise: 0.01,
            poses: 400,
            px: 5.0 * heavy.l,
            q1_0: 0.5,
            alpha: 8e-3,
            k_p: 150.0,
            seed: 1,
        };
        match scenario {
            Scenario::GravityHold => base,
            Scenario::SelfMotion | Scenario::Analysis => Self {
                params: heavy,
                duration: 12.0,
                ..base
            },
        }
    }

    fn t_c(&self) -> f64 {
        1.0 / self.rate
    }

    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    fn ticks(&self) -> Result<usize> {
        if !(self.rate.is_finite() && self.rate > 0.0 && self.duration > 0.0) {
            bail!(
                "rate ({} Hz) and duration ({} s) must be > 0",
                self.rate,
                self.duration
            );
        }
        let n = (self.duration * self.rate).round();
        if n.is_nan() || n > 1e8 {
            bail!("{n} ticks is too many");
        }
        Ok(n as usize)
    }
}

/// The firmware's model built from the same description (f32).
#[allow(clippy::cast_possible_truncation)]
pub fn firmware_arm(d: &RrpDescription) -> Result<RrpArm> {
    Ok(RrpArm::new(RrpParams {
        l: d.l as f32,
        m1: d.m1 as f32,
        m2: d.m2 as f32,
        m3: d.m3 as f32,
        dc1: d.dc1 as f32,
        dc2: d.dc2 as f32,
        dc3: d.dc3 as f32,
        ic1: d.ic1 as f32,
        ic2: d.ic2 as f32,
        ic3: d.ic3 as f32,
        g0: d.g0 as f32,
    })?)
}

#[allow(clippy::cast_possible_truncation)]
fn f32v(v: &Vector3<f64>) -> Vector3<f32> {
    v.map(|x| x as f32)
}

/// Configuration on the self-motion manifold k(q) = p0 with joint 1 at `q1`, from the plant's
/// geometry: joint 2 sits at (L c1, L s1) (the plant's frame-1 origin); P lies q3 along
/// (s12, -c12) from it, so q3 = |p0 - o2| (> 0 branch) and q1 + q2 = atan2(w_x, -w_y).
pub fn on_manifold(chain: &Chain<3>, p0: &Vector2<f64>, q1: f64) -> Result<Vector3<f64>> {
    // The tool at q3 = 0 is the joint-2 origin (DH: a2 = d2 = 0, d3 = q3).
    let o2 = chain.at(&Vector3::new(q1, 0.0, 0.0))?.tool_position();
    let w = Vector2::new(p0.x - o2.x, p0.y - o2.y);
    let q3 = w.norm();
    if q3.is_nan() || q3 < 1e-9 {
        bail!("p0 coincides with joint 2 at q1 = {q1}");
    }
    let q12 = w.x.atan2(-w.y);
    Ok(Vector3::new(q1, wrap(q12 - q1), q3))
}

/// Angle wrapped into (-pi, pi].
fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(2.0 * PI);
    if r > PI {
        r - 2.0 * PI
    } else {
        r
    }
}

/// Result of [`constrained_minimum`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstrainedMin {
    /// The minimiser q on the manifold k(q) = p0 (q3 > 0 branch).
    pub q: Vector3<f64>,
    /// U there (J), from the plant.
    pub u: f64,
}

/// The minimum of U on {q : k(q) = p0, q3 > 0}, found numerically on the plant's f64 chain:
/// the manifold is parametrised by q1 ([`on_manifold`]); a 720-point scan over (-pi, pi] finds
/// the basin, then golden-section search refines q1 to 1e-12 rad. Independent of the seed's
/// closed-form q_m and of the firmware.
pub fn constrained_minimum(chain: &Chain<3>, p0: &Vector2<f64>) -> Result<ConstrainedMin> {
    let u_at = |q1: f64| -> Result<f64> {
        let q = on_manifold(chain, p0, q1)?;
        Ok(chain.at(&q)?.potential_energy())
    };
    let n = 720;
    let step = 2.0 * PI / f64::from(n);
    let mut best = (f64::INFINITY, 0.0);
    for i in 0..n {
        let q1 = -PI + step * f64::from(i);
        let u = u_at(q1)?;
        if u < best.0 {
            best = (u, q1);
        }
    }
    let (mut a, mut b) = (best.1 - step, best.1 + step);
    let phi = 0.5 * (5.0_f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (b - phi * (b - a), a + phi * (b - a));
    let (mut f1, mut f2) = (u_at(x1)?, u_at(x2)?);
    while b - a > 1e-12 {
        if f1 < f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - phi * (b - a);
            f1 = u_at(x1)?;
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + phi * (b - a);
            f2 = u_at(x2)?;
        }
    }
    let q1 = 0.5 * (a + b);
    let q = on_manifold(chain, p0, q1)?;
    Ok(ConstrainedMin {
        q,
        u: chain.at(&q)?.potential_energy(),
    })
}

/// Distance between two configurations: max of |angle difference| (wrapped) for q1, q2 and
/// |q3 difference| (rad or m).
pub fn config_distance(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    wrap(a.x - b.x)
        .abs()
        .max(wrap(a.y - b.y).abs())
        .max((a.z - b.z).abs())
}

/// Upper stop of q3 used by the analysis (m): far beyond any p0 of interest, so the minimum is
/// the unconstrained-stroke one.
const UNBOUNDED_STROKE: f64 = 1.0e6;

/// Mass ratios m1/m2 (= m1/m3) printed by the analysis scenario.
pub const MASS_RATIOS: [f64; 6] = [1000.0, 100.0, 30.0, 10.0, 3.0, 1.0];

/// One row of [`mass_sweep`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassSweepRow {
    /// m1 / m2 (= m1 / m3).
    pub ratio: f64,
    /// The numerical constrained minimum.
    pub numeric: Vector3<f64>,
    /// The seed's closed-form q_m.
    pub seed: Vector3<f64>,
    /// [`config_distance`] between them.
    pub distance: f64,
    /// U(seed q_m) - U(numerical minimum) >= 0 (J), both from the plant.
    pub u_gap: f64,
}

/// How far the seed's q_m (exact only for m1 >> m2, m3) lies from the true constrained minimum
/// as m2 = m3 = m1 / ratio grow, for each ratio, with P at (px, 0).
pub fn mass_sweep(base: &RrpDescription, px: f64, ratios: &[f64]) -> Result<Vec<MassSweepRow>> {
    let p0 = Vector2::new(px, 0.0);
    ratios
        .iter()
        .map(|&ratio| {
            let d = RrpDescription {
                m2: base.m1 / ratio,
                m3: base.m1 / ratio,
                ..*base
            };
            let chain = robots::rrp(&RrpDescription {
                q3_max: UNBOUNDED_STROKE,
                ..d
            })?;
            let numeric = constrained_minimum(&chain, &p0)?;
            let seed = firmware_arm(&d)?.q_m(narrow(px))?.map(f64::from);
            // on the fiber: the f32 seed q_m lies off it by its rounding
            let u_seed = chain
                .at(&on_manifold(&chain, &p0, seed.x)?)?
                .potential_energy();
            Ok(MassSweepRow {
                ratio,
                numeric: numeric.q,
                seed,
                distance: config_distance(&numeric.q, &seed),
                u_gap: u_seed - numeric.u,
            })
        })
        .collect()
}

#[allow(clippy::cast_possible_truncation)]
fn narrow(x: f64) -> f32 {
    x as f32
}

/// The plots written by `--out`.
pub fn plots() -> Vec<PlotSpec> {
    vec![
        PlotSpec::over_time(
            "q.png",
            "joint positions q",
            &["q1", "q2", "q3"],
            "q [rad, m]",
        ),
        PlotSpec::over_time("U.png", "potential energy U (plant)", &["U"], "U [J]"),
        PlotSpec::over_time(
            "p_err.png",
            "end-effector error |p - p0|",
            &["p_err"],
            "|p - p0| [m]",
        )
        .log_abs(),
        PlotSpec::over_time(
            "tau.png",
            "joint torques / force",
            &["tau1", "tau2", "tau3"],
            "tau [N m, N]",
        ),
    ]
}

/// Columns of the run table.
pub const COLUMNS: [&str; 14] = [
    "t", "q1", "q2", "q3", "qd1", "qd2", "qd3", "U", "px", "py", "p_err", "tau1", "tau2", "tau3",
];

/// The controller of a run.
enum Controller {
    Hold {
        ctl: GravityHold,
        q_d: Vector3<f32>,
    },
    SelfMotion {
        cmd: SelfMotion,
        tracker: JointTracker,
    },
}

struct RrpLoop {
    cfg: RrpConfig,
    plant: Plant<3>,
    arm: RrpArm,
    controller: Controller,
    p0: Vector2<f64>,
}

/// Default PD gains of the hold (N m/rad; N/m for q3) and of the tracker (1/s^2, 1/s).
const HOLD_KP: f32 = 200.0;
const HOLD_KD: f32 = 20.0;
const TRACK_KP: f32 = 400.0;
const TRACK_KD: f32 = 40.0;
/// Torque limits of the drives (N m, N m, N).
const TAU_MAX: [f32; 3] = [2000.0, 1000.0, 500.0];

/// Result of [`identify_rho_g`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RhoGIdentification {
    /// What the firmware's identifier says.
    pub estimate: RhoGEstimate,
    /// The true rho_g of the plant's description ((4) written from the description).
    pub truth: Vector3<f64>,
}

/// rho_g of (4) from a description: (m3, m2 dc2 + m3 dc3, m1 dc1 + (m2 + m3) L).
pub fn rho_g_of(d: &RrpDescription) -> Vector3<f64> {
    Vector3::new(
        d.m3,
        d.m2 * d.dc2 + d.m3 * d.dc3,
        d.m1 * d.dc1 + (d.m2 + d.m3) * d.l,
    )
}

/// Identifies rho_g with the firmware's [`RhoGIdentifier`] from static poses `qs`: the torque
/// measured at rest is the plant's gravity torque times (1 + noise), noise ~ N(0, rel_noise).
pub fn identify_rho_g(
    d: &RrpDescription,
    qs: &[Vector3<f64>],
    rel_noise: f64,
    seed: u64,
) -> Result<RhoGIdentification> {
    let chain = robots::rrp(d)?;
    let arm = firmware_arm(d)?;
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, rel_noise.max(0.0)).context("torque noise")?;
    let mut id = RhoGIdentifier::new().map_err(|e| anyhow::anyhow!("{e}"))?;
    for q in qs {
        let g = chain.at(q)?.gravity_torque();
        let tau = g.map(|x| x * (1.0 + noise.sample(&mut rng)));
        id.add_pose(&arm, &f32v(q), &f32v(&tau))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    Ok(RhoGIdentification {
        estimate: id.estimate(),
        truth: rho_g_of(d),
    })
}

/// `n` random static poses within the stroke (q1, q2 uniform in (-pi, pi], q3 in the stroke).
pub fn random_poses(d: &RrpDescription, n: usize, seed: u64) -> Vec<Vector3<f64>> {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed);
    let hi = d.q3_max.min(3.0);
    (0..n)
        .map(|_| {
            Vector3::new(
                rng.random_range(-PI..PI),
                rng.random_range(-PI..PI),
                rng.random_range(d.q3_min..hi),
            )
        })
        .collect()
}

impl RrpLoop {
    fn new(cfg: &RrpConfig) -> Result<Self> {
        let chain = robots::rrp(&cfg.params)?;
        let arm = firmware_arm(&cfg.params)?;
        let limit = TorqueLimit::new("tau_max", Vector3::from(TAU_MAX))?;
        let (q0, p0, controller) = match cfg.scenario {
            Scenario::GravityHold => {
                let q0 = Vector3::from(cfg.q_hold);
                let rho = match cfg.rho_source {
                    RhoSource::Params => arm.rho_g(),
                    RhoSource::Identified => {
                        let poses = random_poses(&cfg.params, cfg.poses, cfg.seed);
                        let id = identify_rho_g(&cfg.params, &poses, cfg.torque_noise, cfg.seed)?;
                        match id.estimate {
                            RhoGEstimate::Ready(r) => r,
                            RhoGEstimate::RankDeficient { rank, info } => bail!(
                                "the {} static poses determine only {rank} of the 3 \
                                 coefficients of rho_g (information eigenvalues {info:?})",
                                cfg.poses
                            ),
                        }
                    }
                };
                let gains = PdGains {
                    kp: Vector3::repeat(HOLD_KP),
                    kd: Vector3::repeat(HOLD_KD),
                };
                let ctl = GravityHold::new(rho, gains, limit)?;
                let p = chain.at(&q0)?.tool_position();
                (
                    q0,
                    Vector2::new(p.x, p.y),
                    Controller::Hold {
                        ctl,
                        q_d: f32v(&q0),
                    },
                )
            }
            Scenario::SelfMotion => {
                let p0 = Vector2::new(cfg.px, 0.0);
                let q0 = on_manifold(&chain, &p0, cfg.q1_0)?;
                let sm = SelfMotion::new(
                    SelfMotionConfig {
                        alpha: narrow(cfg.alpha),
                        k_p: narrow(cfg.k_p),
                        ..SelfMotionConfig::default()
                    },
                    Vector2::new(narrow(p0.x), narrow(p0.y)),
                )?;
                let gains = PdGains {
                    kp: Vector3::repeat(TRACK_KP),
                    kd: Vector3::repeat(TRACK_KD),
                };
                let tracker =
                    JointTracker::new(narrow(cfg.t_c()), gains, limit, arm.rho_g(), &f32v(&q0))?;
                (q0, p0, Controller::SelfMotion { cmd: sm, tracker })
            }
            Scenario::Analysis => bail!("the analysis scenario runs no simulation"),
        };
        let plant = Plant::new(chain, None, (q0, Vector3::zeros()))?.with_substeps(cfg.substeps)?;
        Ok(Self {
            cfg: cfg.clone(),
            plant,
            arm,
            controller,
            p0,
        })
    }
}

impl ClosedLoop for RrpLoop {
    type Sample = (Vector3<f32>, Vector3<f32>);
    type Command = Vector3<f32>;

    fn columns(&self) -> Vec<&'static str> {
        COLUMNS.to_vec()
    }

    fn sense(&mut self) -> Result<Self::Sample> {
        let (q, qd) = self.plant.state();
        Ok((f32v(&q), f32v(&qd)))
    }

    fn control(&mut self, (q, qd): &Self::Sample) -> Result<Vector3<f32>> {
        let tau = match &mut self.controller {
            Controller::Hold { ctl, q_d } => ctl.step(&self.arm, q, qd, q_d, &Vector3::zeros())?.0,
            Controller::SelfMotion { cmd, tracker } => {
                let qdot = cmd.command(&self.arm, q)?.qdot;
                tracker.step(&self.arm, q, qd, &qdot)?.0
            }
        };
        Ok(tau)
    }

    fn actuate(&mut self, tau: &Vector3<f32>, row: &mut Vec<f64>) -> Result<()> {
        let tau = tau.map(f64::from);
        let (q, qd) = self.plant.state();
        let pose = self.plant.chain().at(&q)?;
        let p = pose.tool_position();
        let u = pose.potential_energy();
        let t = self.plant.time();
        let p_err = (Vector2::new(p.x, p.y) - self.p0).norm();
        self.plant.step(&tau, self.cfg.t_c())?;
        row.extend_from_slice(&[
            t, q.x, q.y, q.z, qd.x, qd.y, qd.z, u, p.x, p.y, p_err, tau.x, tau.y, tau.z,
        ]);
        Ok(())
    }
}

/// One RRP run: the table of every tick (empty for `analysis`) and its summary.
#[derive(Debug, Clone)]
pub struct RrpRun {
    /// Every tick (columns [`COLUMNS`]).
    pub table: Table,
    /// Scalar results.
    pub summary: Summary,
}

fn put_vec(s: &mut Summary, key: &str, v: &Vector3<f64>) {
    for (i, x) in v.iter().enumerate() {
        s.num(&format!("{key}_{}", i + 1), *x);
    }
}

/// Largest rise of consecutive samples of `col` (0 when it never rises): U must not rise during
/// the self-motion.
fn max_rise(table: &Table, col: &str) -> Result<f64> {
    let c = table.require(col)?;
    Ok(c.windows(2).fold(0.0_f64, |m, w| {
        m.max(w.get(1).copied().unwrap_or(0.0) - w.first().copied().unwrap_or(0.0))
    }))
}

/// Runs one scenario. Summary keys: `scenario`, `rate_hz`, `duration_s`; gravity-hold:
/// `rho_source`, `rho_g_hat_{1,2,3}`, `rho_g_true_{1,2,3}`, `max_rel_rho_error`,
/// `max_drift_q{1,2,3}`, `max_abs_tau{1,2,3}`; self-motion: see [`self_motion_summary`];
/// analysis: the equilibria's eigenvalues `eq{i}_eig_{1,2,3}` and kinds, `seed_q_m_*`,
/// `numeric_q_m_*`, `dist_to_seed_q_m`, `U_gap_seed`.
pub fn simulate(cfg: &RrpConfig) -> Result<RrpRun> {
    let mut s = Summary::new();
    s.text("scenario", cfg.scenario.name());
    if cfg.scenario == Scenario::Analysis {
        analysis_summary(cfg, &mut s)?;
        return Ok(RrpRun {
            table: Table::new(&COLUMNS),
            summary: s,
        });
    }
    let n = cfg.ticks()?;
    let mut lp = RrpLoop::new(cfg)?;
    let table = run(&mut lp, n)?;
    s.num("rate_hz", cfg.rate).num("duration_s", cfg.duration);
    match (&lp.controller, cfg.scenario) {
        (Controller::Hold { ctl, .. }, _) => {
            let rho = ctl.rho_g_hat().map(f64::from);
            let truth = rho_g_of(&cfg.params);
            s.text(
                "rho_source",
                match cfg.rho_source {
                    RhoSource::Params => "params",
                    RhoSource::Identified => "identified",
                },
            );
            put_vec(&mut s, "rho_g_hat", &rho);
            put_vec(&mut s, "rho_g_true", &truth);
            let rel = (rho - truth)
                .component_div(&truth)
                .iter()
                .fold(0.0_f64, |m, x| m.max(x.abs()));
            s.num("max_rel_rho_error", rel);
            for (i, col) in ["q1", "q2", "q3"].iter().enumerate() {
                let c = table.require(col)?;
                let target = cfg.q_hold.get(i).copied().unwrap_or(f64::NAN);
                let drift = c.iter().fold(0.0_f64, |m, v| m.max((v - target).abs()));
                s.num(&format!("max_drift_q{}", i + 1), drift);
            }
        }
        (Controller::SelfMotion { .. }, _) => self_motion_summary(cfg, &lp, &table, &mut s)?,
    }
    for (i, col) in ["tau1", "tau2", "tau3"].iter().enumerate() {
        s.num(&format!("max_abs_tau{}", i + 1), table.max_abs(col)?);
    }
    Ok(RrpRun { table, summary: s })
}

/// Distance (rad or m) within which the self-motion counts as at the minimum.
pub const CONVERGED: f64 = 1e-5;

/// The self-motion's verdict: where it ended against the exact constrained minimum of U with p
/// fixed (numerical, on the plant, with an unbounded stroke), and the joint limit that stopped
/// it when the minimum lies beyond the stroke. Keys: `px`, `seed_q_m_*`, `numeric_q_m_*`,
/// `final_q_*` (angles in (-pi, pi]), `dist_to_seed_q_m`, `dist_to_numeric_q_m`, `converged`
/// (0/1: within [`CONVERGED`]), `converged_at_s` (from then on within it; NaN if never),
/// `stopped_by` (`none`, `q3_max` or `q3_min`), `q3_needed`, `beyond_limit` (m the minimum
/// lies beyond the stroke; 0 if none), `max_p_err`, `U_start`, `U_final`, `U_numeric_min`,
/// `max_U_rise`.
fn self_motion_summary(
    cfg: &RrpConfig,
    lp: &RrpLoop,
    table: &Table,
    s: &mut Summary,
) -> Result<()> {
    let p0 = lp.p0;
    let seed_qm = wrap_angles(&lp.arm.q_m(narrow(cfg.px))?.map(f64::from));
    let free = robots::rrp(&RrpDescription {
        q3_max: UNBOUNDED_STROKE,
        ..cfg.params
    })?;
    let numeric = constrained_minimum(&free, &p0)?;
    let (q_end, _) = lp.plant.state();
    let q_end = wrap_angles(&q_end);
    let (stopped_by, beyond) = if numeric.q.z > cfg.params.q3_max {
        ("q3_max", numeric.q.z - cfg.params.q3_max)
    } else if numeric.q.z < cfg.params.q3_min {
        ("q3_min", cfg.params.q3_min - numeric.q.z)
    } else {
        ("none", 0.0)
    };
    let dist = config_distance(&q_end, &numeric.q);
    // The first time from which every later sample is within CONVERGED of the minimum.
    let (q1, q2, q3, t) = (
        table.require("q1")?,
        table.require("q2")?,
        table.require("q3")?,
        table.require("t")?,
    );
    let mut converged_at = f64::NAN;
    for i in (0..t.len()).rev() {
        let (Some(&a), Some(&b), Some(&c), Some(&ti)) = (q1.get(i), q2.get(i), q3.get(i), t.get(i))
        else {
            break;
        };
        if config_distance(&Vector3::new(a, b, c), &numeric.q) > CONVERGED {
            break;
        }
        converged_at = ti;
    }
    s.num("px", cfg.px);
    put_vec(s, "seed_q_m", &seed_qm);
    put_vec(s, "numeric_q_m", &numeric.q);
    put_vec(s, "final_q", &q_end);
    s.num("dist_to_seed_q_m", config_distance(&q_end, &seed_qm))
        .num("dist_to_numeric_q_m", dist)
        .num("converged", if dist <= CONVERGED { 1.0 } else { 0.0 })
        .num("converged_at_s", converged_at);
    s.text("stopped_by", stopped_by);
    s.num("q3_needed", numeric.q.z)
        .num("beyond_limit", beyond)
        .num("max_p_err", table.max_abs("p_err")?)
        .num(
            "U_start",
            table.require("U")?.first().copied().unwrap_or(f64::NAN),
        )
        .num(
            "U_final",
            table.require("U")?.last().copied().unwrap_or(f64::NAN),
        )
        .num("U_numeric_min", numeric.u)
        .num("max_U_rise", max_rise(table, "U")?);
    Ok(())
}

/// q with q1, q2 wrapped into (-pi, pi].
fn wrap_angles(q: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(wrap(q.x), wrap(q.y), q.z)
}

fn analysis_summary(cfg: &RrpConfig, s: &mut Summary) -> Result<()> {
    let arm = firmware_arm(&cfg.params)?;
    for (i, e) in arm.equilibria().iter().enumerate() {
        let k = i + 1;
        put_vec(s, &format!("eq{k}_q"), &e.q.map(f64::from));
        put_vec(s, &format!("eq{k}_eig"), &e.eigenvalues.map(f64::from));
        s.text(&format!("eq{k}_kind"), &format!("{:?}", e.kind));
    }
    let chain = robots::rrp(&RrpDescription {
        q3_max: UNBOUNDED_STROKE,
        ..cfg.params
    })?;
    let p0 = Vector2::new(cfg.px, 0.0);
    let numeric = constrained_minimum(&chain, &p0)?;
    let seed_qm = wrap_angles(&arm.q_m(narrow(cfg.px))?.map(f64::from));
    s.num("px", cfg.px);
    put_vec(s, "seed_q_m", &seed_qm);
    put_vec(s, "numeric_q_m", &numeric.q);
    s.num("dist_to_seed_q_m", config_distance(&numeric.q, &seed_qm));
    // U(seed q_m) - U(exact) >= 0, both on the fiber k(q) = p0 (the f32 seed q_m lies off it by
    // its rounding): the seed's q1 carried onto the fiber.
    let on_fiber = on_manifold(&chain, &p0, seed_qm.x)?;
    s.num(
        "U_gap_seed",
        chain.at(&on_fiber)?.potential_energy() - numeric.u,
    );
    Ok(())
}
