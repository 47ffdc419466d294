//! Exciting trajectories for the identification experiment: a finite Fourier series
//!
//! ```text
//! q(t) = q0 + sum_{k=1..K} (a_k / (w_f k)) sin(w_f k t) - (b_k / (w_f k)) cos(w_f k t)
//! qd(t) = sum_k a_k cos(w_f k t) + b_k sin(w_f k t)
//! qdd(t) = sum_k w_f k (b_k cos(w_f k t) - a_k sin(w_f k t))
//! ```
//!
//! (periodic, so it can be repeated and averaged; Swevers et al., IEEE TRA 13 (1997)) whose
//! coefficients minimise the condition number of the regressor stacked over one period, within
//! position and velocity limits. Feasibility is exact by construction: every candidate is scaled
//! so that it just touches the tighter of `|q - q0| <= q_dev_max`, `|qd| <= qd_max` on the
//! evaluation grid. The optimiser is a seeded random search over the coefficient directions
//! followed by Nelder-Mead ([`super::nelder_mead`]) from the best start.
use super::nelder_mead;
use anyhow::{ensure, Result};
use nalgebra::DMatrix;
use rand::{rngs::StdRng, Rng, SeedableRng};
use serde::Serialize;
use std::f64::consts::PI;

/// A finite Fourier series trajectory (module doc).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FourierTrajectory {
    /// Mean position q0, rad.
    pub q0: f64,
    /// Fundamental angular frequency w_f, rad/s.
    pub wf: f64,
    /// Sine coefficients a_k (rad/s), k = 1..K.
    pub a: Vec<f64>,
    /// Cosine coefficients b_k (rad/s), k = 1..K.
    pub b: Vec<f64>,
}

impl FourierTrajectory {
    /// `(q, qd, qdd)` at time `t` (module doc).
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let mut out = (self.q0, 0.0, 0.0);
        for (k, (&a, &b)) in self.a.iter().zip(&self.b).enumerate() {
            let w = self.wf * (k + 1) as f64;
            let (s, c) = (w * t).sin_cos();
            out.0 += (a * s - b * c) / w;
            out.1 += a * c + b * s;
            out.2 += w * (b * c - a * s);
        }
        out
    }

    /// Period `2 pi / w_f`, s.
    pub fn period(&self) -> f64 {
        2.0 * PI / self.wf
    }

    /// The same shape with every coefficient times `s` (amplitude scaling about q0).
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            a: self.a.iter().map(|x| x * s).collect(),
            b: self.b.iter().map(|x| x * s).collect(),
            ..self.clone()
        }
    }

    /// The same shape about another mean position.
    pub fn centred_at(&self, q0: f64) -> Self {
        Self { q0, ..self.clone() }
    }

    /// `(max |q - q0|, max |qd|)` over `grid` points of one period.
    pub fn extremes(&self, grid: usize) -> (f64, f64) {
        let n = grid.max(8);
        (0..n).fold((0.0, 0.0), |(dq, dqd), i| {
            let (q, qd, _) = self.eval(self.period() * i as f64 / n as f64);
            (f64::max(dq, (q - self.q0).abs()), f64::max(dqd, qd.abs()))
        })
    }

    /// Samples `(q, qdd)` on `grid` points of one period.
    pub fn samples(&self, grid: usize) -> Vec<(f64, f64)> {
        (0..grid)
            .map(|i| {
                let (q, _, qdd) = self.eval(self.period() * i as f64 / grid as f64);
                (q, qdd)
            })
            .collect()
    }
}

/// Settings of [`optimise`]; [`Default`] gives the documented values.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExciteOptions {
    /// Number of harmonics K. Default 5.
    pub harmonics: usize,
    /// Fundamental frequency w_f, rad/s. Default 2 pi 0.1 (10 s period, harmonics to 0.5 Hz).
    pub wf: f64,
    /// Mean position q0, rad. Default 0 (hanging).
    pub q0: f64,
    /// Largest excursion |q - q0|, rad. Default 1.5.
    pub q_dev_max: f64,
    /// Largest |qd|, rad/s. Default 3.
    pub qd_max: f64,
    /// Points per period for the limits and the stacked regressor. Default 256.
    pub grid: usize,
    /// Random starts before Nelder-Mead. Default 300.
    pub random_starts: usize,
    /// Nelder-Mead evaluation budget. Default 3000.
    pub max_evals: usize,
    /// RNG seed of the random search. Default 1.
    pub seed: u64,
}

