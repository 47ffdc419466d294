//! Records a controller trace of the bit-for-bit parity check (`docs/parity.md`): 1000 ticks
//! of the in-process `feedback` run of the RP arm (`--robot rp`, default), or of the RRP node
//! robot on its plant (`--robot rrp`: self-motion, stop, hold), replayed and verified, written
//! to PATH (default `firmware/m4/data/rp_feedback.trace` or
//! `firmware/m4/data/rrp_self_motion.trace`, relative to the workspace root).
//!
//! ```sh
//! cargo run -p host-sim --bin record-trace -- firmware/m4/data/rp_feedback.trace
//! ```
use std::path::PathBuf;

use anyhow::Result;
use clap::{Parser, ValueEnum};
use host_sim::{trace, trace_rrp};

/// Which robot's trace.
#[derive(Clone, Copy, ValueEnum)]
enum TraceRobot {
    /// The RP arm's hybrid controller, `rp-guide --scenario feedback`.
    Rp,
    /// The RRP arm's node robot: self-motion (5), stop, gravity hold (4).
    Rrp,
}

/// Records the parity trace of the hybrid controller or of the RRP node robot (docs/parity.md).
#[derive(Parser)]
struct Args {
    /// Output file (default: the committed trace of the robot, in the workspace).
    path: Option<PathBuf>,
    /// Control ticks to record (1 kHz).
    #[arg(long, default_value_t = trace::DEFAULT_TICKS)]
    ticks: u32,
    /// The robot.
    #[arg(long, value_enum, default_value = "rp")]
    robot: TraceRobot,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let default = match args.robot {
        TraceRobot::Rp => trace::DEFAULT_PATH,
        TraceRobot::Rrp => trace_rrp::DEFAULT_PATH,
    };
    let path = args.path.unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(default)
    });
    let (what, ticks, bytes) = match args.robot {
        TraceRobot::Rp => {
            let rec = trace::record(&trace::feedback_config(args.ticks))?;
            rec.write(&path)?;
            (
                "rp-guide --scenario feedback",
                rec.ticks.len(),
                rec.encode().len(),
            )
        }
        TraceRobot::Rrp => {
            let rec = trace_rrp::record(args.ticks)?;
            rec.write(&path)?;
            ("the RRP node robot", rec.ticks.len(), rec.encode().len())
        }
    };
    println!(
        "{}: {ticks} ticks of {what} ({bytes} bytes), replay verified bit for bit",
        path.display()
    );
    Ok(())
}
