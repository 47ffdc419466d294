//! Batch least squares of a stacked regressor by SVD (seed Ex. 2 a): `Ybar rho = taubar`,
//! `rho = Ybar^# taubar`), with numerical rank, condition number, standard errors and, when the
//! rank is deficient, the identifiable base parameters found from the null space.
//!
//! Numerical rank: singular values `sigma_i > tol` count, with
//! `tol = sigma_max * max(rows, cols) * f64::EPSILON * RANK_FACTOR` and `RANK_FACTOR = 10`
//! (the LAPACK/NumPy `matrix_rank` default times a safety factor of 10). The regressor is used in
//! SI units, unscaled, as in the excitation literature (Gautier & Khalil; Swevers et al.).
//!
//! Standard errors: with residual variance `s2 = |taubar - Ybar rho|^2 / (rows - rank)`, the
//! covariance of the minimum-norm estimate is `s2 V_r Sigma_r^-2 V_r^T` (`= s2 (Y^T Y)^-1` at full
//! rank); a base parameter `beta = c^T rho` gets `sqrt(c^T Cov c)`.
use super::base::{base_parameters, BaseParam};
use anyhow::{bail, ensure, Result};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Safety factor on the NumPy rank tolerance, see the module doc.
pub const RANK_FACTOR: f64 = 10.0;

/// Result of [`fit`].
#[derive(Debug, Clone, Serialize)]
pub struct BatchFit {
    /// Parameter names, one per regressor column.
    pub names: Vec<String>,
    /// Rows of the stacked regressor (samples).
    pub rows: usize,
    /// Singular values of the stacked regressor, largest first.
    pub singular_values: Vec<f64>,
    /// Rank tolerance used (see the module doc).
    pub tol: f64,
    /// Numerical rank.
    pub rank: usize,
    /// Condition number `sigma_max / sigma_min` over all columns (infinite when rank deficient).
    pub cond: f64,
    /// Condition number of the identifiable part, `sigma_max / sigma_rank`.
    pub cond_identifiable: f64,
    /// Least-squares estimate, one per column; `None` when the rank is deficient (the columns
    /// cannot be separated: only the base parameters are returned).
    pub theta: Option<Vec<f64>>,
    /// Standard errors of `theta` (same layout).
    pub std_err: Option<Vec<f64>>,
    /// Residual variance `s2` (torque units squared).
    pub sigma2: f64,
    /// Identifiable base parameters when the rank is deficient (empty at full rank).
    pub base: Vec<BaseParam>,
    /// Null-space basis of the regressor, one vector per deficient direction (column layout).
    pub null_space: Vec<Vec<f64>>,
}

/// SVD `r = U S V^T` of a small square matrix, verified by recomposition. nalgebra 0.35's SVD
/// can return wrong factors on nearly rank-deficient input (seen on the rank-1 regressor of (10):
/// `R = ((117.9, 471.5), (0, 2.2e-12))` recomposed 12 off), while the SVD of `R^T` was right;
/// so both orientations are tried and the first that recomposes to 1e-10 relative is used.
fn small_svd(r: &DMatrix<f64>) -> Result<(DMatrix<f64>, DVector<f64>, DMatrix<f64>)> {
    let tol = 1e-10 * r.norm().max(f64::MIN_POSITIVE);
    for transposed in [false, true] {
        let m = if transposed { r.transpose() } else { r.clone() };
        let svd = m.svd(true, true);
        let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
            continue;
        };
        let s = svd.singular_values;
        let (u, v_t) = if transposed {
            (v_t.transpose(), u.transpose())
        } else {
            (u, v_t)
        };
        if (&u * DMatrix::from_diagonal(&s) * &v_t - r).norm() <= tol {
            return Ok((u, s, v_t));
        }
    }
    bail!("the SVD of the regressor did not converge")
}

