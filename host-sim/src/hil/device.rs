//! A robot's plant as a CAN device: the independent `f64` plant ([`crate::plant`]),
//! joint-state (and force-sensor) frames out, torque commands in.
//!
//! Every sample k carries the 4-bit sequence number k mod 16 on its `JointState` frames (and
//! the `ForceReading`); the node answers with one `TorqueCommand` whose seq is that number.
//! The device records one row per control period with the columns of the in-process scenario
//! (the same plant step, [`WirePlant::advance`]), so the same summary applies:
//! - [`RpPlant`]: the RP arm on its guide ([`rp_guide::COLUMNS`]; the controller-internal
//!   `lambda_fb`, `z`, `windup_hold` are NaN here), two joints and the force sensor;
//! - [`RrpPlant`]: the RRP arm ([`rrp::COLUMNS`]), three joints.
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use firmware::protocol::{
    CanFrame, ForceReading, ForceStatus, JointState, Message, Node as BusNode, Topology, MAX_JOINTS,
};
use hal_socketcan::CanBus;
use nalgebra::{Vector2, Vector3};

use super::Mode;
use crate::output::{Discard, RowSink, Table};
use crate::plant::Plant;
use crate::scenario::rp_guide::{self, RpGuideConfig};
use crate::scenario::rrp::{self, RrpConfig};
use crate::sensors::{Noise, Stage};

/// Counters of the plant device.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeviceStats {
    /// Samples published (each: the joint states and, with a sensor, a force reading).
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

/// One sample as the bus carries it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WireSample {
    /// (q, qdot) of each joint (the first [`WirePlant::joints`] entries are sent).
    pub joints: [(f32, f32); MAX_JOINTS],
    /// The force reading lambda_meas (N), for a robot with a sensor.
    pub force: Option<f32>,
}

/// A plant the device can play: what it publishes each period and how it advances.
pub trait WirePlant {
    /// Joints published (one `JointState` each).
    fn joints(&self) -> usize;
    /// Control period T_c (s).
    fn t_c(&self) -> f64;
    /// The sample of the current state (sensor models applied).
    fn sample(&mut self) -> Result<WireSample>;
    /// Hands this period's row (the in-process scenario's columns) to `rows` and advances the
    /// plant by one period under `tau` (zero-order hold).
    fn advance(&mut self, tau: &[f64; MAX_JOINTS], rows: &mut dyn RowSink) -> Result<()>;
    /// The plant's joint positions now.
    fn q(&self) -> Vec<f64>;
}

/// The RP arm on its guide (seed Ex. 3): two joints and the force sensor.
pub struct RpPlant {
    cfg: RpGuideConfig,
    plant: Plant<2>,
    force: Option<Noise>,
    last_meas: f64,
}

impl RpPlant {
    /// The plant of `cfg` (its parameters with the mismatch) at q1(0) on the guide, with the
    /// scenario's initial tangent velocity.
    pub fn new(cfg: &RpGuideConfig) -> Result<Self> {
        let plant = rp_guide::initial_plant(cfg)?;
        let force = if cfg.force_noise > 0.0 || cfg.force_bias != 0.0 {
            Some(Noise::new(cfg.force_noise, cfg.force_bias, cfg.seed)?)
        } else {
            None
        };
        Ok(Self {
            cfg: *cfg,
            plant,
            force,
            last_meas: 0.0,
        })
    }

    /// |h(q)| now (the guide constraint).
    pub fn h(&self) -> f64 {
        self.plant.h().unwrap_or(f64::NAN).abs()
    }
}

impl WirePlant for RpPlant {
    fn joints(&self) -> usize {
        2
    }

    fn t_c(&self) -> f64 {
        self.cfg.t_c()
    }

    #[allow(clippy::cast_possible_truncation)] // the wire is f32
    fn sample(&mut self) -> Result<WireSample> {
        let (q, qd) = self.plant.state();
        let lambda = self.plant.lambda().context("the plant has no constraint")?;
        let meas = match &mut self.force {
            Some(n) => n.apply(lambda),
            None => lambda,
        };
        self.last_meas = meas;
        Ok(WireSample {
            joints: [
                (q.x as f32, qd.x as f32),
                (q.y as f32, qd.y as f32),
                (0.0, 0.0),
            ],
            force: Some(meas as f32),
        })
    }

    fn advance(&mut self, tau: &[f64; MAX_JOINTS], rows: &mut dyn RowSink) -> Result<()> {
        let mut row = [f64::NAN; rp_guide::COLUMNS.len()];
        let (plant_part, controller_part) = row.split_at_mut(13);
        let tau = Vector2::new(tau[0], tau[1]);
        plant_part.copy_from_slice(&rp_guide::step_plant(&mut self.plant, &self.cfg, &tau)?);
        // the controller's internals are not on the bus: lambda_meas only
        if let Some(m) = controller_part.first_mut() {
            *m = self.last_meas;
        }
        rows.push(&row)
    }

    fn q(&self) -> Vec<f64> {
        self.plant.state().0.iter().copied().collect()
    }
}

/// The RRP arm in the vertical plane (seed Ex. 1): three joints, no sensor.
pub struct RrpPlant {
    t_c: f64,
    plant: Plant<3>,
    p0: Vector2<f64>,
}

impl RrpPlant {
    /// The plant of `cfg` at the scenario's initial state ([`rrp::initial_plant`]).
    pub fn new(cfg: &RrpConfig) -> Result<Self> {
        let (plant, p0) = rrp::initial_plant(cfg)?;
        Ok(Self {
            t_c: 1.0 / cfg.rate,
            plant,
            p0,
        })
    }
}

impl WirePlant for RrpPlant {
    fn joints(&self) -> usize {
        3
    }

