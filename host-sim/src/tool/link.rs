//! One node on a SocketCAN interface, seen from the host: commands out (mode, set-point,
//! parameter get/set), answers and status in. Frames go through hal-socketcan and the
//! protocol crate's codec ([`Topology::encode`]/[`Topology::decode`]); no codec of its own.
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use firmware::config::Field;
use firmware::protocol::{
    CanFrame, Heartbeat, HostHeartbeat, Message, ModeCommand, ModeRequest, Node, NodeState,
    ParamAck, ParamGet, ParamResult, ParamSet, Setpoint, Topology,
};
use hal_socketcan::CanBus;

use super::interrupt::{interrupted, Interrupted};
use crate::hil::{controller, open};

/// Longest single wait on the socket, so Ctrl-C is seen within it.
const SLICE: Duration = Duration::from_millis(50);

/// A request (mode, parameter get/set) unanswered for this long is sent again, until the
/// timeout.
pub const RETRY: Duration = Duration::from_millis(500);

/// A received message of the node, with its arrival time.
#[derive(Debug, Clone, Copy)]
pub struct Seen {
    /// Which device sent it (the controller, a joint, the force sensor).
    pub from: Node,
    /// The message.
    pub msg: Message,
    /// When it arrived.
    pub at: Instant,
}

/// The host's end of the conversation with one controller node.
pub struct Link {
    bus: CanBus<CanFrame>,
    topology: Topology,
    node_id: u8,
    /// How long to wait for an answer (`ParamAck`, a heartbeat).
    pub timeout: Duration,
}

impl Link {
    /// Opens `iface` for the controller at `node_id` (the default topology's joints and force
    /// sensor around it).
    pub fn open(iface: &str, node_id: u8, timeout: Duration) -> Result<Self> {
        Ok(Self {
            bus: open(iface)?,
            topology: controller::topology(node_id)?,
            node_id,
            timeout,
        })
    }

    /// Receives only the controller's frames (a kernel filter on the socket, CAN_RAW_FILTER):
    /// a host that only talks to the node then never queues the joints' 1 kHz traffic
    /// behind its answers.
    pub fn only_controller(&self) -> Result<()> {
        use socketcan::{CanFilter, SocketOptions};
        let id = u32::from(self.node_id) << 5;
        let mask = 0x7E0 | socketcan::id::CAN_EFF_FLAG | socketcan::id::CAN_RTR_FLAG;
        self.bus
            .socket()
            .set_filters(&[CanFilter::new(id, mask)])
            .context("setting the CAN filter")
    }

    /// The node id.
    pub fn node_id(&self) -> u8 {
        self.node_id
    }

    /// Sends one message to the controller.
    pub fn send(&mut self, msg: Message) -> Result<()> {
        let f: CanFrame = self
            .topology
            .encode(Node::Controller, &msg)
            .map_err(|e| anyhow::anyhow!("cannot encode {}: {e}", msg.spec().name))?;
        Ok(self.bus.transmit(&f)?)
    }

    /// The next message of this node's bus (controller, joints, force sensor) within `wait`;
    /// `Ok(None)` on timeout; [`Interrupted`] after Ctrl-C. Frames that do not decode are
    /// skipped.
    pub fn next(&mut self, wait: Duration) -> Result<Option<Seen>> {
        let deadline = Instant::now() + wait;
        loop {
            if interrupted() {
                return Err(Interrupted.into());
            }
            let left = deadline.saturating_duration_since(Instant::now());
            let Some(r) = self.bus.receive_timeout(left.min(SLICE))? else {
                if left.is_zero() {
                    return Ok(None);
                }
                continue;
            };
            if let Ok((from, msg)) = self.topology.decode(&r.frame) {
                if let (Node::Controller, Message::Heartbeat(h)) = (from, &msg) {
                    // the host heartbeat (docs/safety.md: arming, the command timeout): every
                    // node heartbeat a listening tool sees is answered with its arm token, so
                    // `mode run` can arm and a node in Run keeps running while a tool listens
                    let _ = self.send(Message::HostHeartbeat(HostHeartbeat {
                        arm_token: h.arm_token,
                    }));
                }
                return Ok(Some(Seen {
                    from,
                    msg,
                    at: Instant::now(),
                }));
            }
        }
    }

    /// The first controller message within the timeout that `want` accepts.
    pub fn expect<T>(&mut self, want: impl FnMut(&Message) -> Option<T>) -> Result<Option<T>> {
        self.expect_within(self.timeout, want)
    }