impl Default for ExciteOptions {
    fn default() -> Self {
        Self {
            harmonics: 5,
            wf: 2.0 * PI * 0.1,
            q0: 0.0,
            q_dev_max: 1.5,
            qd_max: 3.0,
            grid: 256,
            random_starts: 300,
            max_evals: 3000,
            seed: 1,
        }
    }
}

/// Condition number (2-norm, SI units) of `row(q, qdd)` stacked over the samples; infinite for a
/// rank-deficient stack.
pub fn stacked_cond(samples: &[(f64, f64)], row: &dyn Fn(f64, f64) -> Vec<f64>) -> f64 {
    let rows: Vec<Vec<f64>> = samples.iter().map(|&(q, qdd)| row(q, qdd)).collect();
    let cols = rows.first().map_or(0, Vec::len);
    if cols == 0 || rows.len() < cols {
        return f64::INFINITY;
    }
    let y = DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j]);
    let s = y.singular_values();
    let (lo, hi) = (s.min(), s.max());
    if lo > 0.0 && hi.is_finite() {
        hi / lo
    } else {
        f64::INFINITY
    }
}

fn trajectory_from(x: &[f64], opts: &ExciteOptions) -> Option<FourierTrajectory> {
    let k = opts.harmonics;
    let raw = FourierTrajectory {
        q0: opts.q0,
        wf: opts.wf,
        a: x[..k].to_vec(),
        b: x[k..2 * k].to_vec(),
    };
    let (dq, dqd) = raw.extremes(opts.grid);
    let ratio = f64::max(dq / opts.q_dev_max, dqd / opts.qd_max);
    (ratio > 0.0 && ratio.is_finite()).then(|| raw.scaled(1.0 / ratio))
}

/// Result of [`optimise`].
#[derive(Debug, Clone, Serialize)]
pub struct Designed {
    /// The trajectory (feasible: touches the tighter limit).
    pub trajectory: FourierTrajectory,
    /// Condition number of the regressor stacked over one period.
    pub cond: f64,
    /// Best condition number of the random search (before Nelder-Mead).
    pub cond_random: f64,
    /// Objective evaluations used in all.
    pub evals: usize,
}

/// Designs the exciting trajectory for the regressor `row(q, qdd)` (module doc).
pub fn optimise(opts: &ExciteOptions, row: &dyn Fn(f64, f64) -> Vec<f64>) -> Result<Designed> {
    ensure!(opts.harmonics >= 1, "need at least one harmonic");
    ensure!(
        opts.wf > 0.0 && opts.q_dev_max > 0.0 && opts.qd_max > 0.0,
        "w_f and the limits must be > 0"
    );
    ensure!(opts.grid >= 16, "grid of at least 16 points");
    let objective = |x: &[f64]| match trajectory_from(x, opts) {
        Some(tr) => stacked_cond(&tr.samples(opts.grid), row),
        None => f64::INFINITY,
    };
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let dim = 2 * opts.harmonics;
    let mut best = (vec![1.0; dim], f64::INFINITY);
    for _ in 0..opts.random_starts.max(1) {
        let x: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
        let f = objective(&x);
        if f < best.1 {
            best = (x, f);
        }
    }
    let cond_random = best.1;
    let m = nelder_mead::minimise(objective, &best.0, 0.2, 1e-10, opts.max_evals);
    let Some(trajectory) = trajectory_from(&m.x, opts) else {
        anyhow::bail!("the optimiser ended on a zero trajectory");
    };
    Ok(Designed {
        cond: m.f,
        cond_random,
        evals: opts.random_starts + m.evals,
        trajectory,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        let tr = FourierTrajectory {
            q0: 0.2,
            wf: 1.3,
            a: vec![0.5, -0.2],
            b: vec![0.1, 0.3],
        };
        let h = 1e-5;
        for t in [0.0, 0.7, 3.1] {
            let (q, qd, qdd) = tr.eval(t);
            let (qp, qdp, _) = tr.eval(t + h);
            let (qm, qdm, _) = tr.eval(t - h);
            assert!(((qp - qm) / (2.0 * h) - qd).abs() < 1e-7);
            assert!(((qdp - qdm) / (2.0 * h) - qdd).abs() < 1e-6);
            assert!(q.is_finite());
        }
        // Periodic.
        let (q0, _, _) = tr.eval(0.4);
        let (q1, _, _) = tr.eval(0.4 + tr.period());
        assert!((q0 - q1).abs() < 1e-12);
    }
}
