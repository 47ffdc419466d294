//! Bit-for-bit parity of the payload link's identification (seed Ex. 2) between the host build
//! and the Cortex-M4F (`docs/parity.md`, "The payload link").
//!
//! The recorded trace `data/link_ident.trace` (the in-process identification run of
//! `host-sim/tests/link_parity_trace.rs`: the node's `LinkRobot` against the f64 link plant
//! with the `ident` scenario's noise, `Identify` then `Apply`; format in
//! [`crate::parity::link`]) is embedded ([`LINK_TRACE`]); `build.rs` replays it through the
//! firmware compiled for the build machine ([`LINK_HOST`]), the check [`link_parity`] replays
//! it here and compares, per tick, the bits of the torque, the `LinkIdent` estimates and
//! standard errors, and a flags word (fault, state, reason, applied).
#[cfg(target_os = "none")]
use core::fmt::Write;

use crate::check::{Ctx, Outcome};
use crate::parity::link::{LinkTrace, LinkTraceError, Signature};

mod generated {
    use crate::parity::link::Signature;
    include!(concat!(env!("OUT_DIR"), "/link_parity.rs"));
}
pub use generated::{LINK_HOST, LINK_TRACE};

/// What a comparison found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkReport {
    /// Ticks replayed here.
    pub ticks: usize,
    /// Values compared (five f32 and one flags word per tick).
    pub values: usize,
    /// Values whose bits differ from the host's.
    pub differences: usize,
    /// The first differing (tick, field).
    pub first: Option<(usize, &'static str)>,
    /// Ticks whose torque differs from the recorded run's (a stale trace).
    pub recorded_tau_differences: usize,
}

impl core::fmt::Display for LinkReport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} ticks replayed, {} values compared bit for bit with the host build: {} differ",
            self.ticks, self.values, self.differences
        )?;
        if let Some((k, field)) = self.first {
            write!(f, " (first: tick {k} {field})")?;
        }
        write!(
            f,
            "; recorded run: torques bit-equal on {} of {} ticks",
            self.ticks - self.recorded_tau_differences,
            self.ticks
        )
    }
}

/// Replays `trace` here and compares every output with `host`.
pub fn compare(trace: &[u8], host: &[Signature]) -> Result<LinkReport, LinkTraceError> {
    let t = LinkTrace::parse(trace)?;
    let mut r = LinkReport::default();
    t.replay(|k, tick, here| {
        r.ticks += 1;
        if tick.tau.to_bits() != here.values[0] {
            r.recorded_tau_differences += 1;
        }
        let Some(want) = host.get(k) else {
            r.differences += 1;
            return;
        };
        let fields = Signature::NAMES
            .iter()
            .zip(want.values.iter().zip(&here.values))
            .map(|(&n, (&h, &g))| (n, h, g))
            .chain([("flags", want.flags, here.flags)]);
        for (field, h, g) in fields {
            r.values += 1;
            if h != g {
                r.differences += 1;
                r.first.get_or_insert((k, field));
            }
        }
    })?;
    Ok(r)
}

/// The link's identification on this build gives the host build's bits on every tick.
pub fn link_parity(ctx: &mut Ctx<'_>) -> Outcome {
    let host = ctx.ok(
        0,
        "the host's replay of the link trace (build.rs)",
        LINK_HOST,
    )?;
    let r = ctx.ok(0, "replay of the link trace", compare(LINK_TRACE, host))?;
    #[cfg(target_os = "none")]
    let _ = writeln!(crate::rt::Out::stdout(), "     link parity: {r}");
    ctx.ensure(
        0,
        "as many ticks as the host's replay",
        r.ticks == host.len(),
    )?;
    ctx.ensure(
        r.first.map_or(0, |f| f.0),
        "link outputs bit-equal to the host build",
        r.differences == 0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const RERECORD: &str = "re-record with `UPDATE_TRACE=1 cargo test -p host-sim --test \
                            link_parity_trace`";

    /// A stale trace: the link's arithmetic changed since the recording.
    #[test]
    fn committed_link_trace_replays_to_its_recorded_torques() {
        let r = compare(LINK_TRACE, LINK_HOST.expect("host replay")).expect("replay");
        assert!(r.ticks >= 2000, "{r}");
        assert_eq!(r.differences, 0, "{r}");
        assert_eq!(r.recorded_tau_differences, 0, "{r}; {RERECORD}");
    }

    /// One flipped bit of q at tick 1000 changes outputs from tick 1000 on, none before.
    #[test]
    fn one_flipped_input_bit_is_seen() {
        let mut bytes = LINK_TRACE.to_vec();
        let q = crate::parity::link::HEADER_BYTES + 1000 * crate::parity::link::TICK_BYTES;
        bytes[q] ^= 1;
        let r = compare(&bytes, LINK_HOST.expect("host replay")).expect("replay");
        assert_eq!(r.first.map(|f| f.0), Some(1000), "{r}");
    }

    #[test]
    fn bad_link_traces_are_refused() {
        assert_eq!(
            LinkTrace::parse(&LINK_TRACE[..LINK_TRACE.len() - 1]).err(),
            Some(LinkTraceError::Length)
        );
        assert_eq!(
            LinkTrace::parse(&LINK_TRACE[..4]).err(),
            Some(LinkTraceError::Magic)
        );
    }
}
