//! RP arm on a horizontal plane whose end-effector is held on the guide x + y = L (seed Ex. 3).
//!
//! `q = (q1 [rad], q2 [m])`: joint 1 revolute about the base, joint 2 prismatic along the arm;
//! the end-effector is at q2 (cos q1, sin q1), the link-2 COM at (q2 - d)(cos q1, sin q1).
//! Constrained dynamics, seed eq. (12): M qdd + c = tau + A^T lambda, h(q) = 0.
//!
//! Shorthands used in the doc comments: s = sin q1, c = cos q1, sigma = s + c, delta = c - s,
//! r = q2 - d, I = I1 + I2, M11 = I + m2 r^2.
//! Checked before use: A = dh/dq; E, G are the columns of (A; D)^-1 (A E = D G = 1, A G = D E = 0);
//! Gdot u of (16) equals the time derivative of G along qdot (sympy); the printed reduced inertia
//! has a stray factor q1, corrected here per ARCHITECTURE.md.
//!
//! # One evaluation path: [`RpTerms`]
//! Every quantity is built from one [`RpTerms`] (one [`sigma_delta`] of q1, validated inputs);
//! [`RpArm`]'s methods and the hybrid controller ([`crate::control::hybrid`]) both read it.
//! The reduced model reads the velocity through u = D qdot only (seed (14)): where a term of
//! (16)-(19) contains qdot it is evaluated at the tangent velocity qdot = G u, as the seed does
//! ("it will always be qdot = G u_d, e.g., in (19)"). On the plant A qdot = 0, so this is the
//! same; for a measured qdot it drops the normal part A qdot (noise).
//!
//! # f32 forms that keep their accuracy (issue 12)
//! As printed, (17) and (18) cancel in f32 where the guide's ends take the arm (sigma -> 0,
//! q2 = L / sigma -> large): `s + c` of two rounded values has an absolute error of ~1e-7, i.e.
//! 1e-4 relative at sigma = 1e-3; and G^T (M Gdot u + c) is a sum of three terms of size
//! m2 sigma^2 delta u^2 / q2 whose sum is smaller by ~q2^2 m2 / I. Measured on the 4000 random
//! states of `firmware/tests/model_rp_kkt.rs` (2026-12-17, seed 1797497018351849386), the
//! printed forms give lambda off by up to 36 % and udot by 3.1e-5 relative, tau_d by 43x its
//! input-rounding sensitivity. The forms used here:
//! 1. sigma = sqrt(2) sin(q1 + pi/4), delta = sqrt(2) cos(q1 + pi/4) from one
//!    [`sigma_delta`], whose exact reduction includes the pi/4: both keep a few ulp of relative
//!    accuracy also where they vanish.
//! 2. With qdot = G u (qd1 = -sigma u / q2, qd2 = delta u) the velocity terms of (16)-(19)
//!    simplify, symbolically, into products with one honest difference each:
//!    - Gdot u = (2 sigma delta u^2 / q2^2, sigma^2 u^2 / q2), c = -m2 r sigma u^2 / q2^2
//!      (2 delta q2, sigma);
//!    - M Gdot v + c = sigma u / q2^2 (2 delta ((I - m2 r d) v + m2 r q2 (v - u)),
//!      m2 sigma (q2 (v - u) + d u)) (the M11 - m2 r q2 = I - m2 r d of (19) cancels on paper);
//!    - G^T (M Gdot u + c) = sigma^2 delta u^2 (m2 d (q2 + 2 r) - 2 I) / q2^3 (the three terms
//!      of size m2 cancel on paper, leaving d (3 q2 - 2 d) = d (q2 + 2 r)).
//! 3. (17) and (18) over one common denominator den = M11 sigma^2 + m2 q2^2 delta^2 > 0
//!    (= q2^2 G^T M G = m2 M11 A M^-1 A^T):
//!    - udot = (q2 (q2 delta tau2 - sigma tau1) - sigma^2 delta u^2 (m2 d (q2 + 2 r) - 2 I) / q2)
//!      / den;
//!    - lambda = A M^-1 (M Gdot u + c - tau) / (A M^-1 A^T) (the form issue 12 names; it follows
//!      from A qdd = A Gdot u and qdd = M^-1 (tau + A^T lambda - c)), which simplifies to
//!      lambda = (m2 sigma u^2 (2 delta^2 (I - m2 r d) + M11 sigma^2 d / q2) / q2
//!      - m2 q2 delta tau1 - M11 sigma tau2) / den.
//!
//! Error bound: with eps = 2^-24, sigma and delta carry <= 3.5 eps (3 ulp measured for
//! [`sigma_delta`], the sqrt(2) scaling 0.5), every product or quotient of n such factors
//! carries <= (n + 3.5 k) eps for k trig factors, and the only differences left are the
//! physical ones: tau against the velocity terms, I against m2 r d, q2 against d (computed exact
//! by Sterbenz where they are close). So for x = udot or lambda,
//! |x_f32 - x| <= C eps (sum of the magnitudes of the terms of its numerator) / den, C <= 20,
//! i.e. relative error <= C eps kappa with kappa the condition number of the numerator sum, the
//! same kappa by which one-ulp changes of tau, I, m2, d move x (the f32 input-rounding
//! sensitivity). Measured (same test, 4000 random states per run, tau with tangential and normal
//! parts 0.3x to 3x the nominal torque): worst relative error 8.4e-6 for lambda and 2.6e-6 for
//! udot over 4 runs (the test asserts 2e-5; the README's figures table quotes it), tau_d, tau_0
//! and G^T M G within 2x their input-rounding sensitivity.
//!
//! Cost on the Cortex-M4F (scripts/m4-bench): the common denominator and the simplified terms
//! need fewer operations than the printed forms; see the `rp lambda` and `hybrid step` rows.
use nalgebra::{Matrix2, RowVector2, Vector2};

