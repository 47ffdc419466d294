//! The RRP arm's rho_g (seed (4)) identified on the node from static poses it captures itself
//! (`RrpPoseCommand` / `RrpPoseReport`), over the bus and in process.
//!
//! The node's model is wrong (m2 lighter, m3 heavier by `model_error`: a payload it does not
//! know), so its hold with the model's rho_g sags from q_hold. The host moves the hold
//! set-point from pose to pose (`Goto`, a ramp at `v_pose`), waits for the arm to settle, has
//! the node capture the pose (`Capture`: q and its own torque averaged at rest, tau = g(q)),
//! then `Apply`s the estimate and sends the arm back to q_hold (`Goto`). The figures: the
//! identified rho_g (the rows rho_g_1..3 read back by `ParamGet`) against the plant's truth
//! ([`rrp::rho_g_of`]) and the hold's drift |q - q_hold| before (model rho_g) and after
//! (identified). [`RrpPoseHil::in_process`] runs the same schedule on the firmware's
//! [`RrpRobot`] against the same plant without CAN (the wire's quanta applied), the reference
//! of the HIL run.
use anyhow::{bail, Context, Result};
use firmware::config::{id_of, Described};
use firmware::model::rrp::RrpParams;
use firmware::node::{Robot, RobotInput, RobotKind, RrpControl, RrpPoseRows, RrpRobot};
use firmware::protocol::profile::{Profile, RRP};
use firmware::protocol::{
    Message, NodeState, RrpMotion, RrpMotionCode, RrpPoseCommand, RrpPoseCommandCode, MAX_JOINTS,
};

use super::device::{RrpPlant, WirePlant};
use super::session::{rows, HilScenario, Wire};
use crate::output::{PlotSpec, RowSink};
use crate::scenario::rrp::{self, RrpConfig, Scenario};
use crate::scenario::Summary;

/// Ids of the rows rho_g_1..3.
fn rho_ids() -> [u16; 3] {
    ["rho_g_1", "rho_g_2", "rho_g_3"].map(|n| id_of(RrpPoseRows::FIELDS, n))
}

/// One identification run (module doc).
#[derive(Debug, Clone)]
pub struct RrpPoseHil {
    /// The plant (its description is the truth) and the hold pose q_hold.
    pub cfg: RrpConfig,
    /// The node's model error: m2 (1 - e), m3 (1 + e).
    pub model_error: f64,
    /// The poses captured, in order.
    pub poses: Vec<[f64; 3]>,
    /// Wait after each ramp before the capture (s).
    pub settle_s: f64,
    /// Hold at q_hold after `Apply` (s); the drift is its last quarter's.
    pub hold_s: f64,
    /// The node's controller rows (the hold's PD).
    pub control: RrpControl,
    /// The node's identification rows (ramp rate, capture length, rest bound).
    pub pose_rows: RrpPoseRows,
}

impl Default for RrpPoseHil {
    /// Four poses around the default hold pose, 20 % model error, a stiff, damped hold (kp
    /// 2000, kd 160: settled to |qdot| < 2e-3 within 0.6 s, not within 0.45 s), captures of 60 periods.
    fn default() -> Self {
        let cfg = RrpConfig::new(Scenario::GravityHold);
        let mut control = rrp::node_control(&cfg);
        let mut pose_rows = RrpPoseRows::default();
        for (k, v) in [("kp_hold", 2000.0), ("kd_hold", 160.0)] {
            control.set_named(k, v).ok();
        }
        pose_rows.set_named("v_pose", 2.0).ok();
        pose_rows.set_named("capture_periods", 60.0).ok();
        Self {
            cfg,
            model_error: 0.2,
            poses: vec![
                [0.4, -0.9, 1.2],
                [0.9, -0.5, 1.0],
                [0.0, -0.3, 1.4],
                [0.6, -1.5, 0.9],
            ],
            settle_s: 0.6,
            hold_s: 1.0,
            control,
            pose_rows,
        }
    }
}

fn command(command: RrpPoseCommandCode, q: [f64; 3]) -> Message {
    #[allow(clippy::cast_possible_truncation)] // the wire is f32
    Message::RrpPoseCommand(RrpPoseCommand {
        command,
        q: q.map(|x| x as f32),
    })
}

impl RrpPoseHil {
    /// The node's (wrong) model.
    #[allow(clippy::cast_possible_truncation)]
    pub fn model(&self) -> Result<RrpParams> {
        let d = crate::plant::robots::RrpDescription {
            m2: self.cfg.params.m2 * (1.0 - self.model_error),
            m3: self.cfg.params.m3 * (1.0 + self.model_error),
            ..self.cfg.params
        };
        Ok(*rrp::firmware_arm(&d)?.params())
    }

