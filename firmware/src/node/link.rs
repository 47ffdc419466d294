//! The single link with a tip payload (seed Ex. 2) as a node [`Robot`]: identify the payload on
//! the node, then compensate it.
//!
//! - Motion: an exciting finite Fourier trajectory (three harmonics, built-in default
//!   coefficients, every one a row of [`LinkControl`])
//!   `q_d(t) = q0 + sum_k (a_k / (w_f k)) sin(w_f k t) - (b_k / (w_f k)) cos(w_f k t)`,
//!   followed by the computed torque `tau = M_ff (qdd_d + kp e + kd ed) + G_ff sin q` of seed
//!   eq. (7) with the known link ([`LinkParams`]) plus the payload in force (the [`Payload`]
//!   rows: the prior estimate; after `Apply` the identified one).
//! - Identification: the causal (sin q, qdd, tau) samples of [`CausalSampler`] (qdd estimated
//!   on the MCU, its bias in [`crate::ident::filter`]) update the f32 RLS of
//!   [`PayloadIdent`] every tick: (m_p, I_p) of seed (8) under gravity; in the horizontal plane
//!   (g0 = 0) only I_p + m_p l^2 of seed (10) is identifiable, and that is what is identified.
//! - Reported at a tenth of the telemetry rate ([`IDENT_DIVIDER`], 10 Hz) as `LinkIdent`:
//!   estimates, standard errors, state (identifying, converged, not exciting), the verdict's
//!   reason; the state also in the heartbeat.
//!
//! Commands (`LinkCommand`, the set-point): `Hold` holds q_d(0); `Identify` restarts the RLS
//! and the trajectory from t = 0; `Stop` freezes the estimate and holds the reference reached;
//! `Apply` writes the identified payload into the payload rows (the feedforward; a
//! `ParamGet` of m_p, I_p reads it, `ConfigSave` stores it) when the verdict is `Converged`,
//! freezes the estimate and follows the trajectory on. An `Apply` without a converged
//! estimate changes nothing and keeps the reason in `LinkIdent`.
use super::robot::{write_rows, Robot, RobotInput, RobotOutput, TelemetryFrame};
use crate::config::{Described, Field};
use crate::error::ModelError;
use crate::ident::filter::{Biquad, CausalSampler};
use crate::ident::payload::{PayloadIdent, Verdict};
use crate::ident::RlsConfig;
use crate::model::link::{Link, LinkParams, Payload};
use crate::protocol::{
    EncodeError, LinkCommandCode, LinkIdent, LinkIdentReason, LinkIdentState, Message, ParamResult,
    Topology, MAX_JOINTS,
};

crate::described! {
    /// Settings of the payload link on the node (seed Ex. 2): tracking gains, torque limit,
    /// the acceleration filter, the RLS and the exciting trajectory (three harmonics; the
    /// defaults: a trajectory designed like `host-sim ident`'s, period 5 s, |q| <= 1.2 rad).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct LinkControl {
        /// Control period T_c.
        t_c: f32 = 1.0e-3, real("T_c", 0x0070, "s", 0.0 < x <= 1.0),
        /// Proportional gain of the computed-torque loop (times M_ff).
        kp: f32 = 400.0, real("kp", 0x0071, "1/s^2", 0.0 <= x <= 1.0e6),
        /// Derivative gain of the computed-torque loop (times M_ff).
        kd: f32 = 40.0, real("kd", 0x0072, "1/s", 0.0 <= x <= 1.0e6),
        /// Torque limit.
        tau_max: f32 = 100.0, real("tau_max", 0x0073, "N m", 0.0 < x <= 1.0e6),
        /// Cut-off of the low-pass on sin q, qdd and tau (below 1 / (2 T_c)).
        f_c: f32 = 5.0, real("f_c", 0x0074, "Hz", 0.0 < x <= 1.0e4),
        /// Forgetting factor lambda of the RLS (1: none; the standard errors assume 1).
        lambda: f32 = 1.0, real("lambda", 0x0075, "", 0.9 <= x <= 1.0),
        /// Largest condition number of the information matrix the verdict accepts.
        cond_max: f32 = 1.0e3, real("cond_max", 0x0076, "", 1.0 <= x <= 1.0e7),
        /// Convergence: every standard error at most this fraction of its estimate.
        se_rel_max: f32 = 1.0e-2, real("se_rel_max", 0x0077, "", 0.0 <= x <= 1.0),
        /// Mean position q0 of the trajectory.
        q0: f32 = 0.0, real("q0", 0x0078, "rad", -100.0 <= x <= 100.0),
        /// Fundamental angular frequency w_f of the trajectory.
        w_f: f32 = 1.256_637, real("w_f", 0x0079, "rad/s", 0.0 < x <= 1.0e3),
        /// Sine coefficient a_1 (velocity amplitude of harmonic 1).
        a_1: f32 = 1.0, real("a_1", 0x007a, "rad/s", -1.0e3 <= x <= 1.0e3),
        /// Cosine coefficient b_1.
        b_1: f32 = 0.3, real("b_1", 0x007b, "rad/s", -1.0e3 <= x <= 1.0e3),
        /// Sine coefficient a_2.
        a_2: f32 = -0.6, real("a_2", 0x007c, "rad/s", -1.0e3 <= x <= 1.0e3),
        /// Cosine coefficient b_2.
        b_2: f32 = 0.9, real("b_2", 0x007d, "rad/s", -1.0e3 <= x <= 1.0e3),
        /// Sine coefficient a_3.
        a_3: f32 = 0.5, real("a_3", 0x007e, "rad/s", -1.0e3 <= x <= 1.0e3),
        /// Cosine coefficient b_3.
        b_3: f32 = -0.4, real("b_3", 0x007f, "rad/s", -1.0e3 <= x <= 1.0e3),
    }
}

