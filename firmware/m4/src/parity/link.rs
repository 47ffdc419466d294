//! The payload link's identification trace of the parity check (`firmware/m4/data/link_ident.trace`,
//! `docs/parity.md`, "The payload link"): its file format, and its replay through a fresh
//! [`LinkRobot`] (seed Ex. 2: exciting trajectory, causal qdd, the f32 RLS every tick, the
//! standard errors and verdict).
//!
//! Compiled in the same three places as [`super::trace`] (the `firmware-m4` library,
//! `firmware/m4/build.rs` and `host-sim`'s recorder), so it may use only `core` and `firmware`.
//!
//! Format: little-endian 32-bit words, every `f32` as its bit pattern:
//!
//! | word | content |
//! |---|---|
//! | bytes 0..8 | magic [`MAGIC`] |
//! | 0, 1 | format version ([`VERSION`]), number of ticks n |
//! | 2 .. 2 + [`CONFIG_WORDS`] | the rows of `LinkControl`, `LinkParams`, `Payload` (f32, in the order of [`LinkRobot`]'s `FIELDS`) |
//! | then per tick | `q`, `qd` (f32), the sample number, the `LinkCommand` code, the torque of the recorded run (f32) |
//!
//! A tick's output ([`Signature`]): the torque, the `LinkIdent` estimates and standard errors
//! (f32 bits) and one flags word (fault code, state, reason, applied).
use core::fmt;

use firmware::config::Described;
use firmware::model::link::{LinkParams, Payload};
use firmware::node::link::{LinkControl, LinkRobot};
use firmware::node::{Robot, RobotInput};
use firmware::protocol::{LinkCommandCode, MAX_JOINTS};

/// First eight bytes of a link trace.
pub const MAGIC: [u8; 8] = *b"LKTRACE\0";
/// Format version.
pub const VERSION: u32 = 1;
/// Configuration words: every row of the three descriptions.
pub const CONFIG_WORDS: usize =
    LinkControl::FIELDS.len() + LinkParams::FIELDS.len() + Payload::FIELDS.len();
/// Header size (magic, version, n, configuration), bytes.
pub const HEADER_BYTES: usize = MAGIC.len() + 4 * (2 + CONFIG_WORDS);
/// 32-bit words per tick.
pub const TICK_WORDS: usize = 5;
/// Size of one tick, bytes.
pub const TICK_BYTES: usize = 4 * TICK_WORDS;

/// Why a link trace was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinkTraceError {
    /// Not [`MAGIC`].
    Magic,
    /// Another format version.
    Version(u32),
    /// The length is not the header plus n ticks.
    Length,
    /// A configuration row the firmware refuses (its index).
    Config(usize),
    /// A command code that is no `LinkCommandCode` (tick).
    Command(usize),
}

impl fmt::Display for LinkTraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Magic => write!(f, "not a link trace (magic)"),
            Self::Version(v) => write!(f, "link trace format {v}, this code reads {VERSION}"),
            Self::Length => write!(f, "link trace length is not header + n ticks"),
            Self::Config(i) => write!(f, "configuration row {i} refused by the firmware"),
            Self::Command(k) => write!(f, "tick {k}: no LinkCommand code"),
        }
    }
}

/// One tick's input, and the torque of the recorded run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkTick {
    /// Joint position as the node read it (rad).
    pub q: f32,
    /// Joint velocity (rad/s).
    pub qd: f32,
    /// Sample number.
    pub sample: u32,
    /// The set-point in force.
    pub command: LinkCommandCode,
    /// The torque the node returned in the recorded run.
    pub tau: f32,
}

/// One tick's outputs, as bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signature {
    /// tau, theta_1, theta_2, se_1, se_2 (f32 bits).
    pub values: [u32; 5],
    /// Fault code (bits 0..8; 0xFF none), `LinkIdent` state (8..12), reason (12..16), applied
    /// (bit 16).
    pub flags: u32,
}

impl Signature {
    /// Names of [`Signature::values`].
    pub const NAMES: [&'static str; 5] = ["tau", "theta_1", "theta_2", "se_1", "se_2"];
}

fn word(bytes: &[u8], i: usize) -> u32 {
    let mut w = [0u8; 4];
    if let Some(b) = bytes.get(i * 4..i * 4 + 4) {
        w.copy_from_slice(b);
    }
    u32::from_le_bytes(w)
}

/// A parsed link trace (borrowing its bytes).
#[derive(Debug, Clone, Copy)]
pub struct LinkTrace<'a> {
    /// Ticks.
    pub ticks: usize,
    config: &'a [u8],
    body: &'a [u8],
}

/// The three configurations of a trace header.
pub type LinkSetup = (LinkControl, LinkParams, Payload);

