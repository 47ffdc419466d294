//! The payload link (seed Ex. 2) over the bus: the node identifies the payload (`LinkCommand`
//! `Identify` on its exciting trajectory), then switches its feedforward to it (`Apply`); the
//! independent f64 link plant is the CAN device, with the sensor and torque noise of the
//! in-process run ([`crate::ident::node_run`], the same [`LinkPlantSim`] and noise sequence).
//!
//! What the host reads over the wire: the node's last `LinkIdent` (estimates, standard errors,
//! state, verdict) and, after the run, the payload rows `m_p`, `I_p` (`ParamGet`: the payload
//! in force, the identified one after `Apply`). The summary has the keys of the in-process
//! run's ([`NodeRunFigures::summary`]), so the two compare key by key; the torque noise is
//! `noise` times the RMS torque of the in-process noiseless run (the pilot of
//! [`node_run::run`]).
use anyhow::{ensure, Context, Result};
use firmware::config::Described;
use firmware::model::link::Payload;
use firmware::node::RobotKind;
use firmware::protocol::profile::{Profile, LINK};
use firmware::protocol::{LinkCommand, LinkCommandCode, Message, MAX_JOINTS};

use super::device::{WirePlant, WireSample};
use super::session::{rows, HilScenario, Wire};
use crate::ident::node_run::{self, LinkPlantSim, NodeRunFigures, NodeRunSetup};
use crate::output::{PlotSpec, RowSink};
use crate::scenario::Summary;

/// Columns of the link plant's rows.
pub const COLUMNS: [&str; 6] = ["t", "q", "qd", "tau", "q_d", "e"];

/// One identification run over the bus: the in-process run's setup and its torque noise.
#[derive(Debug, Clone)]
pub struct LinkHil {
    /// The run (link, payload truth, noise, seed, durations, the node's settings).
    pub setup: NodeRunSetup,
    /// Torque noise sigma (N m): `setup.noise` times the noiseless run's RMS torque.
    pub tau_sigma: f64,
    /// The noiseless run's RMS torque (N m).
    pub tau_rms: f64,
}

impl LinkHil {
    /// The run of `setup`; the noise scale from the in-process noiseless pilot.
    pub fn new(setup: NodeRunSetup) -> Result<Self> {
        ensure!(
            setup.identify_s > 0.0 && setup.apply_s >= 0.0,
            "identify for a positive time, apply for a non-negative one"
        );
        let tau_rms = node_run::tau_rms(&setup)?;
        Ok(Self {
            tau_sigma: setup.noise * tau_rms,
            tau_rms,
            setup,
        })
    }
}

/// The link plant as the device plays it (one joint).
pub struct LinkPlant {
    sim: LinkPlantSim,
    setup: NodeRunSetup,
    k: u32,
}

impl WirePlant for LinkPlant {
    fn joints(&self) -> usize {
        1
    }

    fn t_c(&self) -> f64 {
        self.sim.t_c()
    }

    fn sample(&mut self) -> Result<WireSample> {
        let mut joints = [(0.0, 0.0); MAX_JOINTS];
        joints[0] = self.sim.sample();
        Ok(WireSample {
            joints,
            force: None,
        })
    }

    fn advance(&mut self, tau: &[f64; MAX_JOINTS], rows: &mut dyn RowSink) -> Result<()> {
        let (q, qd) = self.sim.state();
        let h = self.sim.t_c();
        let (q_d, _, _) = self
            .setup
            .control
            .trajectory((f64::from(self.k) * h) as f32);
        self.sim.advance(tau[0])?;
        let e = node_run::tracking_error(&self.setup, self.k, self.sim.state().0);
        self.k += 1;
        rows.push(&[f64::from(self.k - 1) * h, q, qd, tau[0], f64::from(q_d), e])
    }

    fn q(&self) -> Vec<f64> {
        vec![self.sim.state().0]
    }
}

/// The online analysis of the plant's rows: the RMS tracking error over the last `apply_s`
/// before `Apply` and after it (as [`node_run::run`] computes them).
pub struct LinkRows {
    n_ident: usize,
    n_apply: usize,
    k: usize,
    before: (f64, usize),
    after: (f64, usize),
}

