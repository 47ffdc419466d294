//! Gravity compensation of the RRP arm (seed Ex. 1) with the linear parametrisation
//! g(q) = Y_g(q) rho_g of seed eq. (4), and the identification of rho_g from static poses.
//!
//! At rest (qdot = qddot = 0) the joint torques balance gravity exactly, tau = Y_g(q) rho_g, so
//! every static pose gives three scalar equations linear in rho_g. They are fed, row by row,
//! into the firmware's recursive least squares ([`crate::ident::Rls`], forgetting factor 1:
//! plain least squares with a weak prior), and the rank of the information matrix says whether
//! the chosen poses determine all three coefficients.
use nalgebra::Vector3;

use super::limits::TorqueLimit;
use crate::error::ModelError;
use crate::ident::{IdentError, Rls, RlsConfig};
use crate::model::rrp::{RrpArm, RrpTerms};

/// Proportional and derivative joint gains (N m/rad, N m s/rad; N/m, N s/m for the prismatic joint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGains<const N: usize> {
    /// Proportional gains K_p (diagonal).
    pub kp: nalgebra::SVector<f32, N>,
    /// Derivative gains K_d (diagonal).
    pub kd: nalgebra::SVector<f32, N>,
}

impl<const N: usize> PdGains<N> {
    /// Checks that every gain is finite and >= 0.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.kp
            .iter()
            .try_for_each(|&k| crate::error::non_negative("kp", k).map(|_| ()))?;
        self.kd
            .iter()
            .try_for_each(|&k| crate::error::non_negative("kd", k).map(|_| ()))
    }
}

/// Gravity compensation plus PD: tau = Y_g(q) rho_g_hat + K_p (q_d - q) + K_d (qdot_d - qdot),
/// with Y_g of seed eq. (4) and rho_g_hat from parameters ([`RrpArm::rho_g`]) or from
/// [`RhoGIdentifier`]. Output saturated by the torque limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityHold {
    rho_g_hat: Vector3<f32>,
    gains: PdGains<3>,
    limit: TorqueLimit<3>,
}

impl GravityHold {
    /// Validates the coefficients (finite), the gains and builds the controller.
    pub fn new(
        rho_g_hat: Vector3<f32>,
        gains: PdGains<3>,
        limit: TorqueLimit<3>,
    ) -> Result<Self, ModelError> {
        rho_g_hat
            .iter()
            .try_for_each(|&r| crate::error::finite("rho_g", r).map(|_| ()))?;
        gains.validate()?;
        Ok(Self {
            rho_g_hat,
            gains,
            limit,
        })
    }

    /// The coefficients rho_g_hat in use (seed eq. (4)).
    pub fn rho_g_hat(&self) -> &Vector3<f32> {
        &self.rho_g_hat
    }

    /// One control step at measured (q, qdot) towards the target (q_d, qdot_d): the torque and,
    /// per joint, whether it was limited. Non-finite input is an error (the caller applies zero
    /// torque and reports the fault); the torque is always finite.
    pub fn step(
        &self,
        arm: &RrpArm,
        q: &Vector3<f32>,
        qd: &Vector3<f32>,
        q_d: &Vector3<f32>,
        qd_d: &Vector3<f32>,
    ) -> Result<(Vector3<f32>, [bool; 3]), ModelError> {
        crate::model::check("q_d", q_d)?;
        crate::model::check("qd_d", qd_d)?;
        self.law(&arm.terms(q)?, qd, q_d, qd_d)
    }

    /// [`GravityHold::step`] towards a target at rest (qdot_d = 0) at the terms of the measured
    /// q (one evaluation of the sines and cosines, shared with the caller's other terms);
    /// `q_d` must be finite (a validated configuration row).
    #[inline]
    pub fn step_at(
        &self,
        t: &RrpTerms<'_>,
        qd: &Vector3<f32>,
        q_d: &Vector3<f32>,
    ) -> Result<(Vector3<f32>, [bool; 3]), ModelError> {
        self.law(t, qd, q_d, &Vector3::zeros())
    }

