//! Bit-for-bit parity of the hybrid controller between the host build and the Cortex-M4F
//! (`docs/parity.md`).
//!
//! A recorded trace of the controller's inputs (`data/rp_feedback.trace`: 1000 ticks of the
//! in-process `feedback` run of the RP arm, written by `host-sim`'s `record-trace`; format in
//! [`trace`]) is embedded in the image ([`TRACE`]). `build.rs` replays it through the firmware
//! compiled for the build machine (x86_64) and stores every step's output bits ([`HOST`]); the
//! check [`hybrid_parity`] replays it again here, through a fresh [`HybridController`] built from
//! the trace's configuration, and compares each output value's bits: the torques, lambda_fb, z,
//! e_u, e_lambda and the saturation/anti-windup/fault flags. It prints the number of ticks and
//! values compared and of bit differences, and fails on any difference.
//!
//! The trace also carries the torques of the recorded run; they are compared too, but only
//! reported here (a difference means the controller's arithmetic changed since the recording: the
//! host unit test `committed_trace_replays_to_its_recorded_torques` fails on it).
//!
//! [`HybridController`]: firmware::control::hybrid::HybridController
use core::fmt::{self, Write};

use crate::check::{Ctx, Outcome};

pub mod link;
pub mod rrp;
pub mod rrp_trace;
pub mod trace;

use trace::{Signature, Trace, TraceError};

/// The generated trace and host outputs (`$OUT_DIR/parity.rs`, see `build.rs`).
mod generated {
    use super::trace::Signature;
    include!(concat!(env!("OUT_DIR"), "/parity.rs"));
}
pub use generated::{HOST, TRACE};

/// One output value whose bits differ between this build and the host's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Difference {
    /// Tick index (0-based).
    pub tick: usize,
    /// Which output ([`Signature::NAMES`] or `flags`).
    pub field: &'static str,
    /// The host's bits.
    pub host: u32,
    /// This build's bits.
    pub here: u32,
}

impl fmt::Display for Difference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (h, g) = (self.host, self.here);
        write!(f, "tick {} {}: host {h:#010x}", self.tick, self.field)?;
        if self.field == "flags" {
            write!(f, ", here {g:#010x}")
        } else {
            let (hf, gf) = (f32::from_bits(h), f32::from_bits(g));
            write!(f, " ({hf:e}), here {g:#010x} ({gf:e})")
        }
    }
}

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
    /// Of those, torque values.
    pub tau_differences: usize,
    /// Torque values per tick (2 for the RP arm, 3 for the RRP arm).
    pub taus: usize,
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
            "{} ticks replayed ({} on the host), {} values compared bit for bit with the host \
             build: {} differ (torques: {} of {})",
            self.ticks,
            self.host_ticks,
            self.values,
            self.differences,
            self.tau_differences,
            self.taus * self.ticks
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

