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
use firmware::control::gravity::{GravityHold, RhoGEstimate, RhoGIdentifier};
use firmware::control::self_motion::{
    HeldCommand, JointSample, SelfMotionLoop, SelfMotionState, TrackerState,
};
use firmware::control::Controller as _;
use firmware::model::rrp::{EquilibriumKind, RrpArm, RrpParams};
use firmware::node::RrpControl;
use nalgebra::{Vector2, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

use super::{run, ClosedLoop, Summary, Timing};
use crate::output::{column_names, ColumnDoc, PlotSpec, RowSink, Table};
use crate::plant::robots::{self, RrpDescription};
use crate::plant::{Chain, Plant};
use crate::scenario::stats::{Drift, MaxAbs, MaxRise};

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

impl RhoSource {
    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Params => "params",
            Self::Identified => "identified",
        }
    }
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

    /// Control periods of the run ([`super::ticks`]).
    pub fn ticks(&self) -> Result<usize> {
        super::ticks(self.rate, self.duration)
    }

    /// Checks the settings a flag can set (finite, noise >= 0, at least one tick); errors name
    /// the setting, its flag and the value.
    pub fn check(&self) -> Result<()> {
        let finite = [
            ("px", "--px", self.px),
            ("q1_0", "--q1", self.q1_0),
            ("alpha", "--alpha", self.alpha),
            ("k_p", "--k-p", self.k_p),
        ];
        for (name, flag, v) in finite {
            if !v.is_finite() {
                bail!("{name} = {v} (flag {flag}): must be finite");
            }
        }
        if let Some(v) = self.q_hold.iter().find(|v| !v.is_finite()) {
            bail!("q_hold has {v} (flag --q-hold): must be finite");
        }
        if !(self.torque_noise.is_finite() && self.torque_noise >= 0.0) {
            bail!(
                "torque_noise = {} (flag --torque-noise): must be finite and >= 0",
                self.torque_noise
            );
        }
        if self.substeps == 0 {
            bail!("substeps = 0: must be >= 1");
        }
        if self.scenario != Scenario::Analysis {
            self.ticks()?;
        }
        Ok(())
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

/// The plots written by `--out` for a run of `cfg` with summary `summary`: self-motion: q with
/// the seed's q_m (dashed), U with U at the seed's q_m and the numerical minimum, |p - p0|, the
/// torques; gravity-hold: the drift q - q_hold of each joint, |p - p0|, the torques.
pub fn plots(cfg: &RrpConfig, summary: &RrpSummary) -> Vec<PlotSpec> {
    let p_err = PlotSpec::over_time(
        "p_err.png",
        "end-effector error |p - p0| (plant)",
        &["p_err"],
        "|p - p0| [m]",
    )
    .labels(&["|p - p0|"])
    .log_abs();
    let tau = PlotSpec::over_time(
        "tau.png",
        "joint efforts",
        &["tau1", "tau2", "tau3"],
        "tau1, tau2 [N m], tau3 [N]",
    )
    .labels(&["tau1 [N m]", "tau2 [N m]", "tau3 [N]"]);
    match &summary.figures {
        RrpFigures::SelfMotion(f) => {
            let mut q = PlotSpec::over_time(
                "q.png",
                "joint positions q and the seed's q_m",
                &["q1", "q2", "q3"],
                "q1, q2 [rad], q3 [m]",
            )
            .labels(&["q1 [rad]", "q2 [rad]", "q3 [m]"]);
            // the angles of q_m drawn in the turn the run ended in (q2 may end near q_m2 + 2 pi;
            // final_q is wrapped, the curve is not)
            for (i, v) in f.seed_q_m.iter().enumerate() {
                let label = format!("q_m{} (seed)", i + 1);
                q = if i < 2 {
                    q.angle_reference(&label, *v, i)
                } else {
                    q.reference(&label, *v, i)
                };
            }
            let u = PlotSpec::over_time(
                "U.png",
                "potential energy U (plant) and its constrained minimum",
                &["U"],
                "U [J]",
            )
            .labels(&["U(q) (plant)"])
            .reference("U(q_m), seed q_m", f.u_seed_q_m, 1)
            .reference("U numerical minimum", f.u_numeric_min, 2);
            vec![q, u, p_err, tau]
        }
        RrpFigures::Hold(_) => {
            let mut drift = PlotSpec::over_time(
                "drift.png",
                "drift from the hold pose q - q_hold",
                &[],
                "q - q_hold [rad, rad, m]",
            );
            for (i, target) in cfg.q_hold.iter().enumerate() {
                drift = drift.with(
                    &format!("q{}", i + 1),
                    &format!("q{0} - q{0}_hold", i + 1),
                    *target,
                );
            }
            vec![drift, p_err, tau]
        }
        RrpFigures::Analysis(_) => Vec::new(),
    }
}

/// The columns of an RRP run (`run.csv` of `run rrp`), in order.
pub const COLUMN_DOCS: [ColumnDoc; 14] = [
    ColumnDoc::TIME,
    ColumnDoc::new("q1", "rad", "joint 1 angle (plant)"),
    ColumnDoc::new("q2", "rad", "joint 2 angle (plant)"),
    ColumnDoc::new("q3", "m", "joint 3 extension (plant)"),
    ColumnDoc::new("qd1", "rad/s", "joint 1 rate"),
    ColumnDoc::new("qd2", "rad/s", "joint 2 rate"),
    ColumnDoc::new("qd3", "m/s", "joint 3 rate"),
    ColumnDoc::new("U", "J", "potential energy U(q) (plant)"),
    ColumnDoc::new("px", "m", "end-effector x (plant)"),
    ColumnDoc::new("py", "m", "end-effector y (plant)"),
    ColumnDoc::new(
        "p_err",
        "m",
        "|p - p0|, p0 the held point (the hold pose's point in gravity-hold)",
    ),
    ColumnDoc::new("tau1", "N m", "joint 1 torque applied over the period"),
    ColumnDoc::new("tau2", "N m", "joint 2 torque"),
    ColumnDoc::new("tau3", "N", "joint 3 force"),
];

/// Columns of the run table ([`COLUMN_DOCS`]).
pub const COLUMNS: [&str; 14] = column_names(&COLUMN_DOCS);

/// The controller of a run.
enum Controller {
    Hold {
        ctl: GravityHold,
        q_d: Vector3<f32>,
    },
    /// (5) held for `COMMAND_DIVIDER` steps and the joint loop, as on the node.
    SelfMotion {
        ctl: SelfMotionLoop,
        state: SelfMotionState,
    },
}

struct RrpLoop {
    cfg: RrpConfig,
    plant: Plant<3>,
    arm: RrpArm,
    controller: Controller,
    p0: Vector2<f64>,
}

/// The controller settings of a run, as the node's rows ([`RrpControl`]: the PD gains of the
/// hold and of the joint loop, the torque limits at their defaults) with this run's T_c,
/// alpha, k_p and hold pose: the one source of the in-process controllers and of the
/// parameters the HIL session writes to the node.
pub fn node_control(cfg: &RrpConfig) -> RrpControl {
    RrpControl {
        t_c: narrow(cfg.t_c()),
        alpha: narrow(cfg.alpha),
        k_p: narrow(cfg.k_p),
        q_hold_1: narrow(cfg.q_hold[0]),
        q_hold_2: narrow(cfg.q_hold[1]),
        q_hold_3: narrow(cfg.q_hold[2]),
        ..RrpControl::default()
    }
}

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
    if !(rel_noise.is_finite() && rel_noise >= 0.0) {
        bail!("torque_noise = {rel_noise} (flag --torque-noise): must be finite and >= 0");
    }
    let noise = Normal::new(0.0, rel_noise).context("torque noise")?;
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
        let arm = firmware_arm(&cfg.params)?;
        let node = node_control(cfg);
        let (plant, p0) = initial_plant(cfg)?;
        let q0 = f32v(&plant.state().0);
        let controller = match cfg.scenario {
            Scenario::GravityHold => {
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
                Controller::Hold {
                    ctl: node.hold(rho)?,
                    q_d: node.q_hold(),
                }
            }
            Scenario::SelfMotion => Controller::SelfMotion {
                ctl: SelfMotionLoop {
                    arm,
                    command: node.self_motion(Vector2::new(narrow(p0.x), narrow(p0.y)))?,
                    tracker: node.tracker(arm.rho_g())?,
                },
                state: SelfMotionState {
                    tracker: TrackerState::at(&q0)?,
                    command: HeldCommand::NONE,
                },
            },
            Scenario::Analysis => bail!("the analysis scenario runs no simulation"),
        };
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
            Controller::SelfMotion { ctl, state } => {
                ctl.step(state, &JointSample { q: *q, qd: *qd })?.0
            }
        };
        Ok(tau)
    }

    fn actuate(&mut self, tau: &Vector3<f32>, row: &mut Vec<f64>) -> Result<()> {
        let r = step_plant(
            &mut self.plant,
            &self.p0,
            self.cfg.t_c(),
            &tau.map(f64::from),
        )?;
        row.extend_from_slice(&r);
        Ok(())
    }
}

