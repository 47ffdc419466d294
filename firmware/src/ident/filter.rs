//! The node's causal acceleration estimate for the payload regression (seed Ex. 2 a): "with the
//! acceleration qdd_k estimated"; here on the MCU, sample by sample, instead of offline.
//!
//! Per control period h the node has q_k, qd_k (the joint state) and the torque tau_(k-1) it
//! applied, held, over the last period. Then
//!
//! ```text
//! qdd_(k-1/2) = (qd_k - qd_(k-1)) / h          (the mean acceleration over the period)
//! s_(k-1/2)   = (sin q_k + sin q_(k-1)) / 2     (sin q at the period's midpoint, trapezoid)
//! tau_(k-1/2) = tau_(k-1)                       (zero-order hold: the torque of that period)
//! ```
//!
//! are one consistent sample of seed eq. (7) at the midpoint of the period, and the same
//! 2nd-order Butterworth low-pass H (cut-off f_c, bilinear transform, pre-warped) runs on all
//! three channels. The regression (8)/(10) is linear in (sin q, qdd, tau), so the filtered
//! channels satisfy it with the same parameters: the filter's lag and gain, identical on every
//! channel, bias nothing.
//!
//! Bias of the estimate (what is not exact):
//! - the period mean of qdd is paired with sin q at the midpoint: an error of
//!   O(h^2 d^2/dt^2 (g sin q)) / 8 on the gravity column, ~1e-7 relative at h = 1 ms and the
//!   trajectory's 0.2..0.6 Hz; the trapezoid mean of the two sines (the law's own sin q_k,
//!   no third sine per step) differs from sin at the midpoint by (h qd)^2 / 8 |sin q|, ~5e-7
//!   relative at |qd| = 2 rad/s;
//! - the filter starts at rest on the first sample (DC steady state): its transient (a few
//!   1 / (2 pi f_c) s, 0.1 s at 5 Hz) enters the first rows; [`SETTLE_PERIODS`] rows are
//!   skipped;
//! - torque noise passes the filter: the filtered residuals are correlated over about
//!   `fs / (2 B)` samples (B the filter's noise bandwidth, [`NOISE_BANDWIDTH_RATIO`] f_c), which
//!   the standard errors account for ([`Biquad::correlation_samples`]).
use crate::error::{finite_state, ModelError};

/// Rows skipped after a restart while the filter settles: 5 time constants of the slowest pole
/// at the default cut-off (5 Hz: 1 / (2 pi 5) s = 32 ms each), 160 ms at 1 kHz.
pub const SETTLE_PERIODS: u32 = 160;

/// Noise-equivalent bandwidth of a 2nd-order Butterworth low-pass over its cut-off,
/// (pi / 4) / sin(pi / 4) = pi / (2 sqrt 2).
pub const NOISE_BANDWIDTH_RATIO: f32 = 1.110_720_7;

/// A 2nd-order Butterworth low-pass biquad in f32 (direct form II transposed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    /// b0 = b2, b1 = 2 b0 (the bilinear low-pass's numerator (1 + z^-1)^2 scaled).
    b0: f32,
    a1: f32,
    a2: f32,
}

/// The state of one channel of a [`Biquad`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BiquadState {
    z1: f32,
    z2: f32,
}

impl Biquad {
    /// The low-pass at cut-off `fc` (Hz) for the sampling period `h` (s): 0 < fc < 1 / (2 h).
    pub fn butterworth(fc: f32, h: f32) -> Result<Self, ModelError> {
        if !(h.is_finite() && h > 0.0 && fc.is_finite() && fc > 0.0 && fc * h < 0.5) {
            return Err(ModelError::InvalidParameter {
                name: "f_c",
                value: fc,
                expected: "0 < f_c < 1 / (2 T_c)",
            });
        }
        // tan of the prewarped cut-off (in (0, pi/2): fc h < 1/2), by the models' sin/cos kernel
        let (s, c) = crate::math::sin_cos(core::f32::consts::PI * fc * h);
        let k = s / c;
        let r2 = core::f32::consts::SQRT_2;
        let norm = 1.0 / (1.0 + r2 * k + k * k);
        let b0 = k * k * norm;
        Ok(Self {
            b0,
            a1: 2.0 * (k * k - 1.0) * norm,
            a2: (1.0 - r2 * k + k * k) * norm,
        })
    }

    /// The state of a channel at rest on the constant input `x` (unit DC gain: output `x`).
    pub fn at_rest(&self, x: f32) -> BiquadState {
        // y = x at steady state: z1 = y - b0 x, z2 = b2 x - a2 y (b2 = b0)
        BiquadState {
            z1: x - self.b0 * x,
            z2: self.b0 * x - self.a2 * x,
        }
    }

    /// One output sample of the channel `st` for the input `x`. The low-pass has b1 = 2 b0
    /// and b2 = b0 exactly, so `b0 x` is formed once (b1 x = 2 (b0 x) and b2 x = b0 x bit for
    /// bit).
    #[inline]
    pub fn step(&self, st: &mut BiquadState, x: f32) -> f32 {
        let bx = self.b0 * x;
        let y = bx + st.z1;
        st.z1 = 2.0 * bx - self.a1 * y + st.z2;
        st.z2 = bx - self.a2 * y;
        y
    }