    /// Y_g(q) rho_g_hat + K_p (q_d - q) + K_d (qdot_d - qdot), limited.
    #[inline(always)]
    fn law(
        &self,
        t: &RrpTerms<'_>,
        qd: &Vector3<f32>,
        q_d: &Vector3<f32>,
        qd_d: &Vector3<f32>,
    ) -> Result<(Vector3<f32>, [bool; 3]), ModelError> {
        let tau = self.torque(t, qd, q_d, qd_d)?;
        Ok(self.limit.clamp(&tau))
    }

    /// Y_g(q) rho_g_hat + K_p (q_d - q) + K_d (qdot_d - qdot) before the limits, with one
    /// finiteness test for the lot: a non-finite q, qdot or target makes it non-finite, and the
    /// error names the first of q, qdot, the angle range, Y_g rho_g_hat, in this order.
    #[inline(always)]
    fn torque(
        &self,
        t: &RrpTerms<'_>,
        qd: &Vector3<f32>,
        q_d: &Vector3<f32>,
        qd_d: &Vector3<f32>,
    ) -> Result<Vector3<f32>, ModelError> {
        let tau = self.torque_unchecked(t, qd, q_d, qd_d);
        if crate::model::all_finite(tau.as_slice()) {
            return Ok(tau);
        }
        Err(Self::refused(t, qd, &t.y_g_rho(&self.rho_g_hat), &tau))
    }

    /// [`GravityHold::torque`] without the test (terms from [`RrpArm::terms_unchecked`]
    /// allowed): non-finite whenever q, qdot or the target is (NaN times any gain is NaN), or
    /// an angle is beyond [`crate::math::ANGLE_MAX`]; the caller tests it and asks
    /// [`GravityHold::step`] for the error.
    #[inline(always)]
    pub(crate) fn torque_unchecked(
        &self,
        t: &RrpTerms<'_>,
        qd: &Vector3<f32>,
        q_d: &Vector3<f32>,
        qd_d: &Vector3<f32>,
    ) -> Vector3<f32> {
        t.y_g_rho(&self.rho_g_hat)
            + self.gains.kp.component_mul(&(q_d - t.q()))
            + self.gains.kd.component_mul(&(qd_d - qd))
    }

    /// Why [`GravityHold::torque`] came out non-finite (off the nominal path).
    #[cold]
    #[inline(never)]
    fn refused(
        t: &RrpTerms<'_>,
        qd: &Vector3<f32>,
        g_hat: &Vector3<f32>,
        tau: &Vector3<f32>,
    ) -> ModelError {
        if let Err(e) = crate::model::check("q", t.q()).and(crate::model::check("qd", qd)) {
            return e;
        }
        if !crate::model::all_finite(g_hat.as_slice()) {
            return t.diagnose("Y_g(q) rho_g", g_hat.as_slice());
        }
        t.diagnose("tau", tau.as_slice())
    }
}

/// The gravity hold on its arm: the validated configuration of the [`super::Controller`] step
/// (the hold has no state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityHoldOn {
    /// The model whose Y_g (4) the hold uses.
    pub arm: RrpArm,
    /// Coefficients, gains and limits.
    pub hold: GravityHold,
}

/// One input sample of the gravity hold: measured (q, qdot), target (q_d, qdot_d).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityInput {
    /// Measured joint positions (rad, rad, m).
    pub q: Vector3<f32>,
    /// Measured joint velocities.
    pub qd: Vector3<f32>,
    /// Target positions.
    pub q_d: Vector3<f32>,
    /// Target velocities.
    pub qd_d: Vector3<f32>,
}

impl super::Controller for GravityHoldOn {
    type State = ();
    type Input = GravityInput;
    type Output = Result<(Vector3<f32>, [bool; 3]), ModelError>;

    /// [`GravityHold::step`] on `self.arm`.
    fn step(&self, _: &mut (), i: &GravityInput) -> Self::Output {
        self.hold.step(&self.arm, &i.q, &i.qd, &i.q_d, &i.qd_d)
    }
}

