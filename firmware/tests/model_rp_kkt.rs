//! The RP arm's f32 reduced dynamics (seed Ex. 3) against an independent f64 KKT reference on
//! random feasible states: random parameters over a wide physical range, configurations on the
//! guide including both of its ends (sin q1 + cos q1 -> 0, q2 up to [`Q2_END`]), tangent
//! velocities.
//!
//! The reference is written from (12) directly, in f64, at the f32 inputs as given (exact in
//! f64): M = diag(I1 + I2 + m2 (q2 - d)^2, m2) and c = Mdot qdot - dT/dq from the kinetic
//! energy, A = dh/dq of h = q2 (cos q1 + sin q1) - L, D of (13) (the seed's choice of the
//! complement), and the KKT system [M -A^T; A 0][qdd; lambda] = [tau - c; -Adot qdot] solved by
//! LU (and cross-checked against its Schur complement). udot = D qdd + Ddot qdot. The velocity is
//! the tangent velocity the firmware's reduced model reads: the qdot* with A qdot* = 0 and
//! D qdot* = D qdot (the f32 rounding of a tangent velocity leaves it off the tangent by one
//! rounding; the reduced model (14)-(18) sees qdot only through u = D qdot).
//!
//! Torques: tau = tau_n + M G udot_t - A^T lambda_t, with tau_n the torque that keeps the motion
//! (udot = 0, lambda = 0) and the tangential and normal parts drawn at 0.3x to 3x its size
//! (random sign, log-uniform), so lambda and udot are the size of what the state and the
//! commanded deviation make them; the reference recomputes both from the f32 tau. (A wider
//! spread makes lambda or udot small against tau: its f32 error then grows with that condition
//! number, as the error bound in `firmware::model::rp` says; 1e-4 at a spread of 100.)
//!
//! Acceptance (issue 12): worst relative error <= 2e-5 for lambda (18) and udot (17), or twice
//! their f32 input-rounding sensitivity where that is larger; for tau_d (19), tau_0 (23) and
//! G^T M G, <= max(1e-6, 2 x the f32 input-rounding sensitivity), the sensitivity being the sum
//! over the f32 inputs (state, torque, parameters) of the largest change of the f64 reference
//! when that input moves by one ulp. The graded bound for lambda and udot serves the states
//! near the ends of the guide (sin q1 + cos q1 -> 0, q2 up to 320 L): there one ulp of the inputs
//! moves the exact lambda by up to 2e-3 relative, so no f32 evaluation from these inputs can
//! promise 2e-5. Measured 2026-12-17 (2-core x86_64 dev VM) over seeds 1..=300 (1.2 million
//! states): worst error / bound 0.27 (lambda), 0.22 (udot), 0.78 (tau_d), 0.25 (tau_0), 0.53
//! (G^T M G); widest lambda/udot bound 4.0e-3; the formula before issue 12 had lambda errors of
//! 36 %.
//!
//! Runs >= 2000 states per test from a fixed seed (printed; set `RP_KKT_SEED` to run another:
//! see `DEFAULT_SEED` for what other seeds found).
use firmware::model::rp::{RpArm, RpParams};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use rand::rngs::StdRng;
use rand::{Rng as _, RngCore, SeedableRng};

type V2 = Vector2<f64>;

/// The far end of the guide that the states reach: q2 <= 100 m (the wire's position range).
const Q2_END: f64 = 100.0;
/// States per test.
const N: usize = 4000;

// ------------------------------------------------------------------ random numbers

/// The draws the cases need, over rand's seeded `StdRng`.
struct Rng(StdRng);

impl Rng {
    fn seeded(seed: u64) -> Self {
        Self(StdRng::seed_from_u64(seed))
    }
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    /// Uniform in [a, b).
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.0.random::<f64>()
    }
    /// 10^U(a, b).
    fn log(&mut self, a: f64, b: f64) -> f64 {
        10f64.powf(self.uniform(a, b))
    }
    fn sign(&mut self) -> f64 {
        if self.0.random::<bool>() {
            1.0
        } else {
            -1.0
        }
    }
}