/// The row of this period (columns [`COLUMNS`]: the plant's state, U, p, |p - p0| and the
/// torque applied) and one control period `t_c` of the plant under `tau` (zero-order hold);
/// the in-process loop's and the HIL plant device's step.
pub fn step_plant(
    plant: &mut Plant<3>,
    p0: &Vector2<f64>,
    t_c: f64,
    tau: &Vector3<f64>,
) -> Result<[f64; COLUMNS.len()]> {
    let (q, qd) = plant.state();
    let pose = plant.chain().at(&q)?;
    let p = pose.tool_position();
    let u = pose.potential_energy();
    let t = plant.time();
    let p_err = (Vector2::new(p.x, p.y) - p0).norm();
    plant.step(tau, t_c)?;
    Ok([
        t, q.x, q.y, q.z, qd.x, qd.y, qd.z, u, p.x, p.y, p_err, tau.x, tau.y, tau.z,
    ])
}

/// The run's plant at its initial state (at rest: q_hold for gravity-hold, on the self-motion
/// manifold at q1(0) for self-motion) and the held point p0 (the hold pose's point, or
/// (px, 0)); shared by the in-process loop and the HIL plant device.
pub fn initial_plant(cfg: &RrpConfig) -> Result<(Plant<3>, Vector2<f64>)> {
    let chain = robots::rrp(&cfg.params)?;
    let (q0, p0) = match cfg.scenario {
        Scenario::GravityHold => {
            let q0 = Vector3::from(cfg.q_hold);
            let p = chain.at(&q0)?.tool_position();
            (q0, Vector2::new(p.x, p.y))
        }
        Scenario::SelfMotion => {
            let p0 = Vector2::new(cfg.px, 0.0);
            (on_manifold(&chain, &p0, cfg.q1_0)?, p0)
        }
        Scenario::Analysis => bail!("the analysis scenario runs no simulation"),
    };
    let plant = Plant::new(chain, None, (q0, Vector3::zeros()))?.with_substeps(cfg.substeps)?;
    Ok((plant, p0))
}

