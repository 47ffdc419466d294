//! Bit-for-bit parity of the RRP arm's node robot between the host build and the Cortex-M4F
//! (`docs/parity.md`, section RRP).
//!
//! A recorded trace of the robot's inputs (`data/rrp_self_motion.trace`: 1000 ticks of the
//! RRP node robot on the f64 plant of host-sim, written by `record-trace --robot rrp`; format
//! in [`super::rrp_trace`]) is embedded in the image ([`RRP_TRACE`]); `build.rs` replays it on
//! the build machine ([`RRP_HOST`]); [`rrp_parity`] replays it here through a fresh
//! [`RrpRobot`](firmware::node::rrp::RrpRobot) and compares, per tick, the bits of the three
//! torques, the telemetry's U, |p - p0| and distance to q_m, and a flags word (fault code,
//! telemetry motion).
use core::fmt::{self, Write};

use super::rrp_trace::{Signature, Trace};
use super::trace::TraceError;
use super::Difference;
use crate::check::{Ctx, Outcome};

/// The generated RRP trace and host outputs (`$OUT_DIR/rrp_parity.rs`, see `build.rs`).
mod generated {
    use super::Signature;
    include!(concat!(env!("OUT_DIR"), "/rrp_parity.rs"));
}
pub use generated::{RRP_HOST, RRP_TRACE};

/// What one comparison found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Report {
    /// Ticks replayed on this build.
    pub ticks: usize,
    /// Ticks of the host's replay.
    pub host_ticks: usize,
    /// Values compared (six f32 outputs and one flags word per tick).
    pub values: usize,
    /// Values whose bits differ from the host's.
    pub differences: usize,
    /// The first difference.
    pub first: Option<Difference>,
    /// Ticks whose torque differs from the recorded run's (a stale trace, not a parity failure).
    pub recorded_tau_differences: usize,
}

impl Report {
    /// True when every value of every tick has the host's bits.
    pub fn parity(&self) -> bool {
        self.differences == 0 && self.ticks == self.host_ticks
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} RRP ticks replayed ({} on the host), {} values compared bit for bit with the \
             host build: {} differ",
            self.ticks, self.host_ticks, self.values, self.differences
        )?;
        if let Some(d) = &self.first {
            write!(f, "; first: {d}")?;
        }
        write!(
            f,
            "; recorded run: torques bit-equal on {} of {} ticks",
            self.ticks - self.recorded_tau_differences,
            self.ticks
        )
    }
}

/// Replays `trace` on this build and compares every output with `host`; `each(tick, equal)` is
/// called for every value compared.
pub fn compare(
    trace: &[u8],
    host: &[Signature],
    mut each: impl FnMut(usize, bool),
) -> Result<Report, TraceError> {
    let trace = Trace::parse(trace)?;
    let mut r = Report {
        host_ticks: host.len(),
        ..Report::default()
    };
    for (k, step) in trace.replay()?.enumerate() {
        let (tick, here) = step?;
        r.ticks += 1;
        if tick.tau.map(f32::to_bits) != [here.values[0], here.values[1], here.values[2]] {
            r.recorded_tau_differences += 1;
        }
        let Some(want) = host.get(k) else { continue };
        let fields = Signature::NAMES
            .iter()
            .zip(want.values.iter().zip(&here.values))
            .map(|(&n, (&h, &g))| (n, h, g))
            .chain([("flags", want.flags, here.flags)]);
        for (field, h, g) in fields {
            r.values += 1;
            each(k, h == g);
            if h != g {
                r.differences += 1;
                r.first.get_or_insert(Difference {
                    tick: k,
                    field,
                    host: h,
                    here: g,
                });
            }
        }
    }
    Ok(r)
}

