//! `run`: configure (a parameter file, optional), arm (set-point, Run), run for a duration
//! while watching, stop, and summarise: control steps, telemetry, the last u, e_u, lambda,
//! e_lambda of the hybrid law (24), peak torques, the node's state and refused-frame counters.
//! A fault during the run ends it early and makes the command fail (after the summary).
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use firmware::protocol::{FaultCode, ModeRequest, NodeState};

use super::config_file::{load, Loaded};
use super::link::Link;
use super::monitor::Monitor;
use super::watch::pump;

/// What `run` does.
#[derive(Debug)]
pub struct RunPlan {
    /// Parameters to write first.
    pub config: Option<Loaded>,
    /// Set-point u_d (m/s).
    pub u_d: f32,
    /// Set-point lambda_d (N).
    pub lambda_d: f32,
    /// How long to stay in Run.
    pub duration: Duration,
}

/// The summary lines and whether the node faulted.
#[derive(Debug)]
pub struct RunReport {
    /// Printed lines (`key value unit`).
    pub lines: Vec<String>,
    /// The fault the node latched, if any.
    pub fault: Option<FaultCode>,
}

/// Runs `plan` on the node behind `link`; `units` of the joints' torques.
#[allow(clippy::cast_precision_loss)]
pub fn run(link: &mut Link, plan: &RunPlan, units: &[&str; 3]) -> Result<RunReport> {
    let mut lines = Vec::new();
    link.enter_config()?;
    if let Some(c) = &plan.config {
        lines.extend(load(link, c)?);
    }
    link.setpoint(plan.u_d, plan.lambda_d)?;
    link.mode(ModeRequest::Run, Some(NodeState::Run))?;
    let mut m = Monitor::new();
    let t0 = Instant::now();
    let mut fault = None;
    while t0.elapsed() < plan.duration {
        pump(link, &mut m, Duration::from_millis(50))?;
        if let Some(h) = m.heartbeat {
            if h.state == NodeState::Fault {
                fault = Some(h.fault);
                break;
            }
        }
    }
    let ran = t0.elapsed().as_secs_f64();
    let end = if fault.is_some() {
        NodeState::Fault
    } else {
        link.mode(ModeRequest::Stop, Some(NodeState::Stopped))?
    };
    let c = m.counts;
    lines.push(format!("ran            {ran:.2} s"));
    lines.push(format!("control_steps  {}", c.torques));
    lines.push(format!(
        "step_rate      {:.1} Hz",
        c.torques as f64 / ran.max(1e-9)
    ));
    lines.push(format!("telemetry      {}", c.telemetry));
    lines.push(format!("saturated      {}", c.saturated));
    if let Some(t) = m.telemetry.back() {
        lines.push(format!("final_u        {:+.5} m/s", t.u));
        lines.push(format!("final_e_u      {:+.5} m/s", t.e_u));
        lines.push(format!("final_lambda   {:+.3} N", t.lambda));
        lines.push(format!("final_e_lambda {:+.3} N", t.e_lambda));
    }
    for (i, (p, u)) in m.tau_peak.iter().zip(units).enumerate() {
        if !u.is_empty() {
            lines.push(format!("peak_tau_{}      {p:.3} {u}", i + 1));
        }
    }
    if let Some(h) = m.heartbeat {
        let e = h.errors;
        lines.push(format!(
            "refused        length {} unknown_id {} version {} value {}",
            e.length, e.unknown_id, e.version, e.value
        ));
    }
    lines.push(format!(
        "state          {end:?}{}",
        fault.map_or(String::new(), |f| format!(" (fault {f:?})"))
    ));
    if c.torques == 0 && fault.is_none() {
        bail!(
            "{}\nthe node sent no torque in Run: are the joints on the bus (JointState frames)?",
            lines.join("\n")
        );
    }
    Ok(RunReport { lines, fault })
}