/// Figures of a gravity-hold run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldFigures {
    /// Where rho_g_hat came from.
    pub rho_source: RhoSource,
    /// The controller's rho_g_hat (kg, kg m, kg m).
    pub rho_g_hat: [f64; 3],
    /// rho_g of the plant's description.
    pub rho_g_true: [f64; 3],
    /// max_i |rho_g_hat_i / rho_g_i - 1|.
    pub max_rel_rho_error: f64,
    /// Largest |q_i - q_hold_i| (rad, rad, m).
    pub max_drift_q: [f64; 3],
    /// Largest |tau_i| (N m, N m, N).
    pub max_abs_tau: [f64; 3],
}

/// Figures of a self-motion run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfMotionFigures {
    /// x of the held point (m).
    pub px: f64,
    /// The seed's closed-form q_m (rad, rad, m).
    pub seed_q_m: [f64; 3],
    /// The numerical constrained minimum on the plant.
    pub numeric_q_m: [f64; 3],
    /// q at the end of the run.
    pub final_q: [f64; 3],
    /// [`config_distance`] from the final q to the seed's q_m.
    pub dist_to_seed_q_m: f64,
    /// [`config_distance`] from the final q to the numerical minimum.
    pub dist_to_numeric_q_m: f64,
    /// Whether the run ended within [`CONVERGED`] of the numerical minimum.
    pub converged: bool,
    /// Time (s) from which every later sample is within [`CONVERGED`] of the minimum (NaN if
    /// never).
    pub converged_at_s: f64,
    /// The joint limit that keeps the arm from the minimum, if any.
    pub stopped_by: StopReason,
    /// q3 (m) the minimum needs (with an unbounded stroke).
    pub q3_needed: f64,
    /// How far (m) the minimum lies beyond the stroke (0 if within).
    pub beyond_limit: f64,
    /// Largest |p - p0| (m).
    pub max_p_err: f64,
    /// U at the start (J).
    pub u_start: f64,
    /// U at the end (J).
    pub u_final: f64,
    /// U at the numerical minimum (J).
    pub u_numeric_min: f64,
    /// U at the seed's q_m carried onto the fiber k(q) = p0 (J), from the plant.
    pub u_seed_q_m: f64,
    /// Largest rise of U between consecutive ticks (J).
    pub max_u_rise: f64,
    /// Largest |tau_i| (N m, N m, N).
    pub max_abs_tau: [f64; 3],
}

