//! One `host-sim ident` run as a serialisable report: true vs estimated (batch and RLS),
//! standard errors, rank, condition number, base parameters, and the effect of the acceleration
//! estimate on the result (exact qdd vs zero-phase filtered vs raw double differences).
use super::batch::BatchFit;
use super::excite::FourierTrajectory;
use super::experiment::{
    self, name_bases, rls_names, rls_truth, AccelSource, NamedBase, Record, RlsRun, Setup,
};
use super::regressor::Case;
use anyhow::Result;
use firmware::ident::RlsConfig;
use serde::Serialize;
use std::collections::BTreeMap;

/// Largest condition number (identifiable part, SI units) of an exciting data set.
pub const COND_MAX: f64 = 100.0;

/// Estimates of one acceleration source.
#[derive(Debug, Clone, Serialize)]
pub struct AccelStudy {
    /// Where qdd came from.
    pub source: AccelSource,
    /// Batch estimates of the identifiable quantities.
    pub estimate: BTreeMap<String, f64>,
    /// Relative errors (estimate - true) / true.
    pub rel_err: BTreeMap<String, f64>,
}

/// The report of one run (JSON keys as listed in `host-sim ident --help`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Which part of Ex. 2.
    pub case: Case,
    /// The run's settings.
    pub setup: Setup,
    /// The exciting trajectory that was run.
    pub trajectory: FourierTrajectory,
    /// Its design condition number (one period, exact kinematics).
    pub trajectory_cond: f64,
    /// True values: the regressor's parameters and the identifiable combinations.
    #[serde(rename = "true")]
    pub truth: BTreeMap<String, f64>,
    /// Batch estimates: the parameters at full rank, else the base parameters.
    pub batch: BTreeMap<String, f64>,
    /// Standard errors of `batch`.
    pub std_err: BTreeMap<String, f64>,
    /// Final f32 RLS estimates of the identifiable quantities.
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
    /// Batch estimates with exact, filtered and raw accelerations.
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
    let data = experiment::samples(setup, &record, AccelSource::Filtered)?;
    let fit = experiment::batch_fit(setup, &data)?;
    let rls = experiment::run_rls(setup, &data, RlsConfig::default())?;
    let truth = truth_map(setup);
    let (batch, std_err) = estimates(setup, &fit);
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
    let report = Report {
        case: setup.case,
        setup: setup.clone(),
        trajectory: traj.clone(),
        trajectory_cond: traj_cond,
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
        base_params: name_bases(setup, &fit),
        accel_study,
    };
    Ok(Outcome {
        report,
        record,
        rls,
    })
}