    /// The first controller message within `wait` that `want` accepts.
    pub fn expect_within<T>(
        &mut self,
        wait: Duration,
        mut want: impl FnMut(&Message) -> Option<T>,
    ) -> Result<Option<T>> {
        let deadline = Instant::now() + wait;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let Some(s) = self.next(left)? else {
                return Ok(None);
            };
            if s.from == Node::Controller {
                if let Some(t) = want(&s.msg) {
                    return Ok(Some(t));
                }
            }
            if left.is_zero() {
                return Ok(None);
            }
        }
    }

    /// The node's next heartbeat; an error naming the node when none comes.
    pub fn heartbeat(&mut self) -> Result<Heartbeat> {
        self.expect(|m| match m {
            Message::Heartbeat(h) => Some(*h),
            _ => None,
        })?
        .with_context(|| {
            format!(
                "no heartbeat from node {} within {:?} (is it on the bus? `robot-tool scan`)",
                self.node_id, self.timeout
            )
        })
    }

    /// Requests `request` and waits until the heartbeat shows `want` (`None`: any state);
    /// the state reached.
    pub fn mode(&mut self, request: ModeRequest, want: Option<NodeState>) -> Result<NodeState> {
        let deadline = Instant::now() + self.timeout;
        let (mut last, mut beats) = (None, 0);
        // a heartbeat already on its way may predate the request: wait for the state (or,
        // with no state wanted, for the second heartbeat); the request is repeated every
        // RETRY (a receive queue that overflowed may have lost it; requests are idempotent)
        'send: while Instant::now() < deadline {
            self.send(Message::Mode(ModeCommand { request }))?;
            let resend = Instant::now() + RETRY;
            while Instant::now() < resend.min(deadline) {
                let left = resend
                    .min(deadline)
                    .saturating_duration_since(Instant::now());
                let Some(h) = self.expect_within(left, |m| match m {
                    Message::Heartbeat(h) => Some(*h),
                    _ => None,
                })?
                else {
                    continue 'send;
                };
                last = Some(h);
                beats += 1;
                match want {
                    Some(w) if h.state == w => return Ok(h.state),
                    None if beats >= 2 => return Ok(h.state),
                    _ => {}
                }
            }
        }
        match (last, want) {
            (Some(h), Some(w)) => bail!(
                "node {} is in {:?} (fault {:?}), not {w:?}, after {request:?}{}",
                self.node_id,
                h.state,
                h.fault,
                hint(request, h.state)
            ),
            (Some(h), None) => Ok(h.state),
            (None, _) => bail!(
                "no heartbeat from node {} within {:?} after {request:?}",
                self.node_id,
                self.timeout
            ),
        }
    }

    /// Puts the node in Config from Init, Stopped or Config (Run and Fault need an explicit
    /// stop or clear-fault first: the tool does not take a running arm out of Run by itself).
    pub fn enter_config(&mut self) -> Result<()> {
        let h = self.heartbeat()?;
        match h.state {
            NodeState::Config => Ok(()),
            NodeState::Run => bail!(
                "node {} is in Run: `robot-tool mode stop` first (parameters change in Config only)",
                self.node_id
            ),
            NodeState::Fault => bail!(
                "node {} is faulted ({:?}): `robot-tool mode clear-fault` first",
                self.node_id,
                h.fault
            ),
            _ => self.mode(ModeRequest::Config, Some(NodeState::Config)).map(|_| ()),
        }
    }

    /// Sends the set-point (u_d, lambda_d) of the hybrid law (19)/(24).
    pub fn setpoint(&mut self, u_d: f32, lambda_d: f32) -> Result<()> {
        self.send(Message::Setpoint(Setpoint { u_d, lambda_d }))
    }

    /// Sends `msg` (through `send`) and waits for the `ParamAck` of `id`, sending again every
    /// [`RETRY`] until the timeout (a lost frame; get and set are idempotent).
    fn ack(
        &mut self,
        id: u16,
        what: &str,
        mut send: impl FnMut(&mut Self) -> Result<()>,
    ) -> Result<ParamAck> {
        let deadline = Instant::now() + self.timeout;
        while Instant::now() < deadline {
            send(self)?;
            let wait = RETRY.min(deadline.saturating_duration_since(Instant::now()));
            if let Some(a) = self.expect_within(wait, |m| match m {
                Message::ParamAck(a) if a.param_id == id => Some(*a),
                _ => None,
            })? {
                return Ok(a);
            }
        }
        bail!(
            "no ParamAck for {what} from node {} within {:?}",
            self.node_id,
            self.timeout
        )
    }

    /// Reads `field` from the node.
    pub fn get(&mut self, field: &Field) -> Result<f32> {
        let a = self.ack(field.id, field.name, |l| {
            l.send(Message::ParamGet(ParamGet { param_id: field.id }))
        })?;
        if a.result != ParamResult::Ok {
            bail!(
                "node {} refused to read {}: {:?}",
                self.node_id,
                field.name,
                a.result
            );
        }
        Ok(a.value)
    }

    /// Writes `field` = `value`; the node's answer (its value after the write) or an error
    /// with the reason.
    pub fn set(&mut self, field: &Field, value: f32) -> Result<f32> {
        let a = self.ack(field.id, field.name, |l| {
            l.send(Message::ParamSet(ParamSet {
                param_id: field.id,
                value,
            }))
            .or_else(|e| {
                // a value the encoder refuses (NaN, |v| > 1e6): send its bits anyway, so the
                // node's own answer (NotFinite, BeyondWire) is what the user sees
                l.send_raw_param_set(field.id, value).context(e)
            })
        })?;
        match a.result {
            ParamResult::Ok => Ok(a.value),
            r => bail!(
                "node {} refused {} = {value}: {r:?} ({}; range {})",
                self.node_id,
                field.name,
                reason(r),
                firmware::config::docs::Range(field)
            ),
        }
    }

    /// A `ParamSet` frame written byte by byte (for values the encoder refuses).
    fn send_raw_param_set(&mut self, id: u16, value: f32) -> Result<()> {
        use firmware::protocol::embedded_can::Frame as _;
        let mut d = [0u8; 6];
        d[..2].copy_from_slice(&id.to_le_bytes());
        d[2..].copy_from_slice(&value.to_bits().to_le_bytes());
        let nid = self
            .topology
            .node_id(Node::Controller)
            .context("controller id")?;
        let sid = firmware::protocol::compose_id(nid, firmware::protocol::table::cmd::PARAM_SET)
            .context("ParamSet id")?;
        let f = CanFrame::new(sid, &d).context("ParamSet frame")?;
        Ok(self.bus.transmit(&f)?)
    }

    /// `ConfigSave` (`erase` false) or `ConfigErase`: the node's `ParamAck` under
    /// `ack_id::CONFIG_SAVE`/`CONFIG_ERASE`; the value (stored values) or an error with the
    /// reason (`WrongState`, `NoStore`, `StoreFailed`, `StoreBusy`).
    pub fn store(&mut self, erase: bool) -> Result<f32> {
        use firmware::protocol::table::ack_id;
        use firmware::protocol::{ConfigErase, ConfigSave};
        let (id, what, msg) = if erase {
            (
                ack_id::CONFIG_ERASE,
                "config erase",
                Message::ConfigErase(ConfigErase),
            )
        } else {
            (
                ack_id::CONFIG_SAVE,
                "config save",
                Message::ConfigSave(ConfigSave),
            )
        };
        // (not repeated: a save is no idempotent request for the flash's wear)
        self.send(msg)?;
        let a = self
            .expect(|m| match m {
                Message::ParamAck(a) if a.param_id == id => Some(*a),
                _ => None,
            })?
            .with_context(|| {
                format!(
                    "no answer to {what} from node {} within {:?}",
                    self.node_id, self.timeout
                )
            })?;
        match a.result {
            ParamResult::Ok => Ok(a.value),
            r => bail!(
                "node {} refused {what}: {r:?} ({})",
                self.node_id,
                reason(r)
            ),
        }
    }

    /// Stops the node (Ctrl-C, end of `run`): one Stop request, no wait.
    pub fn stop_now(&mut self) -> Result<()> {
        self.send(Message::Mode(ModeCommand {
            request: ModeRequest::Stop,
        }))
    }
}

