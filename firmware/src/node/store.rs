//! The node's side of the configuration store ([`crate::persist`]): `ConfigSave` /
//! `ConfigErase` become a pending [`StoreRequest`] that the driver carries out after the tick
//! (`persist::service`: the node itself never touches the flash), the answer goes out as a
//! `ParamAck`, and a stored record is loaded through the normal set path.
use embedded_can::nb::Can;

use super::{watchdog_us, Clock, ControllerNode, ForceInput, NodeConfig, Robot, MAX_WATCHDOG_MS};
use crate::config::{id_of, Described};
use crate::persist::MAX_VALUES;
use crate::protocol::table::ack_id;
use crate::protocol::{FaultCode, Message, NodeState, ParamResult};

/// A store operation the node was asked for over CAN.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StoreRequest {
    /// `ConfigSave`: store the configuration in force.
    Save,
    /// `ConfigErase`: forget the stored configuration.
    Erase,
}

impl StoreRequest {
    /// The `ParamAck.param_id` of the answer.
    pub const fn ack_id(self) -> u16 {
        match self {
            Self::Save => ack_id::CONFIG_SAVE,
            Self::Erase => ack_id::CONFIG_ERASE,
        }
    }
}

/// The node's link to a store: whether one is attached, and the request waiting for it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StoreLink {
    attached: bool,
    pending: Option<StoreRequest>,
}

impl<B, C, R, F> ControllerNode<B, C, R, F>
where
    B: Can,
    C: Clock,
    R: Robot,
    F: ForceInput,
{
    /// A `ConfigSave` or `ConfigErase` (any other message: ignored) from the host: pending for
    /// the store in Config, refused at once otherwise (`WrongState`, `NoStore` on a node
    /// without one, `StoreBusy` while another request waits).
    pub(super) fn on_store_message(&mut self, msg: &Message) {
        let request = match msg {
            Message::ConfigSave(_) => StoreRequest::Save,
            Message::ConfigErase(_) => StoreRequest::Erase,
            _ => return,
        };
        let refused = if !self.store.attached {
            Some(ParamResult::NoStore)
        } else if self.state != NodeState::Config {
            Some(ParamResult::WrongState)
        } else if self.store.pending.is_some() {
            Some(ParamResult::StoreBusy)
        } else {
            None
        };
        match refused {
            Some(r) => self.ack(request.ack_id(), 0.0, r),
            None => self.store.pending = Some(request),
        }
    }

    /// Tells the node a store serves it (`persist::boot` does): save and erase are accepted.
    pub fn attach_store(&mut self) {
        self.store.attached = true;
    }

    /// The request waiting for the store, taken (answer it with [`Self::store_done`]).
    pub fn take_store_request(&mut self) -> Option<StoreRequest> {
        self.store.pending.take()
    }

    /// Answers `request`: `ParamAck` `Ok` with the number of values stored, or the refusal.
    pub fn store_done(&mut self, request: StoreRequest, result: Result<usize, ParamResult>) {
        match result {
            #[allow(clippy::cast_precision_loss)] // at most MAX_VALUES
            Ok(n) => self.ack(request.ack_id(), n as f32, ParamResult::Ok),
            Err(r) => self.ack(request.ack_id(), 0.0, r),
        }
    }

    /// Calls `f(id, value)` for every row of the node's and the robot's descriptions, in
    /// description order (what `ConfigSave` stores).
    pub fn for_each_value(&self, mut f: impl FnMut(u16, f32)) {
        let robot = R::FIELDS.iter().flat_map(|s| s.iter());
        for field in NodeConfig::FIELDS.iter().chain(robot) {
            if let Some(v) = self.param(field.id) {
                f(field.id, v);
            }
        }
    }

    /// Sets stored values through the normal set path, all or none (in Init or Config): the
    /// node's rows one by one on a copy, the robot's in one `Robot::set_params` (its combined
    /// checks), then the watchdog bound; on refusal nothing changes. Returns the first refused
    /// id and why (`UnknownParam` for an id neither description has).
    pub fn load_values(&mut self, items: &[(u16, f32)]) -> Result<(), (u16, ParamResult)> {
        if !matches!(self.state, NodeState::Init | NodeState::Config) {
            return Err((0, ParamResult::WrongState));
        }
        let mut cfg = self.cfg;
        let mut robot_items = heapless::Vec::<(u16, f32), MAX_VALUES>::new();
        for &(id, v) in items {
            if NodeConfig::field(id).is_some() {
                cfg.set(id, v).map_err(|e| (id, e.into()))?;
            } else {
                robot_items
                    .push((id, v))
                    .map_err(|_| (id, ParamResult::OutOfRange))?;
            }
        }
        // the robot's values before, to restore them should the watchdog bound refuse
        let mut before = heapless::Vec::<(u16, f32), MAX_VALUES>::new();
        for field in R::FIELDS.iter().flat_map(|s| s.iter()) {
            if let Some(v) = self.robot.param(field.id) {
                let _ = before.push((field.id, v));
            }
        }
        self.robot.set_params(&robot_items)?;
        if watchdog_us(self.robot.period_s(), cfg.watchdog_periods) > MAX_WATCHDOG_MS * 1000 {
            // (the values before were in force, so the robot takes them back)
            let _ = self.robot.set_params(&before);
            return Err((
                id_of(NodeConfig::FIELDS, "watchdog_periods"),
                ParamResult::OutOfRange,
            ));
        }
        self.cfg = cfg;
        Ok(())
    }

    /// The stored configuration was refused at boot: latch `fault` (the defaults stay).
    pub fn refuse_stored(&mut self, fault: FaultCode) {
        self.trip(fault);
    }
}
