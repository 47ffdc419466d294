//! Typed errors of the plant: what was wrong and which value was seen.
use core::fmt;

/// Everything that can go wrong when building or stepping a plant. The plant's state is left
/// unchanged when a step returns an error, so the simulation stays in a safe, finite state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantError {
    /// A parameter of a description, link, body, constraint or limit is out of range.
    InvalidParameter {
        /// Name of the parameter (TOML key where there is one).
        what: &'static str,
        /// Index of the link/joint it belongs to (0-based), if any.
        link: Option<usize>,
        /// The value seen.
        value: f64,
    },
    /// A state, torque or time step is not finite.
    NonFinite {
        /// Which input.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// The time step is not strictly positive (s).
    InvalidStep {
        /// The value seen (s).
        dt: f64,
    },
    /// The inertia matrix M(q) is not positive definite (Cholesky failed).
    SingularInertia,
    /// The constraint is degenerate here: A M^-1 A^T (or A W A^T in the projection) is ~ 0.
    DegenerateConstraint {
        /// The value of the scalar that should be positive.
        value: f64,
    },
    /// The Newton projection onto h(q) = 0 did not reach the tolerance.
    ProjectionFailed {
        /// Remaining |h(q)| (m).
        residual: f64,
    },
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter {
                what,
                link: Some(i),
                value,
            } => write!(f, "invalid parameter `{what}` of link {}: {value}", i + 1),
            Self::InvalidParameter {
                what,
                link: None,
                value,
            } => write!(f, "invalid parameter `{what}`: {value}"),
            Self::NonFinite { what, value } => write!(f, "non-finite {what}: {value}"),
            Self::InvalidStep { dt } => write!(f, "time step must be finite and > 0, got {dt} s"),
            Self::SingularInertia => write!(f, "inertia matrix M(q) is not positive definite"),
            Self::DegenerateConstraint { value } => {
                write!(f, "degenerate constraint: A M^-1 A^T = {value}")
            }
            Self::ProjectionFailed { residual } => {
                write!(f, "projection onto h(q) = 0 failed: |h| = {residual} m")
            }
        }
    }
}

impl std::error::Error for PlantError {}

/// Checks that every entry of `v` is finite.
pub(crate) fn check_finite<'a>(
    what: &'static str,
    v: impl IntoIterator<Item = &'a f64>,
) -> Result<(), PlantError> {
    match v.into_iter().find(|x| !x.is_finite()) {
        Some(&value) => Err(PlantError::NonFinite { what, value }),
        None => Ok(()),
    }
}
