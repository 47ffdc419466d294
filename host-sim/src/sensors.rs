//! Sensor models between the plant's true state and what the firmware reads: encoder
//! quantisation, Gaussian noise with bias, k samples of delay. Each model is a [`Stage`] on one
//! scalar channel; stages compose with [`Stage::then`] and per-joint arrays of them act on
//! vectors through [`Channels`]. Seeded RNG (reproducible runs), no allocation per sample.
//!
//! ```
//! use host_sim::sensors::{Delay, Noise, Quantizer, Stage};
//! // Force sensor: sigma 0.05 N, bias 0.2 N, one sample of delay.
//! let mut force = Noise::new(0.05, 0.2, 7).unwrap().then(Delay::<1>::new(0.0));
//! let first = force.apply(3.0); // the delay's initial value
//! assert_eq!(first, 0.0);
//! // Encoder with 4096 counts per revolution.
//! let mut enc = Quantizer::per_rev(4096.0).unwrap();
//! let step = 2.0 * std::f64::consts::PI / 4096.0;
//! assert!((enc.apply(0.3) - 0.3).abs() <= 0.5 * step);
//! ```
use core::fmt;

use nalgebra::SVector;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// Invalid sensor parameter: which one and the value seen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorError {
    /// Parameter name.
    pub what: &'static str,
    /// The value seen.
    pub value: f64,
}

impl fmt::Display for SensorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "invalid sensor parameter `{}`: {}",
            self.what, self.value
        )
    }
}

impl std::error::Error for SensorError {}

/// One processing stage of a scalar sensor channel. A finite input gives a finite output.
pub trait Stage {
    /// Processes one sample.
    fn apply(&mut self, x: f64) -> f64;

    /// `self` followed by `next`.
    fn then<B: Stage>(self, next: B) -> Then<Self, B>
    where
        Self: Sized,
    {
        Then(self, next)
    }
}

/// Two stages in series (see [`Stage::then`]).
#[derive(Debug, Clone)]
pub struct Then<A, B>(pub A, pub B);

impl<A: Stage, B: Stage> Stage for Then<A, B> {
    fn apply(&mut self, x: f64) -> f64 {
        let y = self.0.apply(x);
        self.1.apply(y)
    }
}

/// An ideal sensor: output = input.
#[derive(Debug, Clone, Copy, Default)]
pub struct Ideal;

impl Stage for Ideal {
    fn apply(&mut self, x: f64) -> f64 {
        x
    }
}

/// Encoder quantisation: the output is the nearest multiple of the resolution `step`
/// (error at most step / 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantizer {
    step: f64,
}

impl Quantizer {
    /// Quantisation to multiples of `step` (rad or m), `step > 0`.
    pub fn new(step: f64) -> Result<Self, SensorError> {
        if step.is_finite() && step > 0.0 {
            Ok(Self { step })
        } else {
            Err(SensorError {
                what: "quantisation step",
                value: step,
            })
        }
    }

    /// A rotary encoder with `counts` counts per revolution (resolution 2 pi / counts rad).
    pub fn per_rev(counts: f64) -> Result<Self, SensorError> {
        if counts.is_finite() && counts >= 1.0 {
            Self::new(core::f64::consts::TAU / counts)
        } else {
            Err(SensorError {
                what: "counts per revolution",
                value: counts,
            })
        }
    }

    /// A linear encoder with `counts` counts per metre (resolution 1 / counts m).
    pub fn per_metre(counts: f64) -> Result<Self, SensorError> {
        if counts.is_finite() && counts > 0.0 {
            Self::new(1.0 / counts)
        } else {
            Err(SensorError {
                what: "counts per metre",
                value: counts,
            })
        }
    }

    /// The resolution (rad or m).
    pub fn step(&self) -> f64 {
        self.step
    }
}

impl Stage for Quantizer {
    fn apply(&mut self, x: f64) -> f64 {
        (x / self.step).round() * self.step
    }
}

/// Additive Gaussian noise N(0, sigma^2) plus a constant bias, from a seeded RNG.
#[derive(Debug, Clone)]
pub struct Noise {
    normal: Normal<f64>,
    bias: f64,
    rng: StdRng,
}

impl Noise {
    /// Noise with standard deviation `sigma >= 0` and bias `bias`, RNG seeded with `seed`.
    pub fn new(sigma: f64, bias: f64, seed: u64) -> Result<Self, SensorError> {
        if !bias.is_finite() {
            return Err(SensorError {
                what: "bias",
                value: bias,
            });
        }
        let normal = Normal::new(0.0, sigma)
            .ok()
            .filter(|_| sigma.is_finite() && sigma >= 0.0)
            .ok_or(SensorError {
                what: "sigma",
                value: sigma,
            })?;
        Ok(Self {
            normal,
            bias,
            rng: StdRng::seed_from_u64(seed),
        })
    }
}

impl Stage for Noise {
    fn apply(&mut self, x: f64) -> f64 {
        x + self.bias + self.normal.sample(&mut self.rng)
    }
}

/// A pure delay of K samples (K = 0: none), ring buffer in place.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delay<const K: usize> {
    buf: [f64; K],
    head: usize,
}

impl<const K: usize> Delay<K> {
    /// A delay whose first K outputs are `initial`.
    pub fn new(initial: f64) -> Self {
        Self {
            buf: [initial; K],
            head: 0,
        }
    }
}

impl<const K: usize> Stage for Delay<K> {
    fn apply(&mut self, x: f64) -> f64 {
        match self.buf.get_mut(self.head) {
            Some(slot) => {
                let out = core::mem::replace(slot, x);
                self.head = (self.head + 1) % K;
                out
            }
            None => x,
        }
    }
}

/// One stage per channel of an N-vector (e.g. one encoder per joint).
#[derive(Debug, Clone)]
pub struct Channels<S, const N: usize>(pub [S; N]);

impl<S: Stage, const N: usize> Channels<S, N> {
    /// Processes one N-vector sample, channel by channel.
    pub fn apply(&mut self, x: &SVector<f64, N>) -> SVector<f64, N> {
        let mut y = *x;
        for (yi, s) in y.iter_mut().zip(self.0.iter_mut()) {
            *yi = s.apply(*yi);
        }
        y
    }
}

/// A seed for channel `channel` derived from a base seed, so that channels get independent but
/// reproducible noise streams.
pub fn channel_seed(base: u64, channel: u64) -> u64 {
    StdRng::seed_from_u64(base ^ channel.wrapping_mul(0x9E37_79B9_7F4A_7C15)).random()
}
