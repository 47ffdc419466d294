//! Markdown tables for `docs/protocol.md` generated from the message table and the schedule
//! (a test fails when the committed document's generated section differs).
use core::fmt::{self, Write};

use firmware::protocol::bus_load::{bus_load, frame_time_s, Traffic};
use firmware::protocol::spec::{Encoding, Endpoint, JointKind, MessageSpec, Unit};
use firmware::protocol::{Topology, MESSAGES};

use firmware::protocol::topology::for_each_instance;

use super::dbc::write_signal_numbers;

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
            write_signal_numbers(w, sig, [" | "; 3])?;
            w.write_str(" | ")?;
            match sig.unit {
                Unit::Si("") => w.write_char('-')?,
                Unit::Si(u) => w.write_str(u)?,
                Unit::Joint(q, _) => write!(
                    w,
                    "{} or {} (joint kind)",
                    q.unit(JointKind::Revolute),
                    q.unit(JointKind::Prismatic)
                )?,
            }
            writeln!(w, " |")?;
        }
    }
    Ok(())
}

/// Writes a bus-load table of `traffic` (CAN FD, worst-case frame times).
pub fn write_load_table<W: Write>(w: &mut W, traffic: &[Traffic]) -> fmt::Result {
    writeln!(
        w,
        "| Message | Bytes | Worst-case frame time | Frames/s | Load |"
    )?;
    writeln!(w, "|---|---|---|---|---|")?;
    for t in traffic.iter().filter(|t| t.count > 0) {
        writeln!(
            w,
            "| {} x{} | {} | {:.1} us | {:.0} | {:.2} % |",
            t.message.name,
            t.count,
            t.message.dlc,
            frame_time_s(t.message.dlc) * 1e6,
            t.frames_per_second(),
            t.busy_fraction() * 100.0
        )?;
    }
    writeln!(
        w,
        "| **total** | | | | **{:.2} %** |",
        bus_load(traffic) * 100.0
    )
}
