//! The simulated physical robot: state, RK4 integration with zero-order-hold torque, projection
//! onto the constraint manifold, hard stops at the joint strokes.
use nalgebra::SVector;

use super::chain::Chain;
use super::constraint::Constraint;
use super::dynamics::{forward_dynamics, Accel, StateDynamics};
use super::error::{check_finite, PlantError};

/// Newton iterations allowed for the position projection.
const MAX_NEWTON: usize = 8;
/// Stop tolerance of the position projection on |h(q)| (m); the guarantee is 1e-9 m.
const H_TOL: f64 = 1e-12;
/// The guaranteed bound on |h(q)| after every step (m).
pub const H_BOUND: f64 = 1e-9;

/// Whether a joint touched one of its stops during the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Contact {
    /// No contact.
    #[default]
    Free,
    /// Hit or rested on the lower stop.
    Lower,
    /// Hit or rested on the upper stop.
    Upper,
}

/// Mechanical energy of the plant (J).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    /// Kinetic energy T.
    pub kinetic: f64,
    /// Potential energy of gravity U.
    pub potential: f64,
}

impl Energy {
    /// T + U (J).
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// One telemetry record of the plant (what an ideal sensor suite would see).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Telemetry<const N: usize> {
    /// Simulated time (s).
    pub t: f64,
    /// Joint positions.
    pub q: SVector<f64, N>,
    /// Joint velocities.
    pub qd: SVector<f64, N>,
    /// True constraint multiplier (seed (12)); `None` when unconstrained.
    pub lambda: Option<f64>,
    /// Constraint value h(q) (m); `None` when unconstrained.
    pub h: Option<f64>,
    /// Stop contacts during the last step, per joint.
    pub contact: [Contact; N],
    /// Mechanical energy.
    pub energy: Energy,
}

/// The simulated robot: a [`Chain`], an optional [`Constraint`] on its tool, and its state.
#[derive(Debug, Clone)]
pub struct Plant<const N: usize> {
    chain: Chain<N>,
    constraint: Option<Constraint>,
    q: SVector<f64, N>,
    qd: SVector<f64, N>,
    t: f64,
    substeps: usize,
    tau: SVector<f64, N>,
    contact: [Contact; N],
    /// The dynamics factored at the current (q, qd): lambda, h, accel and the first RK4 stage
    /// of the next step come from it without another evaluation.
    dynamics: StateDynamics<N>,
}

impl<const N: usize> Plant<N> {
    /// Default number of RK4 sub-steps per [`Self::step`]: one per 1 ms control period keeps the
    /// RP plant's energy to ~1e-13 over 10 s (tests/plant_rp.rs); raise it for faster motion or
    /// finer stop timing.
    pub const DEFAULT_SUBSTEPS: usize = 1;

    /// A plant at `state = (q, qd)`. With a constraint, q is first projected onto h(q) = 0 (Newton
    /// along A^T) and qd onto A qd = 0; the state must lie within the joint strokes.
    pub fn new(
        chain: Chain<N>,
        constraint: Option<Constraint>,
        state: (SVector<f64, N>, SVector<f64, N>),
    ) -> Result<Self, PlantError> {
        let (q, qd, dynamics) = Self::admit(&chain, constraint.as_ref(), state.0, state.1)?;
        Ok(Self {
            chain,
            constraint,
            q,
            qd,
            t: 0.0,
            substeps: Self::DEFAULT_SUBSTEPS,
            tau: SVector::zeros(),
            contact: [Contact::Free; N],
            dynamics,
        })
    }

    /// Sets the number of RK4 sub-steps per [`Self::step`] (>= 1).
    pub fn with_substeps(mut self, substeps: usize) -> Result<Self, PlantError> {
        if substeps == 0 {
            return Err(PlantError::InvalidParameter {
                what: "substeps",
                link: None,
                value: 0.0,
            });
        }
        self.substeps = substeps;
        Ok(self)
    }

    /// Replaces the state (projected onto the constraint as in [`Self::new`]); keeps the time.
    pub fn set_state(&mut self, q: SVector<f64, N>, qd: SVector<f64, N>) -> Result<(), PlantError> {
        let (q, qd, dynamics) = Self::admit(&self.chain, self.constraint.as_ref(), q, qd)?;
        self.q = q;
        self.qd = qd;
        self.dynamics = dynamics;
        self.contact = [Contact::Free; N];
        Ok(())
    }

