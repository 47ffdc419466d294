//! Offline acceleration estimate (seed Ex. 2 a): "with the acceleration qdd_k estimated offline").
//!
//! Measured positions are low-passed by a zero-phase filter: a 2nd-order Butterworth biquad
//! (bilinear transform with the cut-off pre-warped) run forward, then backward over the reversed
//! record ("filtfilt"), so the phase cancels and the magnitude is `|H|^2 = 1 / (1 + (f/fc)^4)`:
//! -6 dB at the cut-off `fc`, 4th-order roll-off. The ends are padded with an odd reflection of
//! `PAD_PERIODS * fs / fc` samples and the filter starts in its steady state, which keeps the
//! edge transients small. Velocity and acceleration then come from central differences
//! `qd_k = (q_{k+1} - q_{k-1}) / (2h)`, `qdd_k = (q_{k+1} - 2 q_k + q_{k-1}) / h^2`
//! (end samples copy their neighbour; callers trim the edges of a record anyway).
//!
//! Default cut-off [`DEFAULT_FC`] = 5 Hz: ten times the highest harmonic of the default exciting
//! trajectory (0.5 Hz), far below the 1 kHz sampling rate, where encoder quantisation and
//! differencing noise live.
use anyhow::{ensure, Result};

/// Default low-pass cut-off of the zero-phase filter, Hz (module doc).
pub const DEFAULT_FC: f64 = 5.0;
/// Length of the odd-reflection padding, in periods of the cut-off (`fs / fc` samples each).
const PAD_PERIODS: f64 = 3.0;

/// Coefficients of a 2nd-order Butterworth low-pass (`b0..b2`, `a1, a2`; `a0 = 1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

impl Biquad {
    /// 2nd-order Butterworth low-pass at cut-off `fc` for sampling rate `fs` (0 < fc < fs/2).
    pub fn butterworth(fs: f64, fc: f64) -> Result<Self> {
        ensure!(
            fs.is_finite() && fc.is_finite() && fc > 0.0 && fc < 0.5 * fs,
            "cut-off {fc} Hz must lie in (0, fs/2) for fs = {fs} Hz"
        );
        let k = (std::f64::consts::PI * fc / fs).tan();
        let r2 = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + r2 * k + k * k);
        let b0 = k * k * norm;
        Ok(Self {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - r2 * k + k * k) * norm],
        })
    }

    /// Runs the filter over `x` (direct form I), starting in the steady state of a constant
    /// input equal to `x[0]` (the DC gain is 1).
    pub fn run(&self, x: &[f64]) -> Vec<f64> {
        let x0 = x.first().copied().unwrap_or(0.0);
        let (mut x1, mut x2, mut y1, mut y2) = (x0, x0, x0, x0);
        x.iter()
            .map(|&xn| {
                let y = self.b[0] * xn + self.b[1] * x1 + self.b[2] * x2
                    - self.a[0] * y1
                    - self.a[1] * y2;
                (x2, x1, y2, y1) = (x1, xn, y1, y);
                y
            })
            .collect()
    }
}

/// Zero-phase low-pass of `x` sampled at `fs`, cut-off `fc` (module doc).
pub fn filtfilt(x: &[f64], fs: f64, fc: f64) -> Result<Vec<f64>> {
    let bq = Biquad::butterworth(fs, fc)?;
    let n = x.len();
    ensure!(n >= 3, "need at least 3 samples to filter");
    ensure!(x.iter().all(|v| v.is_finite()), "non-finite sample");
    let pad = ((PAD_PERIODS * fs / fc).ceil() as usize).min(n - 1);
    let (first, last) = (x[0], x[n - 1]);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    ext.extend((1..=pad).rev().map(|i| 2.0 * first - x[i]));
    ext.extend_from_slice(x);
    ext.extend((1..=pad).map(|i| 2.0 * last - x[n - 1 - i]));
    let mut y = bq.run(&ext);
    y.reverse();
    let mut y = bq.run(&y);
    y.reverse();
    Ok(y[pad..pad + n].to_vec())
}

/// Positions with their central-difference velocity and acceleration.
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    /// Positions used (filtered or raw), rad.
    pub q: Vec<f64>,
    /// Velocity, rad/s.
    pub qd: Vec<f64>,
    /// Acceleration, rad/s^2.
    pub qdd: Vec<f64>,
}

/// Central differences of `q` with step `h` (module doc; ends copy their neighbour).
pub fn central_differences(q: &[f64], h: f64) -> Result<Kinematics> {
    let n = q.len();
    ensure!(n >= 3, "need at least 3 samples to differentiate");
    ensure!(h > 0.0 && h.is_finite(), "sampling step must be > 0");
    let mut qd = vec![0.0; n];
    let mut qdd = vec![0.0; n];
    for k in 1..n - 1 {
        qd[k] = (q[k + 1] - q[k - 1]) / (2.0 * h);
        qdd[k] = (q[k + 1] - 2.0 * q[k] + q[k - 1]) / (h * h);
    }
    qd[0] = qd[1];
    qdd[0] = qdd[1];
    qd[n - 1] = qd[n - 2];
    qdd[n - 1] = qdd[n - 2];
    Ok(Kinematics {
        q: q.to_vec(),
        qd,
        qdd,
    })
}

/// The offline estimate: zero-phase low-pass at `fc` (or none, for raw double differencing),
/// then central differences, for samples taken every `h` seconds.
pub fn estimate(q: &[f64], h: f64, fc: Option<f64>) -> Result<Kinematics> {
    match fc {
        Some(fc) => central_differences(&filtfilt(q, 1.0 / h, fc)?, h),
        None => central_differences(q, h),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steady-state gain of the zero-phase filter at frequency f, measured on a long sine.
    fn gain(f: f64, fs: f64, fc: f64) -> f64 {
        let x: Vec<f64> = (0..20_000)
            .map(|k| (2.0 * std::f64::consts::PI * f * k as f64 / fs).sin())
            .collect();
        let y = filtfilt(&x, fs, fc).unwrap();
        let mid = 5_000..15_000;
        let num: f64 = mid.clone().map(|k| y[k] * x[k]).sum();
        let den: f64 = mid.map(|k| x[k] * x[k]).sum();
        num / den
    }

    #[test]
    fn zero_phase_magnitude_is_butterworth_squared() {
        let (fs, fc) = (1000.0, 5.0);
        for f in [0.5, 2.0, 5.0, 10.0, 20.0] {
            // Pre-warped analog reference: |H|^2 = 1 / (1 + (w_a / w_c)^4).
            let wa = (std::f64::consts::PI * f / fs).tan();
            let wc = (std::f64::consts::PI * fc / fs).tan();
            let reference = 1.0 / (1.0 + (wa / wc).powi(4));
            let g = gain(f, fs, fc);
            assert!((g - reference).abs() < 2e-3, "f = {f}: {g} vs {reference}");
        }
    }

    #[test]
    fn differences_of_a_parabola_are_exact() {
        let h = 0.01;
        let q: Vec<f64> = (0..50).map(|k| 3.0 * (k as f64 * h).powi(2)).collect();
        let k = central_differences(&q, h).unwrap();
        assert!(k.qdd[1..49].iter().all(|&a| (a - 6.0).abs() < 1e-8));
        assert!((k.qd[10] - 6.0 * 10.0 * h).abs() < 1e-10);
    }
}
