//! The payload link robot of the node (`firmware::node::LinkRobot`, seed Ex. 2) on its own,
//! through the `Robot` interface the node drives it with.
//!
//! References, none of them the robot's own formulas:
//! - the plant: the link with its tip payload written here from seed (7),
//!   `(I + I_p + m_p l^2) qdd + (m d_c + m_p l) g sin q = tau` (q from the downward vertical),
//!   in f64, RK4 at sub-steps under the zero-order-held torque;
//! - the trajectory: the module doc's Fourier sum written here in f64 (one sine and cosine per
//!   harmonic, no recurrence, no phasor), its derivatives by central finite differences;
//! - what the robot tracks, read back from its torque: three robots on the same steps with
//!   q = qd = 0, without gains and with kp or kd only, give `M qdd_d`, `M (qdd_d + K q_d)`,
//!   `M (qdd_d + K qd_d)` (M = I with no payload prior; the gravity term vanishes at q = 0);
//! - the trajectory's phase as the module doc states it (advanced by w_f T_c per period in
//!   f32, wrapped to [0, 2 pi)), so that the steps that evaluate sine and cosine exactly
//!   ([`ANCHOR_PERIODS`]) can be told bit for bit from the ones that rotate the phasor.
use firmware::config::{id_of, Described};
use firmware::model::link::{LinkParams, Payload};
use firmware::node::link::{Harmonics, LinkTelemetry, ANCHOR_PERIODS, IDENT_DIVIDER};
use firmware::node::{LinkControl, LinkRobot, Robot, RobotInput, TelemetryFrame};
use firmware::protocol::{
    CanFrame, FaultCode, LinkCommand, LinkCommandCode as Cmd, LinkIdent, LinkIdentReason,
    LinkIdentState, Message, Node as BusNode, ParamResult, Topology,
};

/// The plant's link and payload, as the node's rows hold them (f32 values that are exact in
/// binary, so the plant's f64 copy is the same link; g0 the f32 9.81 widened).
#[derive(Debug, Clone, Copy)]
struct Truth {
    i: f32,
    m_dc: f32,
    l: f32,
    g0: f32,
    m_p: f32,
    i_p: f32,
}

const TRUTH: Truth = Truth {
    i: 0.1875,
    m_dc: 0.5,
    l: 0.5,
    g0: 9.81,
    m_p: 1.25,
    i_p: 0.0625,
};

impl Truth {
    fn horizontal(self) -> Self {
        Self { g0: 0.0, ..self }
    }

    fn params(&self) -> LinkParams {
        LinkParams::new(self.i, self.m_dc, self.l, self.g0).unwrap()
    }

    /// I_p + m_p l^2: what seed (10) identifies without gravity.
    fn rho_p0(&self) -> f64 {
        f64::from(self.i_p) + f64::from(self.m_p) * f64::from(self.l).powi(2)
    }
}

/// The link of seed (7) in f64 (module doc).
#[derive(Debug, Clone, Copy)]
struct Plant {
    /// I + I_p + m_p l^2.
    inertia: f64,
    /// (m d_c + m_p l) g.
    gravity: f64,
    q: f64,
    qd: f64,
}

impl Plant {
    fn new(t: &Truth, q: f64, qd: f64) -> Self {
        let (i, m_dc, l, g0) = (
            f64::from(t.i),
            f64::from(t.m_dc),
            f64::from(t.l),
            f64::from(t.g0),
        );
        let (m_p, i_p) = (f64::from(t.m_p), f64::from(t.i_p));
        Self {
            inertia: i + i_p + m_p * l * l,
            gravity: (m_dc + m_p * l) * g0,
            q,
            qd,
        }
    }

    fn qdd(&self, q: f64, tau: f64) -> f64 {
        (tau - self.gravity * q.sin()) / self.inertia
    }

