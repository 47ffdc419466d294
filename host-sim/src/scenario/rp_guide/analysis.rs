//! Analysis of an RP-guide run: the columns of a tick's row ([`RpRow`], documented with units in
//! [`COLUMN_DOCS`]), the typed summary ([`RpGuideSummary`]) computed online by [`RpAnalyzer`]
//! from the rows as they are produced, and the k_lambda T_c [`sweep`].
use anyhow::{Context, Result};

use super::{simulate_to, RpGuideConfig, Scenario, Source};
use crate::output::{column_names, ColumnDoc, RowSink, Table};
use crate::scenario::stats::{DecayFitter, Drift, Floor, MaxAbs, Mean};
use crate::scenario::Summary;

/// The columns of an RP-guide run (`run.csv` of `run rp-guide` and `hil`), in order.
pub const COLUMN_DOCS: [ColumnDoc; 17] = [
    ColumnDoc::TIME,
    ColumnDoc::new("q1", "rad", "joint 1 angle (plant)"),
    ColumnDoc::new("q2", "m", "joint 2 extension (plant)"),
    ColumnDoc::new("qd1", "rad/s", "joint 1 rate (plant)"),
    ColumnDoc::new("qd2", "m/s", "joint 2 rate (plant)"),
    ColumnDoc::new(
        "u",
        "m/s",
        "tangent velocity (xdot - ydot) / 2 from the plant's Jacobian",
    ),
    ColumnDoc::new(
        "lambda",
        "N",
        "the plant's multiplier at t_k under the torque applied from t_k",
    ),
    ColumnDoc::new(
        "lambda_end",
        "N",
        "the plant's multiplier at t_{k+1}^- under the same torque",
    ),
    ColumnDoc::new("e_u", "m/s", "u_d - u"),
    ColumnDoc::new("e_lambda", "N", "lambda_d - lambda"),
    ColumnDoc::new("tau1", "N m", "joint 1 torque applied over the period"),
    ColumnDoc::new("tau2", "N", "joint 2 force applied over the period"),
    ColumnDoc::new("h", "m", "constraint h(q) = x + y - L (plant)"),
    ColumnDoc::new(
        "lambda_meas",
        "N",
        "force sensor reading given to the controller",
    ),
    ColumnDoc::new(
        "lambda_fb",
        "N",
        "lambda_{k-1} the controller used in (24) (NaN in HIL)",
    ),
    ColumnDoc::new(
        "z",
        "N",
        "the controller's force integral state (NaN in HIL)",
    ),
    ColumnDoc::new(
        "windup_hold",
        "1",
        "1 when the anti-windup held the integral (NaN in HIL)",
    ),
];

/// Names of the run table's columns ([`COLUMN_DOCS`]).
pub const COLUMNS: [&str; 17] = column_names(&COLUMN_DOCS);

/// One tick's row by field (the layout of [`COLUMNS`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(missing_docs)]
pub struct RpRow {
    pub t: f64,
    pub q1: f64,
    pub q2: f64,
    pub u: f64,
    pub lambda: f64,
    pub lambda_end: f64,
    pub e_u: f64,
    pub e_lambda: f64,
    pub tau1: f64,
    pub tau2: f64,
    pub h: f64,
}

impl RpRow {
    /// Columns filled by the plant side (t to h); the controller adds the other 4.
    pub const PLANT_COLUMNS: usize = 13;

    /// The fields of a row laid out as [`COLUMNS`] (`None` for a row of another length).
    pub fn from_slice(r: &[f64]) -> Option<Self> {
        let &[t, q1, q2, _qd1, _qd2, u, lambda, lambda_end, e_u, e_lambda, tau1, tau2, h, _, _, _, _] =
            r
        else {
            return None;
        };
        Some(Self {
            t,
            q1,
            q2,
            u,
            lambda,
            lambda_end,
            e_u,
            e_lambda,
            tau1,
            tau2,
            h,
        })
    }
}

/// Figures of the `static` scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticFigures {
    /// Largest |q(t) - q(0)| per joint (rad, m).
    pub max_drift_q: [f64; 2],
    /// max |lambda - lambda_0| / |lambda_0| (over lambda and lambda_end).
    pub max_rel_lambda_error: f64,
}

