//! `host-sim gen`: the protocol's documentation from its message table, on stdout.
//!
//! `host-sim gen dbc > docs/robot.dbc` (the RP arm's bus; `--robot rrp|link` for the others,
//! `docs/robot-rrp.dbc`, `docs/robot-link.dbc`) and `host-sim gen doc-tables` (the generated
//! section of docs/protocol.md); `tests/tests/protocol_dbc.rs` fails when a committed file
//! differs.
use anyhow::{anyhow, Result};
use clap::{Parser, ValueEnum};
use firmware::protocol::Profile;

use crate::gen;

/// What to print.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum What {
    /// The DBC of the message set under the default node ids.
    Dbc,
    /// The Markdown tables of docs/protocol.md (messages, signals, bus load per robot).
    DocTables,
}

/// Arguments of `host-sim gen`.
#[derive(Debug, Parser)]
pub struct Args {
    /// What to print.
    #[arg(value_enum)]
    pub what: What,
    /// The robot whose bus the DBC describes (its joints' kinds fix the units): rp, rrp, link.
    #[arg(long, default_value = "rp")]
    pub robot: String,
}

/// Prints the requested text.
pub fn run(args: &Args) -> Result<()> {
    let text = match args.what {
        What::Dbc => {
            let robot = Profile::by_name(&args.robot)
                .ok_or_else(|| anyhow!("unknown robot {:?} (rp, rrp or link)", args.robot))?;
            gen::dbc_text(robot)
        }
        What::DocTables => gen::doc_tables_text(),
    }?;
    print!("{text}");
    Ok(())
}
