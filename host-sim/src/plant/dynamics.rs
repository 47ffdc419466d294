//! Forward dynamics: unconstrained through the Cholesky factor of M(q), constrained through
//! the KKT system of the seed's (12).
use nalgebra::{Cholesky, Const, SMatrix, SVector};

use super::chain::{Chain, Pose};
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

/// The constraint's part of a [`StateDynamics`]: everything of the Schur complement that does
/// not depend on tau.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Kkt<const N: usize> {
    /// `A(q)` as a column.
    a: SVector<f64, N>,
    /// `y = M^-1 A^T`.
    y: SVector<f64, N>,
    /// Schur complement `s = A M^-1 A^T` (> 0).
    s: f64,
    /// `Adot qd`.
    adot_qd: f64,
    /// `h(q)` (m).
    h: f64,
}

/// Everything of the forward dynamics at one state (q, qd) that does not depend on the torque,
/// from one kinematic pass: the Cholesky factor of M(q), the bias `b = c + g`, the tool
/// Jacobian J_p and, with a constraint, `A`, `M^-1 A^T`, `A M^-1 A^T`, `Adot qd` and `h(q)`.
/// [`Self::accel`] then solves the KKT system of the seed's (12) for any tau at the cost of one
/// triangular solve pair.
#[derive(Debug, Clone)]
pub struct StateDynamics<const N: usize> {
    chol: Cholesky<f64, Const<N>>,
    b: SVector<f64, N>,
    jp: SMatrix<f64, 3, N>,
    kkt: Option<Kkt<N>>,
}

impl<const N: usize> StateDynamics<N> {
    /// Factors the dynamics at (q, qd) (inputs assumed finite).
    pub fn new(
        chain: &Chain<N>,
        constraint: Option<&Constraint>,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> Result<Self, PlantError> {
        Self::from_pose(&mut chain.frames_unchecked(q), constraint, qd)
    }

    /// Factors the dynamics from the kinematics at q (the inertial parts are added if missing).
    pub(crate) fn from_pose(
        pose: &mut Pose<'_, N>,
        constraint: Option<&Constraint>,
        qd: &SVector<f64, N>,
    ) -> Result<Self, PlantError> {
        pose.add_inertia();
        let pose = &*pose;
        let m = pose.mass_matrix();
        let (b, jdot_qd) = pose.bias_and_tool_jdot_qd(qd);
        let jp = pose.tool_jacobian();
        let chol = m.cholesky().ok_or(PlantError::SingularInertia)?;
        let kkt = match constraint {
            None => None,
            Some(c) => {
                let a = c.a_of(&jp);
                let y = chol.solve(&a);
                let s = a.dot(&y);
                // Exactly, s >= |A|^2 / lambda_max(M) >= |A|^2 / tr M; below that it is rounding
                // noise.
                if !(s > 0.0 && s > 1e-12 * a.norm_squared() / m.trace()) {
                    return Err(PlantError::DegenerateConstraint { value: s });
                }
                Some(Kkt {
                    a,
                    y,
                    s,
                    adot_qd: c.adot_qd(&jdot_qd),
                    h: c.h(pose),
                })
            }
        };
        Ok(Self { chol, b, jp, kkt })
    }

    /// Accelerations and multiplier under torque tau (assumed finite).
    ///
    /// Unconstrained: `M qdd = tau - b` by Cholesky. Constrained: the KKT system
    /// `[M A^T; A 0] [qdd; -lambda] = [tau - b; -Adot qd]` solved by its Schur complement
    /// (`lambda = -(Adot qd + A M^-1 (tau - b)) / (A M^-1 A^T)`,
    /// `qdd = M^-1 (tau - b + A^T lambda)`), exact for one scalar constraint.
    pub fn accel(&self, tau: &SVector<f64, N>) -> Accel<N> {
        let qdd_free = self.chol.solve(&(tau - self.b));
        match &self.kkt {
            None => Accel {
                qdd: qdd_free,
                lambda: None,
            },
            Some(k) => {
                let lambda = -(k.adot_qd + k.a.dot(&qdd_free)) / k.s;
                Accel {
                    qdd: qdd_free + k.y * lambda,
                    lambda: Some(lambda),
                }
            }
        }
    }

    /// Bias forces `b(q, qd) = c + g`.
    pub fn bias(&self) -> SVector<f64, N> {
        self.b
    }

    /// Tool Jacobian `J_p(q)` (3 x N).
    pub fn tool_jacobian(&self) -> SMatrix<f64, 3, N> {
        self.jp
    }

    /// Constraint value h(q) (m); `None` when unconstrained.
    pub fn h(&self) -> Option<f64> {
        self.kkt.map(|k| k.h)
    }
}

/// Forward dynamics at (q, qd) under torque tau (inputs assumed finite): the KKT system of the
/// seed's (12) (see [`StateDynamics::accel`]) or, unconstrained, `M qdd = tau - b`.
pub fn forward_dynamics<const N: usize>(
    chain: &Chain<N>,
    constraint: Option<&Constraint>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    tau: &SVector<f64, N>,
) -> Result<Accel<N>, PlantError> {
    Ok(StateDynamics::new(chain, constraint, q, qd)?.accel(tau))
}