use super::{check, christoffel_matrix, output, output_scalar, param_finite, param_positive};
use crate::error::{angle_in_range, finite_state, non_finite_result, ModelError};
use crate::math::sigma_delta;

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

/// Every term of seed (12)-(19) at one validated state, from one [`sigma_delta`] of q1 (see the
/// module docs for the forms and their f32 accuracy).
///
/// Built by [`RpTerms::at`], which refuses a non-finite q or qdot, |q1| > [`crate::math::ANGLE_MAX`] and
/// |q2| < [`Q2_MIN`]; the accessors then compute without further checks (a finite state can
/// still overflow, e.g. q2 = 1e30 m: [`RpArm`]'s methods check what they return, the controller
/// checks its torque). The velocity enters through u = D qdot (14) alone: terms that contain
/// qdot are evaluated at qdot = G u.
#[derive(Debug, Clone, Copy)]
pub struct RpTerms {
    q2: f32,
    /// 1 / q2.
    inv: f32,
    sigma: f32,
    delta: f32,
    /// r = q2 - d.
    r: f32,
    /// M11 = I1 + I2 + m2 r^2.
    m11: f32,
    /// u = D qdot, (14).
    u: f32,
    /// sigma / q2.
    sinv: f32,
    /// sigma u / q2^2 (the common factor of Gdot u and c at qdot = G u).
    kv: f32,
    /// m2 r.
    mr: f32,
    /// I1 + I2.
    i: f32,
    m2: f32,
    d: f32,
    /// m2 d.
    md: f32,
}