    fn periods(&self, s: f64) -> usize {
        (s * self.cfg.rate).ceil() as usize
    }

    /// The command schedule `(k, message)` (sent before sample k), the tick of the first
    /// command and the number of ticks of the run.
    pub fn schedule(&self) -> (Vec<(usize, Message)>, usize, usize) {
        use RrpPoseCommandCode::{Apply, Capture, Goto};
        let v = f64::from(self.pose_rows.v_pose);
        let capture = f64::from(self.pose_rows.capture_periods).floor() as usize;
        let first = self.periods(self.settle_s);
        let mut k = first;
        let mut at = self.cfg.q_hold;
        let mut out = Vec::new();
        let ramp = |a: [f64; 3], b: [f64; 3]| -> f64 {
            (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max) / v
        };
        for &q in &self.poses {
            out.push((k, command(Goto, q)));
            k += self.periods(ramp(at, q) + self.settle_s) + 1;
            out.push((k, command(Capture, [0.0; 3])));
            k += capture + 2;
            at = q;
        }
        out.push((k, command(Apply, [0.0; 3])));
        out.push((k + 1, command(Goto, self.cfg.q_hold)));
        k += 1 + self.periods(ramp(at, self.cfg.q_hold) + self.hold_s);
        (out, first, k)
    }

    /// The same schedule on the firmware's robot against the plant, without CAN: q to the
    /// wire's 1e-6, qdot to 1e-4, the torque to 1e-3 (the signals' quanta).
    pub fn in_process(&self) -> Result<Summary> {
        let (schedule, _, n) = self.schedule();
        let mut robot = RrpRobot::with_rows(self.model()?, self.control, self.pose_rows)?;
        robot.start();
        let (mut plant, _) = self.plant()?;
        let mut rows = self.analysis()?;
        let quant = |x: f32, q: f32| (x / q).round() * q;
        let mut last = None;
        let mut cmds = schedule.iter().peekable();
        for k in 0..n {
            while let Some((_, msg)) = cmds.next_if(|c| c.0 == k) {
                last = robot.command(msg, NodeState::Run).or(last);
            }
            let s = plant.sample()?;
            let input = RobotInput {
                q: s.joints.map(|j| quant(j.0, 1e-6)),
                qd: s.joints.map(|j| quant(j.1, 1e-4)),
                sample: u32::try_from(k)?,
                setpoint: RrpMotionCode::Hold,
                force: None,
            };
            let out = robot.step(&input);
            if let Some(f) = out.fault {
                bail!("in-process run, tick {k}: the robot faulted ({f:?})");
            }
            let tau: [f64; MAX_JOINTS] = out.tau.map(|t| f64::from(quant(t, 1e-3)));
            plant.advance(&tau, &mut rows)?;
        }
        let (mut s, _) = self.summarize(rows, &plant)?;
        let rho = rho_ids().map(|id| robot.param(id).unwrap_or(f32::NAN));
        self.figures(&mut s, last, rho)?;
        Ok(s)
    }

    /// The figures of the node's side: the rho_g in force (`rho`), the last report.
    fn figures(&self, s: &mut Summary, last: Option<Message>, rho: [f32; 3]) -> Result<()> {
        let Some(Message::RrpPoseReport(r)) = last else {
            bail!("no RrpPoseReport from the node");
        };
        let truth = rrp::rho_g_of(&self.cfg.params);
        let hat = rho.map(f64::from);
        let rel = (0..3)
            .map(|i| (hat[i] / truth[i] - 1.0).abs())
            .fold(0.0, f64::max);
        let model = firmware::model::rrp::RrpArm::new(self.model()?)?
            .rho_g()
            .map(f64::from);
        s.vector("rho_g_hat", &hat, "kg, kg m, kg m")
            .vector("rho_g_true", truth.as_slice(), "kg, kg m, kg m")
            .vector("rho_g_model", model.as_slice(), "kg, kg m, kg m")
            .num("max_rel_rho_error", rel)
            .vector("rho_g_report", &r.rho_g.map(f64::from), "kg, kg m, kg m")
            .num("poses", f64::from(r.poses))
            .num("rank", f64::from(r.rank))
            .num("applied", f64::from(u8::from(r.applied)))
            .text("reason", &format!("{:?}", r.reason));
        Ok(())
    }
}

