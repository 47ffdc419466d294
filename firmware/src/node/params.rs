//! The node's own settings (not the control law's): rows of the configuration description
//! ([`crate::config`]; docs/parameters.md lists them with the robots' rows). The protocol
//! leaves parameters to the node: `ParamSet`/`ParamGet` carry a 16-bit id and an `f32` value
//! in SI units. The safety rows (docs/safety.md) are [`NodeConfig`]'s from 0x0004 on and the
//! joint limits of [`JointLimits`] (block 0x0080).

crate::described_enum! {
    /// What the node does when the host heartbeat stops (the command timeout).
    pub enum TimeoutAction (default Zero) {
        /// Latch `HostTimeout`: zero torque.
        Zero = 0 => "zero",
        /// Latch `HostTimeout`, then hold each joint damped (tau_i = -damping qdot_i, within
        /// the torque limit) on every fresh sample set until ClearFault.
        Damp = 1 => "damp",
    }
}

crate::described! {
    /// Settings of the node itself. Defaults: watchdog 3 periods, telemetry every 10th step
    /// (100 Hz at 1 kHz), heartbeat 10 Hz (the rates of the protocol's bus-load schedule);
    /// the plausibility checks and timeouts of docs/safety.md.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct NodeConfig {
        /// Control periods without a fresh joint sample (in Run) before the watchdog fault.
        watchdog_periods: u32 = 3,
            integer("watchdog_periods", 0x0001, "periods", 2 <= x <= 10000),
        /// Control steps per telemetry frame; 0 disables telemetry.
        telemetry_divider: u32 = 10,
            integer("telemetry_divider", 0x0002, "steps", 0 <= x <= 10000),
        /// Heartbeat period.
        heartbeat_period_s: f32 = 0.1,
            real("heartbeat_period_s", 0x0003, "s", 0.01 <= x <= 10.0),
        /// Force samples in a row with the same value and advancing seq before the ForceFrozen
        /// fault (in Run); 0 disables the check (a noise-free simulated sensor repeats values).
        force_frozen_samples: u32 = 0,
            integer("force_frozen_samples", 0x0004, "samples", 0 <= x <= 100000),
        /// Largest change of any joint's position between two consecutive samples (per sample
        /// period; a gap of n samples allows n times it) before the JointJump fault; 0 disables.
        joint_jump_max: f32 = 0.1,
            real("joint_jump_max", 0x0005, "rad or m", 0.0 <= x <= 1.0e6),
        /// Longest time a torque may stay at its limit (consecutive steps) before the
        /// Saturation fault; 0 disables.
        saturation_max_s: f32 = 1.0,
            real("saturation_max_s", 0x0006, "s", 0.0 <= x <= 100.0),
        /// Longest time without a valid HostHeartbeat in Run before the HostTimeout fault (the
        /// command timeout); 0 disables it (Run still needs one HostHeartbeat with the token).
        host_timeout_s: f32 = 0.5,
            real("host_timeout_s", 0x0007, "s", 0.0 <= x <= 10.0),
        /// What follows the host timeout: zero torque, or damping.
        host_timeout_action: TimeoutAction = TimeoutAction::Zero,
            choice("host_timeout_action", 0x0008),
        /// Damping of the timeout's damped hold, per joint (N m s/rad or N s/m).
        damping: f32 = 1.0,
            real("damping", 0x0009, "N m s/rad or N s/m", 0.0 <= x <= 1.0e6),
        /// Transmit failures in a row (frames the bus refused) before the BusOff fault; 0
        /// disables.
        tx_fail_max: u32 = 100,
            integer("tx_fail_max", 0x000A, "frames", 0 <= x <= 100000),
        // Per-joint position and velocity limits (joint units: rad, m, rad/s, m/s; joint i is
        // row _i; block 0x0080). A sample beyond a limit in Run latches PositionLimit or
        // VelocityLimit; Run is refused while the latest sample is not inside the limits by
        // `limit_hysteresis`, and the heartbeat warns inside that band. Defaults: about the
        // wire's range of q (+-134), off in practice.
        /// Lower position limit of joint 1.
        q_min_1: f32 = -100.0, real("q_min_1", 0x0080, "rad or m", -1.0e6 <= x <= 1.0e6),
        /// Upper position limit of joint 1.
        q_max_1: f32 = 100.0, real("q_max_1", 0x0081, "rad or m", -1.0e6 <= x <= 1.0e6),
        /// Lower position limit of joint 2.
        q_min_2: f32 = -100.0, real("q_min_2", 0x0082, "rad or m", -1.0e6 <= x <= 1.0e6),
        /// Upper position limit of joint 2.
        q_max_2: f32 = 100.0, real("q_max_2", 0x0083, "rad or m", -1.0e6 <= x <= 1.0e6),
        /// Lower position limit of joint 3.
        q_min_3: f32 = -100.0, real("q_min_3", 0x0084, "rad or m", -1.0e6 <= x <= 1.0e6),
        /// Upper position limit of joint 3.
        q_max_3: f32 = 100.0, real("q_max_3", 0x0085, "rad or m", -1.0e6 <= x <= 1.0e6),
        /// Speed limit |qdot_1|.
        qd_max_1: f32 = 100.0, real("qd_max_1", 0x0086, "rad/s or m/s", 0.0 < x <= 1.0e6),
        /// Speed limit |qdot_2|.
        qd_max_2: f32 = 100.0, real("qd_max_2", 0x0087, "rad/s or m/s", 0.0 < x <= 1.0e6),
        /// Speed limit |qdot_3|.
        qd_max_3: f32 = 100.0, real("qd_max_3", 0x0088, "rad/s or m/s", 0.0 < x <= 1.0e6),
        /// Hysteresis band inside every limit (joint units): Run needs the joints this far
        /// inside; the heartbeat's near-limit warning is set inside it.
        limit_hysteresis: f32 = 0.01,
            real("limit_hysteresis", 0x0089, "rad or m, rad/s or m/s", 0.0 <= x <= 1.0e6),
    }
}

impl NodeConfig {
    /// Whether every lower position limit is at most its upper one (a write that breaks it is
    /// refused).
    pub fn limits_ordered(&self) -> bool {
        let (lo, hi, _) = self.joint_limits();
        lo.iter().zip(&hi).all(|(l, h)| l <= h)
    }

    /// Lower and upper position limits and the speed limits per joint.
    pub fn joint_limits(&self) -> ([f32; 3], [f32; 3], [f32; 3]) {
        (
            [self.q_min_1, self.q_min_2, self.q_min_3],
            [self.q_max_1, self.q_max_2, self.q_max_3],
            [self.qd_max_1, self.qd_max_2, self.qd_max_3],
        )
    }
}
