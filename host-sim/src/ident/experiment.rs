//! The identification experiment of seed Ex. 2 end to end: design an exciting trajectory, drive
//! the independent f64 link plant (`plant::robots::link`) along it with a computed-torque PD
//! controller, record q (encoder-quantised) and tau (with noise), estimate qdd offline, and run
//! both estimators: the f64 batch SVD fit and the firmware's f32 RLS.
//!
//! Noise model: the recorded torque is `tau + sigma * rms(tau) * n_k`, `n_k ~ N(0, 1)` white
//! (`sigma` relative to the RMS torque of the run); the recorded position is the true one rounded
//! to an encoder of `encoder_counts` counts per revolution. The tracking controller sees the
//! plant's state (it only has to make the trajectory happen; the estimators see only the
//! recorded channels). It uses the firmware's model of the bare link (no payload):
//! `tau = I_0 (qdd_d + kp e + kd edot) + m d_c g sin q`.
use super::accel::{self, DEFAULT_FC};
use super::base::BaseParam;
use super::batch::{self, BatchFit};
use super::excite::{self, Designed, ExciteOptions};
use super::regressor::{Case, KnownLink};
use crate::plant::robots::{self, LinkDescription};
use crate::plant::Plant;
use anyhow::{Context, Result};
use firmware::ident::link::{all_unknown_sample, horizontal_sample, payload_sample};
use firmware::ident::{Estimate, Excitation, Rls, RlsConfig};
use firmware::model::link::{Link, LinkParams, Payload};
use nalgebra::{DMatrix, DVector, SVector, Vector1};
use rand::{rngs::StdRng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

/// Everything that defines one run; [`Default`] gives the documented values.
#[derive(Debug, Clone, Serialize)]
pub struct Setup {
    /// Which part of Ex. 2.
    pub case: Case,
    /// Bare link: m = 2 kg, d_c = 0.25 m, I = 1/6 kg m^2 (uniform rod of l = 0.5 m), g0 = 9.81.
    pub link: LinkDescription,
    /// Relative torque noise sigma (fraction of the RMS torque). Default 0.01.
    pub noise: f64,
    /// Recorded samples. Default 20 000 (20 s at 1 kHz: two periods of the trajectory).
    pub samples: usize,
    /// Sampling (= control) period, s. Default 1e-3.
    pub dt: f64,
    /// Encoder resolution, counts per revolution (0: none). Default 65 536 (16 bit).
    pub encoder_counts: u32,
    /// Zero-phase low-pass cut-off for qdd, Hz; `None`: raw double differencing. Default 5 Hz.
    pub fc: Option<f64>,
    /// RNG seed of the noise (the trajectory design has its own in `excite`). Default 1.
    pub seed: u64,
    /// Trajectory design.
    pub excite: ExciteOptions,
    /// Computed-torque PD gains (kp 1/s^2, kd 1/s). Default 400, 40.
    pub kp: f64,
    /// See `kp`.
    pub kd: f64,
    /// Samples dropped at each end of the record before estimating. Default 500.
    pub trim: usize,
}

impl Default for Setup {
    fn default() -> Self {
        Self {
            case: Case::Gravity,
            link: LinkDescription {
                i: 2.0 * 0.5 * 0.5 / 3.0,
                m: 2.0,
                dc: 0.25,
                l: 0.5,
                m_p: 1.0,
                i_p: 0.05,
                g0: 9.81,
            },
            noise: 0.01,
            samples: 20_000,
            dt: 1e-3,
            encoder_counts: 65_536,
            fc: Some(DEFAULT_FC),
            seed: 1,
            excite: ExciteOptions::default(),
            kp: 400.0,
            kd: 40.0,
            trim: 500,
        }
    }
}

impl Setup {
    /// The known-link data of the regressors (g0 = 0 in the horizontal case).
    pub fn known(&self) -> KnownLink {
        KnownLink {
            i: self.link.i,
            m_dc: self.link.m * self.link.dc,
            l: self.link.l,
            g0: if self.case.has_gravity() {
                self.link.g0
            } else {
                0.0
            },
        }
    }
}

/// The recorded channels of a run, one entry per sample.
#[derive(Debug, Clone, Default)]
pub struct Record {
    /// Time, s.
    pub t: Vec<f64>,
    /// True position, rad.
    pub q: Vec<f64>,
    /// Exact acceleration of the plant at the sample (for the bias comparison), rad/s^2.
    pub qdd: Vec<f64>,
    /// Applied torque (held over the sample period), N m.
    pub tau: Vec<f64>,
    /// Encoder reading, rad.
    pub q_meas: Vec<f64>,
    /// Torque reading, N m.
    pub tau_meas: Vec<f64>,
}

/// Encoder rounding to `counts` per revolution (identity for 0).
pub fn quantise(q: f64, counts: u32) -> f64 {
    if counts == 0 {
        return q;
    }
    let quantum = std::f64::consts::TAU / f64::from(counts);
    (q / quantum).round() * quantum
}

/// Designs the trajectory for the payload regressor (8) under gravity (the same motion serves
/// all three cases).
pub fn design(setup: &Setup) -> Result<Designed> {
    let k = KnownLink {
        g0: setup.link.g0,
        ..setup.known()
    };
    excite::optimise(&setup.excite, &|q, qdd| {
        Case::Gravity.row(&k, q, qdd, 0.0).0
    })
}

/// Runs the plant along `traj` and records it (module doc for the controller and noise).
pub fn simulate(setup: &Setup, traj: &excite::FourierTrajectory) -> Result<Record> {
    let g0 = if setup.case.has_gravity() {
        setup.link.g0
    } else {
        0.0
    };
    let desc = LinkDescription { g0, ..setup.link };
    let chain = robots::link(&desc).context("building the link plant")?;
    let (q0, qd0, _) = traj.eval(0.0);
    let mut plant = Plant::new(chain, None, (SVector::from([q0]), SVector::from([qd0])))?;
    let ctrl = Link::new(LinkParams::new(
        desc.i as f32,
        (desc.m * desc.dc) as f32,
        desc.l as f32,
        g0 as f32,
    )?)?;
    let mut rec = Record::default();
    for k in 0..setup.samples {
        let t = k as f64 * setup.dt;
        let (q, qd) = plant.state();
        let (q, qd) = (q[0], qd[0]);
        let (q_d, qd_d, qdd_d) = traj.eval(t);
        let v = qdd_d + setup.kp * (q_d - q) + setup.kd * (qd_d - qd);
        let tau = f64::from(ctrl.tau(q as f32, v as f32, &Payload::default())?);
        let tau_v = SVector::from([tau]);
        let qdd = plant.accel(&tau_v)?.qdd[0];
        rec.t.push(t);
        rec.q.push(q);
        rec.qdd.push(qdd);
        rec.tau.push(tau);
        rec.q_meas.push(quantise(q, setup.encoder_counts));
        plant.step(&tau_v, setup.dt)?;
    }
    let rms = (rec.tau.iter().map(|x| x * x).sum::<f64>() / rec.tau.len().max(1) as f64).sqrt();
    let mut rng = StdRng::seed_from_u64(setup.seed);
    rec.tau_meas = rec
        .tau
        .iter()
        .map(|&x| {
            let n: f64 = StandardNormal.sample(&mut rng);
            x + setup.noise * rms * n
        })
        .collect();
    Ok(rec)
}

/// Where the accelerations fed to the estimators come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum AccelSource {
    /// The plant's exact qdd (reference).
    Exact,
    /// Zero-phase Butterworth then central differences of the encoder reading.
    Filtered,
    /// Raw double differencing of the encoder reading.
    Raw,
    /// The qdd column of a logged file (`ident --input`).
    Logged,
}

