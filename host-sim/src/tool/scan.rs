//! `scan`: every controller node on the bus, from its heartbeats (id, state, fault, protocol
//! version, refused-frame counters), whatever its node id and protocol version; `status`: one
//! node's heartbeat and, in Run, its latest telemetry and torques.
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use firmware::protocol::embedded_can::{Frame, Id};
use firmware::protocol::table::{cmd, HEARTBEAT};
use firmware::protocol::{split_id, CanFrame, Heartbeat, Message, PROTOCOL_VERSION};
use hal_socketcan::CanBus;

use super::interrupt::{interrupted, Interrupted};
use super::link::Link;
use crate::hil::open;

/// What one node's heartbeats said.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    /// Node id (upper 6 bits of the heartbeat's id).
    pub node_id: u8,
    /// The protocol version byte it sends.
    pub version: u8,
    /// The heartbeat, when it speaks this tool's protocol version (else it cannot be read).
    pub heartbeat: Option<Heartbeat>,
    /// Heartbeats seen.
    pub beats: u32,
}

/// The heartbeat of a frame, if it is one (any node id): (node id, version, decoded).
pub fn heartbeat_of(f: &CanFrame) -> Option<(u8, u8, Option<Heartbeat>)> {
    let Id::Standard(id) = f.id() else {
        return None;
    };
    let (node, c) = split_id(id);
    if c != cmd::HEARTBEAT || f.data().len() != usize::from(HEARTBEAT.dlc) {
        return None;
    }
    let version = *f.data().first()?;
    let hb = match Message::decode_data(c, f.data()) {
        Some(Ok(Message::Heartbeat(h))) => Some(h),
        _ => None,
    };
    Some((node.get(), version, hb))
}

/// Listens on `iface` for `time` and lists the nodes whose heartbeats it heard.
pub fn scan(iface: &str, time: Duration) -> Result<Vec<Found>> {
    let mut bus: CanBus<CanFrame> = open(iface)?;
    {
        // heartbeats only (any node id), so the joints' traffic never queues up
        use socketcan::{CanFilter, SocketOptions};
        let mask = 0x01F | socketcan::id::CAN_EFF_FLAG | socketcan::id::CAN_RTR_FLAG;
        bus.socket()
            .set_filters(&[CanFilter::new(u32::from(cmd::HEARTBEAT), mask)])
            .context("setting the CAN filter")?;
    }
    let deadline = Instant::now() + time;
    let mut found: BTreeMap<u8, Found> = BTreeMap::new();
    loop {
        if interrupted() {
            return Err(Interrupted.into());
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            break;
        }
        let Some(r) = bus.receive_timeout(left.min(Duration::from_millis(50)))? else {
            continue;
        };
        if let Some((node_id, version, hb)) = heartbeat_of(&r.frame) {
            let e = found.entry(node_id).or_insert(Found {
                node_id,
                version,
                heartbeat: None,
                beats: 0,
            });
            e.version = version;
            e.beats += 1;
            if hb.is_some() {
                e.heartbeat = hb;
            }
        }
    }
    Ok(found.into_values().collect())
}

/// The table `scan` prints.
pub fn scan_table(found: &[Found]) -> String {
    let mut s = String::from("node  state    fault       protocol  refused (len id ver val)\n");
    for f in found {
        match &f.heartbeat {
            Some(h) => {
                let e = h.errors;
                s.push_str(&format!(
                    "{:<5} {:<8} {:<11} {:<9} {} {} {} {}\n",
                    f.node_id,
                    format!("{:?}", h.state),
                    format!("{:?}", h.fault),
                    f.version,
                    e.length,
                    e.unknown_id,
                    e.version,
                    e.value
                ));
            }
            None => s.push_str(&format!(
                "{:<5} {:<8} {:<11} {:<9} (speaks protocol {}, this tool {PROTOCOL_VERSION})\n",
                f.node_id, "?", "?", f.version, f.version
            )),
        }
    }
    if found.is_empty() {
        s.push_str("(no heartbeat heard)\n");
    }
    s
}