/// The seed CI runs (deterministic). Seeds 1..=300 all pass (see the module's doc); the largest
/// relative errors of lambda (to 2.3e-4, seed 124) sit near the ends of the guide where the
/// bound is graded by the input sensitivity. Replay or explore with `RP_KKT_SEED=<n>`.
const DEFAULT_SEED: u64 = 20_261_217;

fn seed() -> u64 {
    let s = std::env::var("RP_KKT_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_SEED);
    println!("RP_KKT_SEED={s}");
    s
}

fn r32(x: f64) -> f64 {
    x as f32 as f64
}

// ------------------------------------------------------------------ the f64 reference

/// The RP arm at f32 parameters, in f64.
#[derive(Clone, Copy, Debug)]
struct Ref {
    i1: f64,
    i2: f64,
    m2: f64,
    d: f64,
    l: f64,
}

impl Ref {
    fn of(p: &RpParams) -> Self {
        Self {
            i1: p.i1 as f64,
            i2: p.i2 as f64,
            m2: p.m2 as f64,
            d: p.d as f64,
            l: p.l as f64,
        }
    }

    /// M(q) from T = (I1 + I2) qd1^2 / 2 + m2 ((q2 - d)^2 qd1^2 + qd2^2) / 2.
    fn m(&self, q: &V2) -> Matrix2<f64> {
        let r = q.y - self.d;
        Matrix2::new(self.i1 + self.i2 + self.m2 * r * r, 0.0, 0.0, self.m2)
    }

    /// c = Mdot qdot - dT/dq (Lagrange), with dM/dq2 = diag(2 m2 (q2 - d), 0).
    fn c(&self, q: &V2, qd: &V2) -> V2 {
        let dm11 = 2.0 * self.m2 * (q.y - self.d);
        let mdot_qd = V2::new(dm11 * qd.y * qd.x, 0.0);
        let dt_dq = V2::new(0.0, 0.5 * dm11 * qd.x * qd.x);
        mdot_qd - dt_dq
    }

    /// A = dh/dq of h = q2 (cos q1 + sin q1) - L.
    fn a(&self, q: &V2) -> V2 {
        let (s, c) = q.x.sin_cos();
        V2::new(q.y * (c - s), c + s)
    }

    /// Adot = d/dt A along qdot (rows of the Hessian of h times qdot).
    fn a_dot(&self, q: &V2, qd: &V2) -> V2 {
        let (s, c) = q.x.sin_cos();
        let hess = Matrix2::new(-q.y * (c + s), c - s, c - s, 0.0);
        hess * qd
    }

    /// D of seed (13): (-q2 (sin q1 + cos q1) / 2, (cos q1 - sin q1) / 2).
    fn d(&self, q: &V2) -> V2 {
        let (s, c) = q.x.sin_cos();
        V2::new(-0.5 * q.y * (s + c), 0.5 * (c - s))
    }

    /// Ddot along qdot (the Jacobian of D's entries times qdot).
    fn d_dot(&self, q: &V2, qd: &V2) -> V2 {
        let (s, c) = q.x.sin_cos();
        let dd1 = V2::new(-0.5 * q.y * (c - s), -0.5 * (s + c));
        let dd2 = V2::new(-0.5 * (s + c), 0.0);
        V2::new(dd1.dot(qd), dd2.dot(qd))
    }

    /// (A; D) as a matrix.
    fn ad(&self, q: &V2) -> Matrix2<f64> {
        let (a, d) = (self.a(q), self.d(q));
        Matrix2::new(a.x, a.y, d.x, d.y)
    }

    /// The qdot with A qdot = 0 and D qdot = u.
    fn tangent(&self, q: &V2, u: f64) -> V2 {
        self.ad(q)
            .lu()
            .solve(&V2::new(0.0, u))
            .expect("(A; D) is invertible off q2 = 0")
    }

    /// The tangent velocity with the same u = D qdot as `qd`.
    fn project(&self, q: &V2, qd: &V2) -> V2 {
        self.tangent(q, self.d(q).dot(qd))
    }

    /// (qdd, lambda) of [M -A^T; A 0][qdd; lambda] = [tau - c; -Adot qdot], by LU.
    fn kkt(&self, q: &V2, qd: &V2, tau: &V2) -> (V2, f64) {
        let m = self.m(q);
        let a = self.a(q);
        let k = Matrix3::new(
            m[(0, 0)],
            m[(0, 1)],
            -a.x,
            m[(1, 0)],
            m[(1, 1)],
            -a.y,
            a.x,
            a.y,
            0.0,
        );
        let f = tau - self.c(q, qd);
        let rhs = Vector3::new(f.x, f.y, -self.a_dot(q, qd).dot(qd));
        let s = k.lu().solve(&rhs).expect("the KKT matrix is nonsingular");
        // Cross-check: the Schur complement of M (M is diagonal here).
        let minv = m.try_inverse().expect("M > 0");
        let lambda_schur = (rhs.z - a.dot(&(minv * f))) / a.dot(&(minv * a));
        let tol = 1e-9
            * (lambda_schur.abs() + (a.dot(&(minv * f)).abs() + rhs.z.abs()) / a.dot(&(minv * a)));
        assert!(
            (s.z - lambda_schur).abs() <= tol,
            "KKT LU {} vs Schur {lambda_schur}",
            s.z
        );
        (V2::new(s.x, s.y), s.z)
    }

    /// udot = D qdd + Ddot qdot under tau.
    fn udot(&self, q: &V2, qd: &V2, tau: &V2) -> f64 {
        let (qdd, _) = self.kkt(q, qd, tau);
        self.d(q).dot(&qdd) + self.d_dot(q, qd).dot(qd)
    }

    /// G = (A; D)^-1 (0, 1).
    fn g(&self, q: &V2) -> V2 {
        self.tangent(q, 1.0)
    }

    /// Gdot v = d/dt ((A; D)^-1) (0, v) = -(A; D)^-1 (Adot; Ddot) G v, along qdot.
    fn gdot(&self, q: &V2, qd: &V2, v: f64) -> V2 {
        let (ad, g) = (self.ad(q), self.g(q) * v);
        let rates = V2::new(self.a_dot(q, qd).dot(&g), self.d_dot(q, qd).dot(&g));
        -ad.lu().solve(&rates).expect("(A; D) is invertible")
    }

    /// The torque that keeps the motion: M Gdot u_d + c at the tangent velocity with D qdot as
    /// in `qd` (G, Gdot from (A; D)^-1, not from (16)).
    fn tau_d(&self, q: &V2, qd: &V2, u_d: f64) -> V2 {
        let qs = self.project(q, qd);
        self.m(q) * self.gdot(q, &qs, u_d) + self.c(q, &qs)
    }

    fn reduced_inertia(&self, q: &V2) -> f64 {
        let g = self.g(q);
        g.dot(&(self.m(q) * g))
    }

    fn tau_0(&self, q: &V2, lambda0: f64) -> V2 {
        -self.a(q) * lambda0
    }
}

// ------------------------------------------------------------------ random feasible states

struct Case {
    p: RpParams,
    q: Vector2<f32>,
    qd: Vector2<f32>,
    tau: Vector2<f32>,
    /// u as an f32 input (u_d of tau_d), lambda0 of tau_0.
    u_d: f32,
    lambda0: f32,
}

fn case(rng: &mut Rng) -> Case {
    loop {
        let l = rng.log(-1.0, 1.0);
        let p = RpParams {
            i1: rng.log(-3.0, 1.0) as f32,
            i2: rng.log(-3.0, 1.0) as f32,
            m2: rng.log(-2.0, 2.0) as f32,
            d: (rng.uniform(-1.0, 1.0) * l) as f32,
            l: l as f32,
        };
        // theta = q1 + pi/4 in (0, pi): either anywhere, or within 1e-4..0.3 rad of an end.
        let theta = match rng.next() % 5 {
            0 | 1 => rng.uniform(1e-3, std::f64::consts::PI - 1e-3),
            2 | 3 => rng.log(-4.0, -0.5),
            _ => std::f64::consts::PI - rng.log(-4.0, -0.5),
        };
        let q1 = theta - std::f64::consts::FRAC_PI_4;
        let q2 = p.l as f64 / (q1.sin() + q1.cos());
        if !(q2 > 0.0 && q2 <= Q2_END) {
            continue;
        }
        let q = Vector2::new(q1 as f32, q2 as f32);
        let r = Ref::of(&p);
        let qf = q.cast::<f64>();
        let u = rng.sign() * rng.log(-2.0, 1.0);
        let u_d = u as f32;
        let qd_exact = r.tangent(&qf, r32(u));
        let qd = qd_exact.map(|x| x as f32);
        let qs = r.project(&qf, &qd.cast::<f64>());
        // tau = tau_n + M G udot_t - A^T lambda_t, each deviation 0.3x..3x |tau_n|.
        let tau_n = r.tau_d(&qf, &qd.cast::<f64>(), r.d(&qf).dot(&qs));
        let n = tau_n.amax();
        let mg = r.m(&qf) * r.g(&qf);
        let at = r.a(&qf);
        let spread = 0.5 * 10f64.log10();
        let udot_t = rng.sign() * rng.log(-spread, spread) * n / mg.amax();
        let lambda_t = rng.sign() * rng.log(-spread, spread) * n / at.amax();
        let tau = (tau_n + mg * udot_t - at * lambda_t).map(|x| x as f32);
        let lambda0 = (rng.sign() * rng.log(-2.0, 3.0)) as f32;
        if RpArm::new(p).is_err() || !tau.iter().all(|x| x.is_finite() && *x != 0.0) {
            continue;
        }
        return Case {
            p,
            q,
            qd,
            tau,
            u_d,
            lambda0,
        };
    }
}

// ------------------------------------------------------------------ error bookkeeping

/// Worst relative error seen, with the case that gave it.
#[derive(Default)]
struct Worst {
    rel: f64,
    /// The error as a multiple of the allowed bound (for the sensitivity-graded quantities).
    of_bound: f64,
    at: String,
}

impl Worst {
    fn see(&mut self, rel: f64, bound: f64, at: impl FnOnce() -> String) {
        let of_bound = rel / bound;
        if of_bound > self.of_bound || (rel > self.rel && of_bound >= self.of_bound) {
            self.rel = self.rel.max(rel);
            self.of_bound = of_bound;
            self.at = at();
        } else {
            self.rel = self.rel.max(rel);
        }
    }
}

fn ulp_step(x: f32, up: bool) -> f32 {
    let b = x.to_bits();
    let step = if (x >= 0.0) == up { b + 1 } else { b - 1 };
    if x == 0.0 {
        if up {
            f32::from_bits(1)
        } else {
            -f32::from_bits(1)
        }
    } else {
        f32::from_bits(step)
    }
}

/// The f32 inputs of a case as a flat list, and the case rebuilt from such a list.
fn inputs(c: &Case) -> [f32; 9] {
    [
        c.q.x, c.q.y, c.qd.x, c.qd.y, c.u_d, c.lambda0, c.p.i1, c.p.i2, c.p.m2,
    ]
}

fn with_inputs(c: &Case, x: &[f32; 9], d: f32) -> (Ref, V2, V2, f64, f64) {
    let p = RpParams {
        i1: x[6],
        i2: x[7],
        m2: x[8],
        d,
        l: c.p.l,
    };
    (
        Ref::of(&p),
        V2::new(x[0] as f64, x[1] as f64),
        V2::new(x[2] as f64, x[3] as f64),
        x[4] as f64,
        x[5] as f64,
    )
}

/// The f32 input-rounding sensitivity of `f`: the sum over the f32 inputs (the list, and d) of
/// the largest change (inf-norm) of `f` when that input moves by one ulp, i.e. the first-order
/// change when every input is off by one ulp at once.
fn sensitivity(c: &Case, f: impl Fn(&Ref, &V2, &V2, f64, f64) -> V2) -> f64 {
    let base = inputs(c);
    let (r, q, qd, u, l0) = with_inputs(c, &base, c.p.d);
    let y0 = f(&r, &q, &qd, u, l0);
    let mut sum = 0.0f64;
    for k in 0..10 {
        let mut worst = 0.0f64;
        for up in [false, true] {
            let mut x = base;
            let mut d = c.p.d;
            if k < 9 {
                x[k] = ulp_step(x[k], up);
            } else {
                d = ulp_step(d, up);
            }
            let (r, q, qd, u, l0) = with_inputs(c, &x, d);
            worst = worst.max((f(&r, &q, &qd, u, l0) - y0).amax());
        }
        sum += worst;
    }
    sum
}

/// As [`sensitivity`] for a function of the state and the torque: the inputs also include
/// tau's two f32 entries; returns the sensitivity of each of `f`'s two outputs.
fn sensitivity_with_tau(c: &Case, f: impl Fn(&Ref, &V2, &V2, &V2) -> V2) -> V2 {
    let base = inputs(c);
    let tau0 = c.tau;
    let eval = |x: &[f32; 9], d: f32, tau: &Vector2<f32>| {
        let (r, q, qd, _, _) = with_inputs(c, x, d);
        f(&r, &q, &qd, &tau.cast::<f64>())
    };
    let y0 = eval(&base, c.p.d, &tau0);
    let mut sum = V2::zeros();
    // inputs 0..9 of `inputs`, d, tau.x, tau.y (u_d and lambda0 do not enter: no change)
    for k in 0..12 {
        let mut worst = V2::zeros();
        for up in [false, true] {
            let (mut x, mut d, mut tau) = (base, c.p.d, tau0);
            match k {
                0..=8 => x[k] = ulp_step(x[k], up),
                9 => d = ulp_step(d, up),
                10 => tau.x = ulp_step(tau.x, up),
                _ => tau.y = ulp_step(tau.y, up),
            }
            worst = worst.sup(&(eval(&x, d, &tau) - y0).abs());
        }
        sum += worst;
    }
    sum
}

fn describe(c: &Case) -> String {
    format!(
        "p = {:?}, q = ({:e}, {:e}), qd = ({:e}, {:e}), tau = ({:e}, {:e}), u_d = {:e}, lambda0 = {:e}",
        c.p, c.q.x, c.q.y, c.qd.x, c.qd.y, c.tau.x, c.tau.y, c.u_d, c.lambda0
    )
}

fn cases() -> Vec<Case> {
    let mut rng = Rng::seeded(seed());
    (0..N).map(|_| case(&mut rng)).collect()
}

#[test]
fn lambda_and_udot_match_the_kkt_solution_to_2e_5() {
    let (mut wl, mut wu) = (Worst::default(), Worst::default());
    let (mut ends, mut floored, mut widest) = (0, 0, 0f64);
    for c in &cases() {
        let arm = RpArm::new(c.p).unwrap();
        let r = Ref::of(&c.p);
        let (q, qd, tau) = (c.q.cast::<f64>(), c.qd.cast::<f64>(), c.tau.cast::<f64>());
        let qs = r.project(&q, &qd);
        let (_, lambda_ref) = r.kkt(&q, &qs, &tau);
        let udot_ref = r.udot(&q, &qs, &tau);
        let lambda = arm.lambda(&c.q, &c.qd, &c.tau).unwrap() as f64;
        let udot = arm.udot(&c.q, &c.qd, &c.tau).unwrap() as f64;
        if q.y > 20.0 * r.l {
            ends += 1;
        }
        // The bound: 2e-5, or twice what one ulp of the f32 inputs (state, torque, parameters)
        // moves the exact solution by, where that is larger: no f32 evaluation from these
        // inputs can promise less than its own backward error (at the far end of the guide,
        // sin q1 + cos q1 -> 0, lambda's condition number grows like q2 / L).
        let sens = sensitivity_with_tau(c, |r, q, qd, tau| {
            let qs = r.project(q, qd);
            V2::new(r.kkt(q, &qs, tau).1, r.udot(q, &qs, tau))
        });
        let bound_l = 2e-5f64.max(2.0 * sens.x / lambda_ref.abs());
        let bound_u = 2e-5f64.max(2.0 * sens.y / udot_ref.abs());
        if bound_l > 2e-5 || bound_u > 2e-5 {
            floored += 1;
        }
        widest = widest.max(bound_l).max(bound_u);
        let rl = (lambda - lambda_ref).abs() / lambda_ref.abs();
        let ru = (udot - udot_ref).abs() / udot_ref.abs();
        wl.see(rl, bound_l, || {
            format!(
                "lambda {lambda:e} vs {lambda_ref:e} (bound {bound_l:.2e}): {}",
                describe(c)
            )
        });
        wu.see(ru, bound_u, || {
            format!(
                "udot {udot:e} vs {udot_ref:e} (bound {bound_u:.2e}): {}",
                describe(c)
            )
        });
    }
    println!(
        "{N} states ({ends} with q2 > 20 L; {floored} where twice the input sensitivity exceeds \
         2e-5, widest bound {widest:.2e})"
    );
    for (name, w) in [("lambda (18)", &wl), ("udot (17)", &wu)] {
        println!(
            "{name}: worst relative error {:.2e}, worst error / bound {:.2} at {}",
            w.rel, w.of_bound, w.at
        );
    }
    assert!(
        wl.of_bound <= 1.0,
        "lambda: {:.3} x the bound at {}",
        wl.of_bound,
        wl.at
    );
    assert!(
        wu.of_bound <= 1.0,
        "udot: {:.3} x the bound at {}",
        wu.of_bound,
        wu.at
    );
}

#[test]
fn tau_d_tau_0_and_reduced_inertia_are_within_the_input_rounding() {
    let (mut wd, mut w0, mut wi) = (Worst::default(), Worst::default(), Worst::default());
    for c in &cases() {
        let arm = RpArm::new(c.p).unwrap();
        let r = Ref::of(&c.p);
        let (q, qd) = (c.q.cast::<f64>(), c.qd.cast::<f64>());
        let rel_bound = |reference: &V2, sens: f64| {
            let n = reference.amax();
            (1e-6f64).max(2.0 * sens / n)
        };

        let ref_d = r.tau_d(&q, &qd, c.u_d as f64);
        let got = arm.tau_d(&c.q, &c.qd, c.u_d).unwrap().cast::<f64>();
        let sens = sensitivity(c, |r, q, qd, u, _| r.tau_d(q, qd, u));
        let rel = (got - ref_d).amax() / ref_d.amax();
        wd.see(rel, rel_bound(&ref_d, sens), || {
            format!(
                "tau_d {got:?} vs {ref_d:?} (sens {sens:e}): {}",
                describe(c)
            )
        });

        let ref_0 = r.tau_0(&q, c.lambda0 as f64);
        let got = arm.tau_0(&c.q, c.lambda0).unwrap().cast::<f64>();
        let sens = sensitivity(c, |r, q, _, _, l0| r.tau_0(q, l0));
        let rel = (got - ref_0).amax() / ref_0.amax();
        w0.see(rel, rel_bound(&ref_0, sens), || {
            format!(
                "tau_0 {got:?} vs {ref_0:?} (sens {sens:e}): {}",
                describe(c)
            )
        });

        let ref_i = r.reduced_inertia(&q);
        let got = arm.reduced_inertia(&c.q).unwrap() as f64;
        let sens = sensitivity(c, |r, q, _, _, _| V2::new(r.reduced_inertia(q), 0.0));
        let rel = (got - ref_i).abs() / ref_i;
        wi.see(rel, (1e-6f64).max(2.0 * sens / ref_i), || {
            format!(
                "G^T M G {got:e} vs {ref_i:e} (sens {sens:e}): {}",
                describe(c)
            )
        });
    }
    for (name, w) in [("tau_d (19)", &wd), ("tau_0 (23)", &w0), ("G^T M G", &wi)] {
        println!(
            "{name}: worst relative error {:.2e}, worst error / bound {:.2} at {}",
            w.rel, w.of_bound, w.at
        );
    }
    for (name, w) in [("tau_d", &wd), ("tau_0", &w0), ("G^T M G", &wi)] {
        assert!(
            w.of_bound <= 1.0,
            "{name}: {:.3} x the bound at {}",
            w.of_bound,
            w.at
        );
    }
}
