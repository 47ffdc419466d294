//! Single actuated link with an unknown tip payload (seed, Exercise 2).
//!
//! Conventions: `q` is the link angle from the downward vertical (q = 0 hangs down), so the link's
//! potential energy is U = -m g d_c cos q and the payload's U_p = -m_p l g cos q (seed, Ex. 2 a)).
//! With the payload the model is seed eq. (7):
//!
//! ```text
//! (I + I_p + m_p l^2) qdd + (m d_c + m_p l) g sin q = tau
//! ```
//!
//! This module gives the model (7) in both directions and the linear parametrisations the seed
//! derives from it: Y_p / tau_p of (8) (payload only, under gravity), Y_p^0 / tau_p^0 and the base
//! form of (10) (horizontal plane), Y of (11) (everything unknown) and the rank-deficient Y'
//! (three columns, shown in the seed after (11)). All functions are allocation-free and refuse
//! non-finite inputs with [`ModelError::NonFiniteState`].
use crate::error::{angle_in_range, finite, finite_state, non_negative, positive, ModelError};
use nalgebra::{RowVector2, RowVector3, Vector2, Vector3};

crate::described! {
    /// Known link parameters of seed eq. (2): `I qdd + m d_c g sin q = tau` (rows of the
    /// configuration description, [`crate::config`]). Defaults: a uniform rod of m = 2 kg and
    /// l = 0.5 m: I = m l^2 / 3 = 1/6 kg m^2, m d_c = m l / 2 = 0.5 kg m, g0 = 9.81 m/s^2.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct LinkParams {
        /// I: link inertia about the joint axis.
        i: f32 = 2.0 * 0.5 * 0.5 / 3.0, real("I", 0x0040, "kg m^2", 0.0 < x <= 1.0e6),
        /// m d_c: link mass times the distance of its centre of mass from the axis.
        m_dc: f32 = 0.5, real("m_dc", 0x0041, "kg m", 0.0 <= x <= 1.0e6),
        /// l: link length (joint axis to tip, where the payload's centre of mass sits).
        l: f32 = 0.5, real("l", 0x0042, "m", 0.0 < x <= 1.0e6),
        /// g: gravity acceleration (0 for a link on a horizontal plane, seed eq. (9)).
        g0: f32 = 9.81, real("g0", 0x0043, "m/s^2", 0.0 <= x <= 1.0e6),
    }
}

impl LinkParams {
    /// Validated link parameters: `i > 0`, `m_dc >= 0`, `l > 0`, `g0 >= 0`, all finite.
    pub fn new(i: f32, m_dc: f32, l: f32, g0: f32) -> Result<Self, ModelError> {
        let p = Self { i, m_dc, l, g0 };
        p.validate()?;
        Ok(p)
    }

    /// Checks the ranges listed in [`LinkParams::new`] (error names the field and value).
    pub fn validate(&self) -> Result<(), ModelError> {
        positive("I", self.i)?;
        non_negative("m_dc", self.m_dc)?;
        positive("l", self.l)?;
        non_negative("g0", self.g0)?;
        Ok(())
    }
}

crate::described! {
    /// Tip payload of seed Ex. 2: mass m_p with centre of mass at the link tip and barycentric
    /// inertia I_p (rows of the configuration description, [`crate::config`]; default none).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Payload {
        /// m_p: payload mass.
        m_p: f32 = 0.0, real("m_p", 0x0044, "kg", 0.0 <= x <= 1.0e6),
        /// I_p: payload inertia about its own centre of mass.
        i_p: f32 = 0.0, real("I_p", 0x0045, "kg m^2", 0.0 <= x <= 1.0e6),
    }
}

impl Payload {
    /// Validated payload: `m_p >= 0`, `i_p >= 0`, both finite.
    pub fn new(m_p: f32, i_p: f32) -> Result<Self, ModelError> {
        non_negative("m_p", m_p)?;
        non_negative("I_p", i_p)?;
        Ok(Self { m_p, i_p })
    }