impl LinkControl {
    /// `(q_d, qd_d, qdd_d)` of the Fourier trajectory at time `t` (module doc).
    pub fn trajectory(&self, t: f32) -> (f32, f32, f32) {
        self.at_phase(wrap_phase(self.w_f * t))
    }

    /// `(q_d, qd_d, qdd_d)` of the Fourier trajectory at the fundamental's phase `x = w_f t`
    /// (rad, wrapped to [0, 2 pi)); [`Harmonics::at_phase`].
    pub fn at_phase(&self, x: f32) -> (f32, f32, f32) {
        Harmonics::of(self).at_phase(x)
    }

    fn rls(&self) -> RlsConfig {
        RlsConfig {
            lambda: self.lambda,
            cond_max: self.cond_max,
            ..RlsConfig::default()
        }
    }
}

/// The trajectory's harmonics k = 1..3 as a step evaluates them: `w_k = k w_f`, `a_k`, `b_k`
/// and the position coefficients `a_k / w_k`, `b_k / w_k` (computed once, at construction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonics {
    q0: f32,
    /// Per harmonic: w_k, a_k, b_k, a_k / w_k, b_k / w_k.
    k: [[f32; 5]; 3],
}

impl Harmonics {
    /// The harmonics of `c`'s coefficients.
    pub fn of(c: &LinkControl) -> Self {
        let ab = [(c.a_1, c.b_1), (c.a_2, c.b_2), (c.a_3, c.b_3)];
        let mut k = [[0.0; 5]; 3];
        for (n, (row, &(a, b))) in (1_u8..).zip(k.iter_mut().zip(ab.iter())) {
            let w = c.w_f * f32::from(n);
            *row = [w, a, b, a / w, b / w];
        }
        Self { q0: c.q0, k }
    }

    /// `(q_d, qd_d, qdd_d)` at the fundamental's phase `x` (module doc): one sine/cosine of `x`,
    /// the harmonics by recurrence.
    pub fn at_phase(&self, x: f32) -> (f32, f32, f32) {
        let (s1, c1) = crate::math::sin_cos(x);
        self.at(s1, c1)
    }

    /// `(q_d, qd_d, qdd_d)` at the fundamental's phase whose sine and cosine are `s1`, `c1`.
    pub fn at(&self, s1: f32, c1: f32) -> (f32, f32, f32) {
        let (mut s, mut c) = (s1, c1);
        let mut out = (self.q0, 0.0, 0.0);
        for &[w, a, b, a_w, b_w] in &self.k {
            out.0 += a_w * s - b_w * c;
            out.1 += a * c + b * s;
            out.2 += w * (b * c - a * s);
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
        }
        out
    }
}

/// Control periods between two evaluations of sin/cos of the trajectory's phase: in between
/// the phasor (sin x, cos x) is rotated by (sin, cos) of one period's w_f T_c (four products;
/// f32 rounding adds at most ~1e-7 per rotation: < 1e-5 at the next anchor), the exact
/// `sin_cos` every this many periods, after a lost sample and when a trajectory starts.
pub const ANCHOR_PERIODS: u8 = 64;

/// `x` wrapped to [0, 2 pi) (for `x >= 0`; a negative `x` is wrapped the same way).
fn wrap_phase(x: f32) -> f32 {
    x - core::f32::consts::TAU * libm::floorf(x * (1.0 / core::f32::consts::TAU))
}

