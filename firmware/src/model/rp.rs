//! RP arm on a horizontal plane whose end-effector is held on the guide x + y = L (seed Ex. 3).
//!
//! `q = (q1 [rad], q2 [m])`: joint 1 revolute about the base, joint 2 prismatic along the arm;
//! the end-effector is at q2 (cos q1, sin q1), the link-2 COM at (q2 - d)(cos q1, sin q1).
//! Constrained dynamics, seed eq. (12): M qdd + c = tau + A^T lambda, h(q) = 0.
//!
//! Shorthands used in the doc comments: s = sin q1, c = cos q1, sigma = s + c, delta = c - s.
//! Checked before use: A = dh/dq; E, G are the columns of (A; D)^-1 (A E = D G = 1, A G = D E = 0);
//! Gdot u of (16) equals the time derivative of G along qdot (sympy); the printed reduced inertia
//! has a stray factor q1, corrected here per ARCHITECTURE.md.
use nalgebra::{Matrix2, RowVector2, Vector2};

use super::{check, christoffel_matrix, output, output_scalar, param_finite, param_positive};
use crate::error::{finite_state, ModelError};
use crate::math::sin_cos;

/// Smallest |q2| (m) at which (A; D), whose determinant is q2, is inverted (E, G divide by q2).
/// On the guide |q2| >= L / sqrt(2), so this only refuses states far off the guide.
pub const Q2_MIN: f32 = 1.0e-6;

crate::described! {
    /// Parameters of the RP arm (SI units; names as in the seed; rows of the configuration
    /// description, [`crate::config`]). Defaults: I1 = 0.5 kg m^2, I2 = 0.1 kg m^2, m2 = 2 kg,
    /// d = 0.2 m, L = 1 m.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct RpParams {
        /// Inertia I1 of link 1 about joint 1, COM on the joint axis (seed footnote 1:
        /// otherwise use I1 + m1 dc1^2).
        i1: f32 = 0.5, real("I1", 0x0020, "kg m^2", 0.0 < x <= 1.0e6),
        /// Barycentric inertia I2 of link 2.
        i2: f32 = 0.1, real("I2", 0x0021, "kg m^2", 0.0 < x <= 1.0e6),
        /// Mass m2 of link 2.
        m2: f32 = 2.0, real("m2", 0x0022, "kg", 0.0 < x <= 1.0e6),
        /// Offset d of the link-2 COM behind the end-effector, along the arm; any sign.
        d: f32 = 0.2, real("d", 0x0023, "m", -1.0e6 <= x <= 1.0e6),
        /// The guide's L > 0 in x + y = L.
        l: f32 = 1.0, real("L", 0x0024, "m", 0.0 < x <= 1.0e6),
    }
}

impl RpParams {
    /// Checks the physical ranges: I1, I2, m2, L in (0, 1e6]; d in [-1e6, 1e6]
    /// (see [`super::MAX_PARAM`]). The error names the field by its seed/TOML name.
    pub fn validate(&self) -> Result<(), ModelError> {
        param_positive("I1", self.i1)?;
        param_positive("I2", self.i2)?;
        param_positive("m2", self.m2)?;
        param_finite("d", self.d)?;
        param_positive("L", self.l)?;
        Ok(())
    }
}

/// sigma = sin q1 + cos q1 and delta = cos q1 - sin q1.
#[derive(Clone, Copy)]
struct Trig {
    sigma: f32,
    delta: f32,
}

impl Trig {
    #[inline]
    fn of(q1: f32) -> Self {
        let (s, c) = sin_cos(q1);
        Self {
            sigma: s + c,
            delta: c - s,
        }
    }
}

/// G, E, M and M Gdot u + c at one state, shared by (17) and (18).
struct Terms {
    g: Vector2<f32>,
    e: Vector2<f32>,
    m: Matrix2<f32>,
    rest: Vector2<f32>,
}

impl Terms {
    /// udot = G^T (tau - M Gdot u - c) / (G^T M G), seed (17). G^T M G > 0 whenever G != 0,
    /// and G = 0 would need sin q1 + cos q1 = cos q1 - sin q1 = 0.
    #[inline]
    fn udot(&self, tau: &Vector2<f32>) -> f32 {
        self.g.dot(&(tau - self.rest)) / self.g.dot(&(self.m * self.g))
    }
}

