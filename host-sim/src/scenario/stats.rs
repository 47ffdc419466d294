//! Running statistics of one signal, updated once per tick in O(1) memory: the summaries of a
//! run are computed from these while its rows stream to disk (a 1e7-tick run holds no table).
//!
//! - [`MaxAbs`]: largest |x| (NaN sticks: a NaN anywhere makes the result NaN);
//! - [`Drift`]: largest |x - x_ref| from a reference (the first sample unless given);
//! - [`Mean`]: mean of the samples with t >= t0 (tail means);
//! - [`MaxRise`]: largest rise between consecutive samples;
//! - [`DecayFitter`] / [`fit_decay`]: the exponential decay rate of an error signal by
//!   log-linear least squares.

/// Largest |x| seen (0 before any sample; NaN once a NaN was seen).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MaxAbs(f64);

impl MaxAbs {
    /// Adds one sample.
    pub fn push(&mut self, x: f64) {
        self.0 = if x.is_nan() || self.0.is_nan() {
            f64::NAN
        } else {
            self.0.max(x.abs())
        };
    }

    /// The largest |x| so far.
    pub fn get(&self) -> f64 {
        self.0
    }
}

/// Largest |x - x_ref|; x_ref is the first sample unless set by [`Drift::from`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Drift {
    reference: Option<f64>,
    max: MaxAbs,
}

impl Drift {
    /// Drift from a given reference.
    pub fn from(reference: f64) -> Self {
        Self {
            reference: Some(reference),
            max: MaxAbs::default(),
        }
    }

    /// Adds one sample.
    pub fn push(&mut self, x: f64) {
        let r = *self.reference.get_or_insert(x);
        self.max.push(x - r);
    }

    /// The largest |x - x_ref| so far.
    pub fn get(&self) -> f64 {
        self.max.get()
    }
}

/// Mean of the samples with t >= t0 (NaN when none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mean {
    t0: f64,
    sum: f64,
    n: f64,
}

impl Mean {
    /// Mean over t >= t0.
    pub fn after(t0: f64) -> Self {
        Self {
            t0,
            sum: 0.0,
            n: 0.0,
        }
    }

    /// Adds one sample taken at time t.
    pub fn push(&mut self, t: f64, x: f64) {
        if t >= self.t0 {
            self.sum += x;
            self.n += 1.0;
        }
    }

    /// The mean so far.
    pub fn get(&self) -> f64 {
        if self.n > 0.0 {
            self.sum / self.n
        } else {
            f64::NAN
        }
    }
}

/// Largest rise x_{k+1} - x_k of consecutive samples (0 when the signal never rises).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MaxRise {
    last: Option<f64>,
    max: f64,
}

impl MaxRise {
    /// Adds one sample.
    pub fn push(&mut self, x: f64) {
        if let Some(l) = self.last {
            self.max = self.max.max(x - l);
        }
        self.last = Some(x);
    }

    /// The largest rise so far.
    pub fn get(&self) -> f64 {
        self.max
    }
}

/// Result of a decay fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecayFit {
    /// Fitted rate r (1/s) in |e(t)| ~ C exp(-r t).
    pub rate: f64,
    /// Coefficient of determination of the log-linear fit (1 = exactly exponential).
    pub r2: f64,
    /// Number of samples used.
    pub samples: usize,
    /// Time window used (s).
    pub window: (f64, f64),
}

/// Where a [`DecayFitter`] stops: at the first sample with |e| <= floor (below it rounding and
/// noise dominate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Floor {
    /// A fixed floor.
    Fixed(f64),
    /// max(rel |e_0|, abs), e_0 the first sample pushed.
    Relative {
        /// Fraction of the first |e|.
        rel: f64,
        /// Lower bound of the floor.
        abs: f64,
    },
}

/// Online least-squares fit of ln |e| against t over the samples with t0 <= t <= t1, up to the
/// first sample at or below the [`Floor`] (or NaN).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecayFitter {
    t0: f64,
    t1: f64,
    floor: Floor,
    floor_value: Option<f64>,
    done: bool,
    // sums over (s = t - t_first, y = ln |e|)
    t_first: Option<f64>,
    t_last: f64,
    n: usize,
    s: f64,
    y: f64,
    ss: f64,
    sy: f64,
    yy: f64,
}

impl DecayFitter {
    /// A fitter over t0 <= t <= t1 that stops at `floor`.
    pub fn new(t0: f64, t1: f64, floor: Floor) -> Self {
        Self {
            t0,
            t1,
            floor,
            floor_value: None,
            done: false,
            t_first: None,
            t_last: t0,
            n: 0,
            s: 0.0,
            y: 0.0,
            ss: 0.0,
            sy: 0.0,
            yy: 0.0,
        }
    }

