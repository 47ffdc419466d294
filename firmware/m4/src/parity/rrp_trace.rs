//! The recorded RRP node trace of the parity check (`firmware/m4/data/rrp_self_motion.trace`,
//! `docs/parity.md`): its file format, and its replay through a fresh [`RrpRobot`], the RRP arm's
//! robot as the node runs it (the gravity hold Y_g rho_g (4), the self-motion (5) with its joint
//! loop, and the `RrpProgress` telemetry: U, |p - p0|, distance to q_m).
//!
//! Compiled, like `trace.rs`, in three places (the `firmware-m4` library, `build.rs`, `host-sim`'s
//! recorder `host_sim::trace::rrp`), so writer, readers and replay cannot drift; it may use only
//! `core`, `firmware` and `nalgebra`.
//!
//! Format: little-endian 32-bit words, every `f32` as its bit pattern. Bytes 0..8: [`MAGIC`];
//! then the header words `version, ticks n, rows r`, then r pairs `(id, value bits)`: every row of
//! [`RrpControl`] and [`RrpParams`] (their wire ids) as the recorded robot had them; then n
//! ticks of [`TICK_WORDS`] words:
//!
//! | tick word | content |
//! |---|---|
//! | 0..3, 3..6 | `q1, q2, q3`, `qd1, qd2, qd3` as the robot saw them (f32) |
//! | 6 | the motion set-point (`RrpMotionCode` wire code) |
//! | 7..10 | the torque `tau1..3` the robot returned in the recorded run (f32) |
use firmware::config::Described;
use firmware::model::rrp::RrpParams;
use firmware::node::robot::{Robot, RobotInput};
use firmware::node::rrp::{RrpControl, RrpRobot};
use firmware::protocol::RrpMotionCode;

use super::trace::{checked_body, get_words as words, put_words, Signature, TraceError};

/// First eight bytes of an RRP trace file.
pub const MAGIC: [u8; 8] = *b"RRPTRACE";
/// Format version written in header word 0.
pub const VERSION: u32 = 1;
/// 32-bit words of the header after the magic, before the rows.
pub const HEAD_WORDS: usize = 3;
/// Most rows a header may hold.
pub const MAX_ROWS: usize = 32;
/// 32-bit words per tick.
pub const TICK_WORDS: usize = 10;
/// Size of one tick, bytes.
pub const TICK_BYTES: usize = 4 * TICK_WORDS;

/// The recorded robot's rows: every row of [`RrpControl`] and [`RrpParams`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Header {
    /// Number of ticks that follow.
    pub ticks: u32,
    /// The controller settings.
    pub cfg: RrpControl,
    /// The model.
    pub params: RrpParams,
}

/// One tick: the robot's input as it saw it, and the torque it returned then.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// Joint positions (rad, rad, m).
    pub q: [f32; 3],
    /// Joint velocities.
    pub qd: [f32; 3],
    /// The motion set-point in force.
    pub motion: RrpMotionCode,
    /// The torque of the recorded run.
    pub tau: [f32; 3],
}

/// Names of the [`Signature`] values of an RRP step: the torques, then the telemetry's U,
/// |p - p0| and distance to q_m (0 when no telemetry). Its flags: bits 0..8 the fault code (0:
/// none), bit 8 telemetry given, bits 16..24 its motion code.
pub const NAMES: [&str; 6] = ["tau1", "tau2", "tau3", "U", "p_err", "dist_q_m"];

fn f(w: u32) -> f32 {
    f32::from_bits(w)
}

/// The header's rows in order: `RrpControl`'s, then `RrpParams`'s.
fn rows() -> impl Iterator<Item = u16> {
    RrpControl::FIELDS
        .iter()
        .chain(RrpParams::FIELDS)
        .map(|r| r.id)
}

impl Header {
    /// Number of rows of the header.
    pub fn rows() -> usize {
        rows().count()
    }

    /// Size of the header (magic included), bytes.
    pub fn bytes() -> usize {
        MAGIC.len() + 4 * (HEAD_WORDS + 2 * Self::rows())
    }

    /// The header as bytes (magic included), into `out` (at least [`Header::bytes`] long).
    pub fn encode_into(&self, out: &mut [u8]) {
        let (magic, rest) = out.split_at_mut(MAGIC.len());
        magic.copy_from_slice(&MAGIC);
        let n = u32::try_from(Self::rows()).unwrap_or(u32::MAX);
        let head = [VERSION, self.ticks, n];
        let values = rows().flat_map(|id| {
            let v = self.cfg.get(id).or_else(|| self.params.get(id));
            [u32::from(id), v.map_or(u32::MAX, f32::to_bits)]
        });
        let mut all = [0; HEAD_WORDS + 2 * MAX_ROWS];
        for (dst, w) in all.iter_mut().zip(head.into_iter().chain(values)) {
            *dst = w;
        }
        put_words(rest, &all);
    }

