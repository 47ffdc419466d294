//! The plant side of an RP-guide run, shared by the in-process loop and the HIL plant device:
//! the plant at its initial state on the guide, one control period under a held torque, and the
//! tangent/normal velocity read from the plant's own tool Jacobian (never the firmware's closed
//! forms).
use anyhow::{bail, Context, Result};
use nalgebra::{Matrix2, Vector2, Vector3};

use super::analysis::RpRow;
use super::RpGuideConfig;
use crate::plant::robots;
use crate::plant::Plant;

/// The plant of `cfg` (its parameters with the mismatch, the guide as constraint, its
/// substeps) at q1(0) on the guide, q2(0) = L / (sin q1 + cos q1), moving with the scenario's
/// initial tangent velocity (qdot(0) with A qdot = 0 and u = u(0), (21), (22), from the plant's
/// own Jacobian). Shared by the in-process loop and the HIL plant device.
pub(crate) fn initial_plant(cfg: &RpGuideConfig) -> Result<Plant<2>> {
    let pp = cfg.plant_params()?;
    let chain = robots::rp(&pp)?;
    let guide = robots::rp_guide(&pp)?;
    let sigma = cfg.q1_0.sin() + cfg.q1_0.cos();
    if sigma.is_nan() || sigma <= 1e-3 {
        bail!(
            "q1_0 = {} rad (flag --q1) has no point on the guide",
            cfg.q1_0
        );
    }
    let q0 = Vector2::new(cfg.q1_0, pp.l / sigma);
    // build once at rest to get the Jacobian, then set the guide velocity
    let mut plant =
        Plant::new(chain, Some(guide), (q0, Vector2::zeros()))?.with_substeps(cfg.substeps)?;
    let qd0 = guide_velocity(&plant, &q0, cfg.initial_u())?;
    plant.set_state(q0, qd0)?;
    Ok(plant)
}

/// Advances the plant by one control period under `tau` (zero-order hold) and returns the
/// plant's columns of that period (the first [`RpRow::PLANT_COLUMNS`] of
/// [`super::COLUMNS`], t to h, at its start; lambda also at its end). Shared by the in-process
/// loop and the HIL plant device, which add the controller's 4 columns.
pub(crate) fn step_plant(
    plant: &mut Plant<2>,
    cfg: &RpGuideConfig,
    tau: &Vector2<f64>,
) -> Result<[f64; RpRow::PLANT_COLUMNS]> {
    let (q, qd) = plant.state();
    let lambda = plant
        .accel(tau)?
        .lambda
        .context("the plant has no constraint")?;
    let u = tangent_velocity(plant);
    let h = plant.h().unwrap_or(f64::NAN);
    let t = plant.time();
    plant.step(tau, cfg.t_c())?;
    let lambda_end = plant.lambda().unwrap_or(f64::NAN);
    Ok([
        t,
        q.x,
        q.y,
        qd.x,
        qd.y,
        u,
        lambda,
        lambda_end,
        cfg.u_d - u,
        cfg.lambda_d - lambda,
        tau.x,
        tau.y,
        h,
    ])
}

/// The tool's tangent velocity along the guide at the plant's current state,
/// u = (xdot - ydot) / 2 (= D(q) qdot of (14)), from the plant's tool Jacobian (already
/// evaluated at the end of the last step).
fn tangent_velocity(plant: &Plant<2>) -> f64 {
    let (_, qd) = plant.state();
    let pd: Vector3<f64> = plant.dynamics().tool_jacobian() * qd;
    0.5 * (pd.x - pd.y)
}

/// Joint velocity with A qdot = 0 and u = u0 at q, from the plant's Jacobian ((21), (22)).
fn guide_velocity(plant: &Plant<2>, q: &Vector2<f64>, u0: f64) -> Result<Vector2<f64>> {
    let j = plant.chain().at(q)?.tool_jacobian();
    let rows = Matrix2::new(
        j[(0, 0)] + j[(1, 0)],
        j[(0, 1)] + j[(1, 1)],
        j[(0, 0)] - j[(1, 0)],
        j[(0, 1)] - j[(1, 1)],
    );
    rows.lu()
        .solve(&Vector2::new(0.0, 2.0 * u0))
        .context("the guide's velocity map is singular at q(0)")
}
