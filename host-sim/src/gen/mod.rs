//! Writers of the protocol's documentation from its message table (host side; the no_std
//! `robot-protocol` crate does no text output): the DBC (`docs/robot.dbc`) and the Markdown
//! tables of `docs/protocol.md`. `host-sim gen dbc` / `host-sim gen doc-tables` print them;
//! `tests/tests/protocol_dbc.rs` fails when the committed files differ.
pub mod dbc;
pub mod doc_table;

use firmware::protocol::bus_load::{rp_hybrid_schedule, rrp_schedule};
use firmware::protocol::Topology;

/// The DBC of the message set under [`Topology::DEFAULT`] (the text of `docs/robot.dbc`).
pub fn dbc_text() -> Result<String, core::fmt::Error> {
    let mut s = String::new();
    dbc::write_dbc(&mut s, &Topology::DEFAULT)?;
    Ok(s)
}

/// The generated section of `docs/protocol.md`: the message/signal table under the default
/// node ids and the bus-load table of each robot's schedule.
pub fn doc_tables_text() -> Result<String, core::fmt::Error> {
    let mut s = String::new();
    s.push_str("### Messages and signals (default node ids)\n\n");
    doc_table::write_message_table(&mut s, &Topology::DEFAULT)?;
    s.push_str(
        "\n### Bus load, RP arm on the guide (Ex. 3, hybrid law (24)), 1 kHz tick, 1 Mbit/s\n\n",
    );
    doc_table::write_load_table(&mut s, &rp_hybrid_schedule())?;
    s.push_str("\n### Bus load, RRP arm (Ex. 1, self-motion (5)), 1 kHz tick, 1 Mbit/s\n\n");
    doc_table::write_load_table(&mut s, &rrp_schedule())?;
    Ok(s)
}