/// One equilibrium of the analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquilibriumFigures {
    /// q_e (rad, rad, m).
    pub q: [f64; 3],
    /// Eigenvalues of the Hessian of U there, ascending.
    pub eigenvalues: [f64; 3],
    /// Their classification.
    pub kind: EquilibriumKind,
}

/// Figures of the analysis (no simulation).
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisFigures {
    /// The equilibria from the firmware's model.
    pub equilibria: Vec<EquilibriumFigures>,
    /// x of the held point (m).
    pub px: f64,
    /// The seed's q_m.
    pub seed_q_m: [f64; 3],
    /// The numerical constrained minimum (unbounded stroke).
    pub numeric_q_m: [f64; 3],
    /// [`config_distance`] between them.
    pub dist_to_seed_q_m: f64,
    /// U(seed q_m) - U(numerical minimum) (J), both on the fiber k(q) = p0: >= 0.
    pub u_gap_seed: f64,
}

/// Distance (rad or m, [`config_distance`]) within which the self-motion counts as at the
/// minimum.
pub const CONVERGED: f64 = 1e-5;

/// What keeps the self-motion from the exact constrained minimum.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// Nothing: the minimum lies within the stroke.
    None,
    /// The minimum needs q3 > q3_max.
    Q3Max,
    /// The minimum needs q3 < q3_min.
    Q3Min,
}

impl StopReason {
    /// The snake_case name used in summaries (`none`, `q3_max`, `q3_min`).
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Q3Max => "q3_max",
            Self::Q3Min => "q3_min",
        }
    }
}

/// q with q1, q2 wrapped into (-pi, pi].
fn wrap_angles(q: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(wrap(q.x), wrap(q.y), q.z)
}

/// Figures that depend on the scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum RrpFigures {
    /// gravity-hold.
    Hold(HoldFigures),
    /// self-motion.
    SelfMotion(SelfMotionFigures),
    /// analysis.
    Analysis(AnalysisFigures),
}

/// The results of one RRP run (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct RrpSummary {
    /// Which scenario.
    pub scenario: Scenario,
    /// Control rate (Hz).
    pub rate: f64,
    /// Simulated time (s; 0 for the analysis).
    pub duration: f64,
    /// Control periods run.
    pub ticks: usize,
    /// The scenario's figures.
    pub figures: RrpFigures,
}

/// The kebab-case name of an equilibrium's kind.
pub fn kind_name(kind: EquilibriumKind) -> &'static str {
    match kind {
        EquilibriumKind::Minimum => "minimum",
        EquilibriumKind::Maximum => "maximum",
        EquilibriumKind::Saddle => "saddle",
        EquilibriumKind::Degenerate => "degenerate",
    }
}

