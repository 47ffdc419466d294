//! The recorded controller trace of the parity check (`firmware/m4/data/*.trace`, see
//! `docs/parity.md`): its file format, and its replay through a fresh [`HybridController`].
//!
//! This one file is compiled in three places, so that writer, readers and replay cannot drift:
//! the `firmware-m4` library (the M4 image and the host unit tests), `firmware/m4/build.rs` (which
//! replays the trace on the build machine, x86_64, for the host's expected outputs) and
//! `host-sim`'s recorder (`host_sim::trace`, which writes it). It may use only `core`, `firmware`
//! and `nalgebra`.
//!
//! Format: little-endian 32-bit words, every `f32` as its IEEE-754 bit pattern (nothing passes
//! through decimal text), [`HEADER_BYTES`] of header then [`TICK_BYTES`] per tick:
//!
//! | header word | content |
//! |---|---|
//! | bytes 0..8 | magic [`MAGIC`] |
//! | 0 | format version ([`VERSION`]) |
//! | 1 | number of ticks n |
//! | 2..7 | arm `I1, I2, m2, d, L` (f32) |
//! | 7..12 | `t_c, k_u, k_lambda, tau_max_1, tau_max_2` (f32) |
//! | 12, 13, 14 | law (0 feedforward, 1 feedback), lambda source (0 model, 1 sensor), `max_force_age` |
//! | 15, 16 | lambda(0^-) given (0/1), its value (f32) |
//!
//! | tick word | content |
//! |---|---|
//! | 0..4 | `q1, q2, qd1, qd2` (f32) |
//! | 4 | joint sequence number |
//! | 5, 6 | `u_d, lambda_d` (f32) |
//! | 7, 8, 9 | force sample given (0/1), its lambda (f32), its sequence number |
//! | 10, 11 | the torque `tau1, tau2` the controller returned in the recorded run (f32) |
use core::fmt;
use core::slice::ChunksExact;

use firmware::config::Choice;
use firmware::control::hybrid::{
    ForceSample, HybridConfig, HybridController, HybridInput, HybridOutput, LambdaSource, Law,
};
use firmware::error::ModelError;
use firmware::model::rp::{RpArm, RpParams};
use nalgebra::Vector2;

/// First eight bytes of a trace file.
pub const MAGIC: [u8; 8] = *b"RPTRACE\0";
/// Format version written in header word 0.
pub const VERSION: u32 = 1;
/// 32-bit words of the header after the magic.
pub const HEADER_WORDS: usize = 17;
/// 32-bit words per tick.
pub const TICK_WORDS: usize = 12;
/// Size of the header (magic included), bytes.
pub const HEADER_BYTES: usize = MAGIC.len() + 4 * HEADER_WORDS;
/// Size of one tick, bytes.
pub const TICK_BYTES: usize = 4 * TICK_WORDS;

/// Why a trace was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TraceError {
    /// The file does not start with [`MAGIC`].
    Magic,
    /// A format version this code does not read.
    Version(u32),
    /// The length does not match the header's tick count.
    Length {
        /// Bytes the header announces.
        expected: usize,
        /// Bytes present.
        got: usize,
    },
    /// An enumeration or flag word holds an undefined value.
    Code {
        /// Which word.
        field: &'static str,
        /// Value seen.
        value: u32,
    },
    /// The recorded configuration is refused by the firmware.
    Controller(ModelError),
}

impl fmt::Display for TraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Magic => write!(f, "not a controller trace (bad magic)"),
            Self::Version(v) => write!(f, "trace format version {v}, expected {VERSION}"),
            Self::Length { expected, got } => {
                write!(
                    f,
                    "trace length {got} bytes, its header announces {expected}"
                )
            }
            Self::Code { field, value } => write!(f, "trace word {field} = {value} is undefined"),
            Self::Controller(e) => write!(f, "the trace's controller configuration: {e}"),
        }
    }
}

impl core::error::Error for TraceError {}

impl From<ModelError> for TraceError {
    fn from(e: ModelError) -> Self {
        Self::Controller(e)
    }
}

/// What the controller was built with: the model, the configuration and lambda(0^-).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Header {
    /// Number of ticks that follow.
    pub ticks: u32,
    /// The controller's model of the arm.
    pub arm: RpParams,
    /// The controller's configuration.
    pub cfg: HybridConfig,
    /// lambda(0^-) given with `HybridController::set_initial_lambda`, if any (N).
    pub lambda_init: Option<f32>,
}

/// One tick: the controller's input exactly as it saw it, and the torque it returned then.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// The input of `HybridController::step`.
    pub input: HybridInput,
    /// The torque of the recorded run (N m, N).
    pub tau: Vector2<f32>,
}

/// A choice's wire code (defined once, by its description: `firmware::described_enum!`).
fn code<T: Choice>(c: T) -> u32 {
    u32::from(c.code())
}