/// `(q, qdd, tau)` samples for the estimators, edges trimmed.
pub fn samples(setup: &Setup, rec: &Record, source: AccelSource) -> Result<Vec<(f64, f64, f64)>> {
    let (q, qdd) = match source {
        AccelSource::Exact | AccelSource::Logged => (rec.q.clone(), rec.qdd.clone()),
        AccelSource::Filtered => {
            let k = accel::estimate(&rec.q_meas, setup.dt, Some(setup.fc.unwrap_or(DEFAULT_FC)))?;
            (k.q, k.qdd)
        }
        AccelSource::Raw => {
            let k = accel::estimate(&rec.q_meas, setup.dt, None)?;
            (k.q, k.qdd)
        }
    };
    let n = rec.t.len();
    anyhow::ensure!(
        n > 2 * setup.trim + 10,
        "too few samples ({n}) for a trim of {}",
        setup.trim
    );
    Ok((setup.trim..n - setup.trim)
        .map(|k| (q[k], qdd[k], rec.tau_meas[k]))
        .collect())
}

/// Batch fit of the case's regressor over `data`.
pub fn batch_fit(setup: &Setup, data: &[(f64, f64, f64)]) -> Result<BatchFit> {
    let k = setup.known();
    let case = setup.case;
    let cols = case.names().len();
    let mut y = DMatrix::zeros(data.len(), cols);
    let mut tau = DVector::zeros(data.len());
    for (r, &(q, qdd, t)) in data.iter().enumerate() {
        let (row, out) = case.row(&k, q, qdd, t);
        for (c, v) in row.into_iter().enumerate() {
            y[(r, c)] = v;
        }
        tau[r] = out;
    }
    batch::fit(&y, &tau, case.names())
}

