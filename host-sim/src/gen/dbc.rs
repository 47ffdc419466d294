//! DBC text generated from the protocol's message table for one robot ([`Profile`]: its joints
//! and their kinds, force sensor, telemetry), so every signal has one unit (rad or m by the
//! joint's kind). `docs/robot.dbc` (RP arm), `docs/robot-rrp.dbc` and `docs/robot-link.dbc`
//! are this output (`host-sim gen dbc --robot NAME`; a test fails when a committed file
//! differs). Every message is a standard-id CAN FD frame with bit-rate switch (`VFrameFormat`
//! `StandardCAN_FD`, `CANFD_BRS` 1; cantools reads them as FD frames).
//!
//! The `param_id` signal of `ParamSet`/`ParamGet`/`ParamAck` gets a value table of the
//! parameters the robot's node serves (wire id -> TOML name), read from the configuration
//! description ([`firmware::config`]: the node's section, then the robot's); the enumerated
//! signals (state, fault, request, ...) get the value tables of their protocol enums.
use core::fmt::{self, Write};

use firmware::config::{self, Section};
use firmware::protocol::spec::{Encoding, Endpoint, MessageSpec, SignalSpec};
use firmware::protocol::table::{FORCE_READING, PARAM_ACK, PARAM_GET, PARAM_SET, TELEMETRY};
use firmware::protocol::topology::{for_each_instance, Instance};
use firmware::protocol::{Node, Profile, Topology, PROTOCOL_VERSION};

/// DBC names of the joint devices, seed joint 1 first.
const JOINT_NAMES: [&str; 3] = ["Joint_1", "Joint_2", "Joint_3"];

/// Name of a bus participant; `joint` picks one joint device.
fn endpoint_name(e: Endpoint, joint: u8) -> &'static str {
    match e {
        Endpoint::Host => "Host",
        Endpoint::Controller => "Controller",
        Endpoint::Joints => JOINT_NAMES
            .get(usize::from(joint))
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

/// The instance is on `robot`'s bus: a joint it has, the force reading if it has a sensor, the
/// telemetry if it sends it, every other controller message.
pub fn on_bus(inst: &Instance, robot: &Profile) -> bool {
    match inst.node {
        Node::Joint(j) => j < robot.joint_count(),
        _ if core::ptr::eq(inst.spec, &FORCE_READING) => robot.force_sensor,
        _ if core::ptr::eq(inst.spec, &TELEMETRY) => robot.telemetry,
        _ => true,
    }
}

/// Calls `f` for every instance on `robot`'s bus under `topology`, in table order.
pub fn for_each_on_bus<E>(
    topology: &Topology,
    robot: &Profile,
    mut f: impl FnMut(Instance) -> Result<(), E>,
) -> Result<(), E> {
    for_each_instance(topology, |inst| {
        if on_bus(&inst, robot) {
            f(inst)
        } else {
            Ok(())
        }
    })
}

/// The unit of `sig` in `inst` for `robot` (`""` for a joint the robot does not have).
pub fn unit_of(sig: &SignalSpec, inst: &Instance, robot: &Profile) -> &'static str {
    let sender = match inst.node {
        Node::Joint(j) => Some(j),
        _ => None,
    };
    sig.unit.resolve(robot.joints, sender).unwrap_or("")
}

/// The described sections a controller node of `robot` serves, by wire id: the node's own
/// ([`config::NODE`]), then the robot's ([`config::ROBOTS`] under the profile's name).
pub fn param_sections(robot: &Profile) -> Vec<&'static Section> {
    let own = config::robot(robot.name).map_or(&[][..], |r| r.sections);
    core::iter::once(&config::NODE).chain(own).collect()
}

/// Whether `sig` of `spec` carries a parameter's wire id (named by the value table of the
/// configuration's rows rather than by `sig.choices`).
fn is_param_id(spec: &MessageSpec, sig: &SignalSpec) -> bool {
    sig.name == "param_id"
        && [&PARAM_SET, &PARAM_GET, &PARAM_ACK]
            .iter()
            .any(|m| core::ptr::eq(spec, *m))
}

