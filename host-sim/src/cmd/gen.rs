//! `host-sim gen`: the protocol's documentation from its message table, on stdout.
//!
//! `host-sim gen dbc > docs/robot.dbc` and `host-sim gen doc-tables` (the generated section of
//! docs/protocol.md); `tests/tests/protocol_dbc.rs` fails when the committed files differ.
use anyhow::Result;
use clap::{Parser, ValueEnum};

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
}

/// Prints the requested text.
pub fn run(args: &Args) -> Result<()> {
    let text = match args.what {
        What::Dbc => gen::dbc_text(),
        What::DocTables => gen::doc_tables_text(),
    }?;
    print!("{text}");
    Ok(())
}