/// Figures of the `feedback` and `mismatch` scenarios: fitted decay rates against the gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecayFigures {
    /// Gain k_u (1/s).
    pub k_u: f64,
    /// Fitted decay rate of e_u (1/s).
    pub rate_u: f64,
    /// Gain k_lambda (1/s).
    pub k_lambda: f64,
    /// Fitted decay rate of e_lambda (1/s).
    pub rate_lambda: f64,
    /// exp(-rate_u T_c), the fitted per-step factor of e_u.
    pub step_factor_u: f64,
    /// 1 - k_u T_c, its prediction.
    pub one_minus_k_u_t_c: f64,
    /// exp(-rate_lambda T_c).
    pub step_factor_lambda: f64,
    /// 1 - k_lambda T_c.
    pub one_minus_k_lambda_t_c: f64,
    /// Mean of e_u over the last 20 % of the run (m/s).
    pub bias_e_u: f64,
    /// Mean of e_lambda over the last 20 % of the run (N).
    pub bias_e_lambda: f64,
    /// Largest |e_lambda| for t >= 1 s (N).
    pub max_abs_e_lambda_after_1s: f64,
}

/// Figures that depend on the scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScenarioFigures {
    /// `nominal`: none beyond the common ones.
    Nominal,
    /// `static`.
    Static(StaticFigures),
    /// `feedback`, `mismatch`.
    Decay(DecayFigures),
}

/// The results of one RP-guide run (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RpGuideSummary {
    /// Which scenario.
    pub scenario: Scenario,
    /// The lambda source.
    pub lambda_source: Source,
    /// Control rate (Hz).
    pub rate: f64,
    /// Simulated time (s).
    pub duration: f64,
    /// Control periods run.
    pub ticks: usize,
    /// u_d (m/s).
    pub u_d: f64,
    /// lambda_d (N).
    pub lambda_d: f64,
    /// Relative parameter error of the plant.
    pub mismatch: f64,
    /// e_u of the last tick (m/s).
    pub final_e_u: f64,
    /// e_lambda of the last tick (N).
    pub final_e_lambda: f64,
    /// Largest |e_u| (m/s).
    pub max_abs_e_u: f64,
    /// Largest |lambda_d - lambda| over lambda and lambda_end (N).
    pub max_abs_e_lambda: f64,
    /// Largest |h(q)| including after the last step (m).
    pub max_abs_h: f64,
    /// Largest |tau| per joint (N m, N).
    pub max_abs_tau: [f64; 2],
    /// Scenario figures.
    pub figures: ScenarioFigures,
}

impl RpGuideSummary {
    /// The rendered form (keys are the field names; vectors as arrays).
    pub fn to_summary(&self) -> Summary {
        let mut s = Summary::new("rp-guide");
        s.text("scenario", self.scenario.name())
            .text("lambda_source", self.lambda_source.name())
            .qty("rate", self.rate, "Hz")
            .qty("duration", self.duration, "s")
            .num("ticks", count(self.ticks))
            .qty("u_d", self.u_d, "m/s")
            .qty("lambda_d", self.lambda_d, "N")
            .num("mismatch", self.mismatch)
            .qty("final_e_u", self.final_e_u, "m/s")
            .qty("final_e_lambda", self.final_e_lambda, "N")
            .qty("max_abs_e_u", self.max_abs_e_u, "m/s")
            .qty("max_abs_e_lambda", self.max_abs_e_lambda, "N")
            .qty("max_abs_h", self.max_abs_h, "m")
            .vector("max_abs_tau", &self.max_abs_tau, "N m, N");
        match &self.figures {
            ScenarioFigures::Nominal => {}
            ScenarioFigures::Static(f) => {
                s.vector("max_drift_q", &f.max_drift_q, "rad, m")
                    .num("max_rel_lambda_error", f.max_rel_lambda_error);
            }
            ScenarioFigures::Decay(f) => {
                s.qty("k_u", f.k_u, "1/s")
                    .qty("rate_u", f.rate_u, "1/s")
                    .qty("k_lambda", f.k_lambda, "1/s")
                    .qty("rate_lambda", f.rate_lambda, "1/s")
                    .num("step_factor_u", f.step_factor_u)
                    .num("one_minus_k_u_t_c", f.one_minus_k_u_t_c)
                    .num("step_factor_lambda", f.step_factor_lambda)
                    .num("one_minus_k_lambda_t_c", f.one_minus_k_lambda_t_c)
                    .qty("bias_e_u", f.bias_e_u, "m/s")
                    .qty("bias_e_lambda", f.bias_e_lambda, "N")
                    .qty(
                        "max_abs_e_lambda_after_1s",
                        f.max_abs_e_lambda_after_1s,
                        "N",
                    );
            }
        }
        s
    }