impl RrpSummary {
    /// The rendered form (keys are the field names; vectors as arrays).
    #[allow(clippy::cast_precision_loss)]
    pub fn to_summary(&self) -> Summary {
        let mut s = Summary::new("rrp");
        s.text("scenario", self.scenario.name());
        if self.scenario != Scenario::Analysis {
            s.qty("rate", self.rate, "Hz")
                .qty("duration", self.duration, "s")
                .num("ticks", self.ticks as f64);
        }
        const Q: &str = "rad, rad, m";
        const TAU: &str = "N m, N m, N";
        match &self.figures {
            RrpFigures::Hold(f) => {
                s.text("rho_source", f.rho_source.name())
                    .vector("rho_g_hat", &f.rho_g_hat, "kg, kg m, kg m")
                    .vector("rho_g_true", &f.rho_g_true, "kg, kg m, kg m")
                    .num("max_rel_rho_error", f.max_rel_rho_error)
                    .vector("max_drift_q", &f.max_drift_q, Q)
                    .vector("max_abs_tau", &f.max_abs_tau, TAU);
            }
            RrpFigures::SelfMotion(f) => {
                s.qty("px", f.px, "m")
                    .vector("seed_q_m", &f.seed_q_m, Q)
                    .vector("numeric_q_m", &f.numeric_q_m, Q)
                    .vector("final_q", &f.final_q, Q)
                    .num("dist_to_seed_q_m", f.dist_to_seed_q_m)
                    .num("dist_to_numeric_q_m", f.dist_to_numeric_q_m)
                    .num("converged", if f.converged { 1.0 } else { 0.0 })
                    .qty("converged_at", f.converged_at_s, "s")
                    .text("stopped_by", f.stopped_by.name())
                    .qty("q3_needed", f.q3_needed, "m")
                    .qty("beyond_limit", f.beyond_limit, "m")
                    .qty("max_p_err", f.max_p_err, "m")
                    .qty("U_start", f.u_start, "J")
                    .qty("U_final", f.u_final, "J")
                    .qty("U_numeric_min", f.u_numeric_min, "J")
                    .qty("U_seed_q_m", f.u_seed_q_m, "J")
                    .qty("max_U_rise", f.max_u_rise, "J")
                    .vector("max_abs_tau", &f.max_abs_tau, TAU);
            }
            RrpFigures::Analysis(f) => {
                for (i, e) in f.equilibria.iter().enumerate() {
                    let k = i + 1;
                    s.vector(&format!("eq{k}_q"), &e.q, Q)
                        .vector(&format!("eq{k}_eig"), &e.eigenvalues, "")
                        .text(&format!("eq{k}_kind"), kind_name(e.kind));
                }
                s.qty("px", f.px, "m")
                    .vector("seed_q_m", &f.seed_q_m, Q)
                    .vector("numeric_q_m", &f.numeric_q_m, Q)
                    .num("dist_to_seed_q_m", f.dist_to_seed_q_m)
                    .qty("U_gap_seed", f.u_gap_seed, "J");
            }
        }
        s
    }

    /// The gravity-hold figures.
    pub fn hold(&self) -> Option<&HoldFigures> {
        match &self.figures {
            RrpFigures::Hold(f) => Some(f),
            _ => None,
        }
    }

    /// The self-motion figures.
    pub fn self_motion(&self) -> Option<&SelfMotionFigures> {
        match &self.figures {
            RrpFigures::SelfMotion(f) => Some(f),
            _ => None,
        }
    }

    /// The analysis figures.
    pub fn analysis(&self) -> Option<&AnalysisFigures> {
        match &self.figures {
            RrpFigures::Analysis(f) => Some(f),
            _ => None,
        }
    }
}

/// One RRP run kept whole in memory: the table of every tick (empty for `analysis`), its
/// summary and timing (none for `analysis`).
#[derive(Debug, Clone)]
pub struct RrpRun {
    /// Every tick (columns [`COLUMNS`]).
    pub table: Table,
    /// The results.
    pub summary: RrpSummary,
    /// Wall time and real-time factor of the closed loop.
    pub timing: Option<Timing>,
}

