//! What a host sees of a running node, accumulated from its frames: the last heartbeat, frame
//! counts per message, the latest joint states and torque, and a bounded history of telemetry
//! (u, e_u, lambda, e_lambda of the hybrid law (24), with its saturation flags) for the
//! sparklines of `watch` and the summary of `run`.
use std::collections::VecDeque;
use std::time::Instant;

use firmware::protocol::{
    Heartbeat, JointState, Message, Node, Telemetry, TorqueCommand, MAX_JOINTS,
};

use super::link::Seen;

/// Telemetry samples kept for the sparklines.
pub const HISTORY: usize = 200;

/// Frames seen, by message.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Heartbeats.
    pub heartbeats: u64,
    /// Torque commands (one per control step).
    pub torques: u64,
    /// Telemetry frames.
    pub telemetry: u64,
    /// Joint states (all joints).
    pub joint_states: u64,
    /// Force readings.
    pub forces: u64,
    /// Parameter acks.
    pub acks: u64,
    /// Telemetry frames with a saturation flag set.
    pub saturated: u64,
}

/// The accumulated view of one node.
#[derive(Debug, Clone)]
pub struct Monitor {
    /// Since when.
    pub since: Instant,
    /// Frame counts.
    pub counts: Counts,
    /// The last heartbeat.
    pub heartbeat: Option<Heartbeat>,
    /// The last torque command.
    pub torque: Option<TorqueCommand>,
    /// The largest |tau_i| commanded, per joint (N m or N).
    pub tau_peak: [f32; MAX_JOINTS],
    /// The last joint state of each joint.
    pub joints: [Option<JointState>; MAX_JOINTS],
    /// The last telemetry frames, oldest first.
    pub telemetry: VecDeque<Telemetry>,
}

impl Default for Monitor {
    fn default() -> Self {
        Self::new()
    }
}

impl Monitor {
    /// Nothing seen yet.
    pub fn new() -> Self {
        Self {
            since: Instant::now(),
            counts: Counts::default(),
            heartbeat: None,
            torque: None,
            tau_peak: [0.0; MAX_JOINTS],
            joints: [None; MAX_JOINTS],
            telemetry: VecDeque::with_capacity(HISTORY),
        }
    }

    /// Takes one message into account.
    pub fn see(&mut self, s: &Seen) {
        let c = &mut self.counts;
        match (s.from, s.msg) {
            (Node::Controller, Message::Heartbeat(h)) => {
                c.heartbeats += 1;
                self.heartbeat = Some(h);
            }
            (Node::Controller, Message::Torque(t)) => {
                c.torques += 1;
                for (p, v) in self.tau_peak.iter_mut().zip(t.tau) {
                    *p = p.max(v.abs());
                }
                self.torque = Some(t);
            }
            (Node::Controller, Message::Telemetry(t)) => {
                c.telemetry += 1;
                if t.saturated != 0 {
                    c.saturated += 1;
                }
                if self.telemetry.len() == HISTORY {
                    self.telemetry.pop_front();
                }
                self.telemetry.push_back(t);
            }
            (Node::Controller, Message::ParamAck(_)) => c.acks += 1,
            (Node::Joint(i), Message::JointState(js)) => {
                c.joint_states += 1;
                if let Some(j) = self.joints.get_mut(usize::from(i)) {
                    *j = Some(js);
                }
            }
            (Node::ForceSensor, Message::Force(_)) => c.forces += 1,
            _ => {}
        }
    }

    /// Seconds since the monitor started.
    pub fn elapsed_s(&self) -> f64 {
        self.since.elapsed().as_secs_f64()
    }

    /// One telemetry channel (0 u, 1 e_u, 2 lambda, 3 e_lambda) over the history.
    pub fn channel(&self, i: usize) -> Vec<f32> {
        self.telemetry
            .iter()
            .map(|t| match i {
                0 => t.u,
                1 => t.e_u,
                2 => t.lambda,
                _ => t.e_lambda,
            })
            .collect()
    }
}

/// The telemetry channels' names and units.
pub const CHANNELS: [(&str, &str); 4] = [
    ("u", "m/s"),
    ("e_u", "m/s"),
    ("lambda", "N"),
    ("e_lambda", "N"),
];
