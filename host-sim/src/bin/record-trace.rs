//! Records the controller trace of the bit-for-bit parity check (`docs/parity.md`): 1000 ticks
//! of the in-process `feedback` run of the RP arm, replayed and verified, written to PATH
//! (default `firmware/m4/data/rp_feedback.trace`, relative to the workspace root).
//!
//! ```sh
//! cargo run -p host-sim --bin record-trace -- firmware/m4/data/rp_feedback.trace
//! ```
use std::path::PathBuf;

use anyhow::Result;
use clap::Parser;
use host_sim::trace::{self, DEFAULT_PATH, DEFAULT_TICKS};

/// Records the parity trace of the hybrid controller (docs/parity.md).
#[derive(Parser)]
struct Args {
    /// Output file (default: firmware/m4/data/rp_feedback.trace in the workspace).
    path: Option<PathBuf>,
    /// Control ticks to record (1 kHz).
    #[arg(long, default_value_t = DEFAULT_TICKS)]
    ticks: u32,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let path = args.path.unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(DEFAULT_PATH)
    });
    let rec = trace::record(&trace::feedback_config(args.ticks))?;
    rec.write(&path)?;
    println!(
        "{}: {} ticks of rp-guide --scenario feedback ({} bytes), replay verified bit for bit",
        path.display(),
        rec.ticks.len(),
        rec.encode().len()
    );
    Ok(())
}