impl RowSink for LinkRows {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        let e = row.get(5).copied().context("a link row without e")?;
        if self.k >= self.n_ident {
            self.after.0 += e * e;
            self.after.1 += 1;
        } else if self.k >= self.n_ident.saturating_sub(self.n_apply) {
            self.before.0 += e * e;
            self.before.1 += 1;
        }
        self.k += 1;
        Ok(())
    }
}

fn rms_of((sum, n): (f64, usize)) -> f64 {
    (sum / n.max(1) as f64).sqrt()
}

/// The payload rows `m_p`, `I_p` (ids of [`Payload`]'s description).
fn payload_ids() -> Result<(u16, u16)> {
    let id = |n: &str| {
        Payload::field_named(n)
            .map(|f| f.id)
            .with_context(|| format!("no payload row {n}"))
    };
    Ok((id("m_p")?, id("I_p")?))
}

fn command(c: LinkCommandCode) -> Message {
    Message::LinkCommand(LinkCommand { command: c })
}

impl HilScenario for LinkHil {
    type Plant = LinkPlant;

    fn robot(&self) -> RobotKind {
        RobotKind::Link
    }

    fn profile(&self) -> &'static Profile {
        &LINK
    }

    fn ticks(&self) -> Result<usize> {
        Ok(node_run::periods(&self.setup).1 as usize)
    }

    /// The node's settings, the known link and the prior payload of the in-process run.
    fn robot_params(&self) -> Result<Vec<(u16, f32)>> {
        let link = self.setup.link_params()?;
        Ok(rows(&self.setup.control)
            .chain(rows(&link))
            .chain(rows(&Payload::default()))
            .collect())
    }

    fn setpoint(&self) -> Message {
        command(LinkCommandCode::Identify)
    }

    fn commands(&self) -> Vec<(usize, Message)> {
        vec![(
            node_run::periods(&self.setup).0 as usize,
            command(LinkCommandCode::Apply),
        )]
    }

    fn watch(msg: &Message) -> bool {
        matches!(msg, Message::LinkIdent(_))
    }

    fn read_back(&self) -> Vec<u16> {
        payload_ids().map_or_else(|_| Vec::new(), |(m, i)| vec![m, i])
    }

    fn plant(&self) -> Result<(LinkPlant, &'static [&'static str])> {
        Ok((
            LinkPlant {
                sim: LinkPlantSim::new(&self.setup, self.tau_sigma)?,
                setup: self.setup.clone(),
                k: 0,
            },
            &COLUMNS,
        ))
    }

    type Analysis = LinkRows;

    fn analysis(&self) -> Result<LinkRows> {
        let (n_ident, n_all) = node_run::periods(&self.setup);
        Ok(LinkRows {
            n_ident: n_ident as usize,
            n_apply: (n_all - n_ident) as usize,
            k: 0,
            before: (0.0, 0),
            after: (0.0, 0),
        })
    }

    /// The plant's part only (the tracking errors); the estimates come from the wire
    /// ([`HilScenario::wire_summary`]).
    fn summarize(&self, rows: LinkRows, _plant: &LinkPlant) -> Result<(Summary, Vec<PlotSpec>)> {
        let mut s = Summary::new("link-ident");
        s.qty("rms_error_before", rms_of(rows.before), "rad").qty(
            "rms_error_after",
            rms_of(rows.after),
            "rad",
        );
        Ok((s, Vec::new()))
    }

    fn wire_summary(&self, s: &mut Summary, wire: &Wire) -> Result<()> {
        let Some(Message::LinkIdent(message)) = wire.last else {
            anyhow::bail!("no LinkIdent from the node during the run");
        };
        let (m_id, i_id) = payload_ids()?;
        let figures = NodeRunFigures {
            message,
            applied: Payload::new(wire.value(m_id)?, wire.value(i_id)?)?,
            rms_error_before: s.get("rms_error_before").unwrap_or(f64::NAN),
            rms_error_after: s.get("rms_error_after").unwrap_or(f64::NAN),
            tau_rms: self.tau_rms,
        };
        *s = figures.summary(&self.setup);
        Ok(())
    }
}
