//! The RP arm on its guide as a CAN device: the independent `f64` plant ([`crate::plant`]),
//! joint-state and force-sensor frames out, torque commands in.
//!
//! Every sample k carries the 4-bit sequence number k mod 16 on the two `JointState` frames
//! and the `ForceReading`; the node answers with one `TorqueCommand` whose seq is that number.
//! The device records one row per control period with the columns of the in-process scenario
//! ([`rp_guide::COLUMNS`]; the controller-internal `lambda_fb`, `z`, `windup_hold` are NaN
//! here), so the same summary applies.
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use firmware::protocol::{
    CanFrame, ForceReading, ForceStatus, JointState, Message, Node as BusNode, Topology,
};
use hal_socketcan::CanBus;
use nalgebra::Vector2;

use super::Mode;
use crate::output::Table;
use crate::plant::Plant;
use crate::scenario::rp_guide::{self, RpGuideConfig, COLUMNS};
use crate::sensors::{Noise, Stage};

/// Counters of the plant device.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeviceStats {
    /// Samples published (each: two joint states and a force reading).
    pub samples: u64,
    /// Frames sent.
    pub tx_frames: u64,
    /// Frames received (all of them, also those not for the plant).
    pub rx_frames: u64,
    /// Torque commands applied.
    pub torques: u64,
    /// Torque commands that answered an older sample (ignored).
    pub stale_torques: u64,
    /// Realtime: periods whose torque did not arrive before the next sample was due.
    pub missed_deadlines: u64,
    /// Round-trip latency sample -> torque of every applied torque (us).
    pub latency_us: Vec<f64>,
}

/// The plant as a CAN device.
pub struct PlantDevice {
    bus: CanBus<CanFrame>,
    topology: Topology,
    cfg: RpGuideConfig,
    plant: Plant<2>,
    force: Option<Noise>,
    seq: u8,
    table: Table,
    stats: DeviceStats,
    last_meas: f64,
}

impl PlantDevice {
    /// The plant of `cfg` (its parameters with the mismatch) at q1(0) on the guide, with the
    /// scenario's initial tangent velocity, on `bus`.
    pub fn new(bus: CanBus<CanFrame>, topology: Topology, cfg: &RpGuideConfig) -> Result<Self> {
        let plant = rp_guide::initial_plant(cfg)?;
        let force = if cfg.force_noise > 0.0 || cfg.force_bias != 0.0 {
            Some(Noise::new(cfg.force_noise, cfg.force_bias, cfg.seed)?)
        } else {
            None
        };
        Ok(Self {
            bus,
            topology,
            cfg: *cfg,
            plant,
            force,
            seq: 0,
            table: Table::new(&COLUMNS),
            stats: DeviceStats::default(),
            last_meas: 0.0,
        })
    }

    /// The counters.
    pub fn stats(&self) -> &DeviceStats {
        &self.stats
    }

    /// The rows recorded so far and |h(q)| now.
    pub fn finish(self) -> (Table, f64, DeviceStats) {
        let h = self.plant.h().unwrap_or(f64::NAN).abs();
        (self.table, h, self.stats)
    }

    fn send(&mut self, node: BusNode, msg: Message) -> Result<()> {
        let f: CanFrame = self
            .topology
            .encode(node, &msg)
            .map_err(|e| anyhow::anyhow!("plant frame {msg:?}: {e}"))?;
        self.bus.transmit(&f)?;
        self.stats.tx_frames += 1;
        Ok(())
    }

    /// Publishes the current state as sample `seq`: two joint states, one force reading.
    #[allow(clippy::cast_possible_truncation)] // the wire is f32
    pub fn publish(&mut self) -> Result<()> {
        let (q, qd) = self.plant.state();
        let lambda = self.plant.lambda().context("the plant has no constraint")?;
        let meas = match &mut self.force {
            Some(n) => n.apply(lambda),
            None => lambda,
        };
        self.last_meas = meas;
        for i in 0..2u8 {
            let js = JointState {
                q: q[usize::from(i)] as f32,
                qdot: qd[usize::from(i)] as f32,
                seq: self.seq,
            };
            self.send(BusNode::Joint(i), Message::JointState(js))?;
        }
        let f = ForceReading {
            lambda_meas: meas as f32,
            status: ForceStatus::Ok,
            seq: self.seq,
        };
        self.send(BusNode::ForceSensor, Message::Force(f))?;
        self.stats.samples += 1;
        Ok(())
    }