impl RrpRun {
    /// The rendered summary with the timing.
    pub fn report(&self) -> Summary {
        let mut s = self.summary.to_summary();
        if let Some(t) = self.timing {
            s.timing(t);
        }
        s
    }
}

/// The running statistics of an RRP run, fed row by row (O(1) memory).
#[derive(Debug, Clone)]
struct RrpAnalyzer {
    ticks: usize,
    drift: [Drift; 3],
    tau: [MaxAbs; 3],
    p_err: MaxAbs,
    u_first: Option<f64>,
    u_last: f64,
    u_rise: MaxRise,
    /// Self-motion: the numerical minimum the run is judged against, and the time from which
    /// every sample has been within [`CONVERGED`] of it.
    target: Option<Vector3<f64>>,
    converged_since: Option<f64>,
}

impl RrpAnalyzer {
    fn new(cfg: &RrpConfig) -> Self {
        Self {
            ticks: 0,
            drift: cfg.q_hold.map(Drift::from),
            tau: [MaxAbs::default(); 3],
            p_err: MaxAbs::default(),
            u_first: None,
            u_last: f64::NAN,
            u_rise: MaxRise::default(),
            target: None,
            converged_since: None,
        }
    }

    fn max_abs_tau(&self) -> [f64; 3] {
        self.tau.map(|m| m.get())
    }
}

impl RowSink for RrpAnalyzer {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        let &[t, q1, q2, q3, _, _, _, u, _, _, p_err, tau1, tau2, tau3] = row else {
            bail!(
                "an RRP row has {} columns, not {}",
                COLUMNS.len(),
                row.len()
            );
        };
        self.ticks += 1;
        for (d, q) in self.drift.iter_mut().zip([q1, q2, q3]) {
            d.push(q);
        }
        for (m, t) in self.tau.iter_mut().zip([tau1, tau2, tau3]) {
            m.push(t);
        }
        self.p_err.push(p_err);
        self.u_first.get_or_insert(u);
        self.u_last = u;
        self.u_rise.push(u);
        if let Some(target) = &self.target {
            if config_distance(&Vector3::new(q1, q2, q3), target) > CONVERGED {
                self.converged_since = None;
            } else {
                self.converged_since.get_or_insert(t);
            }
        }
        Ok(())
    }
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Runs one scenario and keeps every tick (tests, short runs); the CLI streams instead
/// ([`simulate_to`]). Summary fields: [`RrpSummary`].
pub fn simulate(cfg: &RrpConfig) -> Result<RrpRun> {
    let mut table = Table::new(&COLUMNS);
    let (summary, timing) = simulate_to(cfg, &mut [&mut table])?;
    Ok(RrpRun {
        table,
        summary,
        timing,
    })
}

/// Runs one scenario, handing each tick's row (columns [`COLUMNS`]) to `sinks`; returns the
/// summary (computed online) and the closed loop's timing (`None` for `analysis`, which runs
/// no simulation and hands no rows). Checks `cfg` first ([`RrpConfig::check`]).
pub fn simulate_to(
    cfg: &RrpConfig,
    sinks: &mut [&mut dyn RowSink],
) -> Result<(RrpSummary, Option<Timing>)> {
    cfg.check()?;
    if cfg.scenario == Scenario::Analysis {
        let summary = RrpSummary {
            scenario: cfg.scenario,
            rate: cfg.rate,
            duration: 0.0,
            ticks: 0,
            figures: RrpFigures::Analysis(analysis_figures(cfg)?),
        };
        return Ok((summary, None));
    }
    let n = cfg.ticks()?;
    let start = std::time::Instant::now();
    let mut lp = RrpLoop::new(cfg)?;
    let mut an = RrpAnalyzer::new(cfg);
    // The self-motion is judged against the exact constrained minimum of U with p fixed, found
    // on the plant with an unbounded stroke (so a minimum beyond q3_max is reported, not hidden).
    let minimum = self_motion_minimum(cfg, &lp.p0)?;
    if let Some((_, m)) = &minimum {
        an.target = Some(m.q);
    }
    run(&mut lp, n, &mut an, sinks)?;
    let timing = Timing::new(cfg.duration, start.elapsed().as_secs_f64());
    let rho = match &lp.controller {
        Controller::Hold { ctl, .. } => Some(ctl.rho_g_hat().map(f64::from)),
        Controller::SelfMotion { .. } => None,
    };
    let (q_end, _) = lp.plant.state();
    let summary = figures(cfg, &an, rho, &lp.p0, &q_end, minimum)?;
    Ok((summary, Some(timing)))
}