/// The RP arm on the guide, with validated parameters: evaluates the seed's closed forms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RpArm {
    p: RpParams,
}

impl RpArm {
    /// Validates `p` (see [`RpParams::validate`]).
    pub fn new(p: RpParams) -> Result<Self, ModelError> {
        p.validate()?;
        Ok(Self { p })
    }

    /// The validated parameters.
    #[inline]
    pub fn params(&self) -> &RpParams {
        &self.p
    }

    /// M11 = I1 + I2 + m2 (q2 - d)^2.
    #[inline]
    fn m11(&self, q2: f32) -> f32 {
        let r = q2 - self.p.d;
        self.p.i1 + self.p.i2 + self.p.m2 * r * r
    }

    /// Refuses |q2| < [`Q2_MIN`], where (A; D) is singular.
    #[inline]
    fn q2_invertible(q2: f32) -> Result<(), ModelError> {
        if q2.abs() < Q2_MIN {
            Err(ModelError::Singular {
                what: "(A; D) (determinant q2)",
                value: q2,
            })
        } else {
            Ok(())
        }
    }

    /// Inertia matrix M(q) = diag(I1 + I2 + m2 (q2 - d)^2, m2), seed Ex. 3 part a).
    #[inline]
    pub fn m(&self, q: &Vector2<f32>) -> Result<Matrix2<f32>, ModelError> {
        check("q", q)?;
        output("M(q)", self.m_at(q.y))
    }

    #[inline]
    fn m_at(&self, q2: f32) -> Matrix2<f32> {
        Matrix2::new(self.m11(q2), 0.0, 0.0, self.p.m2)
    }

