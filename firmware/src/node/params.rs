//! The node's own settings (not the control law's): rows of the configuration description
//! ([`crate::config`]; docs/parameters.md lists them with the robots' rows). The protocol
//! leaves parameters to the node: `ParamSet`/`ParamGet` carry a 16-bit id and an `f32` value
//! in SI units.

crate::described! {
    /// Settings of the node itself. Defaults: watchdog 3 periods, telemetry every 10th step
    /// (100 Hz at 1 kHz), heartbeat 10 Hz (the rates of the protocol's bus-load schedule).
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
    }
}