    /// The payload dynamic parameters rho_p = (m_p, I_p) of seed eq. (8).
    pub fn rho_p(&self) -> Vector2<f32> {
        Vector2::new(self.m_p, self.i_p)
    }
}

/// The single link of seed Ex. 2, built from validated [`LinkParams`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    p: LinkParams,
}

/// (sin q, cos q) of a link angle ([`crate::math::sin_cos`], the kernel of every model): a
/// non-finite q is `NonFiniteState`, |q| beyond [`crate::math::ANGLE_MAX`] `AngleOutOfRange`.
fn sin_cos_q(q: f32) -> Result<(f32, f32), ModelError> {
    finite_state("q", q)?;
    angle_in_range("q", q)?;
    Ok(crate::math::sin_cos(q))
}

/// sin q of [`sin_cos_q`].
fn sin_q(q: f32) -> Result<f32, ModelError> {
    sin_cos_q(q).map(|(s, _)| s)
}

/// Refuses a non-finite output (e.g. an overflow), so no NaN/inf ever leaves this module.
fn finite_out(name: &'static str, value: f32) -> Result<f32, ModelError> {
    finite_state(name, value)
}

impl Link {
    /// A link with validated parameters (see [`LinkParams::new`]).
    pub fn new(p: LinkParams) -> Result<Self, ModelError> {
        p.validate()?;
        Ok(Self { p })
    }

    /// The parameters this link was built with.
    pub fn params(&self) -> &LinkParams {
        &self.p
    }

    fn check_payload(payload: &Payload) -> Result<(), ModelError> {
        non_negative("m_p", payload.m_p)?;
        non_negative("I_p", payload.i_p)?;
        Ok(())
    }

    /// Total inertia about the joint, I + I_p + m_p l^2 (the coefficient of qdd in seed eq. (7)).
    pub fn inertia(&self, payload: &Payload) -> Result<f32, ModelError> {
        Self::check_payload(payload)?;
        let l = self.p.l;
        finite_out(
            "I + I_p + m_p l^2",
            self.p.i + payload.i_p + payload.m_p * l * l,
        )
    }

    /// Total first mass moment m d_c + m_p l (the coefficient of g sin q in seed eq. (7)), kg m.
    pub fn mass_moment(&self, payload: &Payload) -> Result<f32, ModelError> {
        Self::check_payload(payload)?;
        finite_out("m d_c + m_p l", self.p.m_dc + payload.m_p * self.p.l)
    }

    /// Gravity torque (m d_c + m_p l) g sin q of seed eq. (7), N m.
    pub fn gravity(&self, q: f32, payload: &Payload) -> Result<f32, ModelError> {
        let s = sin_q(q)?;
        finite_out("g(q)", self.mass_moment(payload)? * self.p.g0 * s)
    }

    /// Inverse dynamics, seed eq. (7): tau = (I + I_p + m_p l^2) qdd + (m d_c + m_p l) g sin q.
    pub fn tau(&self, q: f32, qdd: f32, payload: &Payload) -> Result<f32, ModelError> {
        finite_state("qdd", qdd)?;
        let g = self.gravity(q, payload)?;
        finite_out("tau", self.inertia(payload)? * qdd + g)
    }

    /// Forward dynamics, seed eq. (7) solved for the acceleration:
    /// qdd = (tau - (m d_c + m_p l) g sin q) / (I + I_p + m_p l^2).
    pub fn qdd(&self, q: f32, tau: f32, payload: &Payload) -> Result<f32, ModelError> {
        finite_state("tau", tau)?;
        let g = self.gravity(q, payload)?;
        // inertia >= I > 0 by construction, so the division is safe.
        finite_out("qdd", (tau - g) / self.inertia(payload)?)
    }