    /// Checks a new state (finite, within the strokes), projects it onto the constraint and
    /// factors its dynamics (which fails where M is singular or the constraint degenerate).
    fn admit(
        chain: &Chain<N>,
        constraint: Option<&Constraint>,
        q: SVector<f64, N>,
        qd: SVector<f64, N>,
    ) -> Result<(SVector<f64, N>, SVector<f64, N>, StateDynamics<N>), PlantError> {
        check_finite("joint position q", q.iter())?;
        check_finite("joint velocity qd", qd.iter())?;
        for (i, lim) in chain.limits().iter().enumerate() {
            if let Some(l) = lim {
                if q[i] < l.lower || q[i] > l.upper {
                    return Err(PlantError::InvalidParameter {
                        what: "initial q outside the joint stroke",
                        link: Some(i),
                        value: q[i],
                    });
                }
            }
        }
        let (mut q, mut qd) = (q, qd);
        let dynamics = project(chain, constraint, &mut q, &mut qd, &SVector::repeat(1.0))?;
        Ok((q, qd, dynamics))
    }

    /// Advances by `dt` (s) holding `tau` constant (zero-order hold), with the configured number
    /// of RK4 sub-steps, each followed by the stop handling and the projection onto the
    /// constraint. On error the state is unchanged.
    pub fn step(&mut self, tau: &SVector<f64, N>, dt: f64) -> Result<(), PlantError> {
        check_finite("joint torque tau", tau.iter())?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PlantError::InvalidStep { dt });
        }
        let h = dt / self.substeps as f64;
        let (mut q, mut qd) = (self.q, self.qd);
        let mut contact = [Contact::Free; N];
        let mut dynamics = None;
        for _ in 0..self.substeps {
            let start = dynamics.as_ref().unwrap_or(&self.dynamics);
            self.rk4(start, &mut q, &mut qd, tau, h)?;
            let free = self.stops(&mut q, &mut qd, &mut contact);
            dynamics = Some(project(
                &self.chain,
                self.constraint.as_ref(),
                &mut q,
                &mut qd,
                &free,
            )?);
        }
        check_finite("joint position q", q.iter())?;
        check_finite("joint velocity qd", qd.iter())?;
        if let Some(d) = dynamics {
            self.dynamics = d;
        }
        self.q = q;
        self.qd = qd;
        self.t += dt;
        self.tau = *tau;
        self.contact = contact;
        Ok(())
    }

    /// One classical RK4 step of length h of `(q, qd)' = (qd, qdd(q, qd, tau))`; the first
    /// stage comes from `start`, the dynamics already factored at (q, qd).
    fn rk4(
        &self,
        start: &StateDynamics<N>,
        q: &mut SVector<f64, N>,
        qd: &mut SVector<f64, N>,
        tau: &SVector<f64, N>,
        h: f64,
    ) -> Result<(), PlantError> {
        let c = self.constraint.as_ref();
        let f = |q: &SVector<f64, N>, qd: &SVector<f64, N>| {
            forward_dynamics(&self.chain, c, q, qd, tau).map(|a| a.qdd)
        };
        let k1q = *qd;
        let k1v = start.accel(tau).qdd;
        let k2q = *qd + k1v * (0.5 * h);
        let k2v = f(&(*q + k1q * (0.5 * h)), &k2q)?;
        let k3q = *qd + k2v * (0.5 * h);
        let k3v = f(&(*q + k2q * (0.5 * h)), &k3q)?;
        let k4q = *qd + k3v * h;
        let k4v = f(&(*q + k3q * h), &k4q)?;
        *q += (k1q + (k2q + k3q) * 2.0 + k4q) * (h / 6.0);
        *qd += (k1v + (k2v + k3v) * 2.0 + k4v) * (h / 6.0);
        Ok(())
    }

    /// Hard stops: clamps q into the stroke, zeroes the velocity into the stop (perfectly
    /// inelastic), records the contact. Returns the mask of joints free to move (1) or held (0).
    fn stops(
        &self,
        q: &mut SVector<f64, N>,
        qd: &mut SVector<f64, N>,
        contact: &mut [Contact; N],
    ) -> SVector<f64, N> {
        let mut free = SVector::<f64, N>::repeat(1.0);
        for (i, lim) in self.chain.limits().iter().enumerate() {
            let Some(l) = lim else { continue };
            let side = if q[i] <= l.lower {
                q[i] = l.lower;
                qd[i] = qd[i].max(0.0);
                Contact::Lower
            } else if q[i] >= l.upper {
                q[i] = l.upper;
                qd[i] = qd[i].min(0.0);
                Contact::Upper
            } else {
                continue;
            };
            contact[i] = side;
            free[i] = 0.0;
        }
        free
    }

    /// `(q, qd)`.
    pub fn state(&self) -> (SVector<f64, N>, SVector<f64, N>) {
        (self.q, self.qd)
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The true multiplier lambda of the seed's (12) at the current state under the torque last
    /// applied (held by the zero-order hold): what an ideal force sensor reads at the sampling
    /// instant. `None` when unconstrained. From the dynamics factored at the end of the last step.
    pub fn lambda(&self) -> Option<f64> {
        self.dynamics.accel(&self.tau).lambda
    }

    /// Accelerations and multiplier at the current state under an arbitrary torque.
    pub fn accel(&self, tau: &SVector<f64, N>) -> Result<Accel<N>, PlantError> {
        check_finite("joint torque tau", tau.iter())?;
        Ok(self.dynamics.accel(tau))
    }

    /// Constraint value h(q) (m); `None` when unconstrained.
    pub fn h(&self) -> Option<f64> {
        self.dynamics.h()
    }

    /// The dynamics factored at the current state (M's Cholesky factor, bias, tool Jacobian,
    /// constraint terms), as used by [`Self::lambda`], [`Self::accel`] and [`Self::h`].
    pub fn dynamics(&self) -> &StateDynamics<N> {
        &self.dynamics
    }

    /// Mechanical energy at the current state.
    pub fn energy(&self) -> Energy {
        let pose = self.chain.pose_unchecked(&self.q);
        Energy {
            kinetic: pose.kinetic_energy(&self.qd),
            potential: pose.potential_energy(),
        }
    }

    /// Stop contacts during the last step.
    pub fn contact(&self) -> [Contact; N] {
        self.contact
    }

    /// Whether any joint touched a stop during the last step.
    pub fn in_contact(&self) -> bool {
        self.contact.iter().any(|c| *c != Contact::Free)
    }

    /// A full telemetry record.
    pub fn telemetry(&self) -> Telemetry<N> {
        Telemetry {
            t: self.t,
            q: self.q,
            qd: self.qd,
            lambda: self.lambda(),
            h: self.h(),
            contact: self.contact,
            energy: self.energy(),
        }
    }

    /// The chain.
    pub fn chain(&self) -> &Chain<N> {
        &self.chain
    }

    /// The constraint, if any.
    pub fn constraint(&self) -> Option<&Constraint> {
        self.constraint.as_ref()
    }

    /// RK4 sub-steps per step.
    pub fn substeps(&self) -> usize {
        self.substeps
    }
}

