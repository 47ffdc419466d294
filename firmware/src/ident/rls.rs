//! Recursive least squares with exponential forgetting, in Bierman's U-D form (f32, no heap).
//!
//! Solves, sample by sample, the linear regression `y_k = phi_k^T theta + e_k` that the seed
//! builds from (8), (10) or (11), minimising `sum_k lambda^(n-k) e_k^2` (plus the forgotten prior
//! `lambda^n (theta - theta0)^T P0^-1 (theta - theta0)`). With `R = lambda` the update is
//!
//! ```text
//! K = P phi / (lambda + phi^T P phi),  theta += K (y - phi^T theta),  P = (P - K phi^T P) / lambda
//! ```
//!
//! but `P` is never stored: its factors `P = U D U^T` (U unit upper triangular, D diagonal) are
//! propagated by Bierman's measurement update (G. J. Bierman, *Factorization Methods for Discrete
//! Sequential Estimation*, 1977, sec. V.3). D stays positive by construction (each new entry is
//! the old one times a ratio of positive sums) and is clamped to `[d_min, d_max]` (the upper bound
//! stops covariance wind-up when forgetting runs without excitation, the lower one keeps f32 away
//! from underflow), so `P` is symmetric positive definite at every step; no symmetrisation or
//! square root is needed. Cost: `N (N + 1) / 2` multiply-adds for `U^T phi`, `N` for `D f`,
//! `N (N - 1)` for the U/gain sweep, `N` reciprocals, `N` for the parameter step.
//!
//! Rejected samples (non-finite, or large enough to overflow) return an error, are counted in
//! [`RlsStats`], and leave `theta`, `U` and `D` exactly as they were.
use super::error::IdentError;
use super::excitation::{Estimate, Excitation};
use nalgebra::{Const, DefaultAllocator, DimDiff, DimSub, SMatrix, SVector, U1};

/// Settings of [`Rls`]; [`Default`] gives the documented values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RlsConfig {
    /// Forgetting factor lambda in (0, 1]; the memory is about `1 / (1 - lambda)` samples.
    /// Default 0.9999 (10 000 samples, 10 s at a 1 kHz control rate).
    pub lambda: f32,
    /// Initial covariance `P0 = p0 I` (large: a weak prior). Default 1e3.
    pub p0: f32,
    /// Lower clamp of the D factor (keeps `P` positive definite in f32). Default 1e-20.
    pub d_min: f32,
    /// Upper clamp of the D factor (anti-wind-up while unexcited). Default 1e6, must be >= p0.
    pub d_max: f32,
    /// Excitation monitor: largest accepted condition number of the information matrix `P^-1`.
    /// Default 1e4.
    pub cond_max: f32,
    /// Excitation monitor: smallest accepted eigenvalue of `P^-1` (information in the weakest
    /// direction, in the squared units of the regressor). Default 100.
    pub info_min: f32,
}

impl Default for RlsConfig {
    fn default() -> Self {
        Self {
            lambda: 0.9999,
            p0: 1.0e3,
            d_min: 1.0e-20,
            d_max: 1.0e6,
            cond_max: 1.0e4,
            info_min: 100.0,
        }
    }
}

fn config_err(name: &'static str, value: f32, expected: &'static str) -> IdentError {
    IdentError::InvalidConfig {
        name,
        value,
        expected,
    }
}

impl RlsConfig {
    /// Checks every field: `0 < lambda <= 1`, `0 < d_min <= p0 <= d_max` (finite),
    /// `cond_max >= 1`, `info_min >= 0`.
    pub fn validate(&self) -> Result<(), IdentError> {
        if !(self.lambda > 0.0 && self.lambda <= 1.0) {
            return Err(config_err("lambda", self.lambda, "0 < lambda <= 1"));
        }
        if !(self.d_min.is_finite() && self.d_min > 0.0) {
            return Err(config_err("d_min", self.d_min, "a finite number > 0"));
        }
        if !(self.p0.is_finite() && self.p0 >= self.d_min) {
            return Err(config_err("p0", self.p0, "finite and >= d_min"));
        }
        if !(self.d_max.is_finite() && self.d_max >= self.p0) {
            return Err(config_err("d_max", self.d_max, "finite and >= p0"));
        }
        if self.cond_max.is_nan() || self.cond_max < 1.0 {
            return Err(config_err("cond_max", self.cond_max, ">= 1"));
        }
        if !(self.info_min >= 0.0 && self.info_min.is_finite()) {
            return Err(config_err(
                "info_min",
                self.info_min,
                "a finite number >= 0",
            ));
        }
        Ok(())
    }
}

