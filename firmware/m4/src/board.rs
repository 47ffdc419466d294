//! The control path of the board-like image `m4-board`: what one control tick calls, and nothing
//! else, so that its flash/RAM figures and its symbol table (no f64 routine) are those of the
//! firmware proper. Until `firmware::node` lands, a tick is the model evaluations the controllers
//! of the seed need: RRP computed torque M(q) qdd_ref + c + g (Ex. 1) and the RP hybrid torque
//! tau_d (19) plus the normal force lambda (18) of the previous torque (Ex. 3).
use firmware::model::{rp, rrp};
use firmware::ModelError;
use nalgebra::{Vector2, Vector3};

/// The robots of the control path, built from validated parameters.
#[derive(Debug, Clone, Copy)]
pub struct Robots {
    /// RRP arm (Ex. 1).
    pub rrp: rrp::RrpArm,
    /// RP arm on the guide (Ex. 3).
    pub rp: rp::RpArm,
}

impl Robots {
    /// Both robots with their documented default parameters.
    pub fn with_defaults() -> Result<Self, ModelError> {
        Ok(Self {
            rrp: rrp::RrpArm::new(rrp::RrpParams::default())?,
            rp: rp::RpArm::new(rp::RpParams::default())?,
        })
    }
}

/// Measured state of one tick.
#[derive(Debug, Clone, Copy)]
pub struct Sensors {
    /// Time since start (s), for the RRP reference trajectory.
    pub t: f32,
    /// RRP joint positions and velocities.
    pub rrp_q: Vector3<f32>,
    /// RRP joint velocities.
    pub rrp_qd: Vector3<f32>,
    /// RP joint positions.
    pub rp_q: Vector2<f32>,
    /// RP joint velocities.
    pub rp_qd: Vector2<f32>,
    /// RP torque applied in the previous tick.
    pub rp_tau_prev: Vector2<f32>,
    /// Desired RP tangent speed u_d (m/s).
    pub u_d: f32,
}

impl Sensors {
    /// A plausible state (RP on the guide with qdot = G u_d), for the images.
    pub fn sample(rp_arm: &rp::RpArm) -> Result<Self, ModelError> {
        let u_d = 0.2;
        let (rp_q, rp_qd) = rp_arm.initial_state(0.4, u_d)?;
        Ok(Self {
            t: 0.1,
            rrp_q: Vector3::new(0.3, -0.7, 0.9),
            rrp_qd: Vector3::new(0.2, 0.1, -0.4),
            rp_q,
            rp_qd,
            rp_tau_prev: Vector2::new(0.5, -0.2),
            u_d,
        })
    }
}

/// Torques of one tick.
#[derive(Debug, Clone, Copy)]
pub struct Outputs {
    /// RRP joint torques.
    pub rrp_tau: Vector3<f32>,
    /// RP joint torques.
    pub rp_tau: Vector2<f32>,
    /// RP normal force lambda of the previous torque (N).
    pub rp_lambda: f32,
}

/// One control tick (see the module doc).
pub fn tick(robots: &Robots, s: &Sensors) -> Result<Outputs, ModelError> {
    // RRP reference acceleration of q_ref = 0.1 sin(2 t) on every joint.
    let (sin_wt, _) = firmware::math::sin_cos(2.0 * s.t);
    let qdd_ref = Vector3::repeat(-0.4 * sin_wt);
    let arm = &robots.rrp;
    let rrp_tau = arm.m(&s.rrp_q)? * qdd_ref + arm.c(&s.rrp_q, &s.rrp_qd)? + arm.g(&s.rrp_q)?;
    let rp_tau = robots.rp.tau_d(&s.rp_q, &s.rp_qd, s.u_d)?;
    let rp_lambda = robots.rp.lambda(&s.rp_q, &s.rp_qd, &s.rp_tau_prev)?;
    Ok(Outputs {
        rrp_tau,
        rp_tau,
        rp_lambda,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sample_tick_is_finite() {
        let robots = Robots::with_defaults().unwrap();
        let s = Sensors::sample(&robots.rp).unwrap();
        let o = tick(&robots, &s).unwrap();
        assert!(o
            .rrp_tau
            .iter()
            .chain(o.rp_tau.iter())
            .all(|x| x.is_finite()));
        assert!(o.rp_lambda.is_finite());
    }
}