/// The firmware RLS run over `data`, in f32, for the case's identifiable parameters.
#[derive(Debug, Clone, Serialize)]
pub struct RlsRun {
    /// Names of the estimated parameters.
    pub names: Vec<String>,
    /// Estimates after every sample (row per sample).
    pub history: Vec<Vec<f64>>,
    /// Final estimate.
    pub theta: Vec<f64>,
    /// Excitation verdict at the end: `true` if [`Estimate::Ready`].
    pub ready: bool,
    /// Condition number of the RLS information matrix at the end.
    pub cond: f64,
    /// Samples rejected by the RLS.
    pub rejected: u32,
}

/// Names of the RLS parameters of each case (the seed's (8), (10), (11)).
pub fn rls_names(case: Case) -> &'static [&'static str] {
    match case {
        Case::Gravity => &["m_p", "I_p"],
        Case::Horizontal => &["I_p + m_p l^2"],
        Case::AllUnknown => &["m_dc + m_p l", "I + I_p + m_p l^2"],
    }
}

/// True values of [`rls_names`].
pub fn rls_truth(setup: &Setup) -> Vec<f64> {
    let d = &setup.link;
    let (l, m_dc) = (d.l, d.m * d.dc);
    match setup.case {
        Case::Gravity => vec![d.m_p, d.i_p],
        Case::Horizontal => vec![d.i_p + d.m_p * l * l],
        Case::AllUnknown => vec![m_dc + d.m_p * l, d.i + d.i_p + d.m_p * l * l],
    }
}

fn run_rls_n<const N: usize>(
    cfg: RlsConfig,
    data: &[(f64, f64, f64)],
    mut sample: impl FnMut(f32, f32, f32) -> Result<(SVector<f32, N>, f32)>,
) -> Result<(Vec<Vec<f64>>, Rls<N>)> {
    let mut rls = Rls::<N>::new(cfg, SVector::<f32, N>::zeros())?;
    let mut history = Vec::with_capacity(data.len());
    for &(q, qdd, tau) in data {
        let (phi, y) = sample(q as f32, qdd as f32, tau as f32)?;
        // A refused sample is counted inside the RLS and skipped here.
        let _ = rls.update(&phi, y);
        history.push(rls.theta().iter().map(|&x| f64::from(x)).collect());
    }
    Ok((history, rls))
}