/// Replays `trace` on this build and compares every output with `host` (one [`Signature`] per
/// tick). `each(tick, field, equal)` is called for every value compared.
pub fn compare(
    trace: &[u8],
    host: &[Signature],
    each: impl FnMut(usize, &'static str, bool),
) -> Result<Report, TraceError> {
    let trace = Trace::parse(trace)?;
    let steps = trace.replay()?.map(|step| {
        step.map(|(tick, sig)| {
            let recorded = [tick.tau.x.to_bits(), tick.tau.y.to_bits()];
            (recorded[..] == sig.values[..2], sig)
        })
    });
    compare_steps(steps, host, &Signature::NAMES, 2, each)
}

/// Compares replayed `steps` (whether the tick's recorded torques came back, and the step's
/// [`Signature`]) with `host`, the values named by `names`, the first `taus` of them torques.
pub fn compare_steps(
    steps: impl Iterator<Item = Result<(bool, Signature), TraceError>>,
    host: &[Signature],
    names: &[&'static str; 6],
    taus: usize,
    mut each: impl FnMut(usize, &'static str, bool),
) -> Result<Report, TraceError> {
    let mut r = Report {
        host_ticks: host.len(),
        taus,
        ..Report::default()
    };
    for (k, step) in steps.enumerate() {
        let (recorded, here) = step?;
        r.ticks += 1;
        if !recorded {
            r.recorded_tau_differences += 1;
        }
        let Some(want) = host.get(k) else { continue };
        let fields = names
            .iter()
            .zip(want.values.iter().zip(&here.values))
            .map(|(&n, (&h, &g))| (n, h, g))
            .chain([("flags", want.flags, here.flags)]);
        for (i, (field, h, g)) in fields.enumerate() {
            r.values += 1;
            each(k, field, h == g);
            if h != g {
                r.differences += 1;
                if i < taus {
                    r.tau_differences += 1;
                }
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

/// Where the report line goes: the host's stdout over semihosting on the target, nowhere on the
/// host (the unit tests look at the [`Report`] itself).
#[cfg(target_os = "none")]
fn sink() -> impl Write {
    crate::rt::Out::stdout()
}

#[cfg(not(target_os = "none"))]
fn sink() -> impl Write {
    struct Null;
    impl Write for Null {
        fn write_str(&mut self, _: &str) -> fmt::Result {
            Ok(())
        }
    }
    Null
}

/// What a comparison of `field` asserts, for the failure line.
fn claim(field: &str) -> &'static str {
    match field {
        "tau1" => "tau1 bit-equal to the host build",
        "tau2" => "tau2 bit-equal to the host build",
        "lambda_fb" => "lambda_fb bit-equal to the host build",
        "z" => "z bit-equal to the host build",
        "e_u" => "e_u bit-equal to the host build",
        "e_lambda" => "e_lambda bit-equal to the host build",
        "tau3" => "tau3 bit-equal to the host build",
        "U" => "U bit-equal to the host build",
        "p_err" => "p_err bit-equal to the host build",
        "dist_q_m" => "dist_q_m bit-equal to the host build",
        _ => "flags bit-equal to the host build",
    }
}

/// The hybrid controller on this build gives the host build's output bits on every tick of the
/// recorded trace (see the module docs). Each value is one comparison; the first difference
/// fails the check, the report line gives the counts and the first differing bits.
pub fn hybrid_parity(ctx: &mut Ctx<'_>) -> Outcome {
    check(ctx, HOST, |host, each| compare(TRACE, host, each))
}

/// The parity check of a trace: `replay(host, each)` compares this build's replay with the
/// host's outputs `host` (from `build.rs`); each value is one comparison, the first difference
/// fails the check, the report line gives the counts and the first differing bits.
pub fn check(
    ctx: &mut Ctx<'_>,
    host: Result<&'static [Signature], &'static str>,
    replay: impl FnOnce(
        &[Signature],
        &mut dyn FnMut(usize, &'static str, bool),
    ) -> Result<Report, TraceError>,
) -> Outcome {
    let host = ctx.ok(0, "the host's replay of the trace (build.rs)", host)?;
    let mut failed = None;
    let report = replay(host, &mut |tick, field, equal| {
        if failed.is_none() {
            failed = ctx.ensure(tick, claim(field), equal).err();
        }
    });
    let report = ctx.ok(0, "replay of the trace", report)?;
    let _ = writeln!(sink(), "     parity: {report}");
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

    use super::trace::{Header, TraceError, HEADER_BYTES, MAGIC, TICK_BYTES};
    use super::*;

    const RERECORD: &str =
        "re-record with `cargo run -p host-sim --bin record-trace -- firmware/m4/data/rp_feedback.trace`";

    fn parsed() -> Trace<'static> {
        Trace::parse(TRACE).expect("the committed trace parses")
    }

    /// A stale trace: the controller's arithmetic changed since the recording.
    #[test]
    fn committed_trace_replays_to_its_recorded_torques() {
        let r = compare(TRACE, HOST.expect("host replay"), |_, _, _| {}).expect("replay");
        assert_eq!(r.ticks, 1000, "the trace holds 1000 ticks");
        assert_eq!(
            r.recorded_tau_differences, 0,
            "the controller no longer reproduces the recorded run's torques bit for bit: {r}; \
             if the change is intended, {RERECORD}"
        );
    }

    #[test]
    fn host_table_is_a_replay_on_this_machine() {
        let mut calls = 0;
        let r = compare(TRACE, HOST.expect("host replay"), |_, _, _| calls += 1).expect("replay");
        assert!(r.parity(), "{r}");
        assert_eq!((r.values, calls), (7000, 7000));
    }

    /// One ulp on one input of tick 500 changes outputs from tick 500 on and none before.
    #[test]
    fn one_flipped_input_bit_is_seen() {
        let mut bytes = TRACE.to_vec();
        let q2 = HEADER_BYTES + 500 * TICK_BYTES + 4;
        bytes[q2] ^= 1;
        let r = compare(&bytes, HOST.expect("host replay"), |_, _, _| {}).expect("replay");
        assert!(!r.parity(), "{r}");
        assert_eq!(r.first.map(|d| d.tick), Some(500), "{r}");
        assert!(r.tau_differences > 0, "{r}");
    }

    /// A perturbed gain (one ulp of k_lambda) changes the torques: the check can fail.
    #[test]
    fn one_ulp_of_gain_is_seen() {
        let mut bytes = TRACE.to_vec();
        let k_lambda = MAGIC.len() + 4 * 9;
        bytes[k_lambda] ^= 1;
        let r = compare(&bytes, HOST.expect("host replay"), |_, _, _| {}).expect("replay");
        assert!(r.tau_differences > 0, "{r}");
    }

    #[test]
    fn encoding_the_parsed_trace_gives_the_file_back() {
        let t = parsed();
        let mut bytes = Vec::from(t.header().encode());
        for tick in t.ticks() {
            bytes.extend_from_slice(&tick.expect("tick").encode());
        }
        assert!(bytes == TRACE);
    }

    #[test]
    fn bad_traces_are_refused() {
        let short = &TRACE[..TRACE.len() - 1];
        assert!(matches!(
            Trace::parse(short),
            Err(TraceError::Length { .. })
        ));
        assert_eq!(Trace::parse(&TRACE[..4]).err(), Some(TraceError::Magic));
        let mut bad = TRACE.to_vec();
        bad[0] = b'X';
        assert_eq!(Trace::parse(&bad).err(), Some(TraceError::Magic));
        let h = *parsed().header();
        let mut w = h.words();
        w[0] = 2;
        assert_eq!(Header::from_words(&w), Err(TraceError::Version(2)));
        let mut w = h.words();
        w[12] = 7;
        assert!(matches!(
            Header::from_words(&w),
            Err(TraceError::Code { value: 7, .. })
        ));
        let mut w = h.words();
        w[8] = 1e9_f32.to_bits(); // k_u T_c >= 2: refused by HybridConfig::validate
        let cfg = Header::from_words(&w).expect("header").controller();
        assert!(matches!(cfg, Err(TraceError::Controller(_))));
    }
}