    /// `h` seconds under the constant `tau`: RK4 at four sub-steps.
    fn advance(&mut self, tau: f64, h: f64) {
        const SUB: u32 = 4;
        let dt = h / f64::from(SUB);
        for _ in 0..SUB {
            let (q, v) = (self.q, self.qd);
            let (k1q, k1v) = (v, self.qdd(q, tau));
            let (k2q, k2v) = (v + 0.5 * dt * k1v, self.qdd(q + 0.5 * dt * k1q, tau));
            let (k3q, k3v) = (v + 0.5 * dt * k2v, self.qdd(q + 0.5 * dt * k2q, tau));
            let (k4q, k4v) = (v + dt * k3v, self.qdd(q + dt * k3q, tau));
            self.q += dt / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
            self.qd += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
    }
}

/// The control period T_c of `c`.
fn t_c(c: &LinkControl) -> f32 {
    c.get_named("T_c").unwrap()
}

fn row(name: &str) -> u16 {
    let id = id_of(LinkControl::FIELDS, name);
    assert_ne!(id, 0, "{name}");
    id
}

fn control(rows: &[(&str, f32)]) -> LinkControl {
    let mut c = LinkControl::default();
    for &(name, v) in rows {
        c.set_named(name, v).unwrap();
    }
    c
}

fn robot(t: &Truth, prior: Payload, c: LinkControl) -> LinkRobot {
    let mut r = LinkRobot::new(t.params(), prior, c).unwrap();
    r.start();
    r
}

fn input(q: f32, qd: f32, sample: u32, cmd: Cmd) -> RobotInput<Cmd> {
    RobotInput {
        q: [q, 0.0, 0.0],
        qd: [qd, 0.0, 0.0],
        sample,
        setpoint: cmd,
        force: None,
    }
}

/// The trajectory rows of a [`LinkControl`] in f64: q0, w_f and (a_k, b_k) of k = 1..3.
struct Fourier {
    q0: f64,
    w_f: f64,
    ab: [(f64, f64); 3],
}

impl Fourier {
    fn of(c: &LinkControl) -> Self {
        let get = |name: &str| f64::from(c.get_named(name).unwrap());
        Self {
            q0: get("q0"),
            w_f: get("w_f"),
            ab: [1, 2, 3].map(|k| (get(&format!("a_{k}")), get(&format!("b_{k}")))),
        }
    }

    /// The trajectory of the module doc, at time `t`.
    fn q(&self, t: f64) -> f64 {
        (1..=3u8).zip(self.ab).fold(self.q0, |q, (k, (a, b))| {
            let w = self.w_f * f64::from(k);
            q + a / w * (w * t).sin() - b / w * (w * t).cos()
        })
    }