    fn t_c(&self) -> f64 {
        self.t_c
    }

    #[allow(clippy::cast_possible_truncation)] // the wire is f32
    fn sample(&mut self) -> Result<WireSample> {
        let (q, qd) = self.plant.state();
        let mut joints = [(0.0, 0.0); MAX_JOINTS];
        for ((j, q), qd) in joints.iter_mut().zip(q.iter()).zip(qd.iter()) {
            *j = (*q as f32, *qd as f32);
        }
        Ok(WireSample {
            joints,
            force: None,
        })
    }

    fn advance(&mut self, tau: &[f64; MAX_JOINTS], rows: &mut dyn RowSink) -> Result<()> {
        let row = rrp::step_plant(&mut self.plant, &self.p0, self.t_c, &Vector3::from(*tau))?;
        rows.push(&row)
    }

    fn q(&self) -> Vec<f64> {
        self.plant.state().0.iter().copied().collect()
    }
}

/// The plant as a CAN device; each period's row goes to `rows` (a whole [`Table`] by default; a
/// HIL run streams them: `hil::session`).
pub struct PlantDevice<P, S = Table> {
    bus: CanBus<CanFrame>,
    topology: Topology,
    plant: P,
    seq: u8,
    rows: S,
    stats: DeviceStats,
    force_status: ForceStatus,
}

impl<P: WirePlant> PlantDevice<P> {
    /// `plant` on `bus`, keeping every row (columns `columns`) in a [`Table`].
    pub fn new(bus: CanBus<CanFrame>, topology: Topology, plant: P, columns: &[&str]) -> Self {
        Self::with_rows(bus, topology, plant, Table::new(columns))
    }
}

impl<P: WirePlant, S: RowSink> PlantDevice<P, S> {
    /// `plant` on `bus`, handing each period's row to `rows`.
    pub fn with_rows(bus: CanBus<CanFrame>, topology: Topology, plant: P, rows: S) -> Self {
        Self {
            bus,
            topology,
            plant,
            seq: 0,
            rows,
            stats: DeviceStats::default(),
            force_status: ForceStatus::Ok,
        }
    }

    /// The status the force sensor reports from the next sample on (`Ok` at first). Any other
    /// (an ADS1220 saturation: `Saturated`) is sent with `lambda_meas = 0`, as the board's
    /// `LocalForceBus` does (the saturated-sensor HIL case, docs/safety.md).
    pub fn set_force_status(&mut self, status: ForceStatus) {
        self.force_status = status;
    }

    /// The counters.
    pub fn stats(&self) -> &DeviceStats {
        &self.stats
    }

    /// The rows' sink, the plant and the counters.
    pub fn finish(self) -> (S, P, DeviceStats) {
        (self.rows, self.plant, self.stats)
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

    /// Publishes the current state as sample `seq`: the joint states, the force reading.
    pub fn publish(&mut self) -> Result<()> {
        let s = self.plant.sample()?;
        for (i, &(q, qdot)) in (0u8..).zip(s.joints.iter().take(self.plant.joints())) {
            let js = JointState {
                q,
                qdot,
                seq: self.seq,
            };
            self.send(BusNode::Joint(i), Message::JointState(js))?;
        }
        if let Some(lambda_meas) = s.force {
            let ok = self.force_status == ForceStatus::Ok;
            let f = ForceReading {
                lambda_meas: if ok { lambda_meas } else { 0.0 },
                status: self.force_status,
                seq: self.seq,
            };
            self.send(BusNode::ForceSensor, Message::Force(f))?;
        }
        self.stats.samples += 1;
        Ok(())
    }

    /// Waits until `deadline` for the torque answering the current sample.
    pub fn wait_torque(&mut self, deadline: Instant) -> Result<Option<[f64; MAX_JOINTS]>> {
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let Some(r) = self.bus.receive_timeout(left)? else {
                return Ok(None);
            };
            self.stats.rx_frames += 1;
            if let Ok((BusNode::Controller, Message::Torque(t))) = self.topology.decode(&r.frame) {
                if t.seq == self.seq {
                    return Ok(Some(t.tau.map(f64::from)));
                }
                self.stats.stale_torques += 1;
            }
            if left.is_zero() {
                return Ok(None);
            }
        }
    }

    /// Records the row of this period and advances the plant under `tau`; the next sample's
    /// seq.
    pub fn advance(&mut self, tau: &[f64; MAX_JOINTS]) -> Result<()> {
        self.plant.advance(tau, &mut self.rows)?;
        self.seq = firmware::protocol::next_seq(self.seq, 4);
        Ok(())
    }

    /// Runs `ticks` control periods in `mode`. Lockstep: publish, wait (up to `timeout`) for
    /// the answer, apply it, advance. Realtime: publish every period on the wall clock, apply
    /// the answer if it came before the period's end, else hold the last torque (a missed
    /// deadline).
    pub fn run(&mut self, mode: Mode, ticks: usize, timeout: Duration) -> Result<()> {
        let period = Duration::from_secs_f64(self.plant.t_c());
        let mut tau = [0.0; MAX_JOINTS];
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
pub fn run_device_only<S: super::session::HilScenario>(
    cfg: &S,
    iface: &str,
    node_id: u8,
) -> Result<()> {
    let topology = super::controller::topology(node_id)?;
    let (plant, _) = cfg.plant()?; // nothing recorded: the devices only
    let mut device = PlantDevice::with_rows(super::open(iface)?, topology, plant, Discard);
    device.run(Mode::Realtime, cfg.ticks()?, Duration::ZERO)?;
    let st = device.stats();
    println!(
        "plant devices: {} samples, {} torques applied, {} missed deadlines",
        st.samples, st.torques, st.missed_deadlines
    );
    Ok(())
}
