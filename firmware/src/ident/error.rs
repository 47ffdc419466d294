//! Typed errors of the identification layer.
use core::fmt;

/// Why an identification call was refused. A refused sample leaves the estimator untouched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IdentError {
    /// A regressor entry or the measured output is NaN or infinite.
    NonFiniteSample {
        /// Which input: `"phi"` or `"y"`.
        name: &'static str,
        /// Index inside the regressor (0 for `y`).
        index: usize,
        /// The value that was seen.
        value: f32,
    },
    /// The sample is finite but the update would overflow f32 (regressor or output too large).
    Overflow,
    /// A configuration value is out of range.
    InvalidConfig {
        /// Field name of [`crate::ident::RlsConfig`].
        name: &'static str,
        /// The value that was seen.
        value: f32,
        /// What was expected.
        expected: &'static str,
    },
    /// A model input or output of the sample was refused (the model's reason).
    Model(crate::error::ModelError),
}

impl fmt::Display for IdentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFiniteSample { name, index, value } => {
                write!(f, "non-finite sample {name}[{index}] = {value}: ignored")
            }
            Self::Overflow => write!(f, "sample too large for an f32 update: ignored"),
            Self::InvalidConfig {
                name,
                value,
                expected,
            } => write!(
                f,
                "invalid RLS setting {name} = {value}: expected {expected}"
            ),
            Self::Model(e) => write!(f, "sample refused by the model: {e}"),
        }
    }
}

impl core::error::Error for IdentError {}
