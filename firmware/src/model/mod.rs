//! Closed-form models of the seed's three robots: pure, allocation-free functions of validated
//! parameters and state.
//!
//! - [`rrp`]: the RRP arm in the vertical plane (Ex. 1),
//! - [`link`]: the single link with a tip payload (Ex. 2),
//! - [`rp`]: the RP arm whose end-effector is on the guide x + y = L (Ex. 3).
//!
//! This module holds the plumbing they share: the Christoffel-symbol Coriolis matrix built from
//! dM/dq, and (re-exported from [`crate::error`], where all validation lives) the input, output
//! and parameter checks.
use nalgebra::{SMatrix, SVector};

pub mod link;
pub mod rp;
pub mod rrp;

/// Largest magnitude accepted for any robot parameter (SI units: kg, m, kg m^2, m/s^2).
///
/// No physical arm comes close; the bound keeps every product of parameters (up to the Hessians
/// and the inertia matrices) far from `f32` overflow, so that validated parameters alone never
/// produce a non-finite model.
pub const MAX_PARAM: f32 = 1.0e6;

pub(crate) use crate::error::{
    all_finite, check, output, output_scalar, param_finite, param_non_negative, param_positive,
};

/// Coriolis/centrifugal matrix C(q, qdot) from the Christoffel symbols of the first kind,
/// C_ij = sum_k c_ijk qdot_k, c_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2,
/// given the partial derivatives `dm[k] = dM/dq_k` at q.
///
/// In matrix form: with Mdot = sum_k qdot_k dM/dq_k and B = (dM/dq_1 qdot, ..., dM/dq_N qdot)
/// (column j is dM/dq_j qdot), C = (Mdot + B - B^T) / 2; so Mdot - 2C = B^T - B is skew-symmetric
/// by construction and C qdot = c(q, qdot).
#[inline]
pub(crate) fn christoffel_matrix<const N: usize>(
    dm: &[SMatrix<f32, N, N>; N],
    qd: &SVector<f32, N>,
) -> SMatrix<f32, N, N> {
    let mut m_dot = SMatrix::<f32, N, N>::zeros();
    let mut b = SMatrix::<f32, N, N>::zeros();
    for ((dmk, &qdk), mut col) in dm.iter().zip(qd.iter()).zip(b.column_iter_mut()) {
        m_dot += dmk * qdk;
        col.copy_from(&(dmk * qd));
    }
    (m_dot + b - b.transpose()) * 0.5
}