/// What the link does.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Hold q_d (PD plus feedforward).
    Hold { q_d: f32 },
    /// Follow the trajectory at the fundamental's phase `x = w_f t` (wrapped to [0, 2 pi),
    /// advanced by `w_f dt` each step: no floor or product of a growing t), identifying or not.
    Trajectory { x: f32, identify: bool },
}

/// `LinkIdent` goes out on every this many telemetry steps (10 Hz at the default 100 Hz
/// telemetry): the estimate moves on the RLS's time scale (seconds), and the report and its
/// frame (~1200 M4 instructions together) at 100 Hz were an eighth of the link's node tick.
pub const IDENT_DIVIDER: u8 = 10;

/// The link's identification report of the last telemetry step, as `LinkIdent` sends it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkTelemetry(pub LinkIdent);

impl TelemetryFrame for LinkTelemetry {
    fn frame<F: embedded_can::Frame>(&self, topology: &Topology) -> Result<F, EncodeError> {
        topology.encode_outbound(&Message::LinkIdent(self.0))
    }
}

/// The payload link's controller and identification behind the node's parameter interface.
#[derive(Debug, Clone)]
pub struct LinkRobot {
    params: LinkParams,
    payload: Payload,
    cfg: LinkControl,
    /// The trajectory of `cfg`, evaluated each step.
    harmonics: Harmonics,
    /// Phase advance per control period, w_f T_c, and its (sin, cos).
    dx: f32,
    rot: (f32, f32),
    /// (sin x, cos x) of the trajectory's phase at the last step, and the periods until the
    /// next exact evaluation ([`ANCHOR_PERIODS`]; 0: at the next step).
    phasor: (f32, f32),
    anchor_in: u8,
    link: Link,
    /// Feedforward: inertia I + I_p + m_p l^2 and gravity coefficient (m d_c + m_p l) g.
    m_ff: f32,
    g_ff: f32,
    sampler: CausalSampler,
    ident: PayloadIdent,
    /// Whether the identification ran since the start (Idle before).
    started: bool,
    applied: bool,
    phase: Phase,
    command: Option<LinkCommandCode>,
    /// Last applied (clamped) torque: the sampler's tau of the next period.
    tau: f32,
    /// Sample number of the last step (`None` at the start of a run).
    last_sample: Option<u32>,
    /// Telemetry steps since the last `LinkIdent` ([`IDENT_DIVIDER`]; `telemetry` takes
    /// `&self`).
    telemetry_steps: core::cell::Cell<u8>,
}

impl LinkRobot {
    /// A robot with the link `params`, the prior payload `payload` and the settings `cfg`
    /// (all validated; f_c below the Nyquist frequency of T_c).
    pub fn new(params: LinkParams, payload: Payload, cfg: LinkControl) -> Result<Self, ModelError> {
        let link = Link::new(params)?;
        let (m_ff, g_ff) = (
            link.inertia(&payload)?,
            link.mass_moment(&payload)? * params.g0,
        );
        let n_c = Biquad::correlation_samples(cfg.f_c, cfg.t_c);
        let ident =
            PayloadIdent::new(link, &payload, cfg.rls(), n_c, cfg.se_rel_max).map_err(|_| {
                ModelError::InvalidParameter {
                    name: "lambda",
                    value: cfg.lambda,
                    expected: "a valid RLS setting",
                }
            })?;
        Ok(Self {
            params,
            payload,
            cfg,
            harmonics: Harmonics::of(&cfg),
            dx: cfg.w_f * cfg.t_c,
            rot: crate::math::sin_cos(wrap_phase(cfg.w_f * cfg.t_c)),
            phasor: (0.0, 1.0),
            anchor_in: 0,
            link,
            m_ff,
            g_ff,
            sampler: CausalSampler::new(cfg.f_c, cfg.t_c)?,
            ident,
            started: false,
            applied: false,
            phase: Phase::Hold {
                q_d: cfg.trajectory(0.0).0,
            },
            command: None,
            tau: 0.0,
            last_sample: None,
            telemetry_steps: core::cell::Cell::new(0),
        })
    }

    /// The settings in force.
    pub fn config(&self) -> &LinkControl {
        &self.cfg
    }

    /// The payload in force in the feedforward (the rows m_p, I_p).
    pub fn payload(&self) -> &Payload {
        &self.payload
    }

    /// The identification (estimates, standard errors, verdict: [`PayloadIdent::report`]).
    pub fn ident(&self) -> &PayloadIdent {
        &self.ident
    }