    /// Waits until `deadline` for the torque answering the current sample.
    pub fn wait_torque(&mut self, deadline: Instant) -> Result<Option<Vector2<f64>>> {
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let Some(r) = self.bus.receive_timeout(left)? else {
                return Ok(None);
            };
            self.stats.rx_frames += 1;
            if let Ok((BusNode::Controller, Message::Torque(t))) = self.topology.decode(&r.frame) {
                if t.seq == self.seq {
                    let [t1, t2, _] = t.tau;
                    return Ok(Some(Vector2::new(f64::from(t1), f64::from(t2))));
                }
                self.stats.stale_torques += 1;
            }
            if left.is_zero() {
                return Ok(None);
            }
        }
    }

    /// Records the row of this period (as the in-process scenario does) and advances the
    /// plant by one control period under `tau` (zero-order hold); the next sample's seq.
    pub fn advance(&mut self, tau: &Vector2<f64>) -> Result<()> {
        let mut row = [f64::NAN; COLUMNS.len()];
        let (plant_part, controller_part) = row.split_at_mut(13);
        plant_part.copy_from_slice(&rp_guide::step_plant(&mut self.plant, &self.cfg, tau)?);
        // the controller's internals are not on the bus: lambda_meas only
        if let Some(m) = controller_part.first_mut() {
            *m = self.last_meas;
        }
        self.table.push(&row)?;
        self.seq = firmware::protocol::next_seq(self.seq, 4);
        Ok(())
    }

    /// Runs `ticks` control periods in `mode`. Lockstep: publish, wait (up to `timeout`) for
    /// the answer, apply it, advance. Realtime: publish every period on the wall clock, apply
    /// the answer if it came before the period's end, else hold the last torque (a missed
    /// deadline).
    pub fn run(&mut self, mode: Mode, ticks: usize, timeout: Duration) -> Result<()> {
        let period = Duration::from_secs_f64(self.cfg.t_c());
        let mut tau = Vector2::zeros();
        let mut next = Instant::now();
        for k in 0..ticks {
            if mode == Mode::Realtime {
                let now = Instant::now();
                if next > now {
                    std::thread::sleep(next - now);
                }
            }
            let sent = Instant::now();
            self.publish()?;
            let deadline = match mode {
                Mode::Lockstep => sent + timeout,
                Mode::Realtime => next + period,
            };
            match self.wait_torque(deadline)? {
                Some(t) => {
                    self.stats
                        .latency_us
                        .push(sent.elapsed().as_secs_f64() * 1e6);
                    self.stats.torques += 1;
                    tau = t;
                }
                None if mode == Mode::Lockstep => {
                    bail!(
                        "tick {k}: no torque for sample {} within {timeout:?}",
                        self.seq
                    )
                }
                None => self.stats.missed_deadlines += 1,
            }
            self.advance(&tau)?;
            next += period;
        }
        Ok(())
    }
}

/// `host-sim plant --device-only`: the plant of the scenario as devices only, at wall-clock
/// rate (realtime) for the scenario's duration, whatever the node's state (zero torque held
/// until it sends one); prints the device counters at the end.
pub fn run_device_only(s: &crate::cmd::hil::SessionArgs) -> Result<()> {
    let cfg = s.scenario.config()?;
    let topology = super::controller::topology(s.node_id)?;
    let mut device = PlantDevice::new(super::open(&s.iface)?, topology, &cfg)?;
    device.run(Mode::Realtime, cfg.ticks()?, Duration::ZERO)?;
    let st = device.stats();
    println!(
        "plant devices: {} samples, {} torques applied, {} missed deadlines",
        st.samples, st.torques, st.missed_deadlines
    );
    Ok(())
}