/// Counters of an [`Rls`] run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RlsStats {
    /// Samples that updated the estimate.
    pub accepted: u32,
    /// Samples refused (non-finite or overflowing); the state was left untouched.
    pub rejected: u32,
    /// Updates in which a D entry hit `d_min` or `d_max` and was clamped.
    pub clamped: u32,
    /// Explicit [`Rls::reset`] calls.
    pub resets: u32,
}

/// Recursive least-squares estimator of `N` parameters with forgetting (U-D form, see module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Rls<const N: usize> {
    cfg: RlsConfig,
    inv_lambda: f32,
    theta: SVector<f32, N>,
    /// Unit upper-triangular factor; only the strict upper triangle is read/written.
    u: SMatrix<f32, N, N>,
    /// Diagonal factor, every entry in `[d_min, d_max]`.
    d: SVector<f32, N>,
    stats: RlsStats,
}

#[inline]
fn check_finite<const N: usize>(phi: &SVector<f32, N>, y: f32) -> Result<(), IdentError> {
    // One test for the lot on the nominal path; the loop below only names the culprit.
    if crate::model::all_finite(phi.as_slice()) && y.is_finite() {
        return Ok(());
    }
    for (index, &value) in phi.iter().enumerate() {
        if !value.is_finite() {
            return Err(IdentError::NonFiniteSample {
                name: "phi",
                index,
                value,
            });
        }
    }
    if !y.is_finite() {
        return Err(IdentError::NonFiniteSample {
            name: "y",
            index: 0,
            value: y,
        });
    }
    Ok(())
}