/// Outcome of [`RhoGIdentifier::estimate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RhoGEstimate {
    /// The poses determine all three coefficients: rho_g_hat of seed eq. (4).
    Ready(Vector3<f32>),
    /// The poses leave some combination of rho_g undetermined.
    RankDeficient {
        /// Numerical rank of the stacked regressor (0..=2).
        rank: usize,
        /// Eigenvalues of the information matrix Y^T Y (plus the weak prior), ascending.
        info: Vector3<f32>,
    },
}

/// Identifies rho_g of seed eq. (4) from static poses (q_k, tau_k), measured at rest.
#[derive(Debug, Clone)]
pub struct RhoGIdentifier {
    rls: Rls<3>,
    rank_tol: f32,
    poses: u32,
}

impl RhoGIdentifier {
    /// Relative tolerance of the rank test: an eigenvalue of the information matrix below
    /// `RANK_TOL` times the largest one counts as zero. The weak prior of the RLS adds 1/p0 =
    /// 1e-3 to each, so an undetermined direction sits far below this line.
    pub const RANK_TOL: f32 = 1.0e-4;

    /// A direction is determined only when the data give it at least this many times the
    /// information of the prior (1/p0): with no data (or data blind to it) it stays undetermined.
    pub const PRIOR_MARGIN: f32 = 1.0e3;

    /// A fresh identifier (prior rho_g = 0 with a weak covariance p0 I, p0 = 1e3).
    pub fn new() -> Result<Self, IdentError> {
        let cfg = RlsConfig {
            lambda: 1.0,
            ..RlsConfig::default()
        };
        Ok(Self {
            rls: Rls::new(cfg, Vector3::zeros())?,
            rank_tol: Self::RANK_TOL,
            poses: 0,
        })
    }

    /// Number of poses accepted so far.
    pub fn poses(&self) -> u32 {
        self.poses
    }

    /// Adds one static pose: the three rows of Y_g(q) (4) against the measured torques. A pose
    /// with non-finite data is refused as a whole (nothing is changed).
    pub fn add_pose(
        &mut self,
        arm: &RrpArm,
        q: &Vector3<f32>,
        tau: &Vector3<f32>,
    ) -> Result<(), RhoGError> {
        crate::model::check("tau", tau).map_err(RhoGError::Model)?;
        let y_g = arm.y_g(q).map_err(RhoGError::Model)?;
        let saved = self.rls.clone();
        for (row, &t) in y_g.row_iter().zip(tau.iter()) {
            if let Err(e) = self.rls.update(&row.transpose(), t) {
                self.rls = saved;
                return Err(RhoGError::Ident(e));
            }
        }
        self.poses = self.poses.saturating_add(1);
        Ok(())
    }

    /// The estimate when the poses determine rho_g, else the rank they reach.
    pub fn estimate(&self) -> RhoGEstimate {
        let p = self.rls.covariance();
        let mut info: [f32; 3] = match crate::math::sym3_eigenvalues(&p) {
            Some(e) => e.map(|x| if x > 0.0 { 1.0 / x } else { 0.0 }),
            None => [0.0; 3],
        };
        info.sort_unstable_by(f32::total_cmp);
        let max = info.iter().copied().fold(0.0_f32, f32::max);
        // A direction counts when it carries information well above the weak prior's (1/p0)
        // and is not negligible next to the best-determined one.
        let floor = (self.rank_tol * max).max(Self::PRIOR_MARGIN / self.rls.config().p0);
        let rank = info.iter().filter(|&&x| x > floor).count();
        if rank == 3 && max.is_finite() {
            RhoGEstimate::Ready(*self.rls.theta())
        } else {
            RhoGEstimate::RankDeficient {
                rank: rank.min(2),
                info: Vector3::from(info),
            }
        }
    }
}

/// Why a static pose was refused by [`RhoGIdentifier::add_pose`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RhoGError {
    /// The configuration or torque is not a valid input of the model.
    Model(ModelError),
    /// The least-squares update refused the sample.
    Ident(IdentError),
}

impl core::fmt::Display for RhoGError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Model(e) => write!(f, "static pose refused: {e}"),
            Self::Ident(e) => write!(f, "static pose refused: {e}"),
        }
    }
}

impl core::error::Error for RhoGError {}