    /// Parses the header at the front of `bytes`: the header and the rest.
    fn parse(bytes: &[u8]) -> Result<(Self, &[u8]), TraceError> {
        let (magic, rest) = bytes
            .split_at_checked(MAGIC.len())
            .ok_or(TraceError::Magic)?;
        if magic != MAGIC {
            return Err(TraceError::Magic);
        }
        let short = TraceError::Length {
            expected: Self::bytes(),
            got: bytes.len(),
        };
        let (head, rest) = rest.split_at_checked(4 * HEAD_WORDS).ok_or(short)?;
        let [version, ticks, n] = words::<HEAD_WORDS>(head);
        if version != VERSION {
            return Err(TraceError::Version(version));
        }
        let rows = usize::try_from(n)
            .ok()
            .filter(|&r| r <= MAX_ROWS)
            .ok_or(TraceError::Code {
                field: "rows",
                value: n,
            })?;
        let (table, body) = rest.split_at_checked(8 * rows).ok_or(short)?;
        let (mut cfg, mut params) = (RrpControl::default(), RrpParams::default());
        for pair in table.chunks_exact(8) {
            let [id, bits] = words::<2>(pair);
            let id16 = u16::try_from(id).map_err(|_| TraceError::Code {
                field: "row id",
                value: id,
            })?;
            let refused = TraceError::Code {
                field: "row",
                value: id,
            };
            match cfg.set(id16, f(bits)) {
                Err(firmware::config::Error::UnknownId(_)) => {
                    params.set(id16, f(bits)).map_err(|_| refused)?
                }
                other => other.map_err(|_| refused)?,
            }
        }
        Ok((Self { ticks, cfg, params }, body))
    }

    /// A fresh robot as the recorded run built it, started (a run's first step).
    pub fn robot(&self) -> Result<RrpRobot, TraceError> {
        let mut robot = RrpRobot::new(self.params, self.cfg)?;
        robot.start();
        Ok(robot)
    }
}

impl Tick {
    /// The tick's words (see the module docs).
    pub fn words(&self) -> [u32; TICK_WORDS] {
        let [q1, q2, q3] = self.q.map(f32::to_bits);
        let [d1, d2, d3] = self.qd.map(f32::to_bits);
        let [t1, t2, t3] = self.tau.map(f32::to_bits);
        let m = u32::from(self.motion.code());
        [q1, q2, q3, d1, d2, d3, m, t1, t2, t3]
    }

    /// Inverse of [`Self::words`].
    pub fn from_words(w: &[u32; TICK_WORDS]) -> Result<Self, TraceError> {
        let [q1, q2, q3, d1, d2, d3, m, t1, t2, t3] = *w;
        let motion = u8::try_from(m)
            .ok()
            .and_then(RrpMotionCode::from_code)
            .ok_or(TraceError::Code {
                field: "motion",
                value: m,
            })?;
        Ok(Self {
            q: [f(q1), f(q2), f(q3)],
            qd: [f(d1), f(d2), f(d3)],
            motion,
            tau: [f(t1), f(t2), f(t3)],
        })
    }

    /// The tick as bytes.
    pub fn encode(&self) -> [u8; TICK_BYTES] {
        let mut out = [0; TICK_BYTES];
        put_words(&mut out, &self.words());
        out
    }

    /// The robot's input of this tick.
    pub fn input(&self) -> RobotInput<RrpMotionCode> {
        RobotInput {
            q: self.q,
            qd: self.qd,
            sample: 0,
            setpoint: self.motion,
            force: None,
        }
    }
}

/// A parsed RRP trace: its header and the ticks' bytes.
#[derive(Debug, Clone, Copy)]
pub struct Trace<'a>(Header, &'a [u8]);

impl<'a> Trace<'a> {
    /// Checks the magic, the version, the rows (each accepted by its description) and the length.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, TraceError> {
        let (header, rest) = Header::parse(bytes)?;
        Ok(Self(
            header,
            checked_body(bytes, rest, header.ticks, TICK_BYTES)?,
        ))
    }

    /// The ticks, in order.
    pub fn ticks(&self) -> impl Iterator<Item = Result<Tick, TraceError>> + 'a {
        let parse = |c: &[u8]| Tick::from_words(&words(c));
        self.1.chunks_exact(TICK_BYTES).map(parse)
    }

    /// Replays the trace through a fresh robot ([`Header::robot`]): each tick and the
    /// [`Signature`] of the robot's step on it.
    pub fn replay(
        &self,
    ) -> Result<impl Iterator<Item = Result<(Tick, Signature), TraceError>> + 'a, TraceError> {
        let mut robot = self.0.robot()?;
        Ok(self
            .ticks()
            .map(move |t| t.map(|t| (t, step(&mut robot, &t)))))
    }

    /// The header.
    pub fn header(&self) -> &Header {
        &self.0
    }
}

/// The [`Signature`] of one robot step on tick `t` and of the telemetry after it.
fn step(robot: &mut RrpRobot, t: &Tick) -> Signature {
    let out = robot.step(&t.input());
    let [t1, t2, t3] = out.tau;
    let fault = u32::from(out.fault.map_or(0, |c| c.code()));
    let (tel, flags) = match robot.telemetry() {
        Some(p) => (
            [p.0.u, p.0.p_err, p.0.dist_q_m],
            fault | 1 << 8 | u32::from(p.0.motion.code()) << 16,
        ),
        None => ([0.0; 3], fault),
    };
    let [u, p_err, dist] = tel;
    let values = [t1, t2, t3, u, p_err, dist].map(f32::to_bits);
    Signature { values, flags }
}
