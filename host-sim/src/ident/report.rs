//! One `host-sim ident` run as a serialisable report: true vs estimated (batch and RLS),
//! standard errors, rank, condition number, base parameters, and the effect of the acceleration
//! estimate on the result (exact qdd vs zero-phase filtered vs raw double differences).
use super::batch::BatchFit;
use super::excite::FourierTrajectory;
use super::experiment::{
    self, name_bases, rls_names, rls_truth, AccelSource, NamedBase, Record, RlsRun, Setup,
};
use super::logged::Logged;
use super::regressor::Case;
use anyhow::Result;
use firmware::ident::RlsConfig;
use serde::{Serialize, Serializer};
use std::collections::BTreeMap;

/// Version of the JSON layout of [`Report`]; bumped when a key is renamed or removed.
pub const SCHEMA: u32 = 2;

/// The JSON key of a quantity: its name without spaces (`I_p + m_p l^2` -> `I_p_plus_m_p_l2`);
/// also the stem of its CSV columns.
pub fn key_of(name: &str) -> String {
    name.replace(" + ", "_plus_")
        .replace('^', "")
        .replace(' ', "_")
}

fn keyed<S: Serializer>(m: &BTreeMap<String, f64>, s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(m.iter().map(|(k, v)| (key_of(k), v)))
}

/// Largest condition number (identifiable part, SI units) of an exciting data set.
pub const COND_MAX: f64 = 100.0;

/// Estimates of one acceleration source.
#[derive(Debug, Clone, Serialize)]
pub struct AccelStudy {
    /// Where qdd came from.
    pub source: AccelSource,
    /// Batch estimates of the identifiable quantities.
    #[serde(serialize_with = "keyed")]
    pub estimate: BTreeMap<String, f64>,
    /// Relative errors (estimate - true) / true.
    #[serde(serialize_with = "keyed")]
    pub rel_err: BTreeMap<String, f64>,
}

/// The report of one run (JSON keys as listed in `host-sim ident --help`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// [`SCHEMA`].
    pub schema: u32,
    /// Which part of Ex. 2.
    pub case: Case,
    /// The logged file the data came from (`null`: simulated).
    pub input: Option<String>,
    /// Where the accelerations given to the estimators came from.
    pub accel: AccelSource,
    /// The run's settings (for logged data: the known link, the sampling period from the file,
    /// the filter and trim; noise and encoder do not apply).
    pub setup: Setup,
    /// The exciting trajectory that was run (`null` for logged data).
    pub trajectory: Option<FourierTrajectory>,
    /// Its design condition number (one period, exact kinematics; `null` for logged data).
    pub trajectory_cond: Option<f64>,
    /// True values: the regressor's parameters and the identifiable combinations (empty for
    /// logged data, where they are unknown).
    #[serde(rename = "true", serialize_with = "keyed")]
    pub truth: BTreeMap<String, f64>,
    /// Batch estimates: the parameters at full rank, else the base parameters.
    #[serde(serialize_with = "keyed")]
    pub batch: BTreeMap<String, f64>,
    /// Standard errors of `batch`.
    #[serde(serialize_with = "keyed")]
    pub std_err: BTreeMap<String, f64>,
    /// Final f32 RLS estimates of the identifiable quantities.
    #[serde(serialize_with = "keyed")]
    pub rls: BTreeMap<String, f64>,
    /// The RLS excitation monitor's verdict at the end.
    pub rls_ready: bool,
    /// Condition number of the RLS information matrix at the end.
    pub rls_cond: f64,
    /// Numerical rank of the stacked regressor.
    pub rank: usize,
    /// Number of regressor columns.
    pub columns: usize,
    /// Condition number over all columns (`null` when rank deficient: infinite).
    pub cond: Option<f64>,
    /// Condition number of the identifiable part (`sigma_max / sigma_rank`).
    pub cond_identifiable: f64,
    /// Whether `cond_identifiable <= COND_MAX`.
    pub excited: bool,
    /// Singular values of the stacked regressor and the rank tolerance.
    pub singular_values: Vec<f64>,
    /// See `singular_values`.
    pub rank_tol: f64,
    /// Base parameters found from the null space (empty at full rank).
    pub base_params: Vec<NamedBase>,
    /// Batch estimates with exact, filtered and raw accelerations (empty for logged data).
    pub accel_study: Vec<AccelStudy>,
}

fn estimates(setup: &Setup, fit: &BatchFit) -> (BTreeMap<String, f64>, BTreeMap<String, f64>) {
    match (&fit.theta, &fit.std_err) {
        (Some(th), Some(se)) => {
            let n = setup.case.names();
            (
                n.iter()
                    .map(|s| (*s).to_owned())
                    .zip(th.iter().copied())
                    .collect(),
                n.iter()
                    .map(|s| (*s).to_owned())
                    .zip(se.iter().copied())
                    .collect(),
            )
        }
        _ => {
            let b = name_bases(setup, fit);
            (
                b.iter()
                    .map(|b| (b.name.clone(), b.base.estimate))
                    .collect(),
                b.iter().map(|b| (b.name.clone(), b.base.std_err)).collect(),
            )
        }
    }
}