/// Collects an [`RlsRun`]; `ex`/`ready` come from the caller, where `N` is concrete (the
/// excitation monitor's eigen solve needs a concrete dimension).
fn finish<const N: usize>(
    names: &[&str],
    history: Vec<Vec<f64>>,
    rls: &Rls<N>,
    ex: Excitation,
    ready: bool,
) -> RlsRun {
    RlsRun {
        names: names.iter().map(|s| (*s).to_owned()).collect(),
        theta: rls.theta().iter().map(|&x| f64::from(x)).collect(),
        ready,
        cond: f64::from(ex.cond),
        rejected: rls.stats().rejected,
        history,
    }
}

/// Runs the firmware RLS (f32, [`RlsConfig::default`]) on `data`.
pub fn run_rls(setup: &Setup, data: &[(f64, f64, f64)], cfg: RlsConfig) -> Result<RlsRun> {
    let k = setup.known();
    let link = Link::new(LinkParams::new(
        k.i as f32,
        k.m_dc as f32,
        k.l as f32,
        k.g0 as f32,
    )?)?;
    let names = rls_names(setup.case);
    Ok(match setup.case {
        Case::Gravity => {
            let (h, r) = run_rls_n::<2>(cfg, data, |q, qdd, tau| {
                Ok(payload_sample(&link, q, qdd, tau)?)
            })?;
            finish(
                names,
                h,
                &r,
                r.excitation(),
                matches!(r.estimate(), Estimate::Ready(_)),
            )
        }
        Case::Horizontal => {
            let (h, r) = run_rls_n::<1>(cfg, data, |_, qdd, tau| {
                let (phi, y) = horizontal_sample(&link, qdd, tau)?;
                Ok((Vector1::new(phi.x), y))
            })?;
            finish(
                names,
                h,
                &r,
                r.excitation(),
                matches!(r.estimate(), Estimate::Ready(_)),
            )
        }
        Case::AllUnknown => {
            let (h, r) = run_rls_n::<2>(cfg, data, |q, qdd, tau| {
                Ok(all_unknown_sample(&link, q, qdd, tau)?)
            })?;
            finish(
                names,
                h,
                &r,
                r.excitation(),
                matches!(r.estimate(), Estimate::Ready(_)),
            )
        }
    })
}

/// A base parameter with a symbolic label (coefficients equal to l or l^2 are named) and its
/// true value.
#[derive(Debug, Clone, Serialize)]
pub struct NamedBase {
    /// e.g. `"I_p + m_p l^2"`.
    pub name: String,
    /// The combination as found from the null space.
    #[serde(flatten)]
    pub base: BaseParam,
    /// Its true value `c^T rho_true`.
    pub truth: f64,
}

/// Names the base parameters of a rank-deficient fit: a coefficient equal to l (l^2) on `x`
/// prints as `x l` (`x l^2`), any other as `c*x`.
pub fn name_bases(setup: &Setup, fit: &BatchFit) -> Vec<NamedBase> {
    let k = setup.known();
    let names = setup.case.names();
    let truth = setup.case.truth(&k, setup.link.m_p, setup.link.i_p);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs();
    fit.base
        .iter()
        .map(|b| {
            let lead = b.coeffs.iter().position(|&c| c == 1.0).unwrap_or(0);
            let mut name = names[lead].to_owned();
            for (j, &c) in b.coeffs.iter().enumerate() {
                if j == lead || c == 0.0 {
                    continue;
                }
                let term = if close(c, k.l) {
                    format!(" + {} l", names[j])
                } else if close(c, k.l * k.l) {
                    format!(" + {} l^2", names[j])
                } else {
                    format!(" + {c:.6}*{}", names[j])
                };
                name.push_str(&term);
            }
            let t = b.coeffs.iter().zip(&truth).map(|(c, v)| c * v).sum();
            NamedBase {
                name,
                base: b.clone(),
                truth: t,
            }
        })
        .collect()
}
