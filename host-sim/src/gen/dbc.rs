//! DBC text generated from the protocol's message table (`docs/robot.dbc` is this output,
//! `host-sim gen dbc`; a test fails when the committed file differs).
use core::fmt::{self, Write};

use firmware::protocol::spec::{Encoding, Endpoint, MessageSpec, SignalSpec};
use firmware::protocol::topology::{for_each_instance, Instance};
use firmware::protocol::{Node, Topology, MAX_JOINTS, PROTOCOL_VERSION};

/// DBC node names, in `BU_` order.
const NODE_NAMES: [&str; MAX_JOINTS + 3] = [
    "Host",
    "Controller",
    "Joint_1",
    "Joint_2",
    "Joint_3",
    "ForceSensor",
];

/// Name of a bus participant; `joint` picks one joint device.
fn endpoint_name(e: Endpoint, joint: u8) -> &'static str {
    match e {
        Endpoint::Host => "Host",
        Endpoint::Controller => "Controller",
        Endpoint::Joints => NODE_NAMES
            .get(2 + usize::from(joint))
            .copied()
            .unwrap_or("Vector__XXX"),
        Endpoint::ForceSensor => "ForceSensor",
    }
}

/// DBC message name of an instance: the row's name, with `_<joint number>` for joint messages.
pub fn write_name<W: Write>(w: &mut W, inst: &Instance) -> fmt::Result {
    match inst.node {
        Node::Joint(j) => write!(w, "{}_{}", inst.spec.name, u16::from(j) + 1),
        _ => w.write_str(inst.spec.name),
    }
}

/// Decimal places that represent `scale` exactly (a power-of-ten quantum times an integer),
/// and that integer: `scale = mantissa * 10^-places`.
fn decimal(scale: f32) -> (u32, i64) {
    let s = f64::from(scale);
    let mut p10 = 1.0f64;
    for places in 0..=9 {
        let x = s * p10;
        let m = x.round();
        if m >= 1.0 && (x - m).abs() <= 1e-6 * x {
            // m < 1e10 here: the cast is exact.
            #[allow(clippy::cast_possible_truncation)]
            return (places, m as i64);
        }
        p10 *= 10.0;
    }
    (0, 1)
}

/// Writes `n * 10^-places` in fixed point, exactly.
pub fn write_fixed<W: Write>(w: &mut W, n: i64, places: u32) -> fmt::Result {
    let p = 10i64.pow(places);
    let sign = if n < 0 { "-" } else { "" };
    let a = n.unsigned_abs();
    let pu = p.unsigned_abs();
    if places == 0 {
        write!(w, "{sign}{a}")
    } else {
        let width = usize::try_from(places).unwrap_or(0);
        write!(w, "{sign}{}.{:0width$}", a / pu, a % pu)
    }
}

/// Writes a physical value of a signal's range or scale, as the DBC and the docs show it.
fn write_num<W: Write>(w: &mut W, sig: &SignalSpec, what: Num) -> fmt::Result {
    match sig.encoding {
        Encoding::Int {
            scale,
            offset,
            raw_min,
            raw_max,
            ..
        } => {
            let (places, mantissa) = decimal(scale);
            match what {
                Num::Scale => write_fixed(w, mantissa, places),
                Num::Offset => write!(w, "{offset}"),
                Num::Min => write_fixed(w, i64::from(raw_min) * mantissa, places),
                Num::Max => write_fixed(w, i64::from(raw_max) * mantissa, places),
            }
        }
        Encoding::F32 { min, max } => match what {
            Num::Scale => w.write_str("1"),
            Num::Offset => w.write_str("0"),
            Num::Min => write!(w, "{min}"),
            Num::Max => write!(w, "{max}"),
        },
    }
}

/// Which number of a signal to write.
#[derive(Debug, Clone, Copy)]
pub enum Num {
    /// Scale (quantum).
    Scale,
    /// Offset.
    Offset,
    /// Lowest physical value.
    Min,
    /// Highest physical value.
    Max,
}

/// Writes one signal's scale, offset, min or max (exact decimal for scaled integers).
pub fn write_signal_number<W: Write>(w: &mut W, sig: &SignalSpec, what: Num) -> fmt::Result {
    write_num(w, sig, what)
}

fn write_receivers<W: Write>(w: &mut W, spec: &MessageSpec) -> fmt::Result {
    let mut first = true;
    for &r in spec.receivers {
        let n = if r == Endpoint::Joints { MAX_JOINTS } else { 1 };
        for j in 0..n {
            if !first {
                w.write_char(',')?;
            }
            first = false;
            // j < MAX_JOINTS = 3.
            #[allow(clippy::cast_possible_truncation)]
            w.write_str(endpoint_name(r, j as u8))?;
        }
    }
    Ok(())
}