/// The online analysis of the plant's rows: |q - q_hold| at the tick before the first
/// command (the model's rho_g, settled) and its largest value over the last quarter of the
/// final hold (the identified rho_g).
pub struct PoseRows {
    q_hold: [f64; 3],
    k: usize,
    before_at: usize,
    after_from: usize,
    before: [f64; 3],
    after: [f64; 3],
}

impl RowSink for PoseRows {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        let q = row.get(1..4).context("an RRP row without q")?;
        let d: Vec<f64> = (0..3).map(|i| (q[i] - self.q_hold[i]).abs()).collect();
        if self.k + 1 == self.before_at {
            self.before.copy_from_slice(&d);
        }
        if self.k >= self.after_from {
            for (a, x) in self.after.iter_mut().zip(&d) {
                *a = a.max(*x);
            }
        }
        self.k += 1;
        Ok(())
    }
}

impl HilScenario for RrpPoseHil {
    type Plant = RrpPlant;

    fn robot(&self) -> RobotKind {
        RobotKind::Rrp
    }

    fn profile(&self) -> &'static Profile {
        &RRP
    }

    fn ticks(&self) -> Result<usize> {
        Ok(self.schedule().2)
    }

    /// The controller rows, the wrong model, the identification rows.
    fn robot_params(&self) -> Result<Vec<(u16, f32)>> {
        Ok(rows(&self.control)
            .chain(rows(&self.model()?))
            .chain(rows(&self.pose_rows))
            .collect())
    }

    fn setpoint(&self) -> Message {
        Message::RrpMotion(RrpMotion {
            motion: RrpMotionCode::Hold,
        })
    }

    fn plant(&self) -> Result<(RrpPlant, &'static [&'static str])> {
        Ok((RrpPlant::new(&self.cfg)?, &rrp::COLUMNS))
    }

    type Analysis = PoseRows;

    fn analysis(&self) -> Result<PoseRows> {
        let (_, first, n) = self.schedule();
        Ok(PoseRows {
            q_hold: self.cfg.q_hold,
            k: 0,
            before_at: first,
            after_from: n - self.periods(self.hold_s / 4.0),
            before: [f64::NAN; 3],
            after: [0.0; 3],
        })
    }

    fn summarize(&self, rows: PoseRows, _plant: &RrpPlant) -> Result<(Summary, Vec<PlotSpec>)> {
        let mut s = Summary::new("rrp-rho-g");
        s.vector("drift_model_q", &rows.before, "rad, rad, m")
            .vector("drift_identified_q", &rows.after, "rad, rad, m");
        Ok((s, Vec::new()))
    }

    fn commands(&self) -> Vec<(usize, Message)> {
        self.schedule().0
    }

    fn watch(msg: &Message) -> bool {
        matches!(msg, Message::RrpPoseReport(_))
    }

    fn read_back(&self) -> Vec<u16> {
        rho_ids().to_vec()
    }

    fn wire_summary(&self, s: &mut Summary, wire: &Wire) -> Result<()> {
        let [a, b, c] = rho_ids();
        self.figures(
            s,
            wire.last,
            [wire.value(a)?, wire.value(b)?, wire.value(c)?],
        )
    }
}

/// The largest |b_i / a_i - 1| of the vector `key` of two summaries (NaN if either lacks it).
pub fn max_rel_difference(a: &Summary, b: &Summary, key: &str) -> f64 {
    match (a.get_vector(key), b.get_vector(key)) {
        (Some(a), Some(b)) if a.len() == b.len() => a
            .iter()
            .zip(b)
            .map(|(x, y)| (y / x - 1.0).abs())
            .fold(0.0, f64::max),
        _ => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::RrpPoseHil;

    /// In process, against the independent f64 plant: the four poses the node captures give
    /// rho_g within 0.5 % of the plant's truth although the node's model is 20 % off, and the
    /// hold with it drifts a tenth of the model's at most.
    #[test]
    fn the_node_identifies_the_plants_rho_g_from_the_poses_it_captures() {
        let s = RrpPoseHil::default().in_process().unwrap();
        println!("{}", s.to_json());
        assert_eq!(s.get("applied"), Some(1.0));
        assert_eq!((s.get("poses"), s.get("rank")), (Some(4.0), Some(3.0)));
        assert!(
            s.get("max_rel_rho_error").unwrap() < 5e-3,
            "{}",
            s.to_json()
        );
        let worst = |k: &str| s.get_vector(k).unwrap().iter().copied().fold(0.0, f64::max);
        assert!(worst("drift_identified_q") < 0.1 * worst("drift_model_q"));
    }
}
