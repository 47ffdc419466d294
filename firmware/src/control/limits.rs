//! Per-joint torque limits shared by every controller: validated once, then a cheap clamp.
use nalgebra::SVector;

use crate::error::ModelError;

/// Symmetric torque (or force, for a prismatic joint) limits |tau_i| <= tau_max_i, in N m or N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueLimit<const N: usize> {
    tau_max: SVector<f32, N>,
}

impl<const N: usize> TorqueLimit<N> {
    /// Validates every limit: finite and > 0 (`name` is reported with the offending value).
    pub fn new(name: &'static str, tau_max: SVector<f32, N>) -> Result<Self, ModelError> {
        tau_max
            .iter()
            .try_for_each(|&t| crate::error::positive(name, t).map(|_| ()))?;
        Ok(Self { tau_max })
    }

    /// The limits, per joint.
    #[inline]
    pub fn tau_max(&self) -> &SVector<f32, N> {
        &self.tau_max
    }

    /// Clamps `tau` into the limits; a non-finite entry becomes 0 (the safe value). Returns the
    /// clamped torque and, per joint, whether it was limited.
    #[inline]
    pub fn clamp(&self, tau: &SVector<f32, N>) -> (SVector<f32, N>, [bool; N]) {
        let mut saturated = [false; N];
        let mut out = *tau;
        for ((t, &max), sat) in out
            .iter_mut()
            .zip(self.tau_max.iter())
            .zip(saturated.iter_mut())
        {
            if !t.is_finite() {
                *t = 0.0;
                *sat = true;
            } else if t.abs() > max {
                *t = max.copysign(*t);
                *sat = true;
            }
        }
        (out, saturated)
    }
}
