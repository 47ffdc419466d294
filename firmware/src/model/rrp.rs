//! RRP arm in the vertical plane (seed Ex. 1).
//!
//! DH per the seed's Table 1: joint 1 revolute (a1 = L), joint 2 revolute (alpha2 = pi/2),
//! joint 3 prismatic (d3 = q3). The centre of mass of link i lies on a DH axis:
//! ^1 r_c1 = (dc1 - L, 0, 0), ^2 r_c2 = (0, 0, -dc2), ^3 r_c3 = (0, 0, -dc3). Gravity is
//! (0, -g0, 0) in frame 0. `q = (q1 [rad], q2 [rad], q3 [m])`.
//!
//! Checked before use: M(q) of part a) equals the one from T = sum_i (m_i |v_ci|^2 + I_ci w_i^2)/2
//! with v_ci from the DH product (sympy); so do (3), (4), the Hessian of part b), k and (6).
//! The closed form of c(q, qdot) below was derived from the Christoffel symbols of M with sympy.
//! Part d): the seed's q_m is right, see [`RrpArm::q_m`].
//!
//! Shorthands used in the doc comments: s1 = sin q1, c12 = cos(q1 + q2), e = q3 - dc3 (the
//! position of the link-3 COM along z2), b = m3 e - m2 dc2, rho3 = m1 dc1 + (m2 + m3) L.
use nalgebra::{Matrix2x3, Matrix3, Vector2, Vector3};

use super::{check, christoffel_matrix, output, output_scalar, param_non_negative, param_positive};
use crate::error::{angle_in_range, non_finite_result};
use crate::error::{finite_state, ModelError};
use crate::math::sin_cos;

crate::described! {
    /// Dynamic and geometric parameters of the RRP arm (SI units; names as in the seed; rows
    /// of the configuration description, [`crate::config`]). Defaults: a 0.5 m first link of
    /// 10 kg carrying lighter links 2 (2 kg) and 3 (1 kg), g0 = 9.81 (the seed's g).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct RrpParams {
        /// Length L of link 1, DH a1.
        l: f32 = 0.5, real("L", 0x0030, "m", 0.0 < x <= 1.0e6),
        /// Mass m1 of link 1.
        m1: f32 = 10.0, real("m1", 0x0031, "kg", 0.0 < x <= 1.0e6),
        /// Mass m2 of link 2.
        m2: f32 = 2.0, real("m2", 0x0032, "kg", 0.0 < x <= 1.0e6),
        /// Mass m3 of link 3.
        m3: f32 = 1.0, real("m3", 0x0033, "kg", 0.0 < x <= 1.0e6),
        /// Distance dc1 of the link-1 COM from joint 1, along x1.
        dc1: f32 = 0.25, real("dc1", 0x0034, "m", 0.0 <= x <= 1.0e6),
        /// Distance dc2 of the link-2 COM from O2, along -z2.
        dc2: f32 = 0.1, real("dc2", 0x0035, "m", 0.0 <= x <= 1.0e6),
        /// Distance dc3 of the link-3 COM from O3, along -z3.
        dc3: f32 = 0.2, real("dc3", 0x0036, "m", 0.0 <= x <= 1.0e6),
        /// Barycentric inertia Ic1 = ^1 I_1,zz of link 1.
        ic1: f32 = 0.3, real("Ic1", 0x0037, "kg m^2", 0.0 < x <= 1.0e6),
        /// Barycentric inertia Ic2 = ^2 I_2,yy of link 2.
        ic2: f32 = 0.05, real("Ic2", 0x0038, "kg m^2", 0.0 < x <= 1.0e6),
        /// Barycentric inertia Ic3 = ^3 I_3,yy of link 3.
        ic3: f32 = 0.02, real("Ic3", 0x0039, "kg m^2", 0.0 < x <= 1.0e6),
        /// Gravity acceleration g0, acting along -y0.
        g0: f32 = 9.81, real("g0", 0x003a, "m/s^2", 0.0 <= x <= 1.0e6),
    }
}

