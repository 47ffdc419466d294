//! Excitation monitor: is the (forgotten) information matrix `P^-1` well conditioned and large
//! enough for the estimate to mean anything? (Seed Ex. 2 a): "full column rank ... enforced by
//! suitable sampling of the link motion".)
use nalgebra::{
    allocator::Allocator, Const, DefaultAllocator, DimDiff, DimSub, SMatrix, SVector, U1,
};

/// Excitation figures of an information matrix `R = P^-1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excitation {
    /// Condition number `lambda_max(R) / lambda_min(R)` (infinite when an eigen solve fails or
    /// `R` is singular).
    pub cond: f32,
    /// Smallest eigenvalue of `R`: the information in the least excited direction.
    pub info_min: f32,
}

/// Result of asking an estimator for its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Estimate<const N: usize> {
    /// The data excited every direction: the parameter estimate.
    Ready(SVector<f32, N>),
    /// Not enough excitation yet; the figures say why (`cond` too large or `info_min` too small).
    NotExcited {
        /// Condition number of the information matrix.
        cond: f32,
        /// Smallest eigenvalue of the information matrix.
        info_min: f32,
    },
}

/// Iteration cap of the symmetric eigen solve (it converges in a few sweeps for N <= 6).
const EIGEN_MAX_ITER: usize = 200;

impl Excitation {
    /// Figures of `R = P^-1` computed from the covariance `P` (symmetric positive definite):
    /// the eigenvalues of `R` are the reciprocals of those of `P`, so no inverse is formed.
    pub fn of_covariance<const N: usize>(p: SMatrix<f32, N, N>) -> Self
    where
        Const<N>: DimSub<U1>,
        DefaultAllocator: Allocator<DimDiff<Const<N>, U1>>,
    {
        let not_ok = Self {
            cond: f32::INFINITY,
            info_min: 0.0,
        };
        if !p.iter().all(|x| x.is_finite()) {
            return not_ok;
        }
        let Some(eig) =
            nalgebra::SymmetricEigen::<f32, Const<N>>::try_new(p, f32::EPSILON, EIGEN_MAX_ITER)
        else {
            return not_ok;
        };
        let ev = eig.eigenvalues;
        let (lo, hi) = (ev.min(), ev.max());
        if !(lo > 0.0 && hi.is_finite()) {
            return not_ok;
        }
        Self {
            cond: hi / lo,
            info_min: 1.0 / hi,
        }
    }

    /// Figures of `R = P^-1` for two parameters from the U-D factors of `P = U D U^T` (U unit
    /// upper triangular with the one off-diagonal entry `u`, D = diag(d0, d1) > 0, as
    /// [`super::Rls`] keeps them), in closed form: `P = [[d0 + u^2 d1, u d1], [u d1, d1]]`, its
    /// largest eigenvalue `m + sqrt(h^2 + (u d1)^2)` (m the mean, h the half difference of the
    /// diagonal), the smallest `det P / lambda_max` with `det P = d0 d1` exactly (det U = 1): no
    /// cancellation, however ill conditioned. The same figures as [`Excitation::of_covariance`]
    /// without its iterative eigen solve (one square root, one division).
    pub fn of_ud2(u: f32, d0: f32, d1: f32) -> Self {
        let not_ok = Self {
            cond: f32::INFINITY,
            info_min: 0.0,
        };
        let b = u * d1;
        let a = d0 + u * b;
        let (m, h) = (0.5 * (a + d1), 0.5 * (a - d1));
        let hi = m + libm::sqrtf(h * h + b * b);
        let det = d0 * d1;
        if !(det > 0.0 && hi.is_finite() && hi > 0.0) {
            return not_ok;
        }
        // cond = hi / lo = hi^2 / det
        Self {
            cond: hi * (hi / det),
            info_min: 1.0 / hi,
        }
    }

    /// Whether these figures pass both thresholds: `cond <= cond_max` and `info_min >= info_min`.
    pub fn is_excited(&self, cond_max: f32, info_min: f32) -> bool {
        self.cond <= cond_max && self.info_min >= info_min
    }

    /// [`Estimate::Ready`]`(theta)` when [`Excitation::is_excited`], else
    /// [`Estimate::NotExcited`] with these figures.
    pub fn judge<const N: usize>(
        &self,
        cond_max: f32,
        info_min: f32,
        theta: SVector<f32, N>,
    ) -> Estimate<N> {
        if self.is_excited(cond_max, info_min) {
            Estimate::Ready(theta)
        } else {
            Estimate::NotExcited {
                cond: self.cond,
                info_min: self.info_min,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, SymmetricEigen};

    /// The closed form of two parameters against the f64 eigen solve of P = U D U^T, from well
    /// conditioned to cond ~ 1e6 (f32 keeps ~1e-6 relative of the figures there).
    #[test]
    fn the_two_parameter_closed_form_is_the_eigen_solve_of_p() {
        for (u, d0, d1) in [
            (0.0f32, 1.0f32, 1.0f32),
            (0.3, 2.0e-3, 5.0e-4),
            (-4.0, 1.0e-6, 3.0e-2),
            (1.0e2, 1.0e-5, 1.0e-5),
            (-0.07, 7.0e3, 1.0e-3),
        ] {
            let p = Matrix2::new(
                f64::from(d0) + f64::from(u).powi(2) * f64::from(d1),
                f64::from(u) * f64::from(d1),
                f64::from(u) * f64::from(d1),
                f64::from(d1),
            );
            let ev = SymmetricEigen::new(p).eigenvalues;
            let (lo, hi) = (ev.min(), ev.max());
            let ex = Excitation::of_ud2(u, d0, d1);
            let cond = hi / lo;
            assert!(
                (f64::from(ex.cond) - cond).abs() <= 1e-5 * cond,
                "cond {} vs {cond}",
                ex.cond
            );
            assert!(
                (f64::from(ex.info_min) - 1.0 / hi).abs() <= 1e-6 / hi,
                "info_min {} vs {}",
                ex.info_min,
                1.0 / hi
            );
        }
        assert_eq!(Excitation::of_ud2(0.5, 0.0, 1.0).cond, f32::INFINITY);
        assert_eq!(Excitation::of_ud2(0.5, f32::NAN, 1.0).cond, f32::INFINITY);
    }
}