    /// Total energy T + U of link and payload (seed Ex. 2 a): T_p = (I_p + m_p l^2) qd^2 / 2,
    /// U_p = -m_p l g cos q), with U = 0 at the horizontal q = pi/2. Conserved when tau = 0.
    pub fn energy(&self, q: f32, qd: f32, payload: &Payload) -> Result<f32, ModelError> {
        let (_, cos_q) = sin_cos_q(q)?;
        finite_state("qd", qd)?;
        let t = 0.5 * self.inertia(payload)? * qd * qd;
        let u = -self.mass_moment(payload)? * self.p.g0 * cos_q;
        finite_out("energy", t + u)
    }

    /// Payload regressor row Y_p(q, qdd) = (l^2 qdd + l g sin q, qdd) of seed eq. (8), so that
    /// Y_p (m_p, I_p)^T = tau_p.
    pub fn y_p(&self, q: f32, qdd: f32) -> Result<RowVector2<f32>, ModelError> {
        self.y_p_of_sin(sin_q(q)?, qdd)
    }

    /// Y_p of seed eq. (8) from `sin_q` = sin q rather than q: (l^2 qdd + l g sin_q, qdd). The
    /// regressor is linear in (sin q, qdd), so a linear filter applied to both channels (the
    /// node's causal estimate, [`crate::ident::filter`]) gives the row of the filtered signals.
    pub fn y_p_of_sin(&self, sin_q: f32, qdd: f32) -> Result<RowVector2<f32>, ModelError> {
        finite_state("sin q", sin_q)?;
        finite_state("qdd", qdd)?;
        let l = self.p.l;
        let c1 = finite_out("Y_p[0]", l * l * qdd + l * self.p.g0 * sin_q)?;
        Ok(RowVector2::new(c1, qdd))
    }

    /// Modified torque tau_p(tau, q, qdd) = tau - I qdd - m d_c g sin q of seed eq. (8)
    /// (the known link's share removed from the measured torque).
    pub fn tau_p(&self, tau: f32, q: f32, qdd: f32) -> Result<f32, ModelError> {
        self.tau_p_of_sin(tau, sin_q(q)?, qdd)
    }

    /// tau_p of seed eq. (8) from `sin_q` = sin q: tau - I qdd - m d_c g sin_q (linear in the
    /// three channels, see [`Link::y_p_of_sin`]).
    pub fn tau_p_of_sin(&self, tau: f32, sin_q: f32, qdd: f32) -> Result<f32, ModelError> {
        finite_state("tau", tau)?;
        finite_state("sin q", sin_q)?;
        finite_state("qdd", qdd)?;
        finite_out(
            "tau_p",
            tau - self.p.i * qdd - self.p.m_dc * self.p.g0 * sin_q,
        )
    }

    /// Horizontal-plane payload regressor Y_p^0(qdd) = (l^2 qdd, qdd) of seed Ex. 2 b) (before
    /// eq. (10)): its columns are proportional, so any stack of it has rank 1.
    pub fn y_p0(&self, qdd: f32) -> Result<RowVector2<f32>, ModelError> {
        finite_state("qdd", qdd)?;
        let l = self.p.l;
        Ok(RowVector2::new(finite_out("Y_p0[0]", l * l * qdd)?, qdd))
    }

    /// Horizontal-plane modified torque tau_p^0(tau, qdd) = tau - I qdd of seed eqs. (9)-(10).
    pub fn tau_p0(&self, tau: f32, qdd: f32) -> Result<f32, ModelError> {
        finite_state("tau", tau)?;
        finite_state("qdd", qdd)?;
        finite_out("tau_p0", tau - self.p.i * qdd)
    }

    /// Base regressor of seed eq. (10): Y_p^0(qdd) = qdd, multiplying the only identifiable
    /// horizontal-plane coefficient rho_p^0 = I_p + m_p l^2.
    pub fn y_p0_base(&self, qdd: f32) -> Result<f32, ModelError> {
        finite_state("qdd", qdd)
    }

