//! Enumerated signals: each list below is the single source of its Rust enum, its wire codes
//! and its DBC value table (`VAL_`).

/// Declares a `u8` wire enum with `CHOICES` (code, name), `ALL`, `code` and `from_code`.
macro_rules! wire_enum {
    ($(#[$m:meta])* $name:ident { $($(#[$vm:meta])* $var:ident = $val:literal),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u8)]
        pub enum $name {
            $($(#[$vm])* $var = $val),+
        }

        impl $name {
            /// Every variant's wire code and name (the DBC value table).
            pub const CHOICES: &'static [(u8, &'static str)] = &[$(($val, stringify!($var))),+];
            /// Every variant.
            pub const ALL: &'static [Self] = &[$(Self::$var),+];

            /// The wire code.
            pub const fn code(self) -> u8 {
                self as u8
            }

            /// The variant of a wire code, `None` for an unknown code.
            pub const fn from_code(code: u8) -> Option<Self> {
                match code {
                    $($val => Some(Self::$var),)+
                    _ => None,
                }
            }
        }
    };
}

wire_enum! {
    /// State of the control node as reported in the heartbeat (the node's state machine
    /// Init -> Config -> Run <-> Fault, plus Stopped after an explicit stop).
    NodeState {
        /// Booting; not yet configured.
        Init = 0,
        /// Configuring: parameters may be set, no torque is commanded.
        Config = 1,
        /// Running the control law.
        Run = 2,
        /// Stopped by command: zero torque until a new mode command.
        Stopped = 3,
        /// Latched fault: zero torque until ClearFault.
        Fault = 4,
    }
}

wire_enum! {
    /// Latched fault cause reported in the heartbeat (`None` when not faulted).
    FaultCode {
        /// No fault.
        None = 0,
        /// Sensor frames or commands stopped arriving (watchdog).
        Watchdog = 1,
        /// A state or output was non-finite.
        NonFinite = 2,
        /// A hard limit (position, velocity, torque, force) was exceeded.
        Limit = 3,
        /// The model refused the state (singular, off the guide, ...).
        Model = 4,
        /// Too many refused frames on the bus.
        Bus = 5,
        /// The configuration is invalid.
        Config = 6,
        /// The force sensor reported saturation, or a value outside its range.
        ForceRange = 7,
        /// The force sensor's samples stopped advancing (older than the law's bound).
        ForceStale = 8,
        /// The force sensor's value stayed the same while its seq advanced (frozen).
        ForceFrozen = 9,
        /// A joint moved more between two samples than the configured bound.
        JointJump = 10,
        /// The constraint residual |h(q)| exceeded its bound (the arm is off the guide).
        ConstraintResidual = 11,
        /// The torque stayed at its limit longer than the configured time.
        Saturation = 12,
        /// No valid host heartbeat within the host timeout (the command timeout).
        HostTimeout = 13,
        /// Frames under the controller's id that it did not send (a second controller).
        SecondController = 14,
        /// The CAN controller went bus-off, or transmits kept failing.
        BusOff = 15,
        /// A joint position beyond its limit.
        PositionLimit = 16,
        /// A joint velocity beyond its limit.
        VelocityLimit = 17,
        /// The configuration stored in flash was refused at boot (corrupt, another format
        /// version or robot, or a value its row refuses); the defaults are in force.
        StoredConfig = 32,
        /// The configuration store could not be read at boot (flash error); defaults in force.
        Storage = 33,
    }
}

wire_enum! {
    /// Requested state transition (mode command).
    ModeRequest {
        /// Enter Config (from Init or Stopped).
        Config = 0,
        /// Enter Run (from Config or Stopped).
        Run = 1,
        /// Stop: zero torque.
        Stop = 2,
        /// Clear a latched fault (goes to Stopped).
        ClearFault = 3,
    }
}

wire_enum! {
    /// Where the control law (24) takes the constraint force lambda from (seed Ex. 3 c), as
    /// `LambdaSourceSelect` carries it: the wire code of the controller's configuration choice
    /// (`firmware::control::hybrid::LambdaSource`, row `lambda_source`), to which the node
    /// maps it by code (a firmware test keeps the codes and names in step).
    LambdaSourceCode {
        /// Model-based, eq. (18) evaluated with the previous tick's torque (one-step delay that
        /// breaks the algebraic loop).
        Model = 0,
        /// The tip F/T sensor, measured at t_(k-1).
        Sensor = 1,
    }
}

wire_enum! {
    /// Status of a force-sensor reading.
    ForceStatus {
        /// Valid reading.
        Ok = 0,
        /// The sensor is at the end of its range; the value is a bound.
        Saturated = 1,
        /// The sensor reports a fault; the value must not be used.
        Fault = 2,
    }
}

wire_enum! {
    /// Result of a parameter get/set.
    ParamResult {
        /// Done; the value is the parameter's (new) value.
        Ok = 0,
        /// No parameter has this id.
        UnknownParam = 1,
        /// The value is outside the parameter's range; unchanged.
        OutOfRange = 2,
        /// The parameter cannot be written.
        ReadOnly = 3,
        /// Not writable in the current state (e.g. in Run).
        WrongState = 4,
        /// The `ParamSet` value is NaN or infinite (refused by the decoder); unchanged.
        NotFinite = 5,
        /// The `ParamSet` value is finite but beyond the wire's range |value| <= 1e6 (refused
        /// by the decoder); unchanged.
        BeyondWire = 6,
        /// `ConfigSave`/`ConfigErase`: this node has no configuration store.
        NoStore = 13,
        /// `ConfigSave`/`ConfigErase`: the flash refused the write (the store keeps its
        /// previous record).
        StoreFailed = 14,
        /// `ConfigSave`/`ConfigErase`: another one is still waiting for the store.
        StoreBusy = 15,
    }
}

wire_enum! {
    /// What the RRP arm does (seed Ex. 1), as `RrpMotion` carries it: the RRP robot's
    /// set-point on the node.
    RrpMotionCode {
        /// Gravity hold (Y_g rho_g of seed (4) plus PD) at the configured pose q_hold.
        Hold = 0,
        /// Self-motion (5) towards the constrained minimum of U, p held where it is when the
        /// motion starts.
        SelfMotion = 1,
        /// Stop the self-motion: gravity hold where the arm's reference is now.
        Stop = 2,
    }
}

wire_enum! {
    /// What the payload link does (seed Ex. 2), as `LinkCommand` carries it: the link robot's
    /// set-point on the node.
    LinkCommandCode {
        /// Hold the start of the exciting trajectory (PD plus the feedforward in force); no
        /// identification.
        Hold = 0,
        /// Start (or restart) the identification: fresh RLS, the exciting trajectory from t = 0.
        Identify = 1,
        /// Stop identifying: the estimate is frozen, the link holds the reference reached.
        Stop = 2,
        /// Switch the feedforward to the identified payload (only with a `Converged` verdict),
        /// the estimate frozen, the trajectory followed on.
        Apply = 3,
    }
}

wire_enum! {
    /// State of the payload identification on the node (seed Ex. 2), in `LinkIdent`.
    LinkIdentState {
        /// Not identifying (before the first `Identify`).
        Idle = 0,
        /// Identifying: the RLS updates every tick, the verdict not yet reached.
        Identifying = 1,
        /// Excited in every direction and every standard error within its bound.
        Converged = 2,
        /// The data do not excite every direction (the reason says which test failed).
        NotExciting = 3,
    }
}

wire_enum! {
    /// Why the excitation verdict of `LinkIdent` is what it is.
    LinkIdentReason {
        /// Every test passed (or none has been made yet).
        None = 0,
        /// The information matrix is ill conditioned (cond > cond_max): the regressor columns
        /// are (nearly) dependent, the rank is short.
        IllConditioned = 1,
        /// Too little information in the weakest direction (lambda_min < info_min).
        LowInformation = 2,
        /// Excited, but a standard error is above se_rel_max times its estimate.
        LargeError = 3,
        /// The last samples were refused (non-finite or overflowing): nothing learned from them.
        Rejected = 4,
    }
}

wire_enum! {
    /// What `RrpPoseCommand` asks of the RRP arm's static-pose identification of rho_g (seed
    /// (4)) on the node; every command is answered by one `RrpPoseReport`.
    RrpPoseCommandCode {
        /// Report only: nothing changes.
        Report = 0,
        /// Move the hold set-point to the command's pose (a ramp at `v_pose`) and hold it
        /// there (Run, holding, no capture under way).
        Goto = 1,
        /// Capture the static pose held: q and the node's own torque averaged over
        /// `capture_periods` at rest (tau = g(q)), then Y_g(q)^T Y_g(q) and Y_g(q)^T tau added to
        /// the least squares (Run, holding, the set-point reached).
        Capture = 2,
        /// The estimate of the poses taken, or the rank they reach (refused when short).
        Solve = 3,
        /// Solve, then switch the hold's feedforward to the identified rho_g (the rows
        /// rho_g_1..3, rho_g_source = identified); refused, nothing changed, when the poses do
        /// not determine rho_g.
        Apply = 4,
        /// Forget the poses; the feedforward back to the model's rho_g (rho_g_source = model).
        Reset = 5,
    }
}

wire_enum! {
    /// What the RRP arm's static-pose identification is doing, in `RrpPoseReport`.
    RrpPoseState {
        /// Holding; no ramp or capture under way.
        Idle = 0,
        /// The hold set-point ramps to a `Goto` pose.
        Ramping = 1,
        /// A capture averages q and tau.
        Capturing = 2,
    }
}

wire_enum! {
    /// Why the last pose command (or the capture it started) ended as it did, in
    /// `RrpPoseReport`.
    RrpPoseReason {
        /// Done (or accepted and under way).
        None = 0,
        /// `Goto` and `Capture` need Run (the node steps the hold only there).
        NotRunning = 1,
        /// The self-motion (5) is in force, not the hold.
        NotHolding = 2,
        /// A capture (or, for `Capture`, the ramp to the pose) is still under way.
        Busy = 3,
        /// A joint velocity above `qd_static` during the capture: the pose was not static.
        NotStatic = 4,
        /// A torque at its limit during the capture: tau was not the static g(q).
        Saturated = 5,
        /// The least squares refused the pose (non-finite, an angle beyond the model's range).
        Rejected = 6,
        /// The poses determine only `rank` of the three coefficients of rho_g.
        RankDeficient = 7,
        /// The `Goto` pose is not finite or beyond the model's angle range.
        BadPose = 8,
    }
}
