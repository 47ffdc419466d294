//! Records the RRP node trace of the bit-for-bit parity check (`docs/parity.md`, RRP): the
//! inputs of the firmware's RRP node robot (`firmware::node::rrp::RrpRobot`, the laws the node
//! runs) in closed loop with the f64 plant of [`crate::scenario::rrp`] (its self-motion
//! scenario's arm, start and controller rows), exactly as the f32 robot saw them, with the
//! torques it returned. The motion set-point follows [`motion_at`]: the self-motion (5), a stop
//! (the hold of the reference reached) and the gravity hold (4) at q_hold.
//!
//! Before returning, [`record`] replays the encoded trace through a fresh robot and requires
//! every torque back with the run's bits (so the trace holds every input the robot used). The
//! format and the replay are [`format`], the file the `firmware-m4` image and its build script
//! compile (`firmware/m4/src/parity/rrp_trace.rs`).
use std::path::Path;

use anyhow::{bail, ensure, Result};
use firmware::node::robot::Robot;
use firmware::protocol::RrpMotionCode;

use crate::scenario::rrp::{self, RrpConfig, Scenario};

/// The RRP trace format and its replay (shared with `firmware-m4`).
#[path = "../../firmware/m4/src/parity/rrp_trace.rs"]
pub mod format;

// the name the shared format file uses for the RP trace's module (its error type)
use crate::trace::format as trace;

use format::{Header, Tick};

/// The committed trace, relative to the workspace root.
pub const DEFAULT_PATH: &str = "firmware/m4/data/rrp_self_motion.trace";

/// Ticks of the committed trace.
pub const DEFAULT_TICKS: u32 = 1000;

/// The motion of tick `k` of `n`: self-motion for the first 60 %, then stop, then from 80 %
/// the gravity hold at q_hold.
pub fn motion_at(k: u32, n: u32) -> RrpMotionCode {
    let (k, n) = (u64::from(k), u64::from(n));
    if 10 * k < 6 * n {
        RrpMotionCode::SelfMotion
    } else if 10 * k < 8 * n {
        RrpMotionCode::Stop
    } else {
        RrpMotionCode::Hold
    }
}

/// A recorded RRP trace in memory: the robot's rows and every tick's input and torque.
pub type Recording = crate::trace::Recording<Header, Tick>;

impl Recording {
    /// The trace file's bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = vec![0; Header::bytes()];
        self.header.encode_into(&mut out);
        out.extend(self.ticks.iter().flat_map(Tick::encode));
        out
    }

    /// Replays the encoded trace through a fresh robot: the first tick whose torque differs (in
    /// bits) from the recorded one, if any.
    pub fn first_torque_mismatch(&self) -> Result<Option<usize>> {
        let bytes = self.encode();
        let trace = format::Trace::parse(&bytes)?;
        ensure!(
            trace.ticks().count() == self.ticks.len(),
            "the encoded trace lost ticks"
        );
        for (k, step) in trace.replay()?.enumerate() {
            let (tick, sig) = step?;
            if tick.tau.map(f32::to_bits)[..] != sig.values[..3] {
                return Ok(Some(k));
            }
        }
        Ok(None)
    }

    /// Writes the trace file (creating its directory).
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::trace::write_file(path, &self.encode())
    }
}

/// Runs the RRP node robot for `ticks` control periods on the plant of the self-motion
/// scenario (module docs) and records its inputs; fails unless the replay of the encoded trace
/// gives every torque back bit for bit.
#[allow(clippy::cast_possible_truncation)] // the robot's inputs are f32 by design
pub fn record(ticks: u32) -> Result<Recording> {
    let cfg = RrpConfig::new(Scenario::SelfMotion);
    let arm = rrp::firmware_arm(&cfg.params)?;
    let header = Header {
        ticks,
        cfg: rrp::node_control(&cfg),
        params: *arm.params(),
    };
    let mut robot = header.robot()?;
    let limit = robot.tau_max();
    let (mut plant, p0) = rrp::initial_plant(&cfg)?;
    let mut recorded = Vec::with_capacity(ticks as usize);
    for k in 0..ticks {
        let (q, qd) = plant.state();
        let mut tick = Tick {
            q: [q.x as f32, q.y as f32, q.z as f32],
            qd: [qd.x as f32, qd.y as f32, qd.z as f32],
            motion: motion_at(k, ticks),
            tau: [0.0; 3],
        };
        let out = robot.step(&tick.input());
        if let Some(fault) = out.fault {
            bail!("tick {k}: the RRP robot faulted ({fault:?})");
        }
        let [t1, t2, t3] = out.tau;
        tick.tau = [t1, t2, t3];
        // what the node applies: the torque within the robot's limits
        let applied = nalgebra::Vector3::from_fn(|i, _| {
            let m = f64::from(limit.get(i).copied().unwrap_or(0.0));
            f64::from(tick.tau.get(i).copied().unwrap_or(0.0)).clamp(-m, m)
        });
        rrp::step_plant(&mut plant, &p0, 1.0 / cfg.rate, &applied)?;
        recorded.push(tick);
    }
    let rec = Recording {
        header,
        ticks: recorded,
    };
    if let Some(k) = rec.first_torque_mismatch()? {
        bail!("tick {k}: the replay's torque differs from the run's: the trace misses an input");
    }
    Ok(rec)
}