    /// The base coefficient rho_p^0 = I_p + m_p l^2 of seed eq. (10).
    pub fn rho_p0(&self, payload: &Payload) -> Result<f32, ModelError> {
        Self::check_payload(payload)?;
        let l = self.p.l;
        finite_out("I_p + m_p l^2", payload.i_p + payload.m_p * l * l)
    }

    /// All-unknown regressor row Y(q, qdd) = (g sin q, qdd) of seed eq. (11), multiplying
    /// rho = (m d_c + m_p l, I + I_p + m_p l^2); Y rho = tau.
    pub fn y(&self, q: f32, qdd: f32) -> Result<RowVector2<f32>, ModelError> {
        let s = sin_q(q)?;
        finite_state("qdd", qdd)?;
        Ok(RowVector2::new(self.p.g0 * s, qdd))
    }

    /// The coefficients rho = (m d_c + m_p l, I + I_p + m_p l^2) of seed eq. (11).
    pub fn rho(&self, payload: &Payload) -> Result<Vector2<f32>, ModelError> {
        Ok(Vector2::new(
            self.mass_moment(payload)?,
            self.inertia(payload)?,
        ))
    }

    /// Non-identifiable regressor Y'(q, qdd) = (l^2 qdd + l g sin q, g sin q, qdd) (seed, after
    /// eq. (11)), multiplying rho' = (m_p, m d_c, I + I_p): its first column equals
    /// l * (second) + l^2 * (third), so any stack of it has rank <= 2.
    pub fn y_prime(&self, q: f32, qdd: f32) -> Result<RowVector3<f32>, ModelError> {
        let s = sin_q(q)?;
        finite_state("qdd", qdd)?;
        let l = self.p.l;
        let gs = self.p.g0 * s;
        let c1 = finite_out("Y'[0]", l * l * qdd + l * gs)?;
        Ok(RowVector3::new(c1, gs, qdd))
    }

    /// The parameters rho' = (m_p, m d_c, I + I_p) that [`Link::y_prime`] multiplies.
    pub fn rho_prime(&self, payload: &Payload) -> Result<Vector3<f32>, ModelError> {
        Self::check_payload(payload)?;
        finite("I + I_p", self.p.i + payload.i_p)
            .map(|ii| Vector3::new(payload.m_p, self.p.m_dc, ii))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link() -> Link {
        Link::new(LinkParams::default()).unwrap()
    }

    #[test]
    fn validation_names_the_field() {
        let e = LinkParams::new(0.0, 0.5, 0.5, 9.81).unwrap_err();
        assert!(matches!(e, ModelError::InvalidParameter { name: "I", .. }));
        assert!(LinkParams::new(0.1, -1.0, 0.5, 9.81).is_err());
        assert!(LinkParams::new(0.1, 0.5, 0.0, 9.81).is_err());
        assert!(LinkParams::new(0.1, 0.5, 0.5, f32::NAN).is_err());
        assert!(LinkParams::new(0.1, 0.0, 0.5, 0.0).is_ok());
        assert!(Payload::new(-0.1, 0.0).is_err());
    }

    #[test]
    fn forward_inverts_inverse() {
        let l = link();
        let pl = Payload::new(1.2, 0.03).unwrap();
        for &(q, qdd) in &[(0.3f32, 1.0f32), (-2.0, -4.0), (3.0, 0.0)] {
            let tau = l.tau(q, qdd, &pl).unwrap();
            let back = l.qdd(q, tau, &pl).unwrap();
            assert!((back - qdd).abs() < 1e-4, "{back} vs {qdd}");
        }
    }

    #[test]
    fn non_finite_inputs_are_refused() {
        let l = link();
        let pl = Payload::default();
        assert!(l.tau(f32::NAN, 0.0, &pl).is_err());
        assert!(l.qdd(0.0, f32::INFINITY, &pl).is_err());
        assert!(l.y_p(0.0, f32::NAN).is_err());
        assert!(l.y_prime(f32::NAN, 0.0).is_err());
        assert!(l.qdd(0.0, f32::MAX, &pl).is_err());
    }
}