    /// Adds the sample e taken at t.
    pub fn push(&mut self, t: f64, e: f64) {
        let floor = *self.floor_value.get_or_insert(match self.floor {
            Floor::Fixed(f) => f,
            Floor::Relative { rel, abs } => (rel * e.abs()).max(abs),
        });
        if self.done || t < self.t0 {
            return;
        }
        if t > self.t1 || e.is_nan() || e.abs() <= floor {
            self.done = true;
            return;
        }
        let s = t - *self.t_first.get_or_insert(t);
        let y = e.abs().ln();
        self.t_last = t;
        self.n += 1;
        self.s += s;
        self.y += y;
        self.ss += s * s;
        self.sy += s * y;
        self.yy += y * y;
    }

    /// The fit so far; `None` with fewer than 3 usable samples.
    #[allow(clippy::cast_precision_loss)]
    pub fn fit(&self) -> Option<DecayFit> {
        let t_first = self.t_first?;
        if self.n < 3 {
            return None;
        }
        let n = self.n as f64;
        let sxx = self.ss - self.s * self.s / n;
        let sxy = self.sy - self.s * self.y / n;
        let syy = self.yy - self.y * self.y / n;
        if sxx.is_nan() || sxx <= 0.0 {
            return None;
        }
        let slope = sxy / sxx;
        let r2 = if syy > 0.0 {
            (sxy * sxy / (sxx * syy)).min(1.0)
        } else {
            1.0
        };
        Some(DecayFit {
            rate: -slope,
            r2,
            samples: self.n,
            window: (t_first, self.t_last),
        })
    }

    /// The fitted rate (1/s), NaN without a fit.
    pub fn rate(&self) -> f64 {
        self.fit().map_or(f64::NAN, |f| f.rate)
    }
}

/// Fits |e(t)| = C exp(-r t) by least squares on ln |e| over the samples with `t0 <= t <= t1`,
/// stopping at the first sample whose |e| is below `floor`. `None` with fewer than 3 usable
/// samples. (The batch form of [`DecayFitter`].)
pub fn fit_decay(t: &[f64], e: &[f64], t0: f64, t1: f64, floor: f64) -> Option<DecayFit> {
    let mut f = DecayFitter::new(t0, t1, Floor::Fixed(floor));
    for (&ti, &ei) in t.iter().zip(e) {
        f.push(ti, ei);
    }
    f.fit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_known_rate() {
        let t: Vec<f64> = (0..1000).map(|k| f64::from(k) * 1e-3).collect();
        let e: Vec<f64> = t.iter().map(|&ti| -3.0 * (-7.5 * ti).exp()).collect();
        let f = fit_decay(&t, &e, 0.0, 1.0, 1e-12).unwrap();
        assert!((f.rate - 7.5).abs() < 1e-9, "{f:?}");
        assert!(f.r2 > 0.999_999);
        // the floor cuts the window
        let f = fit_decay(&t, &e, 0.1, 1.0, 3.0 * (-7.5_f64 * 0.5).exp()).unwrap();
        assert!(f.window.1 <= 0.5 && f.window.0 >= 0.1);
        assert!(fit_decay(&t, &e, 2.0, 3.0, 0.0).is_none());
        // a relative floor of 1e-2 |e_0| stops at ln(100) / 7.5 = 0.614 s
        let mut r = DecayFitter::new(
            0.0,
            1.0,
            Floor::Relative {
                rel: 1e-2,
                abs: 0.0,
            },
        );
        for (&ti, &ei) in t.iter().zip(&e) {
            r.push(ti, ei);
        }
        let f = r.fit().unwrap();
        assert!((f.window.1 - 100_f64.ln() / 7.5).abs() < 2e-3, "{f:?}");
        assert!((f.rate - 7.5).abs() < 1e-9);
    }

    #[test]
    fn running_statistics_match_their_definitions() {
        let xs = [1.0, -4.0, 2.5, 3.0, 2.0];
        let mut m = MaxAbs::default();
        let mut d = Drift::default();
        let mut d2 = Drift::from(2.0);
        let mut mean = Mean::after(2.0);
        let mut rise = MaxRise::default();
        for (i, &x) in xs.iter().enumerate() {
            m.push(x);
            d.push(x);
            d2.push(x);
            mean.push(f64::from(u8::try_from(i).unwrap()), x);
            rise.push(x);
        }
        assert_eq!(m.get(), 4.0);
        assert_eq!(d.get(), 5.0);
        assert_eq!(d2.get(), 6.0);
        assert!((mean.get() - 2.5).abs() < 1e-15);
        assert_eq!(rise.get(), 6.5);
        m.push(f64::NAN);
        m.push(1.0);
        assert!(m.get().is_nan());
        assert!(Mean::after(0.0).get().is_nan());
    }
}