/// Solves `y theta = tau` in the least-squares sense by SVD (module doc: rank, errors, base).
pub fn fit(y: &DMatrix<f64>, tau: &DVector<f64>, names: &[&str]) -> Result<BatchFit> {
    let (rows, cols) = y.shape();
    ensure!(
        cols > 0 && names.len() == cols,
        "one name per regressor column"
    );
    ensure!(
        tau.len() == rows,
        "regressor has {rows} rows but {} torques",
        tau.len()
    );
    ensure!(
        rows > cols,
        "need more samples ({rows}) than parameters ({cols})"
    );
    ensure!(
        y.iter().chain(tau.iter()).all(|v| v.is_finite()),
        "non-finite sample in the regressor or torque"
    );
    // Thin QR first (Householder), then the SVD of the small p x p factor R: Y = Q R,
    // R = U_r S V^T, so Y = (Q U_r) S V^T (cheaper for s >> p). See [`small_svd`].
    let qr = y.clone().qr();
    let (q, r) = (qr.q(), qr.r());
    let (u_r, sv, v_t) = small_svd(&r)?;
    let u = &q * &u_r;
    let s = &sv;
    let s_max = s.max();
    let tol = s_max * rows.max(cols) as f64 * f64::EPSILON * RANK_FACTOR;
    let rank = s.iter().filter(|&&x| x > tol).count();
    ensure!(rank > 0, "the regressor is zero: no excitation at all");
    let v = v_t.transpose();
    let v_r = v.columns(0, rank);
    // Minimum-norm solution on the identifiable subspace: V_r Sigma_r^-1 U_r^T tau.
    let ut_tau = u.columns(0, rank).tr_mul(tau);
    let coef = DVector::from_iterator(rank, (0..rank).map(|i| ut_tau[i] / s[i]));
    let theta = v_r * &coef;
    let resid = tau - y * &theta;
    let dof = (rows - rank) as f64;
    let sigma2 = resid.norm_squared() / dof;
    let inv_s2 = DMatrix::from_diagonal(&DVector::from_iterator(
        rank,
        (0..rank).map(|i| 1.0 / (s[i] * s[i])),
    ));
    let cov = v_r * inv_s2 * v_r.transpose() * sigma2;
    let s_min = s.min();
    let cond = if rank == cols {
        s_max / s_min
    } else {
        f64::INFINITY
    };
    let cond_identifiable = s_max / s[rank - 1];
    let null = v.columns(rank, cols - rank).into_owned();
    let null_space = null
        .column_iter()
        .map(|c| c.iter().copied().collect())
        .collect();
    let (theta_out, std_out, base) = if rank == cols {
        let se = (0..cols).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
        (Some(theta.iter().copied().collect()), Some(se), Vec::new())
    } else {
        (None, None, base_parameters(&null, names, &theta, &cov)?)
    };
    Ok(BatchFit {
        names: names.iter().map(|s| (*s).to_owned()).collect(),
        rows,
        singular_values: s.iter().copied().collect(),
        tol,
        rank,
        cond,
        cond_identifiable,
        theta: theta_out,
        std_err: std_out,
        sigma2,
        base,
        null_space,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_fit_and_rank() {
        let y = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, -1.0]);
        let truth = DVector::from_vec(vec![2.0, -3.0]);
        let tau = &y * &truth;
        let f = fit(&y, &tau, &["a", "b"]).unwrap();
        assert_eq!(f.rank, 2);
        let th = f.theta.unwrap();
        assert!((th[0] - 2.0).abs() < 1e-12 && (th[1] + 3.0).abs() < 1e-12);
        // Duplicate column: rank 1, base parameter a + b found from the null space.
        let y = DMatrix::from_row_slice(3, 2, &[1.0, 1.0, 2.0, 2.0, -1.0, -1.0]);
        let tau = &y * &truth;
        let f = fit(&y, &tau, &["a", "b"]).unwrap();
        assert_eq!(f.rank, 1);
        assert!(f.theta.is_none());
        assert_eq!(f.base.len(), 1);
        assert!((f.base[0].estimate - (-1.0)).abs() < 1e-12, "{:?}", f.base);
    }

    #[test]
    fn refuses_bad_input() {
        let y = DMatrix::from_row_slice(3, 1, &[1.0, f64::NAN, 2.0]);
        assert!(fit(&y, &DVector::zeros(3), &["a"]).is_err());
        let y = DMatrix::zeros(3, 1);
        assert!(fit(&y, &DVector::zeros(3), &["a"]).is_err());
    }
}