    /// Coriolis and centrifugal vector c(q, qdot) = (2 m2 (q2 - d) qd1 qd2, -m2 (q2 - d) qd1^2),
    /// seed Ex. 3 part a) (Christoffel symbols of M).
    #[inline]
    pub fn c(&self, q: &Vector2<f32>, qd: &Vector2<f32>) -> Result<Vector2<f32>, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        output("c(q, qdot)", self.c_at(q.y, qd))
    }

    #[inline]
    fn c_at(&self, q2: f32, qd: &Vector2<f32>) -> Vector2<f32> {
        let mr = self.p.m2 * (q2 - self.p.d);
        Vector2::new(2.0 * mr * qd.x * qd.y, -mr * qd.x * qd.x)
    }

    /// Coriolis matrix C(q, qdot) of the Christoffel symbols (C qdot = c, Mdot - 2C skew).
    #[inline]
    pub fn coriolis_matrix(
        &self,
        q: &Vector2<f32>,
        qd: &Vector2<f32>,
    ) -> Result<Matrix2<f32>, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        let dm_dq2 = Matrix2::new(2.0 * self.p.m2 * (q.y - self.p.d), 0.0, 0.0, 0.0);
        output(
            "C(q, qdot)",
            christoffel_matrix(&[Matrix2::zeros(), dm_dq2], qd),
        )
    }

    /// Constraint h(q) = q2 (cos q1 + sin q1) - L (m), seed Ex. 3 part a) and (20).
    #[inline]
    pub fn h(&self, q: &Vector2<f32>) -> Result<f32, ModelError> {
        check("q", q)?;
        let t = Trig::of(q.x);
        output_scalar("h(q)", q.y * t.sigma - self.p.l)
    }

    /// Constraint Jacobian A(q) = dh/dq = (q2 delta, sigma), seed Ex. 3 part a).
    #[inline]
    pub fn a(&self, q: &Vector2<f32>) -> Result<RowVector2<f32>, ModelError> {
        check("q", q)?;
        let t = Trig::of(q.x);
        output("A(q)", RowVector2::new(q.y * t.delta, t.sigma))
    }

    /// Complement D(q) = (-q2 sigma / 2, delta / 2) of A, seed eq. (13): det (A; D) = q2.
    #[inline]
    pub fn d(&self, q: &Vector2<f32>) -> Result<RowVector2<f32>, ModelError> {
        check("q", q)?;
        let t = Trig::of(q.x);
        output("D(q)", Self::d_at(q.y, t))
    }

    #[inline]
    fn d_at(q2: f32, t: Trig) -> RowVector2<f32> {
        RowVector2::new(-0.5 * q2 * t.sigma, 0.5 * t.delta)
    }

    /// First column E(q) = (delta / (2 q2), sigma / 2) of (A; D)^-1 (seed, before (16)).
    /// `Singular` when |q2| < [`Q2_MIN`].
    #[inline]
    pub fn e(&self, q: &Vector2<f32>) -> Result<Vector2<f32>, ModelError> {
        check("q", q)?;
        Self::q2_invertible(q.y)?;
        output("E(q)", Self::e_at(q.y, Trig::of(q.x)))
    }

    #[inline]
    fn e_at(q2: f32, t: Trig) -> Vector2<f32> {
        Vector2::new(0.5 * t.delta / q2, 0.5 * t.sigma)
    }

    /// Second column G(q) = (-sigma / q2, delta) of (A; D)^-1 (seed, before (16)): qdot = G u.
    /// G is NOT gravity (this robot is horizontal). `Singular` when |q2| < [`Q2_MIN`].
    #[inline]
    pub fn g(&self, q: &Vector2<f32>) -> Result<Vector2<f32>, ModelError> {
        check("q", q)?;
        Self::q2_invertible(q.y)?;
        output("G(q)", Self::g_at(q.y, Trig::of(q.x)))
    }

    #[inline]
    fn g_at(q2: f32, t: Trig) -> Vector2<f32> {
        Vector2::new(-t.sigma / q2, t.delta)
    }

    /// Reduced (tangent) velocity u = D(q) qdot, seed eq. (14), in m/s.
    #[inline]
    pub fn u(&self, q: &Vector2<f32>, qd: &Vector2<f32>) -> Result<f32, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        let t = Trig::of(q.x);
        output_scalar("u", (Self::d_at(q.y, t) * qd).x)
    }

    /// Gdot(q, qdot) u of seed eq. (16):
    /// (((s - c) qd1 / q2 + sigma qd2 / q2^2) u, -sigma qd1 u).
    /// `Singular` when |q2| < [`Q2_MIN`].
    #[inline]
    pub fn gdot_u(
        &self,
        q: &Vector2<f32>,
        qd: &Vector2<f32>,
        u: f32,
    ) -> Result<Vector2<f32>, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        let u = finite_state("u", u)?;
        Self::q2_invertible(q.y)?;
        output("Gdot u", Self::gdot_u_at(q.y, Trig::of(q.x), qd, u))
    }

    #[inline]
    fn gdot_u_at(q2: f32, t: Trig, qd: &Vector2<f32>, u: f32) -> Vector2<f32> {
        let inv = 1.0 / q2;
        Vector2::new(
            (-t.delta * qd.x * inv + t.sigma * qd.y * inv * inv) * u,
            -t.sigma * qd.x * u,
        )
    }

    /// Reduced inertia G^T M G = (I1 + I2 + m2 (q2 - d)^2) (sigma / q2)^2 + m2 delta^2 > 0
    /// (seed after (17), without its stray factor q1; see ARCHITECTURE.md).
    #[inline]
    pub fn reduced_inertia(&self, q: &Vector2<f32>) -> Result<f32, ModelError> {
        check("q", q)?;
        Self::q2_invertible(q.y)?;
        let t = Trig::of(q.x);
        output_scalar("G^T M G", self.reduced_inertia_at(q.y, t))
    }

    #[inline]
    fn reduced_inertia_at(&self, q2: f32, t: Trig) -> f32 {
        let r = t.sigma / q2;
        self.m11(q2) * r * r + self.p.m2 * t.delta * t.delta
    }

    /// Everything (17) and (18) need at one state (u = D qdot).
    #[inline]
    fn terms(&self, q: &Vector2<f32>, qd: &Vector2<f32>) -> Result<Terms, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        Self::q2_invertible(q.y)?;
        let t = Trig::of(q.x);
        let u = (Self::d_at(q.y, t) * qd).x;
        let m = self.m_at(q.y);
        Ok(Terms {
            g: Self::g_at(q.y, t),
            e: Self::e_at(q.y, t),
            m,
            rest: m * Self::gdot_u_at(q.y, t, qd, u) + self.c_at(q.y, qd),
        })
    }

    /// Reduced acceleration udot of seed eq. (17):
    /// G^T M G udot = G^T (tau - M Gdot u - c), with u = D qdot.
    #[inline]
    pub fn udot(
        &self,
        q: &Vector2<f32>,
        qd: &Vector2<f32>,
        tau: &Vector2<f32>,
    ) -> Result<f32, ModelError> {
        check("tau", tau)?;
        let t = self.terms(q, qd)?;
        output_scalar("udot", t.udot(tau))
    }

    /// Constraint force multiplier lambda of seed eq. (18):
    /// lambda = E^T (M G udot + M Gdot u + c - tau), with udot from (17) and u = D qdot.
    #[inline]
    pub fn lambda(
        &self,
        q: &Vector2<f32>,
        qd: &Vector2<f32>,
        tau: &Vector2<f32>,
    ) -> Result<f32, ModelError> {
        check("tau", tau)?;
        let t = self.terms(q, qd)?;
        let udot = t.udot(tau);
        output_scalar("lambda", t.e.dot(&(t.m * t.g * udot + t.rest - tau)))
    }

    /// lambda = E^T (M qdd + c - tau): seed (12) premultiplied by E^T, for a measured or
    /// estimated acceleration `qdd` (no use of (17)).
    #[inline]
    pub fn lambda_from_accel(
        &self,
        q: &Vector2<f32>,
        qd: &Vector2<f32>,
        qdd: &Vector2<f32>,
        tau: &Vector2<f32>,
    ) -> Result<f32, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        check("qddot", qdd)?;
        check("tau", tau)?;
        Self::q2_invertible(q.y)?;
        let e = Self::e_at(q.y, Trig::of(q.x));
        let f = self.m_at(q.y) * qdd + self.c_at(q.y, qd) - tau;
        output_scalar("lambda", e.dot(&f))
    }

    /// Nominal torque tau_d = M Gdot u_d + c(q, qdot), seed eq. (19): keeps u = u_d (udot = 0)
    /// and lambda = 0 from a state with qdot = G u_d on the guide.
    #[inline]
    pub fn tau_d(
        &self,
        q: &Vector2<f32>,
        qd: &Vector2<f32>,
        u_d: f32,
    ) -> Result<Vector2<f32>, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        let u_d = finite_state("u_d", u_d)?;
        Self::q2_invertible(q.y)?;
        let t = Trig::of(q.x);
        output(
            "tau_d",
            self.m_at(q.y) * Self::gdot_u_at(q.y, t, qd, u_d) + self.c_at(q.y, qd),
        )
    }

    /// Initial state on the guide for a given q1 and tangent speed u_d, seed (20)-(22):
    /// q2 = L / (sin q1 + cos q1) (so h = 0), qdot = G(q) u_d (so A qdot = 0, D qdot = u_d).
    /// `OffGuide` when sin q1 + cos q1 <= 0 (the ray at angle q1 never meets the guide).
    pub fn initial_state(
        &self,
        q1: f32,
        u_d: f32,
    ) -> Result<(Vector2<f32>, Vector2<f32>), ModelError> {
        let q1 = finite_state("q1", q1)?;
        let u_d = finite_state("u_d", u_d)?;
        let t = Trig::of(q1);
        if t.sigma <= 0.0 {
            return Err(ModelError::OffGuide { q1 });
        }
        let q2 = self.p.l / t.sigma;
        let q = output("q(0)", Vector2::new(q1, q2))?;
        Self::q2_invertible(q2)?;
        let qd = output("qdot(0)", Self::g_at(q2, t) * u_d)?;
        Ok((q, qd))
    }

    /// Torque tau_0 = -A^T(q) lambda0 of seed eq. (23): holds qdot = qdd = 0 while pushing on
    /// the guide with normal force lambda0.
    #[inline]
    pub fn tau_0(&self, q: &Vector2<f32>, lambda0: f32) -> Result<Vector2<f32>, ModelError> {
        let lambda0 = finite_state("lambda0", lambda0)?;
        let a = self.a(q)?;
        output("tau_0", -a.transpose() * lambda0)
    }
}
