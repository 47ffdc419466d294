//! Holonomic scalar constraint on the tool point: `h(q) = n . p(q) - L = 0` (a plane in
//! space, a line in the plane; the seed's guide `x + y = L` of Ex. 3 is `n = (1, 1, 0)`).
use nalgebra::{SMatrix, SVector, Vector3};

use super::chain::Pose;
use super::error::{check_finite, PlantError};

/// `h(q) = n . p(q) - L`, with p the tool point in frame 0. The normal is used as given (not
/// normalised), so the multiplier lambda is the one of the seed's (12) for that h.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constraint {
    normal: Vector3<f64>,
    offset: f64,
}

impl Constraint {
    /// The constraint `n . p = L` (n in frame 0, nonzero; L in m).
    pub fn line(normal: Vector3<f64>, offset: f64) -> Result<Self, PlantError> {
        check_finite("constraint normal", normal.iter())?;
        check_finite("constraint offset L", [offset].iter())?;
        if normal.norm() <= 1e-12 {
            return Err(PlantError::InvalidParameter {
                what: "constraint normal (zero)",
                link: None,
                value: normal.norm(),
            });
        }
        Ok(Self { normal, offset })
    }

    /// The normal n.
    pub fn normal(&self) -> Vector3<f64> {
        self.normal
    }

    /// The offset L (m).
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// Constraint value `h(q) = n . p(q) - L` (m), seed (20).
    pub fn h<const N: usize>(&self, pose: &Pose<'_, N>) -> f64 {
        self.normal.dot(&pose.tool_position()) - self.offset
    }

    /// Constraint Jacobian `A(q) = dh/dq = n^T J_p(q)` as a column (seed, A after (12)).
    pub fn a<const N: usize>(&self, pose: &Pose<'_, N>) -> SVector<f64, N> {
        self.a_of(&pose.tool_jacobian())
    }

    /// `A = n^T J_p` from an already computed tool Jacobian J_p (3 x N).
    pub fn a_of<const N: usize>(&self, jp: &SMatrix<f64, 3, N>) -> SVector<f64, N> {
        jp.tr_mul(&self.normal)
    }

    /// `Adot(q, qd) qd = n^T Jdot qd`, from the tool's velocity-product acceleration.
    pub fn adot_qd(&self, jdot_qd: &Vector3<f64>) -> f64 {
        self.normal.dot(jdot_qd)
    }
}