impl RrpParams {
    /// Checks the physical ranges: L, masses and inertias in (0, 1e6]; dc_i and g0 in [0, 1e6]
    /// (see [`super::MAX_PARAM`]). The error names the field by its seed/TOML name.
    pub fn validate(&self) -> Result<(), ModelError> {
        param_positive("L", self.l)?;
        param_positive("m1", self.m1)?;
        param_positive("m2", self.m2)?;
        param_positive("m3", self.m3)?;
        param_non_negative("dc1", self.dc1)?;
        param_non_negative("dc2", self.dc2)?;
        param_non_negative("dc3", self.dc3)?;
        param_positive("Ic1", self.ic1)?;
        param_positive("Ic2", self.ic2)?;
        param_positive("Ic3", self.ic3)?;
        param_non_negative("g0", self.g0)?;
        Ok(())
    }
}

/// Nature of a stationary point of U(q), from the signs of the Hessian's eigenvalues (part b).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EquilibriumKind {
    /// All eigenvalues > 0: a strict local minimum of U.
    Minimum,
    /// All eigenvalues < 0: a strict local maximum of U.
    Maximum,
    /// Eigenvalues of both signs: neither minimum nor maximum (the seed's answer for g0 > 0).
    Saddle,
    /// Some eigenvalue is zero and the others share one sign (e.g. g0 = 0, where U is constant):
    /// the second-order test does not decide.
    Degenerate,
}

impl EquilibriumKind {
    /// Classifies by the signs of `eigenvalues`; an eigenvalue within 1e-5 of the largest
    /// magnitude counts as zero.
    pub fn from_eigenvalues(eigenvalues: &Vector3<f32>) -> Self {
        let scale = eigenvalues.amax();
        let tol = 1e-5 * scale;
        let pos = eigenvalues.iter().any(|&l| l > tol);
        let neg = eigenvalues.iter().any(|&l| l < -tol);
        let zero = eigenvalues.iter().any(|&l| l.abs() <= tol);
        match (pos, neg, zero) {
            (true, true, _) => Self::Saddle,
            (true, false, false) => Self::Minimum,
            (false, true, false) => Self::Maximum,
            _ => Self::Degenerate,
        }
    }
}

/// A free equilibrium q_e (g(q_e) = 0) with the Hessian of U there (seed Ex. 1 part b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibrium {
    /// The configuration q_e.
    pub q: Vector3<f32>,
    /// Hessian of U at q_e (N m per unit of q_i q_j).
    pub hessian: Matrix3<f32>,
    /// Its eigenvalues, ascending.
    pub eigenvalues: Vector3<f32>,
    /// Classification from the eigenvalues' signs.
    pub kind: EquilibriumKind,
}

/// Sines and cosines of one configuration: one [`sin_cos`] per joint angle, and sin/cos of
/// q1 + q2 from the angle-sum formulas (a few ulp, as a third `sin_cos` would be, at a tenth of
/// its cost).
#[derive(Debug, Clone, Copy)]
struct Trig {
    s1: f32,
    c1: f32,
    s2: f32,
    c2: f32,
    s12: f32,
    c12: f32,
}

impl Trig {
    #[inline(always)]
    fn of(q: &Vector3<f32>) -> Self {
        let (s1, c1) = sin_cos(q.x);
        let (s2, c2) = sin_cos(q.y);
        Self {
            s1,
            c1,
            s2,
            c2,
            s12: s1 * c2 + c1 * s2,
            c12: c1 * c2 - s1 * s2,
        }
    }
}

/// The RRP arm at one (finite) configuration q, from [`RrpArm::terms`]: the sines and cosines
/// are computed once (one [`sin_cos`] per joint angle) and shared by M, c, g (3), Y_g (4),
/// k and J (6), which one control tick evaluates together at the same q. Each method gives
/// exactly what the [`RrpArm`] method of the same name gives at q.
#[derive(Debug, Clone, Copy)]
pub struct RrpTerms<'a> {
    arm: &'a RrpArm,
    q: Vector3<f32>,
    t: Trig,
}