    /// `(q_d, qd_d, qdd_d)` at `t`: [`Fourier::q`] and its central differences.
    fn exact(&self, t: f64) -> (f64, f64, f64) {
        let (h1, h2) = (1e-5, 1e-3);
        let q = self.q(t);
        let qd = (self.q(t + h1) - self.q(t - h1)) / (2.0 * h1);
        let qdd = (self.q(t + h2) - 2.0 * q + self.q(t - h2)) / (h2 * h2);
        (q, qd, qdd)
    }
}

/// `(q_d, qd_d, qdd_d)` of `c`'s trajectory at `t` ([`Fourier::exact`]).
fn exact(c: &LinkControl, t: f64) -> (f64, f64, f64) {
    Fourier::of(c).exact(t)
}

/// Gain of the probe robots (module doc).
const K_PROBE: f32 = 100.0;

/// The torques of the three probe robots of `c` (module doc) stepped at q = qd = 0 on `steps`
/// (sample number and command each): no gains, kp = K only, kd = K only.
fn probe_taus(c: LinkControl, steps: &[(u32, Cmd)]) -> Vec<[f32; 3]> {
    let with = |kp: f32, kd: f32| {
        let mut c = c;
        c.set_named("kp", kp).unwrap();
        c.set_named("kd", kd).unwrap();
        robot(&TRUTH, Payload::default(), c)
    };
    let mut r = [with(0.0, 0.0), with(K_PROBE, 0.0), with(0.0, K_PROBE)];
    steps
        .iter()
        .map(|&(sample, cmd)| {
            r.each_mut().map(|r| {
                let out = r.step(&input(0.0, 0.0, sample, cmd));
                assert_eq!(out.fault, None);
                out.tau[0]
            })
        })
        .collect()
}

/// The reference `(q_d, qd_d, qdd_d)` the probe torques `tau` stand for (module doc).
fn reference(tau: [f32; 3]) -> (f64, f64, f64) {
    let [a, b, c] = tau.map(f64::from);
    let (m, k) = (f64::from(TRUTH.i), f64::from(K_PROBE));
    ((b - a) / (m * k), (c - a) / (m * k), a / m)
}

/// The phase x = w_f t (f32) the trajectory reaches at each of `steps` (entered with
/// `Identify` at the first), as the module doc has it: advanced by w_f T_c per period since
/// the last sample, wrapped to [0, 2 pi); and whether the step evaluates sine and cosine
/// exactly ([`ANCHOR_PERIODS`]: the first step, after a lost sample, every ANCHOR_PERIODS).
fn phases(c: &LinkControl, steps: &[(u32, Cmd)]) -> Vec<(f32, bool)> {
    let dx = c.get_named("w_f").unwrap() * t_c(c);
    let (mut x, mut last, mut since) = (0.0f32, None, 0u32);
    steps
        .iter()
        .map(|&(sample, _)| {
            let periods = last.map_or(1, |l: u32| sample - l);
            last = Some(sample);
            #[allow(clippy::cast_precision_loss)]
            let step = if periods == 1 {
                dx
            } else {
                dx * periods as f32
            };
            x += step;
            if x >= core::f32::consts::TAU {
                x -= core::f32::consts::TAU;
            }
            let anchor = since == 0 || periods > 1 || since == u32::from(ANCHOR_PERIODS);
            since = if anchor { 1 } else { since + 1 };
            (x, anchor)
        })
        .collect()
}

fn close(got: (f64, f64, f64), want: (f64, f64, f64), tol: [f64; 3], what: std::fmt::Arguments) {
    let e = [
        (got.0 - want.0).abs(),
        (got.1 - want.1).abs(),
        (got.2 - want.2).abs(),
    ];
    assert!(
        e.iter().zip(tol).all(|(e, t)| *e <= t),
        "{what}: {got:?} vs {want:?} (errors {e:?}, bounds {tol:?})"
    );
}

fn wide((a, b, c): (f32, f32, f32)) -> (f64, f64, f64) {
    (f64::from(a), f64::from(b), f64::from(c))
}

/// A setting other than the defaults in every trajectory row.
fn other_trajectory() -> LinkControl {
    control(&[
        ("q0", 0.3),
        ("w_f", 2.1),
        ("a_1", -0.7),
        ("b_1", 0.45),
        ("a_2", 0.8),
        ("b_2", -0.2),
        ("a_3", -0.35),
        ("b_3", 0.6),
    ])
}

/// `trajectory(t)` is the module doc's Fourier sum, its velocity and acceleration the central
/// differences of it, for times past the first periods (the phase wrapped) and before 0.
#[test]
fn the_trajectory_is_the_fourier_sum_and_its_derivatives() {
    for c in [LinkControl::default(), other_trajectory()] {
        for t in [0.0, 0.37, 1.9, 2.6, 4.99, 5.3, 7.7, 12.1, 19.6, -2.2] {
            let got = wide(c.trajectory(t as f32));
            close(
                got,
                exact(&c, t),
                [1e-5, 3e-5, 2e-4],
                format_args!("t = {t}"),
            );
        }
        // at a phase: the same sum at t = x / w_f, and what `Harmonics` evaluates
        let w_f = f64::from(c.get_named("w_f").unwrap());
        for x in [0.0f32, 0.8, 2.5, 4.4, 6.2] {
            let got = wide(c.at_phase(x));
            close(
                got,
                exact(&c, f64::from(x) / w_f),
                [1e-5, 3e-5, 2e-4],
                format_args!("x = {x}"),
            );
            assert_eq!(Harmonics::of(&c).at_phase(x), c.at_phase(x));
        }
    }
}

/// The samples of `n` steps from `start`, `Identify`, with `lost` periods lost before the
/// steps listed.
fn identify_steps(n: u32, lost: &[(u32, u32)]) -> Vec<(u32, Cmd)> {
    let mut s = 0;
    (0..n)
        .map(|k| {
            s += lost.iter().find(|l| l.0 == k).map_or(0, |l| l.1);
            let out = (s, Cmd::Identify);
            s += 1;
            out
        })
        .collect()
}

/// What the robot tracks on `Identify` is the trajectory at the phase reached: exactly the
/// evaluation at the phase on the first step, every [`ANCHOR_PERIODS`] and after a lost
/// sample; in between (the phasor rotated) within the rotation's rounding; the sine and
/// cosine really rotated in between (not evaluated: the M4 budget); past the phase's wrap at
/// 2 pi and after lost samples; and the f64 trajectory of the time of the step.
#[test]
fn the_reference_is_the_trajectory_at_the_phase_reached() {
    for c in [LinkControl::default(), other_trajectory()] {
        let steps = identify_steps(6500, &[(700, 2), (3001, 5), (4242, 1)]);
        let taus = probe_taus(c, &steps);
        let f = Fourier::of(&c);
        let (mut rotated, mut rotated_exact) = (0, 0);
        for (n, ((tau, (x, anchor)), &(sample, _))) in
            taus.iter().zip(phases(&c, &steps)).zip(&steps).enumerate()
        {
            let want = c.at_phase(x);
            if anchor {
                assert_eq!(tau[0], TRUTH.i * want.2, "step {n}: anchored at x = {x}");
            } else {
                rotated += 1;
                rotated_exact += usize::from(tau[0] == TRUTH.i * want.2);
            }
            let got = reference(*tau);
            close(
                got,
                wide(want),
                [1e-4, 3e-4, 1e-3],
                format_args!("step {n}, x = {x}"),
            );
            let t = f64::from(sample + 1) * f64::from(t_c(&c));
            close(
                got,
                f.exact(t),
                [2e-3, 6e-3, 2e-2],
                format_args!("step {n}, t = {t}"),
            );
        }
        assert!(
            rotated > 6000 && rotated_exact < rotated / 2,
            "{rotated_exact} of {rotated}"
        );
    }
}

/// `Hold` holds q_d(0) with no velocity or acceleration; `Stop` holds the reference the
/// trajectory reached; `Stop` or `Apply` while holding change nothing; `Identify` starts the
/// trajectory from t = 0 again.
#[test]
fn hold_and_stop_hold_references() {
    let c = LinkControl::default();
    let mut steps: Vec<(u32, Cmd)> = Vec::new();
    let push = |cmd: Cmd, n: u32, steps: &mut Vec<(u32, Cmd)>| {
        for _ in 0..n {
            steps.push((steps.len() as u32, cmd));
        }
    };
    push(Cmd::Hold, 50, &mut steps);
    push(Cmd::Identify, 1234, &mut steps);
    push(Cmd::Stop, 50, &mut steps);
    push(Cmd::Hold, 20, &mut steps);
    push(Cmd::Stop, 20, &mut steps);
    push(Cmd::Apply, 20, &mut steps);
    push(Cmd::Identify, 20, &mut steps);
    let refs: Vec<_> = probe_taus(c, &steps).into_iter().map(reference).collect();
    let f = Fourier::of(&c);
    let (q0, _, _) = f.exact(0.0);
    let held = |q: f64| (q, 0.0, 0.0);
    let tol = [1e-6, 1e-6, 1e-6];
    for (n, r) in refs.iter().enumerate() {
        let cmd = steps[n].1;
        match n {
            0..50 | 1334..1394 => close(*r, held(q0), tol, format_args!("step {n}: {cmd:?}")),
            // Stop: the last reference of the trajectory (its exact evaluation)
            1284..1334 => close(
                *r,
                (refs[1283].0, 0.0, 0.0),
                [2e-5, 1e-6, 1e-6],
                format_args!("step {n}: {cmd:?}"),
            ),
            50..1284 => {
                let t = (n - 49) as f64 * f64::from(t_c(&c));
                close(
                    *r,
                    f.exact(t),
                    [1e-3, 3e-3, 1e-2],
                    format_args!("step {n}: {cmd:?}"),
                );
            }
            _ => {
                let t = (n - 1393) as f64 * f64::from(t_c(&c));
                close(
                    *r,
                    f.exact(t),
                    [1e-5, 3e-5, 2e-4],
                    format_args!("step {n}: {cmd:?}"),
                );
            }
        }
    }
    assert!((refs[1283].0 - q0).abs() > 0.1, "the trajectory moved");
}

/// A run of the robot on the plant, and the trajectory's phase as the module doc has it
/// (restarted by `Identify`, advanced by w_f T_c each trajectory step, wrapped to [0, 2 pi)).
struct Run {
    robot: LinkRobot,
    plant: Plant,
    sample: u32,
    h: f64,
    last: Option<Cmd>,
    /// The trajectory's phase, while on it.
    x: Option<f32>,
}

impl Run {
    fn new(t: &Truth, prior: Payload, c: LinkControl) -> Self {
        let (q, qd, _) = exact(&c, 0.0);
        Self {
            robot: robot(t, prior, c),
            plant: Plant::new(t, q, qd),
            sample: 0,
            h: f64::from(t_c(&c)),
            last: None,
            x: None,
        }
    }

