//! Typed errors of the model layer, and every validation helper (parameters, states, outputs):
//! the one place where the crate decides what it accepts.
//!
//! NaN policy (one for the crate): a non-finite or out-of-range input is refused with a
//! [`ModelError`] naming it and the value seen; a finite input whose result overflows is refused
//! the same way ([`output`]); nothing non-finite is ever returned. Controllers turn either into a
//! latched fault with zero torque.
use core::fmt;

use nalgebra::{SMatrix, SVector};

/// Why a parameter set or a state was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelError {
    /// A parameter is non-finite or outside its physical range.
    InvalidParameter {
        /// Field name as in the seed (`L`, `m1`, `dc1`, `Ic1`, ...).
        name: &'static str,
        /// Value that was seen.
        value: f32,
        /// What was expected, e.g. "> 0".
        expected: &'static str,
    },
    /// A state component (q, qdot, tau, ...) is NaN or infinite.
    NonFiniteState {
        /// Which input, e.g. "q[1]".
        name: &'static str,
        /// Value that was seen.
        value: f32,
    },
    /// RP arm (Ex. 3): no point of the guide x + y = L lies at this q1 (sin q1 + cos q1 <= 0).
    OffGuide {
        /// The refused joint angle, rad.
        q1: f32,
    },
    /// An angle beyond the range where its sine and cosine are exact in f32
    /// ([`crate::math::ANGLE_MAX`]).
    AngleOutOfRange {
        /// Which input, e.g. "q1".
        name: &'static str,
        /// Value that was seen (rad).
        value: f32,
    },
    /// A matrix that must be inverted is (numerically) singular here.
    Singular {
        /// What was singular.
        what: &'static str,
        /// Determinant (or pivot) seen.
        value: f32,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter {
                name,
                value,
                expected,
            } => write!(f, "invalid parameter {name} = {value}: expected {expected}"),
            Self::NonFiniteState { name, value } => {
                write!(f, "non-finite state {name} = {value}")
            }
            Self::OffGuide { q1 } => write!(
                f,
                "q1 = {q1} rad has no point on the guide x + y = L (needs sin q1 + cos q1 > 0)"
            ),
            Self::AngleOutOfRange { name, value } => write!(
                f,
                "angle {name} = {value} rad is beyond +-{} rad (unwind it first)",
                crate::math::ANGLE_MAX
            ),
            Self::Singular { what, value } => write!(f, "{what} is singular (value {value})"),
        }
    }
}

impl core::error::Error for ModelError {}

/// Accepts a finite parameter.
pub fn finite(name: &'static str, value: f32) -> Result<f32, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value,
            expected: "a finite number",
        })
    }
}

/// Accepts a finite, strictly positive parameter (masses, lengths, inertias).
pub fn positive(name: &'static str, value: f32) -> Result<f32, ModelError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value,
            expected: "a finite number > 0",
        })
    }
}

/// Accepts a finite, non-negative parameter (centre-of-mass offsets d_ci >= 0 in the seed).
pub fn non_negative(name: &'static str, value: f32) -> Result<f32, ModelError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value,
            expected: "a finite number >= 0",
        })
    }
}

/// Accepts a finite state component.
pub fn finite_state(name: &'static str, value: f32) -> Result<f32, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::NonFiniteState { name, value })
    }
}

/// Accepts an angle with |x| <= [`crate::math::ANGLE_MAX`] (and finite).
#[inline]
pub fn angle_in_range(name: &'static str, value: f32) -> Result<f32, ModelError> {
    if value.abs() <= crate::math::ANGLE_MAX {
        Ok(value)
    } else if value.is_finite() {
        Err(ModelError::AngleOutOfRange { name, value })
    } else {
        Err(ModelError::NonFiniteState { name, value })
    }
}

/// Refuses a state vector (q, qdot, tau, ...) with a NaN or infinite component.
#[inline]
pub fn check<const N: usize>(name: &'static str, v: &SVector<f32, N>) -> Result<(), ModelError> {
    if all_finite(v.as_slice()) {
        return Ok(());
    }
    v.iter()
        .try_for_each(|&x| finite_state(name, x).map(|_| ()))
}

/// Passes a computed matrix or vector on only when every entry is finite (a finite input can
/// still overflow, e.g. a prismatic coordinate of 1e20 m).
#[inline]
pub fn output<const R: usize, const C: usize>(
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
pub fn all_finite(xs: &[f32]) -> bool {
    xs.iter().fold(0.0_f32, |acc, &x| acc + x * 0.0) == 0.0
}

/// Passes a computed scalar on only when it is finite.
#[inline]
pub fn output_scalar(name: &'static str, x: f32) -> Result<f32, ModelError> {
    finite_state(name, x)
}

fn within_bound(name: &'static str, value: f32, expected: &'static str) -> Result<f32, ModelError> {
    if value.abs() <= crate::model::MAX_PARAM {
        Ok(value)
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value,
            expected,
        })
    }
}

/// Accepts a parameter in (0, [`crate::model::MAX_PARAM`]] (masses, lengths, inertias).
#[inline]
pub fn param_positive(name: &'static str, value: f32) -> Result<f32, ModelError> {
    positive(name, value).and_then(|v| within_bound(name, v, "a number in (0, 1e6]"))
}

/// Accepts a parameter in [0, [`crate::model::MAX_PARAM`]] (centre-of-mass offsets, gravity).
#[inline]
pub fn param_non_negative(name: &'static str, value: f32) -> Result<f32, ModelError> {
    non_negative(name, value).and_then(|v| within_bound(name, v, "a number in [0, 1e6]"))
}

/// Accepts a parameter in [-[`crate::model::MAX_PARAM`], [`crate::model::MAX_PARAM`]] (signed offsets).
#[inline]
pub fn param_finite(name: &'static str, value: f32) -> Result<f32, ModelError> {
    finite(name, value).and_then(|v| within_bound(name, v, "a number in [-1e6, 1e6]"))
}

/// The error of a non-finite model result: `AngleOutOfRange` for the first of `angles` beyond
/// [`crate::math::ANGLE_MAX`] (whose sine and cosine are NaN), else `NonFiniteState` naming the
/// result (a finite input that overflowed). Off the nominal path.
#[cold]
#[inline(never)]
pub fn non_finite_result(
    angles: &[(&'static str, f32)],
    name: &'static str,
    values: &[f32],
) -> ModelError {
    match angles
        .iter()
        .try_for_each(|&(n, a)| angle_in_range(n, a).map(|_| ()))
    {
        Err(e) => e,
        Ok(()) => ModelError::NonFiniteState {
            name,
            value: values
                .iter()
                .copied()
                .find(|x| !x.is_finite())
                .unwrap_or(f32::NAN),
        },
    }
}
