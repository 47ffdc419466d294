//! Forward dynamics: unconstrained through the Cholesky factor of M(q), constrained through
//! the KKT system of the seed's (12).
use nalgebra::SVector;

use super::chain::Chain;
use super::constraint::Constraint;
use super::error::PlantError;

/// Joint accelerations and, with a constraint, the multiplier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accel<const N: usize> {
    /// `qdd` (rad/s^2 or m/s^2).
    pub qdd: SVector<f64, N>,
    /// Constraint multiplier lambda of `M qdd + c + g = tau + A^T lambda` (seed (12)); `None`
    /// when unconstrained.
    pub lambda: Option<f64>,
}

/// Forward dynamics at (q, qd) under torque tau (inputs assumed finite).
///
/// Unconstrained: `M qdd = tau - b` by Cholesky. Constrained: the KKT system
/// `[M A^T; A 0] [qdd; -lambda] = [tau - b; -Adot qd]` solved by its Schur complement
/// (`lambda = -(Adot qd + A M^-1 (tau - b)) / (A M^-1 A^T)`, `qdd = M^-1 (tau - b + A^T lambda)`),
/// which is exact for one scalar constraint and needs no (N+1)-sized matrix.
pub fn forward_dynamics<const N: usize>(
    chain: &Chain<N>,
    constraint: Option<&Constraint>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    tau: &SVector<f64, N>,
) -> Result<Accel<N>, PlantError> {
    let pose = chain.pose_unchecked(q);
    let m = pose.mass_matrix();
    let (b, jdot_qd) = pose.bias_and_tool_jdot_qd(qd);
    let chol = m.cholesky().ok_or(PlantError::SingularInertia)?;
    let qdd_free = chol.solve(&(tau - b));
    let Some(c) = constraint else {
        return Ok(Accel {
            qdd: qdd_free,
            lambda: None,
        });
    };
    let a = c.a(&pose);
    let y = chol.solve(&a);
    let s = a.dot(&y);
    // Exactly, s >= |A|^2 / lambda_max(M) >= |A|^2 / tr M; below that it is rounding noise.
    if !(s > 0.0 && s > 1e-12 * a.norm_squared() / m.trace()) {
        return Err(PlantError::DegenerateConstraint { value: s });
    }
    let lambda = -(c.adot_qd(&jdot_qd) + a.dot(&qdd_free)) / s;
    Ok(Accel {
        qdd: qdd_free + y * lambda,
        lambda: Some(lambda),
    })
}