/// The choice of a code word, or the error naming `field`.
fn choice<T: Choice>(field: &'static str, value: u32) -> Result<T, TraceError> {
    u8::try_from(value)
        .ok()
        .and_then(T::from_code)
        .ok_or(TraceError::Code { field, value })
}

fn flag(field: &'static str, value: u32) -> Result<bool, TraceError> {
    match value {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(TraceError::Code { field, value }),
    }
}

impl Header {
    /// The header words after the magic (see the module docs).
    pub fn words(&self) -> [u32; HEADER_WORDS] {
        let (a, c) = (&self.arm, &self.cfg);
        [
            VERSION,
            self.ticks,
            a.i1.to_bits(),
            a.i2.to_bits(),
            a.m2.to_bits(),
            a.d.to_bits(),
            a.l.to_bits(),
            c.t_c.to_bits(),
            c.k_u.to_bits(),
            c.k_lambda.to_bits(),
            c.tau_max_1.to_bits(),
            c.tau_max_2.to_bits(),
            code(c.law),
            code(c.lambda_source),
            c.max_force_age,
            u32::from(self.lambda_init.is_some()),
            self.lambda_init.map_or(0, f32::to_bits),
        ]
    }

    /// Inverse of [`Self::words`].
    pub fn from_words(w: &[u32; HEADER_WORDS]) -> Result<Self, TraceError> {
        let [version, ticks, i1, i2, m2, d, l, t_c, k_u, k_lambda, tau1, tau2, law, source, age, has_init, init] =
            *w;
        if version != VERSION {
            return Err(TraceError::Version(version));
        }
        let f = f32::from_bits;
        let law: Law = choice("law", law)?;
        let lambda_source: LambdaSource = choice("lambda source", source)?;
        Ok(Self {
            ticks,
            arm: RpParams {
                i1: f(i1),
                i2: f(i2),
                m2: f(m2),
                d: f(d),
                l: f(l),
            },
            cfg: HybridConfig {
                t_c: f(t_c),
                k_u: f(k_u),
                k_lambda: f(k_lambda),
                tau_max_1: f(tau1),
                tau_max_2: f(tau2),
                law,
                lambda_source,
                max_force_age: age,
                // rows the trace does not record (residual bound, slew limits): the defaults
                ..HybridConfig::default()
            },
            lambda_init: flag("lambda(0^-) given", has_init)?.then(|| f(init)),
        })
    }

    /// The header as bytes (magic included).
    pub fn encode(&self) -> [u8; HEADER_BYTES] {
        let mut out = [0; HEADER_BYTES];
        let (magic, words) = out.split_at_mut(MAGIC.len());
        magic.copy_from_slice(&MAGIC);
        put_words(words, &self.words());
        out
    }

    /// A fresh controller as the recorded run built it: `HybridController::new(arm, cfg)`, then
    /// `set_initial_lambda` when lambda(0^-) is given.
    pub fn controller(&self) -> Result<HybridController, TraceError> {
        let mut ctrl = HybridController::new(RpArm::new(self.arm)?, self.cfg)?;
        if let Some(l) = self.lambda_init {
            ctrl.set_initial_lambda(l)?;
        }
        Ok(ctrl)
    }
}

impl Tick {
    /// The tick's words (see the module docs).
    pub fn words(&self) -> [u32; TICK_WORDS] {
        let i = &self.input;
        let force = i.force.unwrap_or(ForceSample {
            lambda: 0.0,
            seq: 0,
        });
        [
            i.q.x.to_bits(),
            i.q.y.to_bits(),
            i.qd.x.to_bits(),
            i.qd.y.to_bits(),
            i.joint_seq,
            i.u_d.to_bits(),
            i.lambda_d.to_bits(),
            u32::from(i.force.is_some()),
            force.lambda.to_bits(),
            force.seq,
            self.tau.x.to_bits(),
            self.tau.y.to_bits(),
        ]
    }

    /// Inverse of [`Self::words`].
    pub fn from_words(w: &[u32; TICK_WORDS]) -> Result<Self, TraceError> {
        let [q1, q2, qd1, qd2, joint_seq, u_d, lambda_d, has_force, force_lambda, force_seq, tau1, tau2] =
            *w;
        let f = f32::from_bits;
        let force = flag("force sample given", has_force)?.then(|| ForceSample {
            lambda: f(force_lambda),
            seq: force_seq,
        });
        Ok(Self {
            input: HybridInput {
                q: Vector2::new(f(q1), f(q2)),
                qd: Vector2::new(f(qd1), f(qd2)),
                joint_seq,
                u_d: f(u_d),
                lambda_d: f(lambda_d),
                force,
            },
            tau: Vector2::new(f(tau1), f(tau2)),
        })
    }

    /// The tick as bytes.
    pub fn encode(&self) -> [u8; TICK_BYTES] {
        let mut out = [0; TICK_BYTES];
        put_words(&mut out, &self.words());
        out
    }
}