impl RpTerms {
    /// The terms at (q, qdot): validated (typed errors: `NonFiniteState`, `AngleOutOfRange`,
    /// `Singular` for |q2| < [`Q2_MIN`]).
    #[inline(always)]
    pub fn at(arm: &RpArm, q: &Vector2<f32>, qd: &Vector2<f32>) -> Result<Self, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        angle_in_range("q1", q.x)?;
        RpArm::q2_invertible(q.y)?;
        Ok(Self::new_unchecked(arm, q, qd))
    }

    /// The terms without the input checks of [`RpTerms::at`], for the controller, which checks
    /// |q2| itself and classifies a non-finite or out-of-range input after the fact: such an
    /// input makes the torque NaN (through [`sigma_delta`], u or M11), which fails the limit
    /// comparison and takes the step's checked path.
    #[inline(always)]
    pub(crate) fn new_unchecked(arm: &RpArm, q: &Vector2<f32>, qd: &Vector2<f32>) -> Self {
        let (sigma, delta) = sigma_delta(q.x);
        let q2 = q.y;
        let p = &arm.p;
        let r = q2 - p.d;
        let inv = 1.0 / q2;
        let u = 0.5 * (delta * qd.y - q2 * (sigma * qd.x));
        let sinv = sigma * inv;
        let mr = p.m2 * r;
        Self {
            q2,
            inv,
            sigma,
            delta,
            r,
            m11: arm.i12 + mr * r,
            u,
            sinv,
            kv: sinv * (u * inv),
            mr,
            i: arm.i12,
            m2: p.m2,
            d: p.d,
            md: arm.md,
        }
    }

    /// sigma = sin q1 + cos q1, as sqrt(2) sin(q1 + pi/4).
    #[inline(always)]
    pub fn sigma(&self) -> f32 {
        self.sigma
    }

    /// delta = cos q1 - sin q1, as sqrt(2) cos(q1 + pi/4).
    #[inline(always)]
    pub fn delta(&self) -> f32 {
        self.delta
    }

    /// Reduced (tangent) velocity u = D(q) qdot, seed (14), m/s.
    #[inline(always)]
    pub fn u(&self) -> f32 {
        self.u
    }

    /// Constraint h(q) = q2 sigma - L (m), seed (20).
    #[inline(always)]
    pub fn h(&self, l: f32) -> f32 {
        self.q2 * self.sigma - l
    }

    /// Constraint Jacobian A(q) = dh/dq = (q2 delta, sigma) as a column (A^T), seed Ex. 3 a).
    #[inline(always)]
    pub fn a_t(&self) -> Vector2<f32> {
        Vector2::new(self.q2 * self.delta, self.sigma)
    }

    /// Complement D(q) = (-q2 sigma / 2, delta / 2) of A, seed (13), as a column (D^T).
    #[inline(always)]
    pub fn d_t(&self) -> Vector2<f32> {
        Vector2::new(-0.5 * self.q2 * self.sigma, 0.5 * self.delta)
    }

    /// First column E(q) = (delta / (2 q2), sigma / 2) of (A; D)^-1 (seed, before (16)).
    #[inline(always)]
    pub fn e(&self) -> Vector2<f32> {
        self.e2() * 0.5
    }

    /// 2 E(q) = (delta / q2, sigma) (the form the controller's lambda estimate scales once).
    #[inline(always)]
    pub fn e2(&self) -> Vector2<f32> {
        Vector2::new(self.delta * self.inv, self.sigma)
    }

    /// Second column G(q) = (-sigma / q2, delta) of (A; D)^-1 (seed, before (16)): qdot = G u.
    #[inline(always)]
    pub fn g(&self) -> Vector2<f32> {
        Vector2::new(-self.sinv, self.delta)
    }

    /// Inertia matrix M(q) = diag(M11, m2), seed Ex. 3 a).
    #[inline(always)]
    pub fn m(&self) -> Matrix2<f32> {
        Matrix2::new(self.m11, 0.0, 0.0, self.m2)
    }

    /// The diagonal (M11, m2) of M(q).
    #[inline(always)]
    pub fn m_diag(&self) -> Vector2<f32> {
        Vector2::new(self.m11, self.m2)
    }

    /// M G w (the velocity-loop term of (24) for w = k_u e_u): (-M11 sigma w / q2, m2 delta w).
    #[inline(always)]
    pub fn m_g(&self, w: f32) -> Vector2<f32> {
        Vector2::new(-self.m11 * self.sinv * w, self.m2 * self.delta * w)
    }

    /// Gdot(q, G u) v of seed (16) at the tangent velocity:
    /// (2 sigma delta u v / q2^2, sigma^2 u v / q2).
    #[inline(always)]
    pub fn gdot(&self, v: f32) -> Vector2<f32> {
        Vector2::new(
            2.0 * self.delta * self.kv * v,
            self.sigma * self.q2 * self.kv * v,
        )
    }

    /// Gdot(q, qdot) v of seed (16) along any qdot:
    /// (((s - c) qd1 / q2 + sigma qd2 / q2^2) v, -sigma qd1 v).
    #[inline]
    pub fn gdot_along(&self, qd: &Vector2<f32>, v: f32) -> Vector2<f32> {
        Vector2::new(
            (self.sigma * qd.y * self.inv - self.delta * qd.x) * self.inv * v,
            -self.sigma * qd.x * v,
        )
    }

    /// c(q, G u) = -m2 r sigma u^2 / q2^2 (2 delta q2, sigma): seed Ex. 3 a) at the tangent
    /// velocity.
    #[inline(always)]
    pub fn c(&self) -> Vector2<f32> {
        let k = -self.mr * self.u * self.kv;
        Vector2::new(2.0 * self.delta * self.q2 * k, self.sigma * k)
    }

    /// 2 E^T c(q, G u) = -m2 r sigma u^2 (2 delta^2 + sigma^2) / q2^2
    /// = -m2 r sigma u^2 (2 + delta^2) / q2^2 (sigma^2 + delta^2 = 2): the E^T c of (18) and of
    /// [`RpTerms::lambda_from_accel`], doubled, as one product of positive factors.
    #[inline(always)]
    pub fn e2_t_c(&self) -> f32 {
        -(self.mr * self.u * self.kv) * (2.0 + self.delta * self.delta)
    }

    /// M Gdot(q, G u) v + c(q, G u): the velocity terms of (19) (v = u_d) and of (24) (v = u),
    /// as sigma u / q2^2 (2 delta ((I - m2 r d) v + m2 r q2 (v - u)), m2 sigma (q2 (v - u) + d u))
    /// (module docs, form 2).
    #[inline(always)]
    pub fn bias(&self, v: f32) -> Vector2<f32> {
        let dv = v - self.u;
        let k = self.kv;
        Vector2::new(
            2.0 * self.delta * k * ((self.i - self.md * self.r) * v + self.mr * self.q2 * dv),
            self.m2 * self.sigma * k * (self.q2 * dv + self.d * self.u),
        )
    }

    /// [`RpTerms::bias`] at v = u, M Gdot(q, G u) u + c(q, G u), the velocity terms of (24):
    /// sigma u^2 / q2^2 (2 delta (I - m2 r d), m2 d sigma).
    #[inline(always)]
    pub fn bias_at_u(&self) -> Vector2<f32> {
        let ku = self.kv * self.u;
        Vector2::new(
            2.0 * self.delta * ku * (self.i - self.md * self.r),
            self.md * self.sigma * ku,
        )
    }

    /// The torque of the feedback law (24), M G w + M Gdot u + c - A^T Lambda, for w = k_u e_u and
    /// Lambda = lambda_d + k_lambda z ([`RpTerms::m_g`], [`RpTerms::bias_at_u`], A^T, with delta
    /// and sigma factored out of the last two terms).
    #[inline(always)]
    pub fn tau_24(&self, w: f32, big_lambda: f32) -> Vector2<f32> {
        let ku = self.kv * self.u;
        Vector2::new(
            self.delta * (2.0 * ku * (self.i - self.md * self.r) - self.q2 * big_lambda)
                - self.m11 * self.sinv * w,
            self.sigma * (self.md * ku - big_lambda) + self.m2 * self.delta * w,
        )
    }

    /// The feedforward torque (19) - A^T lambda_d = M Gdot u_d + c - A^T lambda_d
    /// ([`RpTerms::bias`], A^T); (23) at rest.
    #[inline(always)]
    pub fn tau_19(&self, u_d: f32, lambda_d: f32) -> Vector2<f32> {
        self.bias(u_d) - self.a_t() * lambda_d
    }

    /// den = M11 sigma^2 + m2 q2^2 delta^2 > 0, the common denominator of (17) and (18)
    /// (= q2^2 G^T M G = m2 M11 A M^-1 A^T).
    #[inline(always)]
    fn den(&self) -> f32 {
        let qd = self.q2 * self.delta;
        self.m11 * self.sigma * self.sigma + self.m2 * qd * qd
    }

    /// Reduced inertia G^T M G = M11 (sigma / q2)^2 + m2 delta^2 > 0 (seed after (17), without
    /// its stray factor q1).
    #[inline(always)]
    pub fn reduced_inertia(&self) -> f32 {
        self.m11 * self.sinv * self.sinv + self.m2 * self.delta * self.delta
    }

    /// Reduced acceleration udot of seed (17), G^T M G udot = G^T (tau - M Gdot u - c), as
    /// (q2 (q2 delta tau2 - sigma tau1) - sigma^2 delta u^2 (m2 d (q2 + 2 r) - 2 I) / q2) / den.
    #[inline(always)]
    pub fn udot(&self, tau: &Vector2<f32>) -> f32 {
        let t = self.q2 * (self.q2 * self.delta * tau.y - self.sigma * tau.x);
        let w = self.sigma
            * self.delta
            * self.kv
            * self.q2
            * self.u
            * (self.md * (self.q2 + 2.0 * self.r) - 2.0 * self.i);
        (t - w) / self.den()
    }

    /// Constraint force multiplier lambda of seed (18), as A M^-1 (M Gdot u + c - tau) /
    /// (A M^-1 A^T) = (m2 sigma u^2 (2 delta^2 (I - m2 r d) + M11 sigma^2 d / q2) / q2
    /// - m2 q2 delta tau1 - M11 sigma tau2) / den (module docs, form 3).
    #[inline(always)]
    pub fn lambda(&self, tau: &Vector2<f32>) -> f32 {
        let (s, dl) = (self.sigma, self.delta);
        let v = 2.0 * dl * dl * (self.i - self.md * self.r) + self.m11 * self.sinv * s * self.d;
        let vel = self.m2 * self.kv * self.q2 * self.u * v;
        let t = self.m2 * self.q2 * dl * tau.x + self.m11 * s * tau.y;
        (vel - t) / self.den()
    }

    /// lambda = E^T (M qdd + c - tau): seed (12) premultiplied by E^T, for a measured or
    /// estimated acceleration `qdd` (no use of (17)); c at qdot = G u.
    #[inline(always)]
    pub fn lambda_from_accel(&self, qdd: &Vector2<f32>, tau: &Vector2<f32>) -> f32 {
        0.5 * (self.e2().dot(&(self.m_diag().component_mul(qdd) - tau)) + self.e2_t_c())
    }
}