    /// The identification's report as `LinkIdent` carries it (se saturated at the wire's top).
    pub fn ident_message(&self) -> LinkIdent {
        let r = self.ident.report();
        let (state, reason) = match (self.started, r.verdict) {
            (false, _) => (LinkIdentState::Idle, LinkIdentReason::None),
            (true, Verdict::Converged) => (LinkIdentState::Converged, LinkIdentReason::None),
            // refused rows (non-finite, overflowing) said first: nothing was learned from them
            (true, Verdict::LargeError) if self.ident.rejected() > 0 => {
                (LinkIdentState::Identifying, LinkIdentReason::Rejected)
            }
            (true, Verdict::LargeError) => {
                (LinkIdentState::Identifying, LinkIdentReason::LargeError)
            }
            (true, Verdict::IllConditioned) => {
                (LinkIdentState::NotExciting, LinkIdentReason::IllConditioned)
            }
            (true, Verdict::LowInformation) => {
                (LinkIdentState::NotExciting, LinkIdentReason::LowInformation)
            }
        };
        // |se| within the signal's range; a NaN (no residual yet) shows as the top
        let sat = |x: f32, top: f32| if x >= 0.0 && x <= top { x } else { top };
        LinkIdent {
            theta_1: crate::math::clamp_abs(r.theta_1, 1.0e6),
            theta_2: crate::math::clamp_abs(r.theta_2, 1.0e6),
            se_1: sat(r.se_1, 0.040_95),
            se_2: sat(r.se_2, 0.004_095),
            state,
            reason,
            horizontal: r.horizontal,
            applied: self.applied,
        }
    }

    fn restart_ident(&mut self) -> Result<(), ModelError> {
        let n_c = Biquad::correlation_samples(self.cfg.f_c, self.cfg.t_c);
        self.ident = PayloadIdent::new(
            self.link,
            &self.payload,
            self.cfg.rls(),
            n_c,
            self.cfg.se_rel_max,
        )
        .map_err(|_| ModelError::InvalidParameter {
            name: "lambda",
            value: self.cfg.lambda,
            expected: "a valid RLS setting",
        })?;
        self.sampler.restart();
        self.started = true;
        Ok(())
    }

    /// `Apply`: the identified payload into the feedforward, if converged.
    fn apply(&mut self) -> Result<(), ModelError> {
        if self.ident.report().verdict != Verdict::Converged {
            return Ok(());
        }
        let Ok(p) = self.ident.payload() else {
            return Ok(());
        };
        self.m_ff = self.link.inertia(&p)?;
        self.g_ff = self.link.mass_moment(&p)? * self.params.g0;
        self.payload = p;
        self.applied = true;
        Ok(())
    }

    fn enter(&mut self, cmd: LinkCommandCode) -> Result<(), ModelError> {
        match cmd {
            LinkCommandCode::Hold => {
                self.phase = Phase::Hold {
                    q_d: self.cfg.trajectory(0.0).0,
                };
            }
            LinkCommandCode::Identify => {
                self.restart_ident()?;
                self.anchor_in = 0;
                self.phase = Phase::Trajectory {
                    x: 0.0,
                    identify: true,
                };
            }
            LinkCommandCode::Stop => {
                if let Phase::Trajectory { x, .. } = self.phase {
                    self.phase = Phase::Hold {
                        q_d: self.harmonics.at_phase(x).0,
                    };
                }
            }
            LinkCommandCode::Apply => {
                self.apply()?;
                if let Phase::Trajectory { x, .. } = self.phase {
                    self.phase = Phase::Trajectory { x, identify: false };
                }
            }
        }
        self.command = Some(cmd);
        Ok(())
    }

