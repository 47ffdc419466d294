//! Identifiable base parameters of a rank-deficient regressor, found from its null space
//! (seed Ex. 2 b), (10), and c), (11)): nothing is typed in per case.
//!
//! A combination `beta = c^T rho` is identifiable iff `c` is orthogonal to the null space `N` of
//! the stacked regressor (`c^T N = 0`; then `c^T rho` is the same for every least-squares
//! solution). With `k = dim N`, pick `k` "dependent" parameters `D` by Gauss-Jordan elimination on
//! `N^T` with pivots searched in the parameter order (so the first parameters listed are the ones
//! folded into the others: list the payload's first to get the seed's form). The other parameters
//! `J` each give one base parameter with coefficient 1 on itself and `X = -N_J N_D^-1` on `D`:
//! e.g. for Y' = (l^2 qdd + l g sin q, g sin q, qdd) the null space is (1, -l, -l^2) and the base
//! parameters come out as `m d_c + l m_p` and `I + I_p + l^2 m_p`.
use anyhow::{ensure, Result};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Relative size below which a null-space entry or a coefficient counts as zero.
const ZERO_REL: f64 = 1e-9;

/// One identifiable combination `beta = sum_j coeffs[j] * rho_j`.
#[derive(Debug, Clone, Serialize)]
pub struct BaseParam {
    /// Human-readable combination, e.g. `"I_p + 0.25*m_p"`.
    pub label: String,
    /// Coefficients on the original parameters (column order of the regressor).
    pub coeffs: Vec<f64>,
    /// Estimate `c^T rho_hat`.
    pub estimate: f64,
    /// Standard error `sqrt(c^T Cov c)`.
    pub std_err: f64,
}

/// Indices of the dependent parameters: pivot columns of the reduced row echelon form of
/// `null^T`, pivots searched in column (parameter) order.
fn dependent_columns(null: &DMatrix<f64>) -> Vec<usize> {
    let mut a = null.transpose(); // k x p
    let (k, p) = a.shape();
    let scale = a.amax().max(f64::MIN_POSITIVE);
    let mut pivots = Vec::with_capacity(k);
    let mut r = 0;
    for c in 0..p {
        if r == k {
            break;
        }
        let (best, val) = (r..k)
            .map(|i| (i, a[(i, c)].abs()))
            .fold((r, 0.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        if val <= ZERO_REL * scale {
            continue;
        }
        a.swap_rows(r, best);
        let piv = a[(r, c)];
        let row = a.row(r) / piv;
        a.set_row(r, &row);
        for i in 0..k {
            if i != r {
                let f = a[(i, c)];
                let sub = a.row(r) * f;
                let new = a.row(i) - sub;
                a.set_row(i, &new);
            }
        }
        pivots.push(c);
        r += 1;
    }
    pivots
}

fn label(names: &[&str], coeffs: &[f64], lead: usize) -> String {
    let mut s = names.get(lead).copied().unwrap_or("?").to_owned();
    for (j, &c) in coeffs.iter().enumerate() {
        if j == lead || c == 0.0 {
            continue;
        }
        let sign = if c < 0.0 { '-' } else { '+' };
        let name = names.get(j).copied().unwrap_or("?");
        s.push_str(&format!(" {sign} {:.6}*{name}", c.abs()));
    }
    s
}

/// The base parameters of a regressor whose null-space basis is `null` (p x k, k >= 1), with
/// their estimates from any least-squares solution `theta` and covariance `cov` (module doc).
pub fn base_parameters(
    null: &DMatrix<f64>,
    names: &[&str],
    theta: &DVector<f64>,
    cov: &DMatrix<f64>,
) -> Result<Vec<BaseParam>> {
    let (p, k) = null.shape();
    ensure!(
        k >= 1 && k < p,
        "null space of dimension {k} for {p} parameters"
    );
    let dep = dependent_columns(null);
    ensure!(dep.len() == k, "null space basis is degenerate");
    let indep: Vec<usize> = (0..p).filter(|j| !dep.contains(j)).collect();
    let n_d = null.select_rows(dep.iter());
    let n_j = null.select_rows(indep.iter());
    let Some(n_d_inv) = n_d.try_inverse() else {
        anyhow::bail!("dependent block of the null space is singular");
    };
    let x = -(n_j * n_d_inv); // (p - k) x k
    let mut out = Vec::with_capacity(indep.len());
    for (a, &j) in indep.iter().enumerate() {
        let mut c = DVector::<f64>::zeros(p);
        c[j] = 1.0;
        for (b, &d) in dep.iter().enumerate() {
            c[d] = x[(a, b)];
        }
        let cmax = c.amax();
        c.apply(|v| {
            if v.abs() < ZERO_REL * cmax {
                *v = 0.0
            }
        });
        let var = (c.transpose() * cov * &c)[(0, 0)];
        let coeffs: Vec<f64> = c.iter().copied().collect();
        out.push(BaseParam {
            label: label(names, &coeffs, j),
            estimate: c.dot(theta),
            std_err: var.max(0.0).sqrt(),
            coeffs,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn y_prime_null_space_gives_the_seed_combinations() {
        let l = 0.5;
        let n = DVector::from_vec(vec![1.0, -l, -l * l]).normalize();
        let null = DMatrix::from_column_slice(3, 1, n.as_slice());
        let theta = DVector::from_vec(vec![1.0, 2.0, 3.0]);
        let cov = DMatrix::identity(3, 3);
        let b = base_parameters(&null, &["m_p", "m_dc", "I+I_p"], &theta, &cov).unwrap();
        assert_eq!(b.len(), 2);
        assert!((b[0].coeffs[0] - l).abs() < 1e-12 && b[0].coeffs[1] == 1.0);
        assert!((b[1].coeffs[0] - l * l).abs() < 1e-12 && b[1].coeffs[2] == 1.0);
        assert!((b[0].estimate - (2.0 + l)).abs() < 1e-12);
    }
}