/// The RP arm on the guide, with validated parameters: evaluates the seed's closed forms through
/// [`RpTerms`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RpArm {
    p: RpParams,
    /// I1 + I2 (kg m^2).
    i12: f32,
    /// m2 d (kg m).
    md: f32,
}

impl RpArm {
    /// Validates `p` (see [`RpParams::validate`]).
    pub fn new(p: RpParams) -> Result<Self, ModelError> {
        p.validate()?;
        Ok(Self {
            p,
            i12: p.i1 + p.i2,
            md: p.m2 * p.d,
        })
    }

    /// The validated parameters.
    #[inline]
    pub fn params(&self) -> &RpParams {
        &self.p
    }

    /// The terms of (12)-(19) at (q, qdot) ([`RpTerms::at`]).
    #[inline(always)]
    pub fn terms(&self, q: &Vector2<f32>, qd: &Vector2<f32>) -> Result<RpTerms, ModelError> {
        RpTerms::at(self, q, qd)
    }

    /// The terms for this type's methods: the finite and |q2| checks of [`RpTerms::at`], the
    /// angle left to [`RpArm::out`] (an angle beyond [`crate::math::ANGLE_MAX`] makes every
    /// term NaN; named there, off the nominal path).
    #[inline(always)]
    fn terms_for(&self, q: &Vector2<f32>, qd: &Vector2<f32>) -> Result<RpTerms, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        Self::q2_invertible(q.y)?;
        Ok(RpTerms::new_unchecked(self, q, qd))
    }

    /// The terms at q alone (qdot = 0), for the quantities that do not depend on the velocity.
    #[inline(always)]
    fn at_q(&self, q: &Vector2<f32>) -> Result<RpTerms, ModelError> {
        self.terms_for(q, &Vector2::zeros())
    }

    /// Passes a result on when every entry is finite; else the typed error: `AngleOutOfRange`
    /// when |q1| > [`crate::math::ANGLE_MAX`], `NonFiniteState` (overflow) otherwise.
    #[inline(always)]
    fn out<const R: usize, const C: usize>(
        q1: f32,
        name: &'static str,
        m: nalgebra::SMatrix<f32, R, C>,
    ) -> Result<nalgebra::SMatrix<f32, R, C>, ModelError> {
        if super::all_finite(m.as_slice()) {
            Ok(m)
        } else {
            Err(non_finite_result(&[("q1", q1)], name, m.as_slice()))
        }
    }

    /// [`RpArm::out`] for a scalar.
    #[inline(always)]
    fn out1(q1: f32, name: &'static str, x: f32) -> Result<f32, ModelError> {
        Self::out(q1, name, nalgebra::SMatrix::<f32, 1, 1>::new(x)).map(|m| m.x)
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
        let r = q.y - self.p.d;
        output(
            "M(q)",
            Matrix2::new(self.i12 + self.p.m2 * r * r, 0.0, 0.0, self.p.m2),
        )
    }

    /// Coriolis and centrifugal vector c(q, qdot) = (2 m2 (q2 - d) qd1 qd2, -m2 (q2 - d) qd1^2),
    /// seed Ex. 3 part a) (Christoffel symbols of M), along any qdot.
    #[inline]
    pub fn c(&self, q: &Vector2<f32>, qd: &Vector2<f32>) -> Result<Vector2<f32>, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        let mr = self.p.m2 * (q.y - self.p.d);
        output(
            "c(q, qdot)",
            Vector2::new(2.0 * mr * qd.x * qd.y, -mr * qd.x * qd.x),
        )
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
        angle_in_range("q1", q.x)?;
        let (sigma, _) = sigma_delta(q.x);
        output_scalar("h(q)", q.y * sigma - self.p.l)
    }

    /// A qdot = q2 delta qd1 + sigma qd2 (m/s): the normal velocity, zero on the guide (21).
    #[inline]
    pub fn a_qdot(&self, q: &Vector2<f32>, qd: &Vector2<f32>) -> Result<f32, ModelError> {
        check("qdot", qd)?;
        output_scalar("A qdot", self.a(q)?.dot(&qd.transpose()))
    }

    /// Constraint Jacobian A(q) = dh/dq = (q2 delta, sigma), seed Ex. 3 part a).
    #[inline]
    pub fn a(&self, q: &Vector2<f32>) -> Result<RowVector2<f32>, ModelError> {
        check("q", q)?;
        angle_in_range("q1", q.x)?;
        let (sigma, delta) = sigma_delta(q.x);
        output("A(q)", RowVector2::new(q.y * delta, sigma))
    }

    /// Complement D(q) = (-q2 sigma / 2, delta / 2) of A, seed eq. (13): det (A; D) = q2.
    #[inline]
    pub fn d(&self, q: &Vector2<f32>) -> Result<RowVector2<f32>, ModelError> {
        check("q", q)?;
        angle_in_range("q1", q.x)?;
        let (sigma, delta) = sigma_delta(q.x);
        output("D(q)", RowVector2::new(-0.5 * q.y * sigma, 0.5 * delta))
    }

    /// First column E(q) = (delta / (2 q2), sigma / 2) of (A; D)^-1 (seed, before (16)).
    /// `Singular` when |q2| < [`Q2_MIN`].
    #[inline]
    pub fn e(&self, q: &Vector2<f32>) -> Result<Vector2<f32>, ModelError> {
        Self::out(q.x, "E(q)", self.at_q(q)?.e())
    }

    /// Second column G(q) = (-sigma / q2, delta) of (A; D)^-1 (seed, before (16)): qdot = G u.
    /// G is NOT gravity (this robot is horizontal). `Singular` when |q2| < [`Q2_MIN`].
    #[inline]
    pub fn g(&self, q: &Vector2<f32>) -> Result<Vector2<f32>, ModelError> {
        Self::out(q.x, "G(q)", self.at_q(q)?.g())
    }

    /// Reduced (tangent) velocity u = D(q) qdot, seed eq. (14), in m/s.
    #[inline]
    pub fn u(&self, q: &Vector2<f32>, qd: &Vector2<f32>) -> Result<f32, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        let d = self.d(q)?;
        output_scalar("u", d.dot(&qd.transpose()))
    }

    /// Gdot(q, qdot) u of seed eq. (16) along any qdot:
    /// (((s - c) qd1 / q2 + sigma qd2 / q2^2) u, -sigma qd1 u).
    /// `Singular` when |q2| < [`Q2_MIN`].
    #[inline]
    pub fn gdot_u(
        &self,
        q: &Vector2<f32>,
        qd: &Vector2<f32>,
        u: f32,
    ) -> Result<Vector2<f32>, ModelError> {
        let u = finite_state("u", u)?;
        Self::out(q.x, "Gdot u", self.terms_for(q, qd)?.gdot_along(qd, u))
    }

    /// Reduced inertia G^T M G = (I1 + I2 + m2 (q2 - d)^2) (sigma / q2)^2 + m2 delta^2 > 0
    /// (seed after (17), without its stray factor q1; see ARCHITECTURE.md).
    #[inline]
    pub fn reduced_inertia(&self, q: &Vector2<f32>) -> Result<f32, ModelError> {
        Self::out1(q.x, "G^T M G", self.at_q(q)?.reduced_inertia())
    }

    /// Reduced acceleration udot of seed eq. (17):
    /// G^T M G udot = G^T (tau - M Gdot u - c), with u = D qdot ([`RpTerms::udot`]).
    #[inline]
    pub fn udot(
        &self,
        q: &Vector2<f32>,
        qd: &Vector2<f32>,
        tau: &Vector2<f32>,
    ) -> Result<f32, ModelError> {
        check("tau", tau)?;
        Self::out1(q.x, "udot", self.terms_for(q, qd)?.udot(tau))
    }

    /// Constraint force multiplier lambda of seed eq. (18), in the form
    /// A M^-1 (M Gdot u + c - tau) / (A M^-1 A^T), with u = D qdot ([`RpTerms::lambda`]).
    #[inline]
    pub fn lambda(
        &self,
        q: &Vector2<f32>,
        qd: &Vector2<f32>,
        tau: &Vector2<f32>,
    ) -> Result<f32, ModelError> {
        check("tau", tau)?;
        Self::out1(q.x, "lambda", self.terms_for(q, qd)?.lambda(tau))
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
        check("qddot", qdd)?;
        check("tau", tau)?;
        Self::out1(
            q.x,
            "lambda",
            self.terms_for(q, qd)?.lambda_from_accel(qdd, tau),
        )
    }

    /// Nominal torque tau_d = M Gdot u_d + c(q, qdot), seed eq. (19) at qdot = G u, u = D qdot
    /// ([`RpTerms::bias`]): keeps u = u_d (udot = 0) and lambda = 0 from a state with
    /// qdot = G u_d on the guide.
    #[inline]
    pub fn tau_d(
        &self,
        q: &Vector2<f32>,
        qd: &Vector2<f32>,
        u_d: f32,
    ) -> Result<Vector2<f32>, ModelError> {
        let u_d = finite_state("u_d", u_d)?;
        Self::out(q.x, "tau_d", self.terms_for(q, qd)?.bias(u_d))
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
        angle_in_range("q1", q1)?;
        let (sigma, _) = sigma_delta(q1);
        if sigma <= 0.0 {
            return Err(ModelError::OffGuide { q1 });
        }
        let q = output("q(0)", Vector2::new(q1, self.p.l / sigma))?;
        let qd = output("qdot(0)", self.at_q(&q)?.g() * u_d)?;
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