/// What a `ParamResult` means, for the error message.
pub fn reason(r: ParamResult) -> &'static str {
    // (codes added by later protocol versions fall to the last arm)
    #[allow(unreachable_patterns)]
    match r {
        ParamResult::Ok => "done",
        ParamResult::UnknownParam => "the node has no such parameter",
        ParamResult::OutOfRange => "outside the parameter's range, or refused by a combined check",
        ParamResult::ReadOnly => "read-only",
        ParamResult::WrongState => "parameters change in Config only (`robot-tool mode config`)",
        ParamResult::NotFinite => "not a finite number",
        ParamResult::BeyondWire => "beyond the wire's |value| <= 1e6",
        ParamResult::NoStore => "this node has no configuration store",
        ParamResult::StoreFailed => "the flash refused the write; the stored record is kept",
        ParamResult::StoreBusy => "another save or erase is still in progress",
        _ => "see the ParamAck result table of docs/protocol.md",
    }
}

/// Why a request may not have reached its state.
fn hint(request: ModeRequest, state: NodeState) -> &'static str {
    match (request, state) {
        (ModeRequest::Run, NodeState::Config | NodeState::Stopped) => {
            ": Run needs a set-point sent after the last Config or Stop (`robot-tool setpoint`)"
        }
        (_, NodeState::Fault) => ": the node is faulted (`robot-tool mode clear-fault`)",
        _ => "",
    }
}