impl RrpTerms<'_> {
    /// Passes a result on when every entry is finite; else the typed error: `AngleOutOfRange`
    /// when |q1| or |q2| exceeds [`crate::math::ANGLE_MAX`] (sin_cos is NaN there), else
    /// `NonFiniteState` (overflow). The angle test is off the nominal path.
    #[inline(always)]
    fn out<const R: usize, const C: usize>(
        &self,
        name: &'static str,
        m: nalgebra::SMatrix<f32, R, C>,
    ) -> Result<nalgebra::SMatrix<f32, R, C>, ModelError> {
        if super::all_finite(m.as_slice()) {
            Ok(m)
        } else {
            Err(non_finite_result(
                &[("q1", self.q.x), ("q2", self.q.y)],
                name,
                m.as_slice(),
            ))
        }
    }

    /// The configuration q.
    #[inline]
    pub fn q(&self) -> &Vector3<f32> {
        &self.q
    }

    /// Inertia matrix M(q), seed Ex. 1 part a) (see [`RrpArm::m`]).
    #[inline]
    pub fn m(&self) -> Result<Matrix3<f32>, ModelError> {
        self.out("M(q)", self.arm.m_at(self.t.s2, self.t.c2, self.q.z))
    }

    /// Coriolis and centrifugal vector c(q, qdot) (see [`RrpArm::c`]).
    #[inline]
    pub fn c(&self, qd: &Vector3<f32>) -> Result<Vector3<f32>, ModelError> {
        check("qdot", qd)?;
        output(
            "c(q, qdot)",
            self.arm.c_at(self.t.s2, self.t.c2, self.q.z, qd),
        )
    }

    /// M(q), c(q, qdot) and g(q) together (seed Ex. 1 a), Christoffel c, (3)), as
    /// [`RrpTerms::m`], [`RrpTerms::c`] and [`RrpTerms::g`] give them, with one finiteness test
    /// for the lot. Errors, in this order: a non-finite qdot, then the first non-finite output.
    #[inline]
    pub fn dynamics(&self, qd: &Vector3<f32>) -> Result<RrpDynamics, ModelError> {
        self.dynamics_checking(None, qd)
    }

    /// [`RrpTerms::dynamics`]; with `q = Some(..)` (the unchecked configuration of these terms)
    /// q joins the one finiteness test, and a non-finite q is the first error (sines and
    /// cosines of a non-finite q are NaN, so the outputs are then non-finite too).
    #[inline(always)]
    fn dynamics_checking(
        &self,
        q: Option<&Vector3<f32>>,
        qd: &Vector3<f32>,
    ) -> Result<RrpDynamics, ModelError> {
        let (t, q3) = (&self.t, self.q.z);
        let m = self.arm.m_at(t.s2, t.c2, q3);
        let c = self.arm.c_at(t.s2, t.c2, q3, qd);
        let g = self.arm.g_at(t, q3);
        // M holds 4 distinct computed entries (M21 = M12, M31 = M13, M23 = 0, M33 = m3).
        let all = [
            qd.x, qd.y, qd.z, m.m11, m.m12, m.m13, m.m22, c.x, c.y, c.z, g.x, g.y, g.z,
        ];
        if super::all_finite(&all) {
            return Ok(RrpDynamics { m, c, g });
        }
        if let Some(q) = q {
            check("q", q)?;
            // an angle beyond ANGLE_MAX makes sin_cos NaN: named here, off the nominal path
            angle_in_range("q1", q.x)?;
            angle_in_range("q2", q.y)?;
        }
        check("qdot", qd)?;
        Ok(RrpDynamics {
            m: output("M(q)", m)?,
            c: output("c(q, qdot)", c)?,
            g: self.out("g(q)", g)?,
        })
    }

    /// Gravity vector g(q), seed eq. (3) (see [`RrpArm::g`]).
    #[inline]
    pub fn g(&self) -> Result<Vector3<f32>, ModelError> {
        self.out("g(q)", self.arm.g_at(&self.t, self.q.z))
    }

    /// Gravity regressor Y_g(q), seed eq. (4) (see [`RrpArm::y_g`]).
    #[inline]
    pub fn y_g(&self) -> Result<Matrix3<f32>, ModelError> {
        self.out("Y_g(q)", self.arm.y_g_at(&self.t, self.q.z))
    }

    /// Potential energy U(q), part b) (see [`RrpArm::u`]).
    #[inline]
    pub fn u(&self) -> Result<f32, ModelError> {
        output_scalar("U(q)", self.arm.u_at(&self.t, self.q.z))
    }

    /// Direct kinematics p = k(q), part d) (see [`RrpArm::k`]).
    #[inline]
    pub fn k(&self) -> Result<Vector2<f32>, ModelError> {
        self.out("k(q)", self.arm.k_at(&self.t, self.q.z))
    }

    /// Jacobian J(q), seed eq. (6) (see [`RrpArm::j`]).
    #[inline]
    pub fn j(&self) -> Result<Matrix2x3<f32>, ModelError> {
        self.out("J(q)", self.arm.j_at(&self.t, self.q.z))
    }

    /// The error a non-finite result `values` named `name` stands for: `AngleOutOfRange` when
    /// q1 or q2 is beyond [`crate::math::ANGLE_MAX`], else `NonFiniteState` (the diagnosis of
    /// the unchecked terms, off the nominal path).
    #[cold]
    #[inline(never)]
    pub(crate) fn diagnose(&self, name: &'static str, values: &[f32]) -> ModelError {
        if let Err(e) = check("q", &self.q) {
            return e;
        }
        non_finite_result(&[("q1", self.q.x), ("q2", self.q.y)], name, values)
    }

    /// Y_g(q) rho of seed eq. (4) for coefficients `rho` = (rho_1, rho_2, rho_3), in closed
    /// form (no 3x3 product): with b = rho_1 q3 - rho_2,
    /// Y_g rho = g0 (b s12 + rho_3 c1, b s12, -rho_1 c12). Unchecked: the caller tests what it
    /// builds from it (finite for a finite q within [`crate::math::ANGLE_MAX`] and finite rho).
    #[inline(always)]
    pub(crate) fn y_g_rho(&self, rho: &Vector3<f32>) -> Vector3<f32> {
        let (t, g0) = (&self.t, self.arm.p.g0);
        let bs12 = (rho.x * self.q.z - rho.y) * t.s12;
        Vector3::new(g0 * (bs12 + rho.z * t.c1), g0 * bs12, -g0 * rho.x * t.c12)
    }

    /// M(q) v + c(q, qdot) + g_hat, the computed torque of a joint loop (seed Ex. 1 a), c of
    /// [`RrpArm::c`]), with M's zeros not multiplied (M23 = M32 = 0). Unchecked (as
    /// [`RrpTerms::y_g_rho`]).
    #[inline(always)]
    pub(crate) fn m_v_c(
        &self,
        v: &Vector3<f32>,
        qd: &Vector3<f32>,
        g_hat: &Vector3<f32>,
    ) -> Vector3<f32> {
        let (t, q3) = (&self.t, self.q.z);
        let m = self.arm.m_at(t.s2, t.c2, q3);
        let c = self.arm.c_at(t.s2, t.c2, q3, qd);
        Vector3::new(
            m.m11 * v.x + m.m12 * v.y + m.m13 * v.z + c.x + g_hat.x,
            m.m12 * v.x + m.m22 * v.y + c.y + g_hat.y,
            m.m13 * v.x + m.m33 * v.z + c.z + g_hat.z,
        )
    }

    /// g(q) (3), k(q) and J(q) (6) unchecked (as [`RrpTerms::y_g_rho`]).
    #[inline(always)]
    pub(crate) fn g_k_j(&self) -> (Vector3<f32>, Vector2<f32>, Matrix2x3<f32>) {
        let (t, q3) = (&self.t, self.q.z);
        (
            self.arm.g_at(t, q3),
            self.arm.k_at(t, q3),
            self.arm.j_at(t, q3),
        )
    }

    /// U(q) and k(q) unchecked (as [`RrpTerms::y_g_rho`]).
    #[inline(always)]
    pub(crate) fn u_k(&self) -> (f32, Vector2<f32>) {
        let (t, q3) = (&self.t, self.q.z);
        (self.arm.u_at(t, q3), self.arm.k_at(t, q3))
    }
}

