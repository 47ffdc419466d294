//! Records the controller trace of the bit-for-bit parity check (`docs/parity.md`): the inputs of
//! the firmware's `HybridController` during an in-process closed-loop run of the RP arm
//! ([`crate::scenario::rp_guide`]), exactly as the `f32` controller saw them, with its
//! configuration and the torques it returned.
//!
//! The run's table holds every input the controller saw: q, qdot as the plant's `f64` state (the
//! controller gets them rounded to `f32`), the force sample as `f64::from(f32)` (`lambda_meas`),
//! and lambda(0^-) is the first step's `lambda_fb`. [`record`] rebuilds the inputs from it and
//! replays them through a fresh controller before returning: every torque, lambda_fb and z must
//! come back with the run's bits, so the trace provably holds everything the controller used.
//!
//! The file format and the replay are [`format`], the same source file the `firmware-m4` image and
//! its build script compile (`firmware/m4/src/parity/trace.rs`).
use std::path::Path;

use anyhow::{bail, ensure, Context, Result};
use firmware::control::hybrid::{ForceSample, HybridConfig, HybridInput, LambdaSource, Law};
use firmware::model::rp::RpParams;
use nalgebra::Vector2;

use crate::scenario::rp_guide::{self, RpGuideConfig, Scenario, Source};

/// The trace format and its replay (shared with `firmware-m4`, see the module docs).
#[path = "../../firmware/m4/src/parity/trace.rs"]
pub mod format;

use format::{Header, Tick};

/// The committed trace, relative to the workspace root.
pub const DEFAULT_PATH: &str = "firmware/m4/data/rp_feedback.trace";

/// Ticks of the committed trace.
pub const DEFAULT_TICKS: u32 = 1000;

/// The `feedback` scenario of `host-sim run rp-guide` (its defaults), shortened to `ticks`
/// control periods.
pub fn feedback_config(ticks: u32) -> RpGuideConfig {
    let base = RpGuideConfig::new(Scenario::Feedback);
    RpGuideConfig {
        duration: f64::from(ticks) / base.rate,
        ..base
    }
}

/// A recorded trace in memory (of the RP arm's controller by default; the RRP node robot's:
/// [`crate::trace_rrp::Recording`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Recording<H = Header, T = Tick> {
    /// What the controller was built with (model, configuration, initial state).
    pub header: H,
    /// Every tick's input and torque.
    pub ticks: Vec<T>,
}

impl Recording {
    /// The trace file's bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut out =
            Vec::with_capacity(format::HEADER_BYTES + self.ticks.len() * format::TICK_BYTES);
        out.extend_from_slice(&self.header.encode());
        for t in &self.ticks {
            out.extend_from_slice(&t.encode());
        }
        out
    }

    /// Replays the encoded trace through a fresh controller: the first tick whose torque differs
    /// (in bits) from the recorded one, if any.
    pub fn first_torque_mismatch(&self) -> Result<Option<usize>> {
        let bytes = self.encode();
        for (k, step) in format::Trace::parse(&bytes)?.replay()?.enumerate() {
            let (tick, sig) = step?;
            if [tick.tau.x.to_bits(), tick.tau.y.to_bits()] != sig.values[..2] {
                return Ok(Some(k));
            }
        }
        Ok(None)
    }

    /// Writes the trace file (creating its directory).
    pub fn write(&self, path: &Path) -> Result<()> {
        write_file(path, &self.encode())
    }
}

/// Writes a trace file's `bytes` to `path` (creating its directory).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    }
    std::fs::write(path, bytes).with_context(|| format!("{}", path.display()))
}

/// The controller's model and configuration for `cfg`, as `rp_guide` builds them.
#[allow(clippy::cast_possible_truncation)] // the firmware is f32 by design
fn header(cfg: &RpGuideConfig, ticks: u32, lambda_init: Option<f32>) -> Header {
    let p = &cfg.params;
    let law = match cfg.scenario {
        Scenario::Nominal | Scenario::Static => Law::Feedforward,
        Scenario::Feedback | Scenario::Mismatch => Law::Feedback,
    };
    let lambda_source = match cfg.source {
        Source::Model => LambdaSource::Model,
        Source::Sensor => LambdaSource::Sensor,
    };
    Header {
        ticks,
        arm: RpParams {
            i1: p.i1 as f32,
            i2: p.i2 as f32,
            m2: p.m2 as f32,
            d: p.d as f32,
            l: p.l as f32,
        },
        cfg: HybridConfig {
            t_c: cfg.t_c() as f32,
            k_u: cfg.k_u as f32,
            k_lambda: cfg.k_lambda as f32,
            law,
            lambda_source,
            ..HybridConfig::default()
        },
        lambda_init,
    }
}

/// Runs `cfg` in process and records the controller's inputs; checks that replaying them
/// reproduces the run's torques, lambda_fb and z bit for bit (see the module docs).
#[allow(clippy::cast_possible_truncation)] // the controller's inputs are f32 by design
pub fn record(cfg: &RpGuideConfig) -> Result<Recording> {
    let run = rp_guide::simulate(cfg)?;
    let t = &run.table;
    let col = |name: &str| -> Result<Vec<f32>> {
        Ok(t.require(name)?.iter().map(|&x| x as f32).collect())
    };
    let (q1, q2, qd1, qd2) = (col("q1")?, col("q2")?, col("qd1")?, col("qd2")?);
    let (meas, tau1, tau2) = (col("lambda_meas")?, col("tau1")?, col("tau2")?);
    let (lambda_fb, z) = (col("lambda_fb")?, col("z")?);
    let n = u32::try_from(t.len()).context("too many ticks")?;
    // lambda(0^-) is only read by the model source's first step, which returns it as lambda_fb.
    let lambda_init = match cfg.source {
        Source::Model => lambda_fb.first().copied(),
        Source::Sensor => None,
    };
    let header = header(cfg, n, lambda_init);
    let ticks: Vec<Tick> = (0..t.len())
        .map(|k| {
            let seq = k as u32; // < n, checked above
            Tick {
                input: HybridInput {
                    q: Vector2::new(q1[k], q2[k]),
                    qd: Vector2::new(qd1[k], qd2[k]),
                    joint_seq: seq,
                    u_d: cfg.u_d as f32,
                    lambda_d: cfg.lambda_d as f32,
                    force: Some(ForceSample {
                        lambda: meas[k],
                        seq: seq.wrapping_add(1),
                    }),
                },
                tau: Vector2::new(tau1[k], tau2[k]),
            }
        })
        .collect();
    let rec = Recording { header, ticks };
    verify(&rec, &lambda_fb, &z)?;
    Ok(rec)
}

/// Replays `rec` from its encoded bytes and compares each step with the run.
fn verify(rec: &Recording, lambda_fb: &[f32], z: &[f32]) -> Result<()> {
    let bytes = rec.encode();
    let trace = format::Trace::parse(&bytes)?;
    ensure!(
        trace.ticks().count() == rec.ticks.len(),
        "the encoded trace lost ticks"
    );
    for (k, step) in trace.replay()?.enumerate() {
        let (tick, sig) = step?;
        let run = [tick.tau.x, tick.tau.y, lambda_fb[k], z[k]];
        let replay = &sig.values[..4];
        if run.iter().map(|x| x.to_bits()).ne(replay.iter().copied()) {
            bail!(
                "tick {k}: the replay gives tau, lambda_fb, z = {:?}, the run {run:?}: the trace \
                 misses an input of the controller",
                replay
                    .iter()
                    .map(|&b| f32::from_bits(b))
                    .collect::<Vec<_>>()
            );
        }
    }
    Ok(())
}