/// The summary of the rows of a run of `cfg` (columns [`COLUMNS`]) that ended at `q_end`, as
/// the in-process run computes it; rho_g_hat for gravity-hold is `rho_g_hat` (the HIL node's:
/// the exact rho_g of the configuration). For runs outside this process (the HIL plant).
pub fn summarize(
    cfg: &RrpConfig,
    table: &Table,
    q_end: &Vector3<f64>,
    rho_g_hat: Vector3<f64>,
) -> Result<RrpSummary> {
    let mut rows = RrpRows::new(cfg)?;
    let names: Vec<&str> = COLUMNS.to_vec();
    let cols: Vec<&[f64]> = names
        .iter()
        .map(|c| table.require(c))
        .collect::<Result<_>>()?;
    let mut row = [0.0; COLUMNS.len()];
    for k in 0..table.len() {
        for (x, c) in row.iter_mut().zip(&cols) {
            *x = c.get(k).copied().unwrap_or(f64::NAN);
        }
        rows.push(&row)?;
    }
    rows.finish(cfg, q_end, rho_g_hat)
}

/// The summary of a run outside this process (the HIL plant's rows) computed online, row by
/// row as they come ([`RowSink`], O(1) memory), with the figures [`summarize`] gives.
pub struct RrpRows {
    an: RrpAnalyzer,
    p0: Vector2<f64>,
    minimum: Option<(Chain<3>, ConstrainedMin)>,
}

impl RrpRows {
    /// The analysis of a run of `cfg` (its start point p0 and, for the self-motion, the exact
    /// constrained minimum the run should reach).
    pub fn new(cfg: &RrpConfig) -> Result<Self> {
        let (_, p0) = initial_plant(cfg)?;
        let mut an = RrpAnalyzer::new(cfg);
        let minimum = self_motion_minimum(cfg, &p0)?;
        if let Some((_, m)) = &minimum {
            an.target = Some(m.q);
        }
        Ok(Self { an, p0, minimum })
    }

    /// The figures of the rows seen, for a run that ended at `q_end` with the node's
    /// `rho_g_hat` (gravity-hold).
    pub fn finish(
        self,
        cfg: &RrpConfig,
        q_end: &Vector3<f64>,
        rho_g_hat: Vector3<f64>,
    ) -> Result<RrpSummary> {
        let rho = (cfg.scenario == Scenario::GravityHold).then_some(rho_g_hat);
        figures(cfg, &self.an, rho, &self.p0, q_end, self.minimum)
    }
}

impl RowSink for RrpRows {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        self.an.push(row)
    }
}

/// The exact constrained minimum of U with p fixed at `p0` for a self-motion run, on the plant
/// with an unbounded stroke (so a minimum beyond q3_max is reported, not hidden).
fn self_motion_minimum(
    cfg: &RrpConfig,
    p0: &Vector2<f64>,
) -> Result<Option<(Chain<3>, ConstrainedMin)>> {
    if cfg.scenario != Scenario::SelfMotion {
        return Ok(None);
    }
    let free = robots::rrp(&RrpDescription {
        q3_max: UNBOUNDED_STROKE,
        ..cfg.params
    })?;
    let m = constrained_minimum(&free, p0)?;
    Ok(Some((free, m)))
}