    /// Samples over which white noise through this filter stays correlated, for the standard
    /// errors of a regression on filtered data: `fs / (2 B)`, B = [`NOISE_BANDWIDTH_RATIO`] f_c.
    pub fn correlation_samples(fc: f32, h: f32) -> f32 {
        1.0 / (2.0 * NOISE_BANDWIDTH_RATIO * fc * h)
    }
}

/// One filtered sample of seed eq. (7): (sin q, qdd, tau) at a period's midpoint (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilteredSample {
    /// Filtered sin q.
    pub sin_q: f32,
    /// Filtered qdd (rad/s^2).
    pub qdd: f32,
    /// Filtered tau (N m).
    pub tau: f32,
}

/// The causal estimator: previous sample, the filter and its three channels (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CausalSampler {
    filter: Biquad,
    h: f32,
    /// 1 / h.
    inv_h: f32,
    /// The previous call's (sin q, qd, tau).
    prev: Option<(f32, f32, f32)>,
    sin_q: BiquadState,
    qdd: BiquadState,
    tau: BiquadState,
    rows: u32,
}

impl CausalSampler {
    /// A sampler with the low-pass at `fc` (Hz) for the control period `h` (s).
    pub fn new(fc: f32, h: f32) -> Result<Self, ModelError> {
        Ok(Self {
            filter: Biquad::butterworth(fc, h)?,
            h,
            inv_h: 1.0 / h,
            prev: None,
            sin_q: BiquadState::default(),
            qdd: BiquadState::default(),
            tau: BiquadState::default(),
            rows: 0,
        })
    }

    /// Forgets the history: the next call starts the filters again.
    pub fn restart(&mut self) {
        self.prev = None;
        self.rows = 0;
    }

    /// Takes `(sin q_k, qd_k)` and the torque `tau_k` applied from now on, `periods` control
    /// periods after the previous call (1 normally); returns the filtered sample of the
    /// previous period once the filter has settled ([`SETTLE_PERIODS`]), else `None`.
    pub fn push(
        &mut self,
        sin_q: f32,
        qd: f32,
        tau: f32,
        periods: u32,
    ) -> Result<Option<FilteredSample>, ModelError> {
        if !crate::model::all_finite(&[sin_q, qd, tau]) {
            finite_state("sin q", sin_q)?;
            finite_state("qd", qd)?;
            finite_state("tau", tau)?;
        }
        let prev = self.prev.replace((sin_q, qd, tau));
        let Some((s0, qd0, tau0)) = prev else {
            return Ok(None);
        };
        // a lost sample: the difference spans several periods (the torque of the last one held)
        #[allow(clippy::cast_precision_loss)]
        let qdd = if periods <= 1 {
            (qd - qd0) * self.inv_h
        } else {
            (qd - qd0) / (self.h * periods as f32)
        };
        let s = 0.5 * (sin_q + s0);
        if self.rows == 0 {
            self.sin_q = self.filter.at_rest(s);
            self.qdd = self.filter.at_rest(qdd);
            self.tau = self.filter.at_rest(tau0);
        }
        let out = FilteredSample {
            sin_q: self.filter.step(&mut self.sin_q, s),
            qdd: self.filter.step(&mut self.qdd, qdd),
            tau: self.filter.step(&mut self.tau, tau0),
        };
        self.rows = self.rows.saturating_add(1);
        if !crate::model::all_finite(&[out.sin_q, out.qdd, out.tau]) {
            self.restart();
            return Err(ModelError::NonFiniteState {
                name: "filtered sample",
                value: f32::NAN,
            });
        }
        Ok((self.rows > SETTLE_PERIODS).then_some(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_dc_gain_and_minus_3db_at_the_cut_off() {
        let (fc, h) = (5.0f32, 1e-3f32);
        let f = Biquad::butterworth(fc, h).unwrap();
        let mut st = f.at_rest(2.0);
        assert!((f.step(&mut st, 2.0) - 2.0).abs() < 1e-5);
        // amplitude of a sine at fc after the transient, by its peak: 1/sqrt(2)
        let mut st = BiquadState::default();
        let mut peak = 0.0f32;
        for k in 0..4000 {
            let x = libm::sinf(2.0 * core::f32::consts::PI * fc * h * k as f32);
            let y = f.step(&mut st, x);
            if k > 2000 {
                peak = peak.max(y.abs());
            }
        }
        assert!(
            (peak - core::f32::consts::FRAC_1_SQRT_2).abs() < 5e-3,
            "{peak}"
        );
        assert!(Biquad::butterworth(600.0, 1e-3).is_err());
    }

    #[test]
    fn the_acceleration_of_a_parabola_is_exact() {
        // q = a t^2 / 2: qd = a t, qdd = a everywhere; the filtered qdd at rest is a
        let mut s = CausalSampler::new(5.0, 1e-3).unwrap();
        let a = 3.0f32;
        let mut last = None;
        for k in 0..400u32 {
            let t = k as f32 * 1e-3;
            let q = 0.5 * a * t * t;
            last = s.push(libm::sinf(q), a * t, 1.0, 1).unwrap().or(last);
        }
        let out = last.unwrap();
        assert!((out.qdd - a).abs() < 1e-2 * a, "{out:?}");
        // the DC gain is 1 up to the f32 rounding of the coefficients (~1e-4: the same on every
        // channel, so no bias of the regression)
        assert!((out.tau - 1.0).abs() < 1e-3, "{out:?}");
    }
}