/// M(q), c(q, qdot) and g(q) of the RRP arm at one state (see [`RrpTerms::dynamics`]): the
/// terms of the equations of motion M qdd + c + g = tau.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrpDynamics {
    /// Inertia matrix M(q), seed Ex. 1 part a).
    pub m: Matrix3<f32>,
    /// Coriolis and centrifugal vector c(q, qdot).
    pub c: Vector3<f32>,
    /// Gravity vector g(q), seed eq. (3).
    pub g: Vector3<f32>,
}

/// The RRP arm with validated parameters: evaluates the seed's closed forms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrpArm {
    p: RrpParams,
    /// Ic2 + m2 dc2^2 + Ic3: the constant part of M22.
    k22: f32,
    /// Ic1 + m1 dc1^2 + (m2 + m3) L^2: what M11 adds to M22 besides 2 L b s2.
    k11: f32,
    /// rho3 = m1 dc1 + (m2 + m3) L.
    rho3: f32,
    /// m2 dc2 (in b).
    m2dc2: f32,
    /// m3 L (M13, c).
    m3l: f32,
}

impl RrpArm {
    /// Validates `p` (see [`RrpParams::validate`]) and precomputes the constant terms.
    pub fn new(p: RrpParams) -> Result<Self, ModelError> {
        p.validate()?;
        Ok(Self {
            p,
            k22: p.ic2 + p.m2 * p.dc2 * p.dc2 + p.ic3,
            k11: p.ic1 + p.m1 * p.dc1 * p.dc1 + (p.m2 + p.m3) * p.l * p.l,
            rho3: p.m1 * p.dc1 + (p.m2 + p.m3) * p.l,
            m2dc2: p.m2 * p.dc2,
            m3l: p.m3 * p.l,
        })
    }