/// The RRP node robot on this build gives the host build's output bits on every tick of the
/// recorded trace (module docs); the first difference fails the check.
pub fn rrp_parity(ctx: &mut Ctx<'_>) -> Outcome {
    let host = ctx.ok(0, "the host's replay of the RRP trace (build.rs)", RRP_HOST)?;
    let mut failed = None;
    let report = compare(RRP_TRACE, host, |tick, equal| {
        if failed.is_none() {
            failed = ctx
                .ensure(tick, "RRP output bit-equal to the host build", equal)
                .err();
        }
    });
    let report = ctx.ok(0, "replay of the RRP trace", report)?;
    let _ = writeln!(super::sink(), "     parity: {report}");
    let lengths = if report.ticks == report.host_ticks {
        Ok(())
    } else {
        Err("its number of ticks differs from the trace's")
    };
    ctx.ok(0, "the host's replay", lengths)?;
    failed.map_or(Ok(()), Err)
}

#[cfg(test)]
mod tests {
    use std::vec::Vec;

    use super::super::rrp_trace::{Header, TICK_BYTES};
    use super::*;

    const RERECORD: &str = "re-record with `cargo run -p host-sim --bin record-trace -- \
                            --robot rrp firmware/m4/data/rrp_self_motion.trace`";

    /// A stale trace: the RRP laws' arithmetic changed since the recording.
    #[test]
    fn committed_rrp_trace_replays_to_its_recorded_torques() {
        let r = compare(RRP_TRACE, RRP_HOST.expect("host replay"), |_, _| {}).expect("replay");
        assert_eq!(r.ticks, 1000, "the trace holds 1000 ticks");
        assert!(r.parity(), "{r}");
        assert_eq!(
            r.recorded_tau_differences, 0,
            "the RRP robot no longer reproduces the recorded run's torques bit for bit: {r}; \
             if the change is intended, {RERECORD}"
        );
    }

    /// The trace exercises every phase: self-motion, stop, hold (motion codes of the ticks).
    #[test]
    fn the_trace_covers_self_motion_stop_and_hold() {
        let t = Trace::parse(RRP_TRACE).expect("parse");
        let mut seen = [false; 3];
        for tick in t.ticks() {
            let m = tick.expect("tick").motion;
            if let Some(s) = seen.get_mut(usize::from(m.code())) {
                *s = true;
            }
        }
        assert_eq!(seen, [true; 3]);
    }

    /// One ulp on q3 of tick 300 changes outputs from tick 300 on and none before.
    #[test]
    fn one_flipped_input_bit_is_seen() {
        let mut bytes = RRP_TRACE.to_vec();
        let q3 = Header::bytes() + 300 * TICK_BYTES + 8;
        bytes[q3] ^= 1;
        let r = compare(&bytes, RRP_HOST.expect("host replay"), |_, _| {}).expect("replay");
        assert!(!r.parity(), "{r}");
        assert_eq!(r.first.map(|d| d.tick), Some(300), "{r}");
    }

    #[test]
    fn encoding_the_parsed_trace_gives_the_file_back() {
        let t = Trace::parse(RRP_TRACE).expect("parse");
        let mut bytes = std::vec![0; Header::bytes()];
        t.header().encode_into(&mut bytes);
        for tick in t.ticks() {
            bytes.extend_from_slice(&tick.expect("tick").encode());
        }
        assert!(bytes == RRP_TRACE);
    }

    #[test]
    fn bad_traces_are_refused() {
        let short = &RRP_TRACE[..RRP_TRACE.len() - 1];
        assert!(matches!(
            Trace::parse(short),
            Err(TraceError::Length { .. })
        ));
        let mut bad: Vec<u8> = RRP_TRACE.to_vec();
        bad[0] = b'X';
        assert_eq!(Trace::parse(&bad).err(), Some(TraceError::Magic));
        // the first row's value (T_c) set to -1: refused by its description
        let mut bad: Vec<u8> = RRP_TRACE.to_vec();
        let t_c = 8 + 4 * 3 + 4;
        bad[t_c..t_c + 4].copy_from_slice(&(-1.0_f32).to_bits().to_le_bytes());
        assert!(matches!(
            Trace::parse(&bad),
            Err(TraceError::Code { field: "row", .. })
        ));
        // an undefined motion code in tick 0
        let mut bad: Vec<u8> = RRP_TRACE.to_vec();
        bad[Header::bytes() + 24] = 9;
        let first = Trace::parse(&bad).expect("parse").ticks().next();
        assert!(matches!(
            first,
            Some(Err(TraceError::Code {
                field: "motion",
                ..
            }))
        ));
    }
}
