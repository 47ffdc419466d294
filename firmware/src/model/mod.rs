//! Closed-form models of the seed's three robots: pure, allocation-free functions of validated
//! parameters and state.
//!
//! - [`rrp`]: the RRP arm in the vertical plane (Ex. 1),
//! - [`link`]: the single link with a tip payload (Ex. 2),
//! - [`rp`]: the RP arm whose end-effector is on the guide x + y = L (Ex. 3).
//!
//! This module holds the plumbing they share: input checks (every state is refused when not
//! finite), output checks (a finite input that overflows gives an error, never an inf or NaN),
//! parameter checks, and the Christoffel-symbol Coriolis matrix built from dM/dq.
use nalgebra::{SMatrix, SVector};

use crate::error::{self, ModelError};

pub mod link;
pub mod rp;
pub mod rrp;

/// Largest magnitude accepted for any robot parameter (SI units: kg, m, kg m^2, m/s^2).
///
/// No physical arm comes close; the bound keeps every product of parameters (up to the Hessians
/// and the inertia matrices) far from `f32` overflow, so that validated parameters alone never
/// produce a non-finite model.
pub const MAX_PARAM: f32 = 1.0e6;

/// Refuses a state vector (q, qdot, tau, ...) with a NaN or infinite component.
#[inline]
pub(crate) fn check<const N: usize>(
    name: &'static str,
    v: &SVector<f32, N>,
) -> Result<(), ModelError> {
    if all_finite(v.as_slice()) {
        return Ok(());
    }
    v.iter()
        .try_for_each(|&x| error::finite_state(name, x).map(|_| ()))
}

/// Passes a computed matrix or vector on only when every entry is finite (a finite input can
/// still overflow, e.g. a prismatic coordinate of 1e20 m).
#[inline]
pub(crate) fn output<const R: usize, const C: usize>(
    name: &'static str,
    m: SMatrix<f32, R, C>,
) -> Result<SMatrix<f32, R, C>, ModelError> {
    if all_finite(m.as_slice()) {
        return Ok(m);
    }
    match m.iter().find(|x| !x.is_finite()) {
        Some(&value) => Err(ModelError::NonFiniteState { name, value }),
        None => Ok(m),
    }
}

/// Whether every entry is finite, with one comparison for the lot: `x * 0` is +-0 for a finite
/// `x` and NaN for an infinite or NaN one, so the sum is 0 exactly when all are finite (one
/// multiply-accumulate per entry on the Cortex-M4F).
#[inline]
pub(crate) fn all_finite(xs: &[f32]) -> bool {
    xs.iter().fold(0.0_f32, |acc, &x| acc + x * 0.0) == 0.0
}

/// Passes a computed scalar on only when it is finite.
#[inline]
pub(crate) fn output_scalar(name: &'static str, x: f32) -> Result<f32, ModelError> {
    error::finite_state(name, x)
}

fn within_bound(name: &'static str, value: f32, expected: &'static str) -> Result<f32, ModelError> {
    if value.abs() <= MAX_PARAM {
        Ok(value)
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value,
            expected,
        })
    }
}

/// Accepts a parameter in (0, [`MAX_PARAM`]] (masses, lengths, inertias).
#[inline]
pub(crate) fn param_positive(name: &'static str, value: f32) -> Result<f32, ModelError> {
    error::positive(name, value).and_then(|v| within_bound(name, v, "a number in (0, 1e6]"))
}

/// Accepts a parameter in [0, [`MAX_PARAM`]] (centre-of-mass offsets, gravity).
#[inline]
pub(crate) fn param_non_negative(name: &'static str, value: f32) -> Result<f32, ModelError> {
    error::non_negative(name, value).and_then(|v| within_bound(name, v, "a number in [0, 1e6]"))
}

/// Accepts a parameter in [-[`MAX_PARAM`], [`MAX_PARAM`]] (signed offsets).
#[inline]
pub(crate) fn param_finite(name: &'static str, value: f32) -> Result<f32, ModelError> {
    error::finite(name, value).and_then(|v| within_bound(name, v, "a number in [-1e6, 1e6]"))
}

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