fn truth_map(setup: &Setup) -> BTreeMap<String, f64> {
    let k = setup.known();
    let names = setup.case.names();
    let vals = setup.case.truth(&k, setup.link.m_p, setup.link.i_p);
    let mut m: BTreeMap<String, f64> = names.iter().map(|s| (*s).to_owned()).zip(vals).collect();
    m.extend(
        rls_names(setup.case)
            .iter()
            .map(|s| (*s).to_owned())
            .zip(rls_truth(setup)),
    );
    m
}

/// Everything a run produced: the report, the raw record and the RLS history.
pub struct Outcome {
    /// The report.
    pub report: Report,
    /// The recorded channels.
    pub record: Record,
    /// The RLS run (history of estimates).
    pub rls: RlsRun,
}

/// Runs the whole experiment of `setup` (see [`experiment`]).
pub fn run(setup: &Setup) -> Result<Outcome> {
    let designed = experiment::design(setup)?;
    run_with(setup, &designed.trajectory, designed.cond)
}

/// Runs the experiment along a given trajectory.
pub fn run_with(setup: &Setup, traj: &FourierTrajectory, traj_cond: f64) -> Result<Outcome> {
    let record = experiment::simulate(setup, traj)?;
    let truth = truth_map(setup);
    let mut accel_study = Vec::new();
    for source in [AccelSource::Exact, AccelSource::Filtered, AccelSource::Raw] {
        let d = experiment::samples(setup, &record, source)?;
        let f = experiment::batch_fit(setup, &d)?;
        let (est, _) = estimates(setup, &f);
        let rel_err = est
            .iter()
            .filter_map(|(k, v)| truth.get(k).map(|t| (k.clone(), (v - t) / t)))
            .collect();
        accel_study.push(AccelStudy {
            source,
            estimate: est,
            rel_err,
        });
    }
    let mut o = estimate(setup, record, AccelSource::Filtered, truth)?;
    o.report.trajectory = Some(traj.clone());
    o.report.trajectory_cond = Some(traj_cond);
    o.report.accel_study = accel_study;
    Ok(o)
}

/// Runs both estimators on logged data (`input` names the file in the report): the setup's
/// known link, filter and trim; the sampling period from the file; qdd as logged, else
/// estimated from q as for a simulated run. No true values.
pub fn run_logged(setup: &Setup, data: &Logged, input: &str) -> Result<Outcome> {
    let setup = Setup {
        dt: data.dt,
        samples: data.t.len(),
        ..setup.clone()
    };
    let (source, qdd) = match &data.qdd {
        Some(a) => (AccelSource::Logged, a.clone()),
        None => (AccelSource::Filtered, Vec::new()),
    };
    let record = Record {
        t: data.t.clone(),
        q: data.q.clone(),
        qdd,
        tau: data.tau.clone(),
        q_meas: data.q.clone(),
        tau_meas: data.tau.clone(),
    };
    let mut o = estimate(&setup, record, source, BTreeMap::new())?;
    o.report.input = Some(input.to_owned());
    Ok(o)
}

/// Both estimators on a record, qdd from `source`.
fn estimate(
    setup: &Setup,
    record: Record,
    source: AccelSource,
    truth: BTreeMap<String, f64>,
) -> Result<Outcome> {
    let data = experiment::samples(setup, &record, source)?;
    let fit = experiment::batch_fit(setup, &data)?;
    let rls = experiment::run_rls(setup, &data, RlsConfig::default())?;
    let (batch, std_err) = estimates(setup, &fit);
    let base_params = if truth.is_empty() {
        name_bases(setup, &fit)
            .into_iter()
            .map(|b| NamedBase {
                truth: f64::NAN,
                ..b
            })
            .collect()
    } else {
        name_bases(setup, &fit)
    };
    let report = Report {
        schema: SCHEMA,
        case: setup.case,
        input: None,
        accel: source,
        setup: setup.clone(),
        trajectory: None,
        trajectory_cond: None,
        truth,
        batch,
        std_err,
        rls: rls
            .names
            .iter()
            .cloned()
            .zip(rls.theta.iter().copied())
            .collect(),
        rls_ready: rls.ready,
        rls_cond: rls.cond,
        rank: fit.rank,
        columns: fit.names.len(),
        cond: fit.cond.is_finite().then_some(fit.cond),
        cond_identifiable: fit.cond_identifiable,
        excited: fit.cond_identifiable <= COND_MAX,
        singular_values: fit.singular_values.clone(),
        rank_tol: fit.tol,
        base_params,
        accel_study: Vec::new(),
    };
    Ok(Outcome {
        report,
        record,
        rls,
    })
}
