//! Markdown tables for `docs/protocol.md` generated from the message table and the schedule
//! (a test fails when the committed document's generated section differs).
use core::fmt::{self, Write};

use firmware::protocol::bus_load::{bus_load, frame_bits, Traffic, BITRATE};
use firmware::protocol::spec::{Encoding, Endpoint, MessageSpec};
use firmware::protocol::{Topology, MESSAGES};

use firmware::protocol::topology::for_each_instance;

use super::dbc::{write_signal_number, Num};

fn endpoint(e: Endpoint) -> &'static str {
    match e {
        Endpoint::Host => "Host",
        Endpoint::Controller => "Controller",
        Endpoint::Joints => "Joints",
        Endpoint::ForceSensor => "ForceSensor",
    }
}

fn write_ids<W: Write>(w: &mut W, topology: &Topology, spec: &MessageSpec) -> fmt::Result {
    let mut first = true;
    for_each_instance(topology, |inst| {
        if core::ptr::eq(inst.spec, spec) {
            if !first {
                w.write_str(", ")?;
            }
            first = false;
            write!(w, "0x{:03X}", inst.frame_id)?;
        }
        Ok(())
    })
}

/// Writes the message/signal table (one row per signal) for `topology`.
pub fn write_message_table<W: Write>(w: &mut W, topology: &Topology) -> fmt::Result {
    writeln!(
        w,
        "| Message | Frame id | cmd | DLC | From -> to | Period | Signal | Bits (start+len) | Type | Scale | Offset | Min | Max | Unit |"
    )?;
    writeln!(
        w,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )?;
    for spec in MESSAGES {
        for (i, sig) in spec.signals.iter().enumerate() {
            if i == 0 {
                write!(w, "| {} | ", spec.name)?;
                write_ids(w, topology, spec)?;
                write!(
                    w,
                    " | 0x{:02X} | {} | {} ->",
                    spec.cmd,
                    spec.dlc,
                    endpoint(spec.sender)
                )?;
                for r in spec.receivers {
                    write!(w, " {}", endpoint(*r))?;
                }
                if spec.period_s > 0.0 {
                    write!(w, " | {} ms |", spec.period_s * 1000.0)?;
                } else {
                    w.write_str(" | event |")?;
                }
            } else {
                w.write_str("| | | | | | |")?;
            }
            let ty = match sig.encoding {
                Encoding::F32 { .. } => "f32",
                Encoding::Int { signed: true, .. } => "int",
                Encoding::Int { signed: false, .. } if !sig.choices.is_empty() => "enum",
                Encoding::Int { signed: false, .. } => "uint",
            };
            write!(w, " {} | {}+{} | {ty} | ", sig.name, sig.start, sig.len)?;
            write_signal_number(w, sig, Num::Scale)?;
            w.write_str(" | ")?;
            write_signal_number(w, sig, Num::Offset)?;
            w.write_str(" | ")?;
            write_signal_number(w, sig, Num::Min)?;
            w.write_str(" | ")?;
            write_signal_number(w, sig, Num::Max)?;
            w.write_str(" | ")?;
            if sig.unit.is_empty() {
                w.write_char('-')?;
            }
            // A '|' inside a cell would split the Markdown table: escape it.
            for (k, part) in sig.unit.split('|').enumerate() {
                if k > 0 {
                    w.write_str("\\|")?;
                }
                w.write_str(part)?;
            }
            writeln!(w, " |")?;
        }
    }
    Ok(())
}

/// Writes a bus-load table of `traffic` on a [`BITRATE`] bus.
pub fn write_load_table<W: Write>(w: &mut W, traffic: &[Traffic]) -> fmt::Result {
    writeln!(
        w,
        "| Message | DLC | Worst-case bits/frame | Frames/s | kbit/s | Load |"
    )?;
    writeln!(w, "|---|---|---|---|---|---|")?;
    for t in traffic.iter().filter(|t| t.count > 0) {
        let bps = t.bits_per_second();
        writeln!(
            w,
            "| {} x{} | {} | {} | {:.0} | {:.1} | {:.2} % |",
            t.message.name,
            t.count,
            t.message.dlc,
            frame_bits(t.message.dlc),
            // frames per second
            bps / frame_bits_f32(t.message.dlc),
            bps / 1000.0,
            bps / BITRATE * 100.0
        )?;
    }
    writeln!(
        w,
        "| **total** | | | | | **{:.2} %** |",
        bus_load(traffic, BITRATE) * 100.0
    )
}

// Frame lengths are < 200 bits: exact in f32.
#[allow(clippy::cast_precision_loss)]
fn frame_bits_f32(dlc: u8) -> f32 {
    frame_bits(dlc) as f32
}