    fn step(&mut self, cmd: Cmd) -> f32 {
        #[allow(clippy::cast_possible_truncation)]
        let i = input(self.plant.q as f32, self.plant.qd as f32, self.sample, cmd);
        let out = self.robot.step(&i);
        assert_eq!(out.fault, None);
        self.plant.advance(f64::from(out.tau[0]), self.h);
        self.sample += 1;
        if self.last != Some(cmd) {
            match cmd {
                Cmd::Identify => self.x = Some(0.0),
                Cmd::Hold | Cmd::Stop => self.x = None,
                Cmd::Apply => {}
            }
        }
        self.last = Some(cmd);
        if let Some(x) = &mut self.x {
            let c = self.robot.config();
            *x += c.get_named("w_f").unwrap() * t_c(c);
            if *x >= core::f32::consts::TAU {
                *x -= core::f32::consts::TAU;
            }
        }
        out.tau[0]
    }

    /// `seconds` of `cmd`.
    fn run(&mut self, cmd: Cmd, seconds: f64) {
        for _ in 0..(seconds / self.h).round() as u32 {
            self.step(cmd);
        }
    }

    /// `seconds` of `cmd` on the trajectory: the RMS of q - q_d over them. A step's torque
    /// aims at the reference of the step's phase x over the period that follows, so the plant
    /// it drives is one period ahead: at the next step q = q_d(x / w_f + T_c).
    fn tracking(&mut self, cmd: Cmd, seconds: f64) -> f64 {
        let f = Fourier::of(self.robot.config());
        let n = (seconds / self.h).round() as u32;
        let mut sum = 0.0;
        for _ in 0..n {
            self.step(cmd);
            let x = f64::from(self.x.expect("on the trajectory"));
            sum += (self.plant.q - f.q(x / f.w_f + self.h)).powi(2);
        }
        (sum / f64::from(n)).sqrt()
    }

