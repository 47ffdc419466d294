//! The payload identification of seed Ex. 2 on the node: the f32 [`Rls`] fed with the rows of
//! [`super::link`] built from the causal samples of [`super::filter`], the standard errors of
//! its estimates and the excitation/rank verdict.
//!
//! - Gravity case (g0 > 0), seed eq. (8): theta = (m_p, I_p), both identifiable when the
//!   trajectory excites (l^2 qdd + l g sin q) and qdd independently (Ex. 2 a)).
//! - Horizontal case (g0 = 0), seed eq. (10): the columns of Y_p^0 = (l^2 qdd, qdd) are
//!   proportional (Ex. 2 b)), so m_p and I_p cannot be told apart: only the one coefficient
//!   rho_p^0 = I_p + m_p l^2 is identified, theta = (I_p + m_p l^2).
//!
//! Standard errors: `se_i = sqrt(s2 n_c P_ii)`, P the RLS covariance, s2 the variance of the
//! a-priori residuals (exponentially averaged over [`RESIDUAL_MEMORY`] samples) and n_c the
//! correlation length of the filtered noise ([`super::filter::Biquad::correlation_samples`]):
//! the least-squares formula `s2 (Y^T Y)^-1` for white residuals, widened for residuals that a
//! low-pass made coloured. Exact for no forgetting (lambda = 1); with lambda < 1 it
//! overstates the error (about twice the variance once the run is longer than the memory).
use nalgebra::{SVector, Vector1, Vector2};

use super::error::IdentError;
use super::excitation::Excitation;
use super::filter::FilteredSample;
use super::link::{horizontal_sample_filtered, payload_sample_filtered};
use super::rls::{Rls, RlsConfig};
use crate::model::link::{Link, Payload};

/// Samples over which the residual variance s2 is averaged (exponential weight 1 / this).
pub const RESIDUAL_MEMORY: f32 = 2000.0;

/// Which estimator runs (module doc).
#[derive(Debug, Clone, PartialEq)]
enum Estimator {
    /// theta = (m_p, I_p), seed (8).
    Gravity(Rls<2>),
    /// theta = (I_p + m_p l^2), seed (10).
    Horizontal(Rls<1>),
}

/// The verdict on the data so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Excited in every direction, every standard error within `se_rel_max` of its estimate.
    Converged,
    /// Excited, not yet precise enough.
    LargeError,
    /// The information matrix is ill conditioned: a short rank (cond > cond_max).
    IllConditioned,
    /// Too little information in the weakest direction (lambda_min < info_min).
    LowInformation,
}

/// Estimates, standard errors and verdict of [`PayloadIdent::report`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentReport {
    /// m_p (gravity) or I_p + m_p l^2 (horizontal).
    pub theta_1: f32,
    /// I_p (gravity); 0 (horizontal).
    pub theta_2: f32,
    /// Standard error of `theta_1`.
    pub se_1: f32,
    /// Standard error of `theta_2` (0 horizontal).
    pub se_2: f32,
    /// The verdict.
    pub verdict: Verdict,
    /// The horizontal case (10).
    pub horizontal: bool,
    /// Excitation figures of the information matrix.
    pub excitation: Excitation,
}

/// The identification (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct PayloadIdent {
    link: Link,
    est: Estimator,
    /// Mean of the squared a-priori residuals.
    s2: f32,
    /// Correlation length of the filtered noise (samples).
    n_c: f32,
    se_rel_max: f32,
}

impl PayloadIdent {
    /// An identification for `link` (horizontal when its g0 is 0) starting at `prior`, with
    /// the RLS settings `cfg`, the filtered noise correlated over `n_c` samples, and
    /// convergence declared when every standard error is within `se_rel_max` of its estimate.
    pub fn new(
        link: Link,
        prior: &Payload,
        cfg: RlsConfig,
        n_c: f32,
        se_rel_max: f32,
    ) -> Result<Self, IdentError> {
        let est = if link.params().g0 > 0.0 {
            Estimator::Gravity(Rls::new(cfg, prior.rho_p())?)
        } else {
            let rho0 = link.rho_p0(prior).map_err(IdentError::Model)?;
            Estimator::Horizontal(Rls::new(cfg, Vector1::new(rho0))?)
        };
        Ok(Self {
            link,
            est,
            s2: 0.0,
            n_c,
            se_rel_max,
        })
    }