/// Projects q onto h(q) = 0 by Newton steps along `W A^T` and qd onto `A qd = 0` along `W A^T`
/// (W = diag(free): joints held by a stop do not move), then factors the dynamics at the result
/// from the projection's last kinematics. Without a constraint only the factoring is done.
fn project<const N: usize>(
    chain: &Chain<N>,
    constraint: Option<&Constraint>,
    q: &mut SVector<f64, N>,
    qd: &mut SVector<f64, N>,
    free: &SVector<f64, N>,
) -> Result<StateDynamics<N>, PlantError> {
    let mut residual = f64::INFINITY;
    for _ in 0..=MAX_NEWTON {
        let mut pose = chain.frames_unchecked(q);
        if let Some(c) = constraint {
            let h = c.h(&pose);
            let a = c.a(&pose);
            let wa = a.component_mul(free);
            let s = a.dot(&wa);
            if !(s > 0.0 && s.is_finite()) {
                return Err(PlantError::DegenerateConstraint { value: s });
            }
            if h.abs() > H_TOL {
                residual = h.abs();
                *q -= wa * (h / s);
                continue;
            }
            *qd -= wa * (a.dot(qd) / s);
        }
        return StateDynamics::from_pose(&mut pose, constraint, qd);
    }
    Err(PlantError::ProjectionFailed { residual })
}