    /// The decay figures (`feedback`, `mismatch`).
    pub fn decay(&self) -> Option<&DecayFigures> {
        match &self.figures {
            ScenarioFigures::Decay(f) => Some(f),
            _ => None,
        }
    }

    /// The `static` figures.
    pub fn static_figures(&self) -> Option<&StaticFigures> {
        match &self.figures {
            ScenarioFigures::Static(f) => Some(f),
            _ => None,
        }
    }
}

#[allow(clippy::cast_precision_loss)]
fn count(n: usize) -> f64 {
    n as f64
}

/// The summary of a run, computed online from its rows ([`RowSink`]): O(1) memory.
#[derive(Debug, Clone)]
pub struct RpAnalyzer {
    cfg: RpGuideConfig,
    ticks: usize,
    last: Option<RpRow>,
    e_u: MaxAbs,
    e_lambda: MaxAbs,
    e_lambda_end: MaxAbs,
    h: MaxAbs,
    tau: [MaxAbs; 2],
    drift: [Drift; 2],
    fit_u: DecayFitter,
    fit_lambda: DecayFitter,
    tail_e_u: Mean,
    tail_e_lambda: Mean,
    e_lambda_after_1s: MaxAbs,
}

impl RpAnalyzer {
    /// The analysis of a run of `cfg`.
    pub fn new(cfg: &RpGuideConfig) -> Self {
        // Fit floors: above the controller's f32 rounding (~1e-7 m/s, ~1e-4 N) and above the
        // steady e_u bias of the zero-order hold: -A(q_k)^T lambda held over a period has a
        // mean tangential component O(T_c lambda |Adot|) (~1e-4 m/s at 1 kHz, 10 N); with a
        // mismatch, above the remaining model bias.
        let (fu, fl) = if cfg.scenario == Scenario::Mismatch {
            (0.1, 0.05)
        } else {
            (1e-2, 1e-3)
        };
        let tail = 0.8 * cfg.duration;
        Self {
            cfg: *cfg,
            ticks: 0,
            last: None,
            e_u: MaxAbs::default(),
            e_lambda: MaxAbs::default(),
            e_lambda_end: MaxAbs::default(),
            h: MaxAbs::default(),
            tau: [MaxAbs::default(); 2],
            drift: [Drift::default(); 2],
            fit_u: DecayFitter::new(0.0, cfg.duration, Floor::Relative { rel: fu, abs: 1e-6 }),
            fit_lambda: DecayFitter::new(0.0, cfg.duration, Floor::Relative { rel: fl, abs: 1e-3 }),
            tail_e_u: Mean::after(tail),
            tail_e_lambda: Mean::after(tail),
            e_lambda_after_1s: MaxAbs::default(),
        }
    }

    /// Adds one tick.
    pub fn add(&mut self, r: &RpRow) {
        self.ticks += 1;
        self.e_u.push(r.e_u);
        self.e_lambda.push(r.e_lambda);
        self.e_lambda_end.push(self.cfg.lambda_d - r.lambda_end);
        self.h.push(r.h);
        self.tau[0].push(r.tau1);
        self.tau[1].push(r.tau2);
        self.drift[0].push(r.q1);
        self.drift[1].push(r.q2);
        self.fit_u.push(r.t, r.e_u);
        self.fit_lambda.push(r.t, r.e_lambda);
        self.tail_e_u.push(r.t, r.e_u);
        self.tail_e_lambda.push(r.t, r.e_lambda);
        if r.t >= 1.0 {
            self.e_lambda_after_1s.push(r.e_lambda);
        }
        self.last = Some(*r);
    }