    fn law(&mut self, q: f32, qd: f32, periods: u32) -> Result<f32, ModelError> {
        let (q_d, qd_d, qdd_d, identify) = match &mut self.phase {
            Phase::Hold { q_d } => (*q_d, 0.0, 0.0, false),
            Phase::Trajectory { x, identify } => {
                #[allow(clippy::cast_precision_loss)]
                let dx = if periods <= 1 {
                    self.dx
                } else {
                    self.anchor_in = 0;
                    self.dx * periods as f32
                };
                *x += dx;
                if *x >= core::f32::consts::TAU {
                    *x = wrap_phase(*x);
                }
                let (s1, c1) = if self.anchor_in > 0 {
                    self.anchor_in -= 1;
                    let ((s, c), (sr, cr)) = (self.phasor, self.rot);
                    (s * cr + c * sr, c * cr - s * sr)
                } else {
                    self.anchor_in = ANCHOR_PERIODS - 1;
                    crate::math::sin_cos(*x)
                };
                self.phasor = (s1, c1);
                let (a, b, c) = self.harmonics.at(s1, c1);
                (a, b, c, *identify)
            }
        };
        let (s, _) = crate::math::sin_cos(q);
        let v = qdd_d + self.cfg.kp * (q_d - q) + self.cfg.kd * (qd_d - qd);
        let tau = crate::math::clamp_abs(self.m_ff * v + self.g_ff * s, self.cfg.tau_max);
        let tau = crate::error::finite_state("tau", tau)?;
        if identify {
            // the sample of the period that just ended (the torque held over it: self.tau)
            if let Some(sample) = self.sampler.push(s, qd, self.tau, periods)? {
                // a refused row is counted by the RLS and leaves it as it was
                let _ = self.ident.update(&sample);
            }
        }
        self.tau = tau;
        Ok(tau)
    }

    /// One step with the command `cmd` (the set-point), for any input type (the run-time
    /// robot choice, [`super::select`], passes its own).
    #[inline(always)]
    pub(crate) fn step_on<S>(
        &mut self,
        input: &RobotInput<S>,
        cmd: LinkCommandCode,
    ) -> RobotOutput {
        let [q, ..] = input.q;
        let [qd, ..] = input.qd;
        let periods = self
            .last_sample
            .map_or(1, |l| input.sample.wrapping_sub(l).max(1));
        self.last_sample = Some(input.sample);
        let result = if self.command == Some(cmd) {
            Ok(())
        } else {
            self.enter(cmd)
        }
        .and_then(|()| self.law(q, qd, periods));
        match result {
            Ok(tau) => RobotOutput {
                tau: [tau, 0.0, 0.0],
                fault: None,
            },
            Err(e) => {
                self.tau = 0.0;
                RobotOutput {
                    tau: [0.0; MAX_JOINTS],
                    fault: Some(super::robot::model_fault(e)),
                }
            }
        }
    }
}

impl Robot for LinkRobot {
    const JOINTS: usize = 1;
    const FIELDS: &'static [&'static [Field]] =
        &[LinkControl::FIELDS, LinkParams::FIELDS, Payload::FIELDS];
    type Setpoint = LinkCommandCode;
    const NO_SETPOINT: LinkCommandCode = LinkCommandCode::Hold;
    type Telemetry = LinkTelemetry;

    fn setpoint_of(msg: &Message) -> Option<LinkCommandCode> {
        match msg {
            Message::LinkCommand(c) => Some(c.command),
            _ => None,
        }
    }

    fn period_s(&self) -> f32 {
        self.cfg.t_c
    }

    fn param(&self, id: u16) -> Option<f32> {
        self.cfg
            .get(id)
            .or_else(|| self.params.get(id))
            .or_else(|| self.payload.get(id))
    }

    fn set_params(&mut self, items: &[(u16, f32)]) -> Result<(), (u16, ParamResult)> {
        let (mut c, mut p, mut pl) = (self.cfg, self.params, self.payload);
        for &(id, v) in items {
            if c.get(id).is_some() {
                write_rows(&mut c, &mut p, &[(id, v)])?;
            } else {
                write_rows(&mut p, &mut pl, &[(id, v)])?;
            }
        }
        let first = items.first().map_or(0, |i| i.0);
        *self = Self::new(p, pl, c).map_err(|_| (first, ParamResult::OutOfRange))?;
        Ok(())
    }

    fn start(&mut self) {
        self.command = None;
        self.last_sample = None;
        self.tau = 0.0;
        self.telemetry_steps.set(0);
    }

    fn step(&mut self, input: &RobotInput<LinkCommandCode>) -> RobotOutput {
        self.step_on(input, input.setpoint)
    }

    /// `LinkIdent` on the first telemetry step of a run and on every [`IDENT_DIVIDER`]-th after.
    fn telemetry(&self) -> Option<LinkTelemetry> {
        let n = self.telemetry_steps.get();
        self.telemetry_steps
            .set(if n + 1 >= IDENT_DIVIDER { 0 } else { n + 1 });
        (n == 0).then(|| LinkTelemetry(self.ident_message()))
    }

    fn tau_max(&self) -> [f32; MAX_JOINTS] {
        [self.cfg.tau_max, 0.0, 0.0]
    }

    /// The `LinkIdent` state, for the heartbeat (issue 15 item 2).
    fn ident_state(&self) -> LinkIdentState {
        self.ident_message().state
    }
}