impl<'a> LinkTrace<'a> {
    /// Checks magic, version and length.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, LinkTraceError> {
        let (magic, rest) = bytes
            .split_at_checked(MAGIC.len())
            .ok_or(LinkTraceError::Magic)?;
        if magic != MAGIC {
            return Err(LinkTraceError::Magic);
        }
        let version = word(rest, 0);
        if version != VERSION {
            return Err(LinkTraceError::Version(version));
        }
        let ticks = word(rest, 1) as usize;
        if bytes.len() != HEADER_BYTES + ticks * TICK_BYTES {
            return Err(LinkTraceError::Length);
        }
        let config = rest
            .get(8..8 + 4 * CONFIG_WORDS)
            .ok_or(LinkTraceError::Length)?;
        let body = bytes.get(HEADER_BYTES..).ok_or(LinkTraceError::Length)?;
        Ok(Self {
            ticks,
            config,
            body,
        })
    }

    /// The node's settings, link and prior payload of the recording.
    pub fn setup(&self) -> Result<LinkSetup, LinkTraceError> {
        let (mut c, mut p, mut pl) = (
            LinkControl::default(),
            LinkParams::default(),
            Payload::default(),
        );
        let fields = LinkControl::FIELDS
            .iter()
            .chain(LinkParams::FIELDS)
            .chain(Payload::FIELDS);
        for (i, f) in fields.enumerate() {
            let v = f32::from_bits(word(self.config, i));
            let ok = c
                .set(f.id, v)
                .or_else(|_| p.set(f.id, v))
                .or_else(|_| pl.set(f.id, v));
            ok.map_err(|_| LinkTraceError::Config(i))?;
        }
        Ok((c, p, pl))
    }

    /// Tick `k`.
    pub fn tick(&self, k: usize) -> Result<LinkTick, LinkTraceError> {
        let b = self
            .body
            .get(k * TICK_BYTES..(k + 1) * TICK_BYTES)
            .ok_or(LinkTraceError::Length)?;
        let code = u8::try_from(word(b, 3)).map_err(|_| LinkTraceError::Command(k))?;
        Ok(LinkTick {
            q: f32::from_bits(word(b, 0)),
            qd: f32::from_bits(word(b, 1)),
            sample: word(b, 2),
            command: LinkCommandCode::from_code(code).ok_or(LinkTraceError::Command(k))?,
            tau: f32::from_bits(word(b, 4)),
        })
    }

    /// Replays every tick through a fresh robot (open loop: each tick gets the recorded input),
    /// calling `out` with the tick, its input and its outputs.
    pub fn replay(
        &self,
        mut out: impl FnMut(usize, &LinkTick, Signature),
    ) -> Result<(), LinkTraceError> {
        let (c, p, pl) = self.setup()?;
        let mut robot = LinkRobot::new(p, pl, c).map_err(|_| LinkTraceError::Config(0))?;
        robot.start();
        for k in 0..self.ticks {
            let t = self.tick(k)?;
            out(k, &t, step(&mut robot, &t));
        }
        Ok(())
    }
}

/// One step of `robot` on tick `t`, and its outputs.
pub fn step(robot: &mut LinkRobot, t: &LinkTick) -> Signature {
    let mut q = [0.0f32; MAX_JOINTS];
    let mut qd = [0.0f32; MAX_JOINTS];
    q[0] = t.q;
    qd[0] = t.qd;
    let o = robot.step(&RobotInput {
        q,
        qd,
        sample: t.sample,
        setpoint: t.command,
        force: None,
    });
    let m = robot.ident_message();
    let fault = o.fault.map_or(0xFF, |f| u32::from(f.code()));
    Signature {
        values: [
            o.tau[0].to_bits(),
            m.theta_1.to_bits(),
            m.theta_2.to_bits(),
            m.se_1.to_bits(),
            m.se_2.to_bits(),
        ],
        flags: fault
            | u32::from(m.state.code()) << 8
            | u32::from(m.reason.code()) << 12
            | u32::from(m.applied) << 16,
    }
}

/// Appends the header of a trace of `ticks` ticks with `setup` to `out` (the recorder's).
pub fn write_header(out: &mut impl Extend<u8>, ticks: u32, setup: &LinkSetup) {
    out.extend(MAGIC);
    out.extend(VERSION.to_le_bytes());
    out.extend(ticks.to_le_bytes());
    let (c, p, pl) = setup;
    let values = LinkControl::FIELDS
        .iter()
        .map(|f| c.get(f.id))
        .chain(LinkParams::FIELDS.iter().map(|f| p.get(f.id)))
        .chain(Payload::FIELDS.iter().map(|f| pl.get(f.id)));
    for v in values {
        out.extend(v.unwrap_or(f32::NAN).to_bits().to_le_bytes());
    }
}

/// Appends one tick to `out`.
pub fn write_tick(out: &mut impl Extend<u8>, t: &LinkTick) {
    for w in [
        t.q.to_bits(),
        t.qd.to_bits(),
        t.sample,
        u32::from(t.command.code()),
        t.tau.to_bits(),
    ] {
        out.extend(w.to_le_bytes());
    }
}