const NS: &str =
    "NS_ :\n\tNS_DESC_\n\tCM_\n\tBA_DEF_\n\tBA_\n\tVAL_\n\tCAT_DEF_\n\tCAT_\n\tFILTER\n\
\tBA_DEF_DEF_\n\tEV_DATA_\n\tENVVAR_DATA_\n\tSGTYPE_\n\tSGTYPE_VAL_\n\tBA_DEF_SGTYPE_\n\
\tBA_SGTYPE_\n\tSIG_TYPE_REF_\n\tVAL_TABLE_\n\tSIG_GROUP_\n\tSIG_VALTYPE_\n\tSIGTYPE_VALTYPE_\n\
\tBO_TX_BU_\n\tBA_DEF_REL_\n\tBA_REL_\n\tBA_DEF_DEF_REL_\n\tBU_SG_REL_\n\tBU_EV_REL_\n\
\tBU_BO_REL_\n\tSG_MUL_VAL_\n";

/// Writes the DBC of the whole message set under `topology`.
pub fn write_dbc<W: Write>(w: &mut W, topology: &Topology) -> fmt::Result {
    writeln!(w, "VERSION \"robot-can protocol {PROTOCOL_VERSION}\"\n\n")?;
    writeln!(w, "{NS}")?;
    writeln!(w, "BS_:\n")?;
    write!(w, "BU_:")?;
    for n in NODE_NAMES {
        write!(w, " {n}")?;
    }
    writeln!(w, "\n\n")?;

    // Messages and signals.
    for_each_instance(topology, |inst| {
        let joint = match inst.node {
            Node::Joint(j) => j,
            _ => 0,
        };
        write!(w, "BO_ {} ", inst.frame_id)?;
        write_name(w, &inst)?;
        writeln!(
            w,
            ": {} {}",
            inst.spec.dlc,
            endpoint_name(inst.spec.sender, joint)
        )?;
        for sig in inst.spec.signals {
            let signed = match sig.encoding {
                Encoding::Int { signed, .. } => signed,
                Encoding::F32 { .. } => true,
            };
            write!(
                w,
                " SG_ {} : {}|{}@1{} (",
                sig.name,
                sig.start,
                sig.len,
                if signed { '-' } else { '+' }
            )?;
            write_num(w, sig, Num::Scale)?;
            w.write_char(',')?;
            write_num(w, sig, Num::Offset)?;
            w.write_str(") [")?;
            write_num(w, sig, Num::Min)?;
            w.write_char('|')?;
            write_num(w, sig, Num::Max)?;
            write!(w, "] \"{}\" ", sig.unit)?;
            write_receivers(w, inst.spec)?;
            w.write_char('\n')?;
        }
        w.write_char('\n')
    })?;
    w.write_char('\n')?;

    // Comments.
    for_each_instance(topology, |inst| {
        writeln!(w, "CM_ BO_ {} \"{}\";", inst.frame_id, inst.spec.comment)?;
        for sig in inst.spec.signals {
            writeln!(
                w,
                "CM_ SG_ {} {} \"{}\";",
                inst.frame_id, sig.name, sig.comment
            )?;
        }
        Ok(())
    })?;

    // Cycle times (ms) of the periodic messages.
    writeln!(w, "BA_DEF_ BO_  \"GenMsgCycleTime\" INT 0 65535;")?;
    writeln!(w, "BA_DEF_DEF_  \"GenMsgCycleTime\" 0;")?;
    for_each_instance(topology, |inst| {
        if inst.spec.period_s > 0.0 {
            // Periods are whole milliseconds (1, 10, 100).
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let ms = (inst.spec.period_s * 1000.0).round() as u32;
            writeln!(w, "BA_ \"GenMsgCycleTime\" BO_ {} {ms};", inst.frame_id)?;
        }
        Ok(())
    })?;

    // Value tables of the enumerated signals.
    for_each_instance(topology, |inst| {
        for sig in inst.spec.signals.iter().filter(|s| !s.choices.is_empty()) {
            write!(w, "VAL_ {} {}", inst.frame_id, sig.name)?;
            for (code, name) in sig.choices.iter().rev() {
                write!(w, " {code} \"{name}\"")?;
            }
            writeln!(w, " ;")?;
        }
        Ok(())
    })?;

    // IEEE float signals.
    for_each_instance(topology, |inst| {
        for sig in inst.spec.signals {
            if matches!(sig.encoding, Encoding::F32 { .. }) {
                writeln!(w, "SIG_VALTYPE_ {} {} : 1;", inst.frame_id, sig.name)?;
            }
        }
        Ok(())
    })
}