/// `status`: the node's heartbeat, then what it sent for `time` (telemetry, torque).
pub fn status(link: &mut Link, time: Duration) -> Result<String> {
    let h = link.heartbeat()?;
    let e = h.errors;
    let mut s = format!(
        "node {}: state {:?}, fault {:?}, protocol {PROTOCOL_VERSION}, heartbeat seq {}\n\
         refused frames: length {}, unknown id {}, version {}, value {}\n",
        link.node_id(),
        h.state,
        h.fault,
        h.seq,
        e.length,
        e.unknown_id,
        e.version,
        e.value
    );
    let deadline = Instant::now() + time;
    let (mut tel, mut tau, mut torques) = (None, None, 0u32);
    while let Some(seen) = link.next(deadline.saturating_duration_since(Instant::now()))? {
        match seen.msg {
            Message::Telemetry(t) => tel = Some(t),
            Message::Torque(t) => {
                tau = Some(t);
                torques += 1;
            }
            _ => {}
        }
        if Instant::now() >= deadline {
            break;
        }
    }
    if let Some(t) = tel {
        s.push_str(&format!(
            "telemetry: u {:.5} m/s, e_u {:.5} m/s, lambda {:.3} N, e_lambda {:.3} N, saturated {:#06b}\n",
            t.u, t.e_u, t.lambda, t.e_lambda, t.saturated
        ));
    }
    if let Some(t) = tau {
        s.push_str(&format!(
            "torque commands: {torques} in {:.1} s, last tau = [{:.3}, {:.3}, {:.3}] (seq {})\n",
            time.as_secs_f64(),
            t.tau[0],
            t.tau[1],
            t.tau[2],
            t.seq
        ));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use firmware::protocol::{compose_id, ErrorCounters, FaultCode, NodeId, NodeState};

    fn heartbeat_frame(node: u8, version: u8) -> CanFrame {
        let hb = Heartbeat {
            state: NodeState::Config,
            fault: FaultCode::None,
            arm_token: 7,
            warnings: 0,
            ident_state: firmware::protocol::LinkIdentState::Idle,
            errors: ErrorCounters {
                length: 1,
                unknown_id: 2,
                version: 3,
                value: 4,
            },
            seq: 9,
        };
        let t = crate::hil::controller::topology(node).unwrap();
        let f: CanFrame = t
            .encode(
                firmware::protocol::Node::Controller,
                &Message::Heartbeat(hb),
            )
            .unwrap();
        let mut d = f.data().to_vec();
        d[0] = version;
        CanFrame::new(f.id(), &d).unwrap()
    }

    #[test]
    fn a_heartbeat_is_read_at_any_node_id_and_another_version_is_named() {
        let (id, v, hb) = heartbeat_of(&heartbeat_frame(5, PROTOCOL_VERSION)).unwrap();
        assert_eq!((id, v), (5, PROTOCOL_VERSION));
        let hb = hb.unwrap();
        assert_eq!(
            (hb.state, hb.errors.value, hb.seq),
            (NodeState::Config, 4, 9)
        );
        let (id, v, hb) = heartbeat_of(&heartbeat_frame(7, PROTOCOL_VERSION + 1)).unwrap();
        assert_eq!((id, v, hb), (7, PROTOCOL_VERSION + 1, None));
        let table = scan_table(&[Found {
            node_id: 7,
            version: v,
            heartbeat: None,
            beats: 1,
        }]);
        assert!(table.contains("speaks protocol 3"), "{table}");
        // not a heartbeat: a ParamAck id
        let sid = compose_id(NodeId::new(1).unwrap(), cmd::PARAM_ACK).unwrap();
        assert!(heartbeat_of(&CanFrame::new(sid, &[0; 7]).unwrap()).is_none());
    }
}