    fn message(&self) -> LinkIdent {
        self.robot.ident_message()
    }

    /// The state and reason of `LinkIdent`; the heartbeat's state is the same.
    fn verdict(&self) -> (LinkIdentState, LinkIdentReason) {
        let m = self.message();
        assert_eq!(self.robot.ident_state(), m.state);
        (m.state, m.reason)
    }
}

fn rel(got: f32, want: f64) -> f64 {
    (f64::from(got) - want).abs() / want.abs()
}

/// Under gravity (seed (8)): Idle before `Identify`; not exciting (too little information)
/// and the standard errors saturated at first; identifying with large errors; converged on
/// m_p within 1 % and I_p within 3 % of the plant's, the standard errors within
/// `se_rel_max`. `Apply` writes them into the payload rows and the feedforward: the
/// computed-torque law then balances the plant's own gravity and inertia, and tracks.
#[test]
fn the_payload_is_identified_under_gravity_and_applied() {
    let mut r = Run::new(&TRUTH, Payload::default(), LinkControl::default());
    r.run(Cmd::Hold, 0.2);
    let m = r.message();
    assert_eq!(r.verdict(), (LinkIdentState::Idle, LinkIdentReason::None));
    assert!(!m.applied && !m.horizontal);
    // the plant back at the trajectory's start
    let (q, qd, _) = exact(&LinkControl::default(), 0.0);
    r.plant = Plant::new(&TRUTH, q, qd);
    let e_before = r.tracking(Cmd::Identify, 0.5);
    let m = r.message();
    let raw = r.robot.ident().report();
    assert_eq!(
        r.verdict(),
        (LinkIdentState::NotExciting, LinkIdentReason::LowInformation)
    );
    assert!(raw.se_1 > 0.04095 && raw.se_2 > 0.004095, "{raw:?}");
    assert_eq!((m.se_1, m.se_2), (0.04095, 0.004095));
    // Apply before the verdict: nothing applied, the reason kept, the estimate frozen
    let mut early = r.robot.clone();
    for s in r.sample..r.sample + 100 {
        early.step(&input(-0.3, 0.1, s, Cmd::Apply));
    }
    let me = early.ident_message();
    assert_eq!((me.state, me.reason), (m.state, m.reason));
    assert!(!me.applied);
    assert_eq!(early.ident().report().theta_1, raw.theta_1);
    assert_eq!(*early.payload(), Payload::default());
    assert_eq!(early.param(id_of(Payload::FIELDS, "m_p")), Some(0.0));

    r.run(Cmd::Identify, 1.5);
    let m = r.message();
    let raw = r.robot.ident().report();
    assert_eq!(
        r.verdict(),
        (LinkIdentState::Identifying, LinkIdentReason::LargeError)
    );
    assert!(raw.se_1 < 0.04095 && raw.se_1 > 0.0);
    assert_eq!(m.se_1, raw.se_1);

    r.run(Cmd::Identify, 8.0);
    let m = r.message();
    assert_eq!(
        r.verdict(),
        (LinkIdentState::Converged, LinkIdentReason::None)
    );
    assert!(rel(m.theta_1, f64::from(TRUTH.m_p)) < 0.01, "{m:?}");
    assert!(rel(m.theta_2, f64::from(TRUTH.i_p)) < 0.03, "{m:?}");
    assert!(
        m.se_1 <= 0.01 * m.theta_1 && m.se_2 <= 0.01 * m.theta_2,
        "{m:?}"
    );
    assert!(!m.applied);

    // Apply: the rows hold the estimate, the estimate is frozen, the trajectory goes on
    r.step(Cmd::Apply);
    let m = r.message();
    assert!(m.applied);
    assert_eq!(
        r.verdict(),
        (LinkIdentState::Converged, LinkIdentReason::None)
    );
    assert_eq!(
        *r.robot.payload(),
        Payload::new(m.theta_1, m.theta_2).unwrap()
    );
    assert_eq!(
        r.robot.param(id_of(Payload::FIELDS, "m_p")),
        Some(m.theta_1)
    );
    assert_eq!(
        r.robot.param(id_of(Payload::FIELDS, "I_p")),
        Some(m.theta_2)
    );
    // after the transient from the prior's tracking error (kp 400, kd 40: 0.3 s)
    r.run(Cmd::Apply, 0.5);
    let e_after = r.tracking(Cmd::Apply, 1.5);
    assert_eq!(r.message(), m, "the estimate is frozen after Apply");
    assert!(e_before > 5e-3 && e_after < 1e-4, "{e_before} {e_after}");

    // the feedforward is the plant's: at rest on the held reference the torque is the
    // plant's gravity torque; a velocity there is damped with the plant's inertia times kd
    let (q0, _, _) = exact(&LinkControl::default(), 0.0);
    let plant = Plant::new(&TRUTH, q0, 0.0);
    let mut s = r.sample;
    let mut at = |q: f64, qd: f64| {
        s += 1;
        #[allow(clippy::cast_possible_truncation)]
        let out = r.robot.step(&input(q as f32, qd as f32, s, Cmd::Hold));
        f64::from(out.tau[0])
    };
    let tau_rest = at(q0, 0.0);
    let want = plant.gravity * q0.sin();
    assert!(
        (tau_rest - want).abs() < 2e-3 * want.abs(),
        "{tau_rest} vs {want}"
    );
    let tau_moving = at(q0, 0.5);
    let want = -plant.inertia * 40.0 * 0.5;
    assert!(
        (tau_moving - tau_rest - want).abs() < 5e-3 * want.abs(),
        "{tau_moving} vs {want}"
    );
}

/// With the plant's own payload as the prior, the computed-torque law of seed (7) tracks the
/// trajectory on the plant (the error dynamics e'' + kd e' + kp e = 0 up to the torque's
/// zero-order hold).
#[test]
fn with_the_plant_s_payload_the_computed_torque_law_tracks() {
    let prior = Payload::new(TRUTH.m_p, TRUTH.i_p).unwrap();
    for c in [LinkControl::default(), other_trajectory()] {
        let mut r = Run::new(&TRUTH, prior, c);
        r.run(Cmd::Identify, 0.3);
        let e = r.tracking(Cmd::Identify, 3.0);
        assert!(e < 1e-4, "{e}");
    }
}

/// Without gravity (seed (10)) only I_p + m_p l^2 is identified: the horizontal flag, one
/// estimate within 1 %, none and no error for the second; `Apply` puts it in as the
/// equivalent payload (0, I_p + m_p l^2), and no gravity term.
#[test]
fn without_gravity_only_i_p_plus_m_p_l2_is_identified() {
    let t = TRUTH.horizontal();
    let mut r = Run::new(&t, Payload::default(), LinkControl::default());
    r.run(Cmd::Identify, 3.0);
    let m = r.message();
    let raw = r.robot.ident().report();
    assert!(m.horizontal);
    assert_eq!(
        (m.state, m.reason),
        (LinkIdentState::Converged, LinkIdentReason::None)
    );
    assert!(rel(m.theta_1, t.rho_p0()) < 0.01, "{m:?}");
    assert_eq!((m.theta_2, m.se_2), (0.0, 0.0));
    assert_eq!(m.se_1, raw.se_1);
    r.step(Cmd::Apply);
    assert!(r.message().applied);
    assert_eq!(*r.robot.payload(), Payload::new(0.0, m.theta_1).unwrap());
    // on the held reference at rest: no torque at all (no gravity)
    let q0 = r.robot.config().trajectory(0.0).0;
    let out = r.robot.step(&input(q0, 0.0, r.sample, Cmd::Hold));
    assert_eq!(out.tau[0], 0.0);
    r.run(Cmd::Identify, 0.5);
    let e = r.tracking(Cmd::Identify, 0.5);
    assert!(e < 1e-4, "{e}");
}

/// The rows `cond_max` and `lambda` are the RLS's: a condition bound of 1 (no data are that
/// well conditioned) makes the same run not exciting (ill conditioned); a forgetting factor
/// of 0.995 (memory 200 samples) follows a payload changed during the run, which a long
/// memory would average with the old one.
#[test]
fn the_condition_bound_and_the_forgetting_factor_reach_the_rls() {
    let mut r = Run::new(&TRUTH, Payload::default(), control(&[("cond_max", 1.0)]));
    r.run(Cmd::Identify, 2.0);
    let m = r.message();
    assert_eq!(
        (m.state, m.reason),
        (LinkIdentState::NotExciting, LinkIdentReason::IllConditioned)
    );
    let mut r = Run::new(&TRUTH, Payload::default(), control(&[("lambda", 0.995)]));
    r.run(Cmd::Identify, 3.0);
    let m = r.message();
    assert!(rel(m.theta_1, f64::from(TRUTH.m_p)) < 0.01, "{m:?}");
    let heavier = Truth {
        m_p: 2.0,
        i_p: 0.125,
        ..TRUTH
    };
    r.plant = Plant::new(&heavier, r.plant.q, r.plant.qd);
    r.run(Cmd::Identify, 1.5);
    let m = r.message();
    assert!(
        rel(m.theta_1, 2.0) < 0.01 && rel(m.theta_2, 0.125) < 0.05,
        "{m:?}"
    );
}

/// Rows the RLS refused (an absurd but finite velocity: its rows overflow) are the reason
/// while the error is large; refused or not, no fault and a torque within the limit.
#[test]
fn refused_rows_are_the_reason_while_the_error_is_large() {
    let mut r = Run::new(&TRUTH, Payload::default(), LinkControl::default());
    r.run(Cmd::Identify, 2.0);
    assert_eq!(r.message().reason, LinkIdentReason::LargeError);
    assert_eq!(r.robot.ident().rejected(), 0);
    #[allow(clippy::cast_possible_truncation)]
    let out = r
        .robot
        .step(&input(r.plant.q as f32, 1e30, r.sample, Cmd::Identify));
    r.sample += 1;
    assert_eq!(out.fault, None);
    assert_eq!(out.tau[0].abs(), 100.0);
    r.run(Cmd::Identify, 0.04);
    assert!(r.robot.ident().rejected() > 0);
    let m = r.message();
    assert_eq!(
        (m.state, m.reason),
        (LinkIdentState::Identifying, LinkIdentReason::Rejected)
    );
}

/// A non-finite position or velocity: the fault NonFinite and zero torque (held or
/// identifying).
#[test]
fn a_non_finite_state_faults_with_zero_torque() {
    for (q, qd, cmd) in [
        (f32::NAN, 0.0, Cmd::Hold),
        (f32::INFINITY, 0.0, Cmd::Identify),
        (0.1, f32::NAN, Cmd::Hold),
        (0.1, f32::NAN, Cmd::Identify),
        (0.1, f32::NEG_INFINITY, Cmd::Identify),
    ] {
        let mut r = robot(&TRUTH, Payload::default(), LinkControl::default());
        let first = r.step(&input(0.1, 0.0, 0, cmd));
        assert_eq!(first.fault, None);
        assert_ne!(first.tau[0], 0.0);
        let out = r.step(&input(q, qd, 1, cmd));
        assert_eq!(out.fault, Some(FaultCode::NonFinite), "{q} {qd} {cmd:?}");
        assert_eq!(out.tau, [0.0; 3]);
    }
}

/// The torque is clamped at the row `tau_max`, both ways; within it, it is the law's.
#[test]
fn the_torque_is_clamped_at_tau_max() {
    let mut r = robot(&TRUTH, Payload::default(), control(&[("tau_max", 2.5)]));
    let (q0, _, _) = exact(&LinkControl::default(), 0.0);
    let (m, g) = (
        f64::from(TRUTH.i),
        f64::from(TRUTH.m_dc) * f64::from(TRUTH.g0),
    );
    for (s, dq) in [1.0, -1.0, 1e-3, -4e-3].into_iter().enumerate() {
        let q = q0 + dq;
        #[allow(clippy::cast_possible_truncation)]
        let out = r.step(&input(q as f32, 0.0, s as u32, Cmd::Hold));
        let law = m * 400.0 * (q0 - q) + g * q.sin();
        let want = law.clamp(-2.5, 2.5);
        assert!(
            (f64::from(out.tau[0]) - want).abs() < 1e-4,
            "{dq}: {out:?} vs {want}"
        );
    }
}

/// `set_params`: all or none; a refused set (a cut-off above the Nyquist frequency, a
/// forgetting factor or a payload out of range, an unknown id) leaves the robot as it was
/// and running on as it would have; an accepted one is in force in every section.
#[test]
fn refused_settings_leave_the_robot_as_it_was() {
    let m_p = id_of(Payload::FIELDS, "m_p");
    let i_link = id_of(LinkParams::FIELDS, "I");
    let mut r = robot(&TRUTH, Payload::default(), LinkControl::default());
    // identifying on a made-up motion, samples `from..from + n`
    let steps = |r: &mut LinkRobot, from: u32, n: u32| -> Vec<f32> {
        (from..from + n)
            .map(|s| {
                #[allow(clippy::cast_precision_loss)]
                let q = 0.3 * (s as f32 * 1e-2).sin();
                r.step(&input(q, 0.1, s, Cmd::Identify)).tau[0]
            })
            .collect()
    };
    steps(&mut r, 0, 300);
    let mut s = 300;
    for (items, refused) in [
        (
            vec![(row("f_c"), 600.0)],
            (row("f_c"), ParamResult::OutOfRange),
        ),
        (
            vec![(row("lambda"), 0.5)],
            (row("lambda"), ParamResult::OutOfRange),
        ),
        (
            vec![(row("kp"), 300.0), (row("f_c"), 501.0)],
            (row("kp"), ParamResult::OutOfRange),
        ),
        (
            vec![(row("kp"), 300.0), (m_p, -1.0)],
            (m_p, ParamResult::OutOfRange),
        ),
        (vec![(0x7ff0, 1.0)], (0x7ff0, ParamResult::UnknownParam)),
    ] {
        let before = r.clone();
        assert_eq!(r.set_params(&items), Err(refused), "{items:?}");
        assert_eq!(r.param(row("kp")), Some(400.0));
        assert_eq!(r.param(row("f_c")), Some(5.0));
        assert_eq!(r.param(row("lambda")), Some(1.0));
        let mut b = before;
        assert_eq!(steps(&mut r, s, 200), steps(&mut b, s, 200), "{items:?}");
        s += 200;
        assert_eq!(r.ident_message(), b.ident_message());
    }
    assert_eq!(r.param(0x7ff0), None);
    assert_eq!(
        r.set_params(&[
            (row("kp"), 250.0),
            (i_link, 0.25),
            (m_p, 0.5),
            (row("T_c"), 2e-3)
        ]),
        Ok(())
    );
    assert_eq!(r.param(row("kp")), Some(250.0));
    assert_eq!(r.config().get_named("kp"), Some(250.0));
    assert_eq!(r.param(i_link), Some(0.25));
    assert_eq!(r.param(m_p), Some(0.5));
    assert_eq!(r.payload().m_p, 0.5);
    assert_eq!(r.period_s(), 2e-3);
    // a fresh start on the new rows: Idle, holding q_d(0) with their gravity torque
    assert_eq!(r.ident_state(), LinkIdentState::Idle);
    let q0 = r.config().trajectory(0.0).0;
    let out = r.step(&input(q0, 0.0, s + 1, Cmd::Hold));
    let g = (f64::from(TRUTH.m_dc) + 0.5 * f64::from(TRUTH.l)) * f64::from(TRUTH.g0);
    let want = g * f64::from(q0).sin();
    assert!(
        (f64::from(out.tau[0]) - want).abs() < 1e-5 * want.abs(),
        "{out:?} {want}"
    );
    // the Nyquist frequency is that of the new period: 250 Hz
    assert_eq!(
        r.set_params(&[(row("f_c"), 260.0)]),
        Err((row("f_c"), ParamResult::OutOfRange))
    );
    assert_eq!(r.set_params(&[(row("f_c"), 240.0)]), Ok(()));
}

/// `LinkIdent` goes out on the first telemetry step of a run and on every tenth after; a
/// start begins the count again; the frame is the controller's `LinkIdent` of the report.
#[test]
fn link_ident_goes_out_on_the_first_telemetry_step_and_every_tenth_after() {
    assert_eq!(IDENT_DIVIDER, 10);
    let mut r = Run::new(&TRUTH, Payload::default(), LinkControl::default());
    r.run(Cmd::Identify, 1.6);
    let sent: Vec<bool> = (0..25).map(|_| r.robot.telemetry().is_some()).collect();
    let want: Vec<bool> = (0..25).map(|n| n % 10 == 0).collect();
    assert_eq!(sent, want);
    r.robot.start();
    let t = r.robot.telemetry().expect("the first after a start");
    assert_eq!(r.robot.telemetry(), None);
    let m = r.message();
    assert_eq!(t, LinkTelemetry(m));
    let f: CanFrame = t.frame(&Topology::DEFAULT).unwrap();
    let Ok((BusNode::Controller, Message::LinkIdent(got))) = Topology::DEFAULT.decode(&f) else {
        panic!("{f:?}");
    };
    assert_eq!(
        (got.state, got.reason, got.horizontal, got.applied),
        (m.state, m.reason, m.horizontal, m.applied)
    );
    assert!((got.theta_1 - m.theta_1).abs() < 1e-3 && (got.se_1 - m.se_1).abs() < 2e-5);
    assert!(
        m.theta_1 > 1.0 && m.state == LinkIdentState::Identifying,
        "{m:?}"
    );
}

/// The robot's side of the node interface: one joint, its period and torque limit, the
/// `LinkCommand` set-point (and no other message's).
#[test]
fn the_robot_interface() {
    let r = robot(&TRUTH, Payload::default(), control(&[("tau_max", 42.0)]));
    assert_eq!(LinkRobot::JOINTS, 1);
    assert_eq!(LinkRobot::NO_SETPOINT, Cmd::Hold);
    assert_eq!(r.period_s(), 1e-3);
    assert_eq!(r.tau_max(), [42.0, 0.0, 0.0]);
    for &cmd in Cmd::ALL {
        let msg = Message::LinkCommand(LinkCommand { command: cmd });
        assert_eq!(LinkRobot::setpoint_of(&msg), Some(cmd));
    }
    let other = Message::LinkIdent(r.ident_message());
    assert_eq!(LinkRobot::setpoint_of(&other), None);
    assert_eq!(r.param(row("kd")), Some(40.0));
    assert_eq!(r.param(id_of(LinkParams::FIELDS, "l")), Some(TRUTH.l));
}

/// `start` forgets the run: the same command on the next step enters again (`Identify`
/// restarts the estimate from the prior).
#[test]
fn start_forgets_the_run() {
    let mut r = Run::new(&TRUTH, Payload::default(), LinkControl::default());
    r.run(Cmd::Identify, 1.0);
    assert!(r.message().theta_1 > 1.0);
    r.robot.start();
    r.step(Cmd::Identify);
    let m = r.message();
    assert_eq!((m.theta_1, m.theta_2), (0.0, 0.0));
    assert_eq!(m.state, LinkIdentState::NotExciting);
}
