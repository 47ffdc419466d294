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
use super::rrp_trace::{Tick, Trace, NAMES};
use super::trace::{Signature, TraceError};
use super::Report;
use crate::check::{Ctx, Outcome};

/// The generated RRP trace and host outputs (`$OUT_DIR/rrp_parity.rs`, see `build.rs`).
mod generated {
    use super::Signature;
    include!(concat!(env!("OUT_DIR"), "/rrp_parity.rs"));
}
pub use generated::{RRP_HOST, RRP_TRACE};

/// [`super::compare`] for the RRP trace (values [`NAMES`], three torques).
pub fn compare(trace: &[u8], host: &[Signature], each: Each<'_>) -> Result<Report, TraceError> {
    let recorded =
        |(t, sig): (Tick, Signature)| (t.tau.map(f32::to_bits)[..] == sig.values[..3], sig);
    let steps = Trace::parse(trace)?.replay()?.map(|s| s.map(recorded));
    super::compare_steps(steps, host, &NAMES, 3, each)
}

/// What [`compare`] calls for every value compared: `(tick, field, equal)`.
pub type Each<'a> = &'a mut dyn FnMut(usize, &'static str, bool);

/// The RRP node robot on this build gives the host build's output bits on every tick of the
/// recorded trace (module docs); the first difference fails the check.
pub fn rrp_parity(ctx: &mut Ctx<'_>) -> Outcome {
    super::check(ctx, RRP_HOST, |host, each| compare(RRP_TRACE, host, each))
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
        let r =
            compare(RRP_TRACE, RRP_HOST.expect("host replay"), &mut |_, _, _| {}).expect("replay");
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
        let r = compare(&bytes, RRP_HOST.expect("host replay"), &mut |_, _, _| {}).expect("replay");
        assert!(!r.parity(), "{r}");
        assert_eq!(r.first.map(|d| d.tick), Some(300), "{r}");
    }

    #[test]
    fn bad_traces_are_refused() {
        let mut bad: Vec<u8> = RRP_TRACE.to_vec();
        bad[0] = b'X';
        assert_eq!(Trace::parse(&bad).err(), Some(TraceError::Magic));
        let cut = Trace::parse(&RRP_TRACE[..RRP_TRACE.len() - 1]);
        assert!(matches!(cut, Err(TraceError::Length { .. })), "{cut:?}");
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
