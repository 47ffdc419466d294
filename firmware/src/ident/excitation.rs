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