impl<const N: usize> Rls<N> {
    /// A fresh estimator at `theta0` with covariance `p0 I`. The configuration is validated.
    pub fn new(cfg: RlsConfig, theta0: SVector<f32, N>) -> Result<Self, IdentError> {
        cfg.validate()?;
        if let Some((index, &value)) = theta0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(IdentError::NonFiniteSample {
                name: "theta0",
                index,
                value,
            });
        }
        Ok(Self {
            cfg,
            inv_lambda: 1.0 / cfg.lambda,
            theta: theta0,
            u: SMatrix::identity(),
            d: SVector::repeat(cfg.p0),
            stats: RlsStats::default(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &RlsConfig {
        &self.cfg
    }

    /// Current parameter estimate theta (whatever the excitation; see [`Rls::estimate`]).
    pub fn theta(&self) -> &SVector<f32, N> {
        &self.theta
    }

    /// The diagonal factor D of `P = U D U^T`.
    pub fn d(&self) -> &SVector<f32, N> {
        &self.d
    }

    /// The unit upper-triangular factor U of `P = U D U^T`.
    pub fn u(&self) -> &SMatrix<f32, N, N> {
        &self.u
    }

    /// Counters of accepted / rejected / clamped updates.
    pub fn stats(&self) -> RlsStats {
        self.stats
    }

    /// The covariance `P = U D U^T`, formed in f32 and symmetrised exactly. The factors are the
    /// state and are positive definite by construction; when `P` is badly conditioned its smallest
    /// eigenvalues are lost to f32 rounding here, which the excitation monitor reports as
    /// "not excited" (infinite condition number), never as excited.
    pub fn covariance(&self) -> SMatrix<f32, N, N> {
        let ud = self.u * SMatrix::from_diagonal(&self.d);
        let p = ud * self.u.transpose();
        (p + p.transpose()) * 0.5
    }

    /// Restarts the covariance at `p0 I`, keeping theta (e.g. after a payload change).
    pub fn reset(&mut self) {
        self.u = SMatrix::identity();
        self.d = SVector::repeat(self.cfg.p0);
        self.stats.resets = self.stats.resets.saturating_add(1);
    }

    /// One RLS step with regressor `phi` and measured output `y` (Bierman U-D update, module doc).
    /// Returns the a-priori residual `y - phi^T theta`. A refused sample returns an error, is
    /// counted in [`RlsStats::rejected`], and changes nothing else.
    pub fn update(&mut self, phi: &SVector<f32, N>, y: f32) -> Result<f32, IdentError> {
        match self.try_update(phi, y) {
            Ok(r) => {
                self.stats.accepted = self.stats.accepted.saturating_add(1);
                Ok(r)
            }
            Err(e) => {
                self.stats.rejected = self.stats.rejected.saturating_add(1);
                Err(e)
            }
        }
    }

    #[inline]
    fn try_update(&mut self, phi: &SVector<f32, N>, y: f32) -> Result<f32, IdentError> {
        check_finite(phi, y)?;
        let residual = y - phi.dot(&self.theta);
        // Plain arrays (columns of U): the fixed-size loops below unroll completely.
        let [phi_a] = phi.data.0;
        let mut u = self.u.data.0;
        let [mut d] = self.d.data.0;
        // f = U^T phi (U unit upper triangular: rows 0..=j of column j), v = D f.
        let mut f = [0.0_f32; N];
        let mut v = [0.0_f32; N];
        for (j, ((fj, vj), (col, &dj))) in f
            .iter_mut()
            .zip(v.iter_mut())
            .zip(u.iter().zip(d.iter()))
            .enumerate()
        {
            *fj = col
                .iter()
                .zip(phi_a.iter())
                .take(j + 1)
                .fold(0.0, |acc, (&uij, &pi)| acc + uij * pi);
            *vj = dj * *fj;
        }
        let mut b = [0.0_f32; N];
        let mut alpha = self.cfg.lambda;
        let mut inv_alpha = self.inv_lambda;
        let mut clamped = false;
        let cols = u.iter_mut().zip(f.iter().zip(v.iter())).zip(d.iter_mut());
        for (j, ((col, (&fj, &vj)), dj)) in cols.enumerate() {
            let beta = alpha;
            let inv_beta = inv_alpha;
            alpha = beta + fj * vj; // >= beta > 0 since vj * fj = d_j fj^2 >= 0
            inv_alpha = 1.0 / alpha;
            let dn = *dj * beta * inv_alpha * self.inv_lambda;
            // d_min <= d_max (validated); comparisons rather than `f32::clamp`, whose
            // `min <= max` assertion would link a panic. NaN stays NaN (caught below).
            let dn_c = if dn < self.cfg.d_min {
                self.cfg.d_min
            } else if dn > self.cfg.d_max {
                self.cfg.d_max
            } else {
                dn
            };
            clamped |= dn_c != dn;
            *dj = dn_c;
            let pj = -fj * inv_beta;
            // Strict upper part of column j: u_ij += b_i p_j, then b_i += u_ij(old) v_j.
            for (uij, bi) in col.iter_mut().zip(b.iter_mut()).take(j) {
                let old = *uij;
                *uij = old + *bi * pj;
                *bi += old * vj;
            }
            if let Some(bj) = b.get_mut(j) {
                *bj = vj;
            }
        }
        let k = inv_alpha * residual;
        let mut theta = self.theta;
        for (t, &bi) in theta.iter_mut().zip(b.iter()) {
            *t += bi * k;
        }
        let all_finite = crate::model::all_finite(&[residual, alpha])
            && crate::model::all_finite(theta.as_slice())
            && crate::model::all_finite(&d)
            && u.iter().all(|col| crate::model::all_finite(col));
        if !all_finite {
            return Err(IdentError::Overflow);
        }
        self.theta = theta;
        self.u = SMatrix::from_data(nalgebra::ArrayStorage(u));
        self.d = SVector::from_data(nalgebra::ArrayStorage([d]));
        if clamped {
            self.stats.clamped = self.stats.clamped.saturating_add(1);
        }
        Ok(residual)
    }
}

impl<const N: usize> Rls<N>
where
    Const<N>: DimSub<U1>,
    DefaultAllocator: nalgebra::allocator::Allocator<DimDiff<Const<N>, U1>>,
{
    /// The excitation measures of the forgotten information matrix `P^-1` (see
    /// [`Excitation::of_covariance`]). Not for every tick: it runs a small symmetric eigen solve.
    pub fn excitation(&self) -> Excitation {
        Excitation::of_covariance(self.covariance())
    }

    /// The estimate if the data were exciting enough (`cond(P^-1) <= cond_max` and
    /// `lambda_min(P^-1) >= info_min`), otherwise [`Estimate::NotExcited`] with the figures.
    pub fn estimate(&self) -> Estimate<N> {
        self.excitation()
            .judge(self.cfg.cond_max, self.cfg.info_min, self.theta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn converges_on_exact_data() {
        let mut r = Rls::<2>::new(RlsConfig::default(), Vector2::zeros()).unwrap();
        let truth = Vector2::new(1.5f32, -0.25);
        for k in 0..2000 {
            let t = k as f32 * 0.01;
            let phi = Vector2::new(libm::sinf(t), libm::cosf(3.0 * t));
            r.update(&phi, phi.dot(&truth)).unwrap();
        }
        assert!((r.theta() - truth).norm() < 1e-3, "{:?}", r.theta());
        assert!(matches!(r.estimate(), Estimate::Ready(_)));
    }

    #[test]
    fn config_is_validated() {
        let bad = RlsConfig {
            lambda: 1.5,
            ..RlsConfig::default()
        };
        assert!(Rls::<2>::new(bad, Vector2::zeros()).is_err());
        let bad = RlsConfig {
            d_max: 1.0,
            ..RlsConfig::default()
        };
        assert!(Rls::<2>::new(bad, Vector2::zeros()).is_err());
    }
}
