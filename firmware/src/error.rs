//! Typed errors of the model layer, and the validation helpers every parameter set uses.
use core::fmt;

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