/// Writes the value table of a parameter-id signal: every row of `params` as
/// `id "name"`, highest id first (the order of the other tables).
fn write_param_table<W: Write>(w: &mut W, params: &[&Section]) -> fmt::Result {
    let mut rows: Vec<(u16, &str)> = params
        .iter()
        .flat_map(|s| s.fields.iter().map(|f| (f.id, f.name)))
        .collect();
    rows.sort_unstable_by(|a, b| b.cmp(a));
    for (id, name) in rows {
        write!(w, " {id} \"{name}\"")?;
    }
    Ok(())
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
enum Num {
    /// Scale (quantum).
    Scale,
    /// Offset.
    Offset,
    /// Lowest physical value.
    Min,
    /// Highest physical value.
    Max,
}

/// Writes a signal's scale, offset, min and max (exact decimals for scaled integers) with
/// `seps` between them: the DBC's `(scale,offset) [min|max]`, the docs table's cells.
pub fn write_signal_numbers<W: Write>(w: &mut W, sig: &SignalSpec, seps: [&str; 3]) -> fmt::Result {
    write_num(w, sig, Num::Scale)?;
    for (sep, what) in seps.into_iter().zip([Num::Offset, Num::Min, Num::Max]) {
        w.write_str(sep)?;
        write_num(w, sig, what)?;
    }
    Ok(())
}

fn write_receivers<W: Write>(w: &mut W, spec: &MessageSpec, robot: &Profile) -> fmt::Result {
    let mut first = true;
    for &r in spec.receivers {
        let n = match r {
            Endpoint::Joints => robot.joint_count(),
            Endpoint::ForceSensor if !robot.force_sensor => 0,
            _ => 1,
        };
        for j in 0..n {
            if !first {
                w.write_char(',')?;
            }
            first = false;
            w.write_str(endpoint_name(r, j))?;
        }
    }
    if first {
        w.write_str("Vector__XXX")?;
    }
    Ok(())
}

const NS: &str =
    "NS_ :\n\tNS_DESC_\n\tCM_\n\tBA_DEF_\n\tBA_\n\tVAL_\n\tCAT_DEF_\n\tCAT_\n\tFILTER\n\
\tBA_DEF_DEF_\n\tEV_DATA_\n\tENVVAR_DATA_\n\tSGTYPE_\n\tSGTYPE_VAL_\n\tBA_DEF_SGTYPE_\n\
\tBA_SGTYPE_\n\tSIG_TYPE_REF_\n\tVAL_TABLE_\n\tSIG_GROUP_\n\tSIG_VALTYPE_\n\tSIGTYPE_VALTYPE_\n\
\tBO_TX_BU_\n\tBA_DEF_REL_\n\tBA_REL_\n\tBA_DEF_DEF_REL_\n\tBU_SG_REL_\n\tBU_EV_REL_\n\
\tBU_BO_REL_\n\tSG_MUL_VAL_\n";

/// The `VFrameFormat` choices (Vector's enumeration; 14 = `StandardCAN_FD`).
const VFRAME_FORMATS: &str = "\"StandardCAN\",\"ExtendedCAN\",\"reserved\",\"J1939PG\",\
\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\
\"reserved\",\"reserved\",\"reserved\",\"StandardCAN_FD\",\"ExtendedCAN_FD\"";

/// Writes the DBC of the message set on `robot`'s bus under `topology`; `params` are the
/// described sections whose rows name the parameter ids ([`param_sections`] for the robot).
pub fn write_dbc<W: Write>(
    w: &mut W,
    topology: &Topology,
    robot: &Profile,
    params: &[&Section],
) -> fmt::Result {
    writeln!(
        w,
        "VERSION \"robot-can protocol {PROTOCOL_VERSION}, {}\"\n\n",
        robot.name
    )?;
    writeln!(w, "{NS}")?;
    writeln!(w, "BS_:\n")?;
    w.write_str("BU_: Host Controller")?;
    for n in JOINT_NAMES.iter().take(usize::from(robot.joint_count())) {
        write!(w, " {n}")?;
    }
    if robot.force_sensor {
        w.write_str(" ForceSensor")?;
    }
    writeln!(w, "\n\n")?;

    // Messages and signals.
    for_each_on_bus(topology, robot, |inst| {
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
            write_signal_numbers(w, sig, [",", ") [", "|"])?;
            write!(w, "] \"{}\" ", unit_of(sig, &inst, robot))?;
            write_receivers(w, inst.spec, robot)?;
            w.write_char('\n')?;
        }
        w.write_char('\n')
    })?;
    w.write_char('\n')?;

    // Comments.
    writeln!(
        w,
        "CM_ \"robot-can protocol {PROTOCOL_VERSION} for the {}: CAN FD, 1 Mbit/s arbitration, \
         5 Mbit/s data (BRS), 11-bit ids node_id << 5 | cmd\";",
        robot.title
    )?;
    for_each_on_bus(topology, robot, |inst| {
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

    // Attributes: the bus type, each message's frame format and bit-rate switch, the cycle
    // times (ms) of the periodic messages.
    writeln!(w, "BA_DEF_  \"BusType\" STRING ;")?;
    writeln!(w, "BA_DEF_ BO_  \"VFrameFormat\" ENUM  {VFRAME_FORMATS};")?;
    writeln!(w, "BA_DEF_ BO_  \"CANFD_BRS\" ENUM  \"0\",\"1\";")?;
    writeln!(w, "BA_DEF_ BO_  \"GenMsgCycleTime\" INT 0 65535;")?;
    writeln!(w, "BA_DEF_DEF_  \"BusType\" \"CAN FD\";")?;
    writeln!(w, "BA_DEF_DEF_  \"VFrameFormat\" \"StandardCAN_FD\";")?;
    writeln!(w, "BA_DEF_DEF_  \"CANFD_BRS\" \"1\";")?;
    writeln!(w, "BA_DEF_DEF_  \"GenMsgCycleTime\" 0;")?;
    writeln!(w, "BA_ \"BusType\" \"CAN FD\";")?;
    for_each_on_bus(topology, robot, |inst| {
        writeln!(w, "BA_ \"VFrameFormat\" BO_ {} 14;", inst.frame_id)?;
        writeln!(w, "BA_ \"CANFD_BRS\" BO_ {} 1;", inst.frame_id)?;
        if inst.spec.period_s > 0.0 {
            // Periods are whole milliseconds (1, 10, 100).
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let ms = (inst.spec.period_s * 1000.0).round() as u32;
            writeln!(w, "BA_ \"GenMsgCycleTime\" BO_ {} {ms};", inst.frame_id)?;
        }
        Ok(())
    })?;

    // Value tables of the enumerated signals and of the parameter ids.
    for_each_on_bus(topology, robot, |inst| {
        for sig in inst.spec.signals {
            if is_param_id(inst.spec, sig) {
                write!(w, "VAL_ {} {}", inst.frame_id, sig.name)?;
                write_param_table(w, params)?;
            } else if !sig.choices.is_empty() {
                write!(w, "VAL_ {} {}", inst.frame_id, sig.name)?;
                for (code, name) in sig.choices.iter().rev() {
                    write!(w, " {code} \"{name}\"")?;
                }
            } else {
                continue;
            }
            writeln!(w, " ;")?;
        }
        Ok(())
    })?;

    // IEEE float signals.
    for_each_on_bus(topology, robot, |inst| {
        for sig in inst.spec.signals {
            if matches!(sig.encoding, Encoding::F32 { .. }) {
                writeln!(w, "SIG_VALTYPE_ {} {} : 1;", inst.frame_id, sig.name)?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use firmware::config::{Field, Kind};
    use firmware::protocol::profile::RP;
    use firmware::protocol::PROFILES;

    use super::*;

    /// The `param_id` value tables of a DBC text, read back from its `VAL_` lines: one map
    /// (id -> name) per message that has one, by frame id.
    fn param_tables(dbc: &str) -> BTreeMap<u32, BTreeMap<u16, String>> {
        let mut out = BTreeMap::new();
        for line in dbc.lines() {
            let Some(rest) = line.strip_prefix("VAL_ ") else {
                continue;
            };
            let mut words = rest.splitn(3, ' ');
            let (Some(frame), Some("param_id"), Some(body)) =
                (words.next(), words.next(), words.next())
            else {
                continue;
            };
            let mut table = BTreeMap::new();
            for pair in body
                .trim_end_matches(" ;")
                .split('"')
                .collect::<Vec<_>>()
                .chunks(2)
            {
                if let [id, name] = pair {
                    table.insert(id.trim().parse().unwrap(), (*name).to_owned());
                }
            }
            out.insert(frame.parse().unwrap(), table);
        }
        out
    }

    #[test]
    fn every_robot_names_its_node_and_robot_parameter_ids() {
        for robot in PROFILES {
            let desc = config::robot(robot.name)
                .unwrap_or_else(|| panic!("no configuration description for {}", robot.name));
            let mut dbc = String::new();
            write_dbc(&mut dbc, &Topology::DEFAULT, robot, &param_sections(robot)).unwrap();
            let tables = param_tables(&dbc);
            // ParamSet, ParamGet, ParamAck
            assert_eq!(tables.len(), 3, "{}: {tables:?}", robot.name);
            let want: BTreeMap<u16, String> = config::NODE
                .fields
                .iter()
                .chain(desc.sections.iter().flat_map(|s| s.fields.iter()))
                .map(|f| (f.id, f.name.to_owned()))
                .collect();
            for t in tables.values() {
                assert_eq!(*t, want, "{}", robot.name);
            }
        }
    }

    /// A row added to a described section (here a test-only one) shows up in the DBC's
    /// parameter-id value tables without touching the writer.
    #[test]
    fn a_row_added_in_one_place_shows_in_the_dbc() {
        static ADDED: [Field; 1] = [Field {
            name: "b",
            id: 0x0025,
            unit: "N m s",
            min: 0.0,
            min_open: false,
            max: 100.0,
            default: 0.05,
            kind: Kind::Real,
            doc: &["Viscous friction b of joint 1 (the added row)."],
        }];
        let extended = Section {
            name: "test.extended",
            title: "Test",
            fields: &ADDED,
        };
        let mut params = param_sections(&RP);
        let mut before = String::new();
        write_dbc(&mut before, &Topology::DEFAULT, &RP, &params).unwrap();
        params.push(&extended);
        let mut after = String::new();
        write_dbc(&mut after, &Topology::DEFAULT, &RP, &params).unwrap();
        let (before, after) = (param_tables(&before), param_tables(&after));
        assert_eq!(after.len(), 3);
        for (frame, t) in &after {
            assert_eq!(
                t.get(&0x0025).map(String::as_str),
                Some("b"),
                "frame {frame}"
            );
            assert!(!before[frame].contains_key(&0x0025));
            assert_eq!(t.len(), before[frame].len() + 1);
            // the RP rows are still there, T_c at its v1 id
            assert_eq!(t.get(&0x0010).map(String::as_str), Some("T_c"));
        }
    }
}