/// Writes `words` little-endian into `out` (as far as both go).
pub fn put_words(out: &mut [u8], words: &[u32]) {
    for (dst, w) in out.chunks_exact_mut(4).zip(words) {
        dst.copy_from_slice(&w.to_le_bytes());
    }
}

/// Reads `N` little-endian words from the front of `bytes` (zeros past its end; callers check
/// the length first).
pub fn get_words<const N: usize>(bytes: &[u8]) -> [u32; N] {
    let mut w = [0; N];
    for (dst, src) in w.iter_mut().zip(bytes.chunks_exact(4)) {
        *dst = <[u8; 4]>::try_from(src).map_or(0, u32::from_le_bytes);
    }
    w
}

/// `body`, the tail of the trace file `bytes` after its header, when it holds exactly `ticks`
/// ticks of `tick_bytes`; else the length error (in bytes of the whole file).
pub fn checked_body<'a>(
    bytes: &[u8],
    body: &'a [u8],
    ticks: u32,
    tick_bytes: usize,
) -> Result<&'a [u8], TraceError> {
    let head = bytes.len().saturating_sub(body.len());
    let expected = usize::try_from(ticks)
        .ok()
        .and_then(|n| n.checked_mul(tick_bytes))
        .and_then(|n| n.checked_add(head))
        .unwrap_or(usize::MAX);
    if expected == bytes.len() {
        Ok(body)
    } else {
        Err(TraceError::Length {
            expected,
            got: bytes.len(),
        })
    }
}

/// A parsed trace: the header and the ticks' bytes (decoded one by one by [`Trace::ticks`]).
#[derive(Debug, Clone, Copy)]
pub struct Trace<'a> {
    header: Header,
    body: &'a [u8],
}

impl<'a> Trace<'a> {
    /// Checks the magic, the version, the header's codes and the length.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, TraceError> {
        let (magic, rest) = bytes
            .split_at_checked(MAGIC.len())
            .ok_or(TraceError::Magic)?;
        if magic != MAGIC {
            return Err(TraceError::Magic);
        }
        let (head, body) = rest
            .split_at_checked(4 * HEADER_WORDS)
            .ok_or(TraceError::Length {
                expected: HEADER_BYTES,
                got: bytes.len(),
            })?;
        let header = Header::from_words(&get_words(head))?;
        checked_body(bytes, body, header.ticks, TICK_BYTES)?;
        Ok(Self { header, body })
    }

    /// The header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The ticks, in order.
    pub fn ticks(&self) -> impl Iterator<Item = Result<Tick, TraceError>> + 'a {
        self.body
            .chunks_exact(TICK_BYTES)
            .map(|c| Tick::from_words(&get_words(c)))
    }

    /// Replays the trace through a fresh controller ([`Header::controller`]).
    pub fn replay(&self) -> Result<Replay<'a>, TraceError> {
        Ok(Replay {
            ctrl: self.header.controller()?,
            ticks: self.body.chunks_exact(TICK_BYTES),
        })
    }
}

/// Every output value of one step as bits: what the parity check compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signature {
    /// Bit patterns of the f32 outputs, named by [`Signature::NAMES`].
    pub values: [u32; 6],
    /// bit 0, 1: joint 1, 2 saturated; bit 2: anti-windup hold; bits 8..16: fault code (0: none).
    pub flags: u32,
}

impl Signature {
    /// Names of [`Signature::values`].
    pub const NAMES: [&'static str; 6] = ["tau1", "tau2", "lambda_fb", "z", "e_u", "e_lambda"];

    /// The signature of one output of `HybridController::step`.
    pub fn of(out: &HybridOutput) -> Self {
        let [s1, s2] = out.saturated;
        Self {
            values: [
                out.tau.x.to_bits(),
                out.tau.y.to_bits(),
                out.lambda_fb.to_bits(),
                out.z.to_bits(),
                out.e_u.to_bits(),
                out.e_lambda.to_bits(),
            ],
            flags: u32::from(s1)
                | u32::from(s2) << 1
                | u32::from(out.windup_hold) << 2
                | u32::from(out.fault.map_or(0, |f| f.code())) << 8,
        }
    }
}

/// The replay: one controller step per tick, yielding the tick and the step's [`Signature`].
#[derive(Debug, Clone)]
pub struct Replay<'a> {
    ctrl: HybridController,
    ticks: ChunksExact<'a, u8>,
}

impl Iterator for Replay<'_> {
    type Item = Result<(Tick, Signature), TraceError>;

    fn next(&mut self) -> Option<Self::Item> {
        let bytes = self.ticks.next()?;
        Some(Tick::from_words(&get_words(bytes)).map(|t| {
            let out = self.ctrl.step(&t.input);
            (t, Signature::of(&out))
        }))
    }
}
