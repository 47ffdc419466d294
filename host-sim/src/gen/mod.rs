//! Writers of the protocol's documentation from its message table (host side; the no_std
//! `robot-protocol` crate does no text output): the DBC (`docs/robot.dbc`) and the Markdown
//! tables of `docs/protocol.md`. `host-sim gen dbc` / `host-sim gen doc-tables` print them;
//! `tests/tests/protocol_dbc.rs` fails when the committed files differ.
pub mod dbc;
pub mod doc_table;

use firmware::protocol::bus_load::{schedule, DATA_BITRATE, NOMINAL_BITRATE, TICK_HZ};
use firmware::protocol::{Profile, Topology, PROFILES};

/// The DBC of the message set on `robot`'s bus under [`Topology::DEFAULT`], the parameter ids
/// named by the robot's configuration description (the text of `docs/robot.dbc` for the RP
/// arm, `docs/robot-<name>.dbc` for the others).
pub fn dbc_text(robot: &Profile) -> Result<String, core::fmt::Error> {
    let mut s = String::new();
    dbc::write_dbc(
        &mut s,
        &Topology::DEFAULT,
        robot,
        &dbc::param_sections(robot),
    )?;
    Ok(s)
}

/// The repository path of `robot`'s DBC (relative to the workspace root).
pub fn dbc_path(robot: &Profile) -> String {
    if robot.name == "rp" {
        "docs/robot.dbc".to_owned()
    } else {
        format!("docs/robot-{}.dbc", robot.name)
    }
}

/// The generated section of `docs/protocol.md`: the message/signal table under the default
/// node ids and the bus-load table of each robot's schedule.
pub fn doc_tables_text() -> Result<String, core::fmt::Error> {
    use core::fmt::Write as _;
    let mut s = String::new();
    s.push_str("### Messages and signals (default node ids)\n\n");
    doc_table::write_message_table(&mut s, &Topology::DEFAULT)?;
    for robot in PROFILES {
        write!(
            s,
            "\n### Bus load, {}, {} Hz tick, CAN FD {} / {} Mbit/s\n\n",
            robot.title,
            TICK_HZ,
            NOMINAL_BITRATE / 1e6,
            DATA_BITRATE / 1e6
        )?;
        doc_table::write_load_table(&mut s, &schedule(robot))?;
    }
    Ok(s)
}