/// The figures of a run from its analyzer, rho_g_hat (gravity-hold), p0, the final q and the
/// minimum (self-motion).
fn figures(
    cfg: &RrpConfig,
    an: &RrpAnalyzer,
    rho: Option<Vector3<f64>>,
    p0: &Vector2<f64>,
    q_end: &Vector3<f64>,
    minimum: Option<(Chain<3>, ConstrainedMin)>,
) -> Result<RrpSummary> {
    let figures = match rho {
        Some(rho) => {
            let truth = rho_g_of(&cfg.params);
            let rel = (rho - truth)
                .component_div(&truth)
                .iter()
                .fold(0.0_f64, |m, x| m.max(x.abs()));
            RrpFigures::Hold(HoldFigures {
                rho_source: cfg.rho_source,
                rho_g_hat: arr(&rho),
                rho_g_true: arr(&truth),
                max_rel_rho_error: rel,
                max_drift_q: an.drift.map(|d| d.get()),
                max_abs_tau: an.max_abs_tau(),
            })
        }
        None => {
            let (free, numeric) = minimum.context("self-motion without its minimum")?;
            let seed_qm = wrap_angles(
                &firmware_arm(&cfg.params)?
                    .q_m(narrow(cfg.px))?
                    .map(f64::from),
            );
            // on the fiber: the f32 seed q_m lies off it by its rounding
            let u_seed_q_m = free
                .at(&on_manifold(&free, p0, seed_qm.x)?)?
                .potential_energy();
            let q_end = wrap_angles(q_end);
            let (stopped_by, beyond_limit) = if numeric.q.z > cfg.params.q3_max {
                (StopReason::Q3Max, numeric.q.z - cfg.params.q3_max)
            } else if numeric.q.z < cfg.params.q3_min {
                (StopReason::Q3Min, cfg.params.q3_min - numeric.q.z)
            } else {
                (StopReason::None, 0.0)
            };
            let dist = config_distance(&q_end, &numeric.q);
            RrpFigures::SelfMotion(SelfMotionFigures {
                px: cfg.px,
                seed_q_m: arr(&seed_qm),
                numeric_q_m: arr(&numeric.q),
                final_q: arr(&q_end),
                dist_to_seed_q_m: config_distance(&q_end, &seed_qm),
                dist_to_numeric_q_m: dist,
                converged: dist <= CONVERGED,
                converged_at_s: an.converged_since.unwrap_or(f64::NAN),
                stopped_by,
                q3_needed: numeric.q.z,
                beyond_limit,
                max_p_err: an.p_err.get(),
                u_start: an.u_first.unwrap_or(f64::NAN),
                u_final: an.u_last,
                u_numeric_min: numeric.u,
                u_seed_q_m,
                max_u_rise: an.u_rise.get(),
                max_abs_tau: an.max_abs_tau(),
            })
        }
    };
    Ok(RrpSummary {
        scenario: cfg.scenario,
        rate: cfg.rate,
        duration: cfg.duration,
        ticks: an.ticks,
        figures,
    })
}

fn analysis_figures(cfg: &RrpConfig) -> Result<AnalysisFigures> {
    let arm = firmware_arm(&cfg.params)?;
    let equilibria = arm
        .equilibria()
        .iter()
        .map(|e| EquilibriumFigures {
            q: arr(&e.q.map(f64::from)),
            eigenvalues: arr(&e.eigenvalues.map(f64::from)),
            kind: e.kind,
        })
        .collect();
    let chain = robots::rrp(&RrpDescription {
        q3_max: UNBOUNDED_STROKE,
        ..cfg.params
    })?;
    let p0 = Vector2::new(cfg.px, 0.0);
    let numeric = constrained_minimum(&chain, &p0)?;
    let seed_qm = wrap_angles(&arm.q_m(narrow(cfg.px))?.map(f64::from));
    // U(seed q_m) - U(exact) >= 0, both on the fiber k(q) = p0 (the f32 seed q_m lies off it by
    // its rounding): the seed's q1 carried onto the fiber.
    let on_fiber = on_manifold(&chain, &p0, seed_qm.x)?;
    Ok(AnalysisFigures {
        equilibria,
        px: cfg.px,
        seed_q_m: arr(&seed_qm),
        numeric_q_m: arr(&numeric.q),
        dist_to_seed_q_m: config_distance(&numeric.q, &seed_qm),
        u_gap_seed: chain.at(&on_fiber)?.potential_energy() - numeric.u,
    })
}