    /// The summary; `h_final` is |h| after the last plant step (the rows hold h at the start of
    /// each tick).
    pub fn finish(&self, h_final: f64) -> RpGuideSummary {
        let cfg = &self.cfg;
        let t_c = cfg.t_c();
        let max_abs_e_lambda = self.e_lambda.get().max(self.e_lambda_end.get());
        let figures = match cfg.scenario {
            Scenario::Nominal => ScenarioFigures::Nominal,
            Scenario::Static => ScenarioFigures::Static(StaticFigures {
                max_drift_q: [self.drift[0].get(), self.drift[1].get()],
                max_rel_lambda_error: max_abs_e_lambda / cfg.lambda_d.abs(),
            }),
            Scenario::Feedback | Scenario::Mismatch => {
                let (rate_u, rate_lambda) = (self.fit_u.rate(), self.fit_lambda.rate());
                ScenarioFigures::Decay(DecayFigures {
                    k_u: cfg.k_u,
                    rate_u,
                    k_lambda: cfg.k_lambda,
                    rate_lambda,
                    step_factor_u: (-rate_u * t_c).exp(),
                    one_minus_k_u_t_c: 1.0 - cfg.k_u * t_c,
                    step_factor_lambda: (-rate_lambda * t_c).exp(),
                    one_minus_k_lambda_t_c: 1.0 - cfg.k_lambda * t_c,
                    bias_e_u: self.tail_e_u.get(),
                    bias_e_lambda: self.tail_e_lambda.get(),
                    max_abs_e_lambda_after_1s: self.e_lambda_after_1s.get(),
                })
            }
        };
        RpGuideSummary {
            scenario: cfg.scenario,
            lambda_source: cfg.source,
            rate: cfg.rate,
            duration: cfg.duration,
            ticks: self.ticks,
            u_d: cfg.u_d,
            lambda_d: cfg.lambda_d,
            mismatch: cfg.mismatch,
            final_e_u: self.last.map_or(f64::NAN, |r| r.e_u),
            final_e_lambda: self.last.map_or(f64::NAN, |r| r.e_lambda),
            max_abs_e_u: self.e_u.get(),
            max_abs_e_lambda,
            max_abs_h: self.h.get().max(h_final),
            max_abs_tau: [self.tau[0].get(), self.tau[1].get()],
            figures,
        }
    }
}

impl RowSink for RpAnalyzer {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        let r = RpRow::from_slice(row).with_context(|| {
            format!(
                "an RP-guide row has {} columns, not {}",
                COLUMNS.len(),
                row.len()
            )
        })?;
        self.add(&r);
        Ok(())
    }
}

/// The typed summary of a whole table of rows (columns [`COLUMNS`]); `h_final` is |h| after
/// the last plant step.
pub fn analyse(cfg: &RpGuideConfig, table: &Table, h_final: f64) -> Result<RpGuideSummary> {
    let mut a = RpAnalyzer::new(cfg);
    let cols: Vec<&[f64]> = COLUMNS
        .iter()
        .map(|c| table.require(c))
        .collect::<Result<_>>()?;
    let mut row = vec![0.0; COLUMNS.len()];
    for k in 0..table.len() {
        for (dst, col) in row.iter_mut().zip(&cols) {
            *dst = col.get(k).copied().unwrap_or(f64::NAN);
        }
        a.push(&row)?;
    }
    Ok(a.finish(h_final))
}

/// The rendered summary of a run's table (the keys of [`RpGuideSummary::to_summary`]); `h_final`
/// is |h| after the last plant step. Shared by the in-process run and the HIL run over
/// SocketCAN, which adds its bus figures.
pub fn summarize(cfg: &RpGuideConfig, table: &Table, h_final: f64) -> Result<Summary> {
    Ok(analyse(cfg, table, h_final)?.to_summary())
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

/// The e_lambda decay fit of the sweep, fed row by row.
struct LambdaFit(DecayFitter);

impl RowSink for LambdaFit {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        let r = RpRow::from_slice(row).context("an RP-guide row")?;
        self.0.push(r.t, r.e_lambda);
        Ok(())
    }
}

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
        let mut fit = LambdaFit(DecayFitter::new(
            0.0,
            cfg.duration,
            Floor::Relative {
                rel: 1e-4,
                abs: 1e-3,
            },
        ));
        simulate_to(&cfg, &mut [&mut fit])?;
        let factor = fit.0.fit().map(|f| (-f.rate * cfg.t_c()).exp());
        rows.push(SweepRow {
            k_lambda_t_c: kt,
            factor,
            predicted,
            accepted: true,
        });
    }
    Ok(rows)
}
