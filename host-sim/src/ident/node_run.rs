//! The payload identification as the node runs it (seed Ex. 2 on the MCU), in process: the
//! firmware's link robot ([`firmware::node::LinkRobot`]: exciting trajectory, causal qdd, f32
//! RLS, verdict) stepped against the independent f64 link plant ([`robots::link`]), with the
//! sensor noise of the `ident` scenario ([`super::experiment`]):
//!
//! - position: a 16-bit encoder ([`Quantizer::per_rev`] of `encoder_counts`); velocity: the
//!   plant's, at the joint-state frame's quantum 1e-4 rad/s;
//! - torque: the plant receives the commanded torque plus white noise of `noise` times the RMS
//!   torque of the noiseless run (the node regresses on the torque it commanded: the same
//!   statistics as the scenario's noisy torque reading of an exact actuator).
//!
//! The run: `Identify` for `identify_s`, then `Apply`, then `apply_s` more on the trajectory
//! with the identified feedforward (the tracking error before and after is reported).
use anyhow::{Context, Result};
use firmware::ident::payload::IdentReport;
use firmware::model::link::{LinkParams, Payload};
use firmware::node::{LinkControl, LinkRobot, Robot, RobotInput};
use firmware::protocol::{LinkCommandCode, LinkIdent, LinkIdentReason, LinkIdentState, MAX_JOINTS};
use nalgebra::SVector;
use rand::{rngs::StdRng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

use super::regressor::Case;
use crate::plant::robots::{self, LinkDescription};
use crate::plant::Plant;
use crate::scenario::Summary;
use crate::sensors::{Quantizer, Stage};

/// Quantum of the joint-state frame's velocity (rad/s).
pub const QD_QUANTUM: f64 = 1e-4;

/// One run's settings; [`Default`]: the `ident` scenario's link, payload and noise.
#[derive(Debug, Clone)]
pub struct NodeRunSetup {
    /// Gravity (8) or horizontal (10).
    pub case: Case,
    /// The plant's link and payload (the truth).
    pub link: LinkDescription,
    /// Relative torque noise (fraction of the RMS torque).
    pub noise: f64,
    /// Encoder counts per revolution.
    pub encoder_counts: u32,
    /// Noise seed.
    pub seed: u64,
    /// Seconds of identification before `Apply`.
    pub identify_s: f64,
    /// Seconds after `Apply`.
    pub apply_s: f64,
    /// The node's settings.
    pub control: LinkControl,
}

impl Default for NodeRunSetup {
    fn default() -> Self {
        let s = super::experiment::Setup::default();
        Self {
            case: Case::Gravity,
            link: s.link,
            noise: s.noise,
            encoder_counts: s.encoder_counts,
            seed: 1,
            identify_s: 20.0,
            apply_s: 5.0,
            control: LinkControl::default(),
        }
    }
}

impl NodeRunSetup {
    /// The plant's gravity for this case.
    pub fn g0(&self) -> f64 {
        if self.case.has_gravity() {
            self.link.g0
        } else {
            0.0
        }
    }

    /// The node's known link (seed eq. (2)) of the plant's bare link.
    pub fn link_params(&self) -> Result<LinkParams> {
        let d = &self.link;
        Ok(LinkParams::new(
            d.i as f32,
            (d.m * d.dc) as f32,
            d.l as f32,
            self.g0() as f32,
        )?)
    }

    /// The truth the estimate aims at: (m_p, I_p) (gravity) or (I_p + m_p l^2, 0).
    pub fn truth(&self) -> (f64, f64) {
        let d = &self.link;
        if self.case.has_gravity() {
            (d.m_p, d.i_p)
        } else {
            (d.i_p + d.m_p * d.l * d.l, 0.0)
        }
    }
}

/// What a run gave.
#[derive(Debug, Clone)]
pub struct NodeRun {
    /// The identification's report at `Apply`.
    pub report: IdentReport,
    /// The `LinkIdent` message at the end of the run (after `Apply`; what the node sends).
    pub message: LinkIdent,
    /// The payload in force after `Apply`.
    pub applied: Payload,
    /// RMS tracking error |q_d - q| over the last `apply_s` s before `Apply` and after it.
    pub rms_error_before: f64,
    /// See `rms_error_before`.
    pub rms_error_after: f64,
    /// RMS of the commanded torque (noiseless pilot run), N m.
    pub tau_rms: f64,
}

/// The link plant of a run as the node's sensors see it (module doc): the independent f64
/// plant, the encoder and the velocity quantum on the way out, the torque noise on the way in.
/// The in-process run ([`run`]) and the HIL plant device (`host_sim::hil::link`) step the same
/// one, so both draw the same noise sequence.
pub struct LinkPlantSim {
    plant: Plant<1>,
    enc: Quantizer,
    vel: Quantizer,
    rng: StdRng,
    tau_sigma: f64,
    h: f64,
}

impl LinkPlantSim {
    /// The plant of `s` at the trajectory's start (q_d(0), qd_d(0)), torque noise `tau_sigma`
    /// (N m).
    pub fn new(s: &NodeRunSetup, tau_sigma: f64) -> Result<Self> {
        let desc = LinkDescription {
            g0: s.g0(),
            ..s.link
        };
        let chain = robots::link(&desc).context("building the link plant")?;
        let (q0, qd0, _) = s.control.trajectory(0.0);
        let plant = Plant::new(
            chain,
            None,
            (
                SVector::from([f64::from(q0)]),
                SVector::from([f64::from(qd0)]),
            ),
        )?;
        Ok(Self {
            plant,
            enc: Quantizer::per_rev(f64::from(s.encoder_counts))?,
            vel: Quantizer::new(QD_QUANTUM)?,
            rng: StdRng::seed_from_u64(s.seed),
            tau_sigma,
            h: f64::from(s.control.t_c),
        })
    }

    /// Control period (s).
    pub fn t_c(&self) -> f64 {
        self.h
    }

    /// `(q, qd)` as the node reads them: the encoder's q, qd at the frame's quantum (f32).
    #[allow(clippy::cast_possible_truncation)] // the node is f32
    pub fn sample(&mut self) -> (f32, f32) {
        let (q, qd) = self.plant.state();
        (self.enc.apply(q[0]) as f32, self.vel.apply(qd[0]) as f32)
    }

    /// One period under the commanded `tau` plus the torque noise (zero-order hold).
    pub fn advance(&mut self, tau: f64) -> Result<()> {
        let n: f64 = StandardNormal.sample(&mut self.rng);
        self.plant
            .step(&SVector::from([tau + self.tau_sigma * n]), self.h)?;
        Ok(())
    }

    /// The plant's `(q, qd)` now.
    pub fn state(&self) -> (f64, f64) {
        let (q, qd) = self.plant.state();
        (q[0], qd[0])
    }
}

/// Control periods of `Identify` and of the whole run.
pub fn periods(s: &NodeRunSetup) -> (u32, u32) {
    let h = f64::from(s.control.t_c);
    let n_ident = (s.identify_s / h).round() as u32;
    (n_ident, n_ident + (s.apply_s / h).round() as u32)
}

/// Steps the node robot against the plant (module doc); `tau_sigma` the torque noise (N m),
/// returns the robot, the tracking errors, the torques applied.
fn simulate(
    s: &NodeRunSetup,
    tau_sigma: f64,
    mut on_apply: impl FnMut(&LinkRobot),
) -> Result<(LinkRobot, Vec<f64>, Vec<f64>)> {
    let mut plant = LinkPlantSim::new(s, tau_sigma)?;
    let mut robot = LinkRobot::new(s.link_params()?, Payload::default(), s.control)?;
    robot.start();
    let (n_ident, n_all) = periods(s);
    let (mut errors, mut taus) = (Vec::new(), Vec::new());
    for k in 0..n_all {
        let cmd = if k < n_ident {
            LinkCommandCode::Identify
        } else {
            LinkCommandCode::Apply
        };
        if k == n_ident {
            on_apply(&robot);
        }
        let (q, qd) = plant.sample();
        let mut qa = [0.0f32; MAX_JOINTS];
        let mut qda = [0.0f32; MAX_JOINTS];
        qa[0] = q;
        qda[0] = qd;
        let out = robot.step(&RobotInput {
            q: qa,
            qd: qda,
            sample: k,
            setpoint: cmd,
            force: None,
        });
        anyhow::ensure!(
            out.fault.is_none(),
            "node fault {:?} at step {k}",
            out.fault
        );
        let tau = f64::from(out.tau[0]);
        taus.push(tau);
        plant.advance(tau)?;
        errors.push(tracking_error(s, k, plant.state().0));
    }
    Ok((robot, errors, taus))
}

/// `q_d - q` after period `k` (against the trajectory at the time the node is at).
pub fn tracking_error(s: &NodeRunSetup, k: u32, q: f64) -> f64 {
    let h = f64::from(s.control.t_c);
    let (q_d, _, _) = s.control.trajectory(((f64::from(k) + 1.0) * h) as f32);
    f64::from(q_d) - q
}

/// The RMS torque of the noiseless run (N m): the scale of the torque noise.
pub fn tau_rms(s: &NodeRunSetup) -> Result<f64> {
    let (_, _, taus) = simulate(s, 0.0, |_| {})?;
    Ok(rms(&taus))
}

/// Root mean square of `x` (0 for none).
pub fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// One run (module doc): a noiseless pilot for the RMS torque, then the noisy run.
pub fn run(s: &NodeRunSetup) -> Result<NodeRun> {
    let tau_rms = tau_rms(s)?;
    let mut at_apply = None;
    let (robot, errors, _) = simulate(s, s.noise * tau_rms, |r| {
        at_apply = Some(r.ident().report());
    })?;
    let report = at_apply.context("the run never reached Apply")?;
    let message = robot.ident_message();
    let h = f64::from(s.control.t_c);
    let n_apply = (s.apply_s / h).round() as usize;
    let n_ident = errors.len() - n_apply;
    Ok(NodeRun {
        report,
        message,
        applied: *robot.payload(),
        rms_error_before: rms(&errors[n_ident.saturating_sub(n_apply)..n_ident]),
        rms_error_after: rms(&errors[n_ident..]),
        tau_rms,
    })
}

/// The figures of one identification run on the node, in process ([`NodeRun::summary`]) or
/// over the bus (`host_sim::hil::link`): the same keys, so the two compare key by key.
#[derive(Debug, Clone, Copy)]
pub struct NodeRunFigures {
    /// The node's `LinkIdent` at the end of the run.
    pub message: LinkIdent,
    /// The payload rows (m_p, I_p) in force at the end (after `Apply`: the identified one).
    pub applied: Payload,
    /// RMS tracking error over the last `apply_s` s before `Apply` (rad).
    pub rms_error_before: f64,
    /// RMS tracking error after `Apply` (rad).
    pub rms_error_after: f64,
    /// RMS torque of the noiseless run (N m).
    pub tau_rms: f64,
}

impl NodeRunFigures {
    /// The summary (kind `link-ident`): the estimates of `LinkIdent` (theta_1, theta_2, their
    /// standard errors, state, reason), their relative errors against the plant's truth, the
    /// payload in force, the tracking errors before and after `Apply`.
    pub fn summary(&self, s: &NodeRunSetup) -> Summary {
        let m = &self.message;
        let (t1, t2) = s.truth();
        let name = |c: &[(u8, &'static str)], code: u8| {
            c.iter().find(|(k, _)| *k == code).map_or("?", |(_, n)| *n)
        };
        let mut out = Summary::new("link-ident");
        out.text(
            "case",
            if m.horizontal {
                "horizontal"
            } else {
                "gravity"
            },
        )
        .num("seed", s.seed as f64)
        .qty(
            "theta_1",
            f64::from(m.theta_1),
            if m.horizontal { "kg m^2" } else { "kg" },
        )
        .qty("theta_2", f64::from(m.theta_2), "kg m^2")
        .qty(
            "se_1",
            f64::from(m.se_1),
            if m.horizontal { "kg m^2" } else { "kg" },
        )
        .qty("se_2", f64::from(m.se_2), "kg m^2")
        .qty("true_1", t1, if m.horizontal { "kg m^2" } else { "kg" })
        .qty("true_2", t2, "kg m^2")
        .num("rel_err_1", (f64::from(m.theta_1) - t1) / t1);
        if !m.horizontal {
            out.num("rel_err_2", (f64::from(m.theta_2) - t2) / t2);
        }
        out.text("state", name(LinkIdentState::CHOICES, m.state.code()))
            .text("reason", name(LinkIdentReason::CHOICES, m.reason.code()))
            .flag("applied", m.applied)
            .qty("m_p_in_force", f64::from(self.applied.m_p), "kg")
            .qty("I_p_in_force", f64::from(self.applied.i_p), "kg m^2")
            .qty("rms_error_before", self.rms_error_before, "rad")
            .qty("rms_error_after", self.rms_error_after, "rad")
            .qty("tau_rms", self.tau_rms, "N m");
        out
    }
}

impl NodeRun {
    /// The run's figures ([`NodeRunFigures`]).
    pub fn figures(&self) -> NodeRunFigures {
        NodeRunFigures {
            message: self.message,
            applied: self.applied,
            rms_error_before: self.rms_error_before,
            rms_error_after: self.rms_error_after,
            tau_rms: self.tau_rms,
        }
    }

    /// The run's summary ([`NodeRunFigures::summary`]).
    pub fn summary(&self, s: &NodeRunSetup) -> Summary {
        self.figures().summary(s)
    }
}