    /// The validated parameters.
    #[inline]
    pub fn params(&self) -> &RrpParams {
        &self.p
    }

    /// The arm at configuration q (refused when not finite; an angle beyond
    /// [`crate::math::ANGLE_MAX`] is refused by each result, `AngleOutOfRange`): M, c, g, Y_g, k
    /// and J there from one evaluation of the sines and cosines (see [`RrpTerms`]).
    #[inline]
    pub fn terms(&self, q: &Vector3<f32>) -> Result<RrpTerms<'_>, ModelError> {
        check("q", q)?;
        Ok(RrpTerms {
            arm: self,
            q: *q,
            t: Trig::of(q),
        })
    }

    /// The arm at configuration q without a test of q: for a q the caller knows finite (the
    /// node's sample set, decoded from the wire's fixed-point signals) or whose results the
    /// caller tests (a non-finite q makes the torque of every law on these terms non-finite,
    /// through its position error; [`RrpTerms::diagnose`] names it).
    #[inline(always)]
    pub(crate) fn terms_unchecked(&self, q: &Vector3<f32>) -> RrpTerms<'_> {
        RrpTerms {
            arm: self,
            q: *q,
            t: Trig::of(q),
        }
    }

    /// M(q), c(q, qdot) and g(q) at one state from one evaluation of the sines and cosines
    /// (see [`RrpTerms::dynamics`]; errors: non-finite q, non-finite qdot, non-finite output).
    #[inline]
    pub fn dynamics(&self, q: &Vector3<f32>, qd: &Vector3<f32>) -> Result<RrpDynamics, ModelError> {
        // q is checked with the outputs: a non-finite q makes them non-finite (see
        // `RrpTerms::dynamics_checking`), so one finiteness test covers the lot.
        RrpTerms {
            arm: self,
            q: *q,
            t: Trig::of(q),
        }
        .dynamics_checking(Some(q), qd)
    }

    /// b = m3 (q3 - dc3) - m2 dc2, the coefficient of s12 in g1, g2 (3).
    #[inline]
    fn b(&self, q3: f32) -> f32 {
        self.p.m3 * (q3 - self.p.dc3) - self.m2dc2
    }

    /// Inertia matrix M(q), seed Ex. 1 part a) (moving frames):
    /// M22 = Ic2 + m2 dc2^2 + Ic3 + m3 e^2, M12 = M22 + L b s2,
    /// M11 = M22 + Ic1 + m1 dc1^2 + (m2 + m3) L^2 + 2 L b s2, M13 = -m3 L c2, M23 = 0, M33 = m3.
    #[inline]
    pub fn m(&self, q: &Vector3<f32>) -> Result<Matrix3<f32>, ModelError> {
        check("q", q)?;
        let (s2, c2) = sin_cos(q.y);
        output("M(q)", self.m_at(s2, c2, q.z))
    }

    #[inline]
    fn m_at(&self, s2: f32, c2: f32, q3: f32) -> Matrix3<f32> {
        let p = &self.p;
        let e = q3 - p.dc3;
        let lbs2 = p.l * self.b(q3) * s2;
        let m22 = self.k22 + p.m3 * e * e;
        let m12 = m22 + lbs2;
        let m11 = m22 + self.k11 + 2.0 * lbs2;
        let m13 = -self.m3l * c2;
        Matrix3::new(m11, m12, m13, m12, m22, 0.0, m13, 0.0, p.m3)
    }

    /// Partial derivatives (dM/dq1, dM/dq2, dM/dq3) of M(q) (dM/dq1 = 0: M does not depend on q1).
    #[inline]
    pub fn dm_dq(&self, q: &Vector3<f32>) -> Result<[Matrix3<f32>; 3], ModelError> {
        check("q", q)?;
        let (s2, c2) = sin_cos(q.y);
        let p = &self.p;
        let e = q.z - p.dc3;
        let lbc2 = p.l * self.b(q.z) * c2;
        let m3ls2 = p.m3 * p.l * s2;
        let dq2 = Matrix3::new(2.0 * lbc2, lbc2, m3ls2, lbc2, 0.0, 0.0, m3ls2, 0.0, 0.0);
        let m3e2 = 2.0 * p.m3 * e;
        let dq3 = Matrix3::new(
            m3e2 + 2.0 * m3ls2,
            m3e2 + m3ls2,
            0.0,
            m3e2 + m3ls2,
            m3e2,
            0.0,
            0.0,
            0.0,
            0.0,
        );
        Ok([
            Matrix3::zeros(),
            output("dM/dq2", dq2)?,
            output("dM/dq3", dq3)?,
        ])
    }

    /// Coriolis and centrifugal vector c(q, qdot) (Christoffel symbols of M, closed form):
    /// c1 = L b c2 qd2 (2 qd1 + qd2) + 2 m3 qd3 (L s2 + e)(qd1 + qd2),
    /// c2 = -L b c2 qd1^2 + 2 m3 e qd3 (qd1 + qd2),
    /// c3 = -m3 (L s2 qd1^2 + e (qd1 + qd2)^2).
    #[inline]
    pub fn c(&self, q: &Vector3<f32>, qd: &Vector3<f32>) -> Result<Vector3<f32>, ModelError> {
        check("q", q)?;
        check("qdot", qd)?;
        let (s2, c2) = sin_cos(q.y);
        output("c(q, qdot)", self.c_at(s2, c2, q.z, qd))
    }

    #[inline]
    fn c_at(&self, s2: f32, c2: f32, q3: f32, qd: &Vector3<f32>) -> Vector3<f32> {
        let p = &self.p;
        let e = q3 - p.dc3;
        let lbc2 = p.l * self.b(q3) * c2;
        let w = qd.x + qd.y;
        // 2 m3 qd3 (qd1 + qd2), shared by c1 and c2
        let m3w = 2.0 * p.m3 * qd.z * w;
        let ls2 = p.l * s2;
        let qd1s = qd.x * qd.x;
        let c1 = lbc2 * qd.y * (2.0 * qd.x + qd.y) + m3w * (ls2 + e);
        let c2v = -lbc2 * qd1s + m3w * e;
        let c3 = -p.m3 * (ls2 * qd1s + e * w * w);
        Vector3::new(c1, c2v, c3)
    }

    /// Coriolis matrix C(q, qdot) of the Christoffel symbols, with C qdot = c(q, qdot) and
    /// Mdot - 2C skew-symmetric (see [`super::christoffel_matrix`]).
    #[inline]
    pub fn coriolis_matrix(
        &self,
        q: &Vector3<f32>,
        qd: &Vector3<f32>,
    ) -> Result<Matrix3<f32>, ModelError> {
        check("qdot", qd)?;
        let dm = self.dm_dq(q)?;
        output("C(q, qdot)", christoffel_matrix(&dm, qd))
    }

    /// Gravity vector g(q) = (dU/dq)^T, seed eq. (3):
    /// g = g0 (rho3 c1 + b s12, b s12, -m3 c12).
    #[inline]
    pub fn g(&self, q: &Vector3<f32>) -> Result<Vector3<f32>, ModelError> {
        self.terms(q)?.g()
    }

    #[inline]
    fn g_at(&self, t: &Trig, q3: f32) -> Vector3<f32> {
        let g0 = self.p.g0;
        let bs12 = self.b(q3) * t.s12;
        Vector3::new(
            g0 * (self.rho3 * t.c1 + bs12),
            g0 * bs12,
            -g0 * self.p.m3 * t.c12,
        )
    }

    /// Potential energy U(q) = U1 + U2 + U3 (part b) = g0 (rho3 s1 - b c12), in J
    /// (zero level: y0 = 0).
    #[inline]
    pub fn u(&self, q: &Vector3<f32>) -> Result<f32, ModelError> {
        self.terms(q)?.u()
    }

    #[inline]
    fn u_at(&self, t: &Trig, q3: f32) -> f32 {
        self.p.g0 * (self.rho3 * t.s1 - self.b(q3) * t.c12)
    }

    /// Gravity regressor Y_g(q) of g(q) = Y_g(q) rho_g, seed eq. (4) (labelled (1) in the question):
    /// Y_g = g0 ((q3 s12, -s12, c1), (q3 s12, -s12, 0), (-c12, 0, 0)).
    #[inline]
    pub fn y_g(&self, q: &Vector3<f32>) -> Result<Matrix3<f32>, ModelError> {
        self.terms(q)?.y_g()
    }

    #[inline]
    fn y_g_at(&self, t: &Trig, q3: f32) -> Matrix3<f32> {
        let g0 = self.p.g0;
        let a = g0 * q3 * t.s12;
        let s = -g0 * t.s12;
        Matrix3::new(a, s, g0 * t.c1, a, s, 0.0, -g0 * t.c12, 0.0, 0.0)
    }

    /// Dynamic coefficients rho_g of seed eq. (4):
    /// (m3, m2 dc2 + m3 dc3, m1 dc1 + (m2 + m3) L).
    #[inline]
    pub fn rho_g(&self) -> Vector3<f32> {
        let p = &self.p;
        Vector3::new(p.m3, p.m2 * p.dc2 + p.m3 * p.dc3, self.rho3)
    }

    /// Direct kinematics p = k(q) of the end-effector point P (origin of DH frame 3), part d):
    /// (L c1 + q3 s12, L s1 - q3 c12), in m.
    #[inline]
    pub fn k(&self, q: &Vector3<f32>) -> Result<Vector2<f32>, ModelError> {
        self.terms(q)?.k()
    }

    #[inline]
    fn k_at(&self, t: &Trig, q3: f32) -> Vector2<f32> {
        let l = self.p.l;
        Vector2::new(l * t.c1 + q3 * t.s12, l * t.s1 - q3 * t.c12)
    }

    /// Jacobian J(q) = dk/dq, seed eq. (6):
    /// ((-L s1 + q3 c12, q3 c12, s12), (L c1 + q3 s12, q3 s12, -c12)).
    #[inline]
    pub fn j(&self, q: &Vector3<f32>) -> Result<Matrix2x3<f32>, ModelError> {
        self.terms(q)?.j()
    }

    #[inline]
    fn j_at(&self, t: &Trig, q3: f32) -> Matrix2x3<f32> {
        let l = self.p.l;
        let q3c = q3 * t.c12;
        let q3s = q3 * t.s12;
        Matrix2x3::new(-l * t.s1 + q3c, q3c, t.s12, l * t.c1 + q3s, q3s, -t.c12)
    }

    /// Hessian of U(q) (part b) = dg/dq:
    /// g0 ((-rho3 s1 + b c12, b c12, m3 s12), (b c12, b c12, m3 s12), (m3 s12, m3 s12, 0)).
    #[inline]
    pub fn hessian_u(&self, q: &Vector3<f32>) -> Result<Matrix3<f32>, ModelError> {
        check("q", q)?;
        let t = Trig::of(q);
        output("Hessian of U", self.hessian_at(&t, q.z))
    }

    #[inline]
    fn hessian_at(&self, t: &Trig, q3: f32) -> Matrix3<f32> {
        let g0 = self.p.g0;
        let bc = g0 * self.b(q3) * t.c12;
        let ms = g0 * self.p.m3 * t.s12;
        Matrix3::new(-g0 * self.rho3 * t.s1 + bc, bc, ms, bc, bc, ms, ms, ms, 0.0)
    }

    /// The four free equilibria of part b): c12 = 0, c1 = 0 and q3 = dc3 + m2 dc2 / m3, i.e.
    /// q1 = +-pi/2, q2 in {0, pi}; in the seed's order q_e1 = (pi/2, 0, .), q_e2 = (pi/2, pi, .),
    /// q_e3 = (-pi/2, 0, .), q_e4 = (-pi/2, pi, .). Each with its Hessian of U, the eigenvalues
    /// (ascending) and the classification: for g0 > 0 all four are saddles, as the seed says
    /// (the Hessian is g0 ((-+rho3, 0, +-m3), (0, 0, +-m3), (+-m3, +-m3, 0)); its principal minor
    /// on (q2, q3) is -(g0 m3)^2 < 0, so it is indefinite).
    pub fn equilibria(&self) -> [Equilibrium; 4] {
        use core::f32::consts::{FRAC_PI_2, PI};
        let q3 = self.p.dc3 + self.p.m2 * self.p.dc2 / self.p.m3;
        [
            (FRAC_PI_2, 0.0),
            (FRAC_PI_2, PI),
            (-FRAC_PI_2, 0.0),
            (-FRAC_PI_2, PI),
        ]
        .map(|(q1, q2)| {
            let q = Vector3::new(q1, q2, q3);
            let hessian = self.hessian_at(&Trig::of(&q), q3);
            let eigenvalues = sorted_eigenvalues(&hessian);
            Equilibrium {
                q,
                hessian,
                eigenvalues,
                kind: EquilibriumKind::from_eigenvalues(&eigenvalues),
            }
        })
    }

    /// Configuration q_m of part d): the minimum of U with P held at p0 = (px, 0) when
    /// m1 >> max(m2, m3) and |px| >> L, q_m = (-pi/2, -pi/2 - atan(px/L), sqrt(L^2 + px^2)).
    ///
    /// Checked: k(q_m) = (px, 0) exactly (sympy), and link 1's COM (dc1 s1) is at its lowest
    /// (q1 = -pi/2). The seed's q2 = -pi/2 - atan(px/L) equals atan2(-L, -px) for every px (no
    /// branch slip, also for px < 0), and the branch q3 = +sqrt(L^2 + px^2) has the lower U of the
    /// two (q3 = -sqrt(...) adds 2 g0 (m2 dc2 + m3 dc3) L / sqrt(L^2 + px^2)). On the self-motion
    /// manifold U = g0 s1 (m1 dc1 + m2 L + (m2 dc2 + m3 dc3) L / q3) (P_y = 0 eliminates m3 q3
    /// c12), so q_m is the exact minimiser only in the seed's limit: the true one is offset in q1
    /// by O((m2 dc2 + m3 dc3) / (m1 dc1 + m2 L) (L/px)^2).
    pub fn q_m(&self, px: f32) -> Result<Vector3<f32>, ModelError> {
        let px = finite_state("px", px)?;
        let l = self.p.l;
        // sqrt(L^2 + px^2) without overflow for large |px|.
        let (big, small) = if px.abs() > l {
            (px.abs(), l)
        } else {
            (l, px.abs())
        };
        let ratio = small / big;
        let r = big * libm::sqrtf(1.0 + ratio * ratio);
        let q2 = -core::f32::consts::FRAC_PI_2 - libm::atanf(px / l);
        output("q_m", Vector3::new(-core::f32::consts::FRAC_PI_2, q2, r))
    }
}

/// Eigenvalues of a symmetric 3x3 matrix, ascending ([`crate::math::sym3_eigenvalues`]; the
/// matrix is finite because the parameters are bounded by [`super::MAX_PARAM`]).
fn sorted_eigenvalues(h: &Matrix3<f32>) -> Vector3<f32> {
    let mut ev: [f32; 3] = match crate::math::sym3_eigenvalues(h) {
        Some(e) => e,
        // Not reached for finite input; the diagonal keeps the result finite and ordered.
        None => h.diagonal().into(),
    };
    ev.sort_unstable_by(f32::total_cmp);
    Vector3::from(ev)
}