    /// Whether this is the horizontal case (10).
    pub fn horizontal(&self) -> bool {
        matches!(self.est, Estimator::Horizontal(_))
    }

    /// One RLS update with the row of `s` (seed (8) or (10)); returns the a-priori residual.
    pub fn update(&mut self, s: &FilteredSample) -> Result<f32, IdentError> {
        let r = match &mut self.est {
            Estimator::Gravity(rls) => {
                let (phi, y) = payload_sample_filtered(&self.link, s).map_err(IdentError::Model)?;
                rls.update(&phi, y)?
            }
            Estimator::Horizontal(rls) => {
                let (phi, y) =
                    horizontal_sample_filtered(&self.link, s).map_err(IdentError::Model)?;
                rls.update(&phi, y)?
            }
        };
        self.s2 += (r * r - self.s2) * (1.0 / RESIDUAL_MEMORY);
        Ok(r)
    }

    /// Samples refused so far (non-finite or overflowing rows).
    pub fn rejected(&self) -> u32 {
        match &self.est {
            Estimator::Gravity(r) => r.stats().rejected,
            Estimator::Horizontal(r) => r.stats().rejected,
        }
    }

    /// `sqrt(s2 n_c P_ii)` of the diagonal `p_ii` of P.
    fn se<const N: usize>(&self, p_ii: SVector<f32, N>) -> SVector<f32, N> {
        p_ii.map(|pii| libm::sqrtf(self.s2 * self.n_c * pii))
    }

    fn verdict<const N: usize>(
        &self,
        cfg: &RlsConfig,
        ex: &Excitation,
        theta: &SVector<f32, N>,
        se: &SVector<f32, N>,
    ) -> Verdict {
        // NaN figures fail the tests (is_excited compares, NaN compares false)
        let conditioned = ex.cond <= cfg.cond_max;
        let informed = ex.info_min >= cfg.info_min;
        if !conditioned {
            Verdict::IllConditioned
        } else if !informed {
            Verdict::LowInformation
        } else if theta
            .iter()
            .zip(se.iter())
            .all(|(t, s)| *s <= self.se_rel_max * t.abs())
        {
            Verdict::Converged
        } else {
            Verdict::LargeError
        }
    }

    /// Estimates, standard errors and the verdict (closed forms from the RLS factors: a few
    /// dozen operations and three square roots).
    pub fn report(&self) -> IdentReport {
        match &self.est {
            Estimator::Gravity(rls) => {
                // P = U D U^T from its factors: diagonal (d0 + u^2 d1, d1), closed-form figures
                let (u, d) = (rls.u().m12, rls.d());
                let ex = Excitation::of_ud2(u, d.x, d.y);
                let p_ii = Vector2::new(d.x + u * (u * d.y), d.y);
                let (theta, se) = (*rls.theta(), self.se(p_ii));
                IdentReport {
                    theta_1: theta.x,
                    theta_2: theta.y,
                    se_1: se.x,
                    se_2: se.y,
                    verdict: self.verdict(rls.config(), &ex, &theta, &se),
                    horizontal: false,
                    excitation: ex,
                }
            }
            Estimator::Horizontal(rls) => {
                // N = 1: the information is 1 / P, the condition number 1.
                let p = rls.d().x;
                let ex = Excitation {
                    cond: 1.0,
                    info_min: if p > 0.0 { 1.0 / p } else { 0.0 },
                };
                let (theta, se) = (*rls.theta(), self.se(Vector1::new(p)));
                IdentReport {
                    theta_1: theta.x,
                    theta_2: 0.0,
                    se_1: se.x,
                    se_2: 0.0,
                    verdict: self.verdict(rls.config(), &ex, &theta, &se),
                    horizontal: true,
                    excitation: ex,
                }
            }
        }
    }

    /// The payload the estimate stands for: (m_p, I_p) in the gravity case; in the horizontal
    /// case the equivalent payload (0, I_p + m_p l^2) (only the sum acts without gravity).
    /// Negative estimates are refused.
    pub fn payload(&self) -> Result<Payload, IdentError> {
        let rho: Vector2<f32> = match &self.est {
            Estimator::Gravity(r) => *r.theta(),
            Estimator::Horizontal(r) => Vector2::new(0.0, r.theta().x),
        };
        Payload::new(rho.x, rho.y).map_err(IdentError::Model)
    }
}
