//! The on-target checks: one function each, listed in [`ALL`]. To add one, write
//! `fn name(ctx: &mut Ctx<'_>) -> Outcome` comparing firmware results with references through
//! `ctx`, and add `name` to [`ALL`].
use firmware::model::{rp, rrp};
use nalgebra::{Vector2, Vector3};

use crate::check::{Check, Ctx, Outcome, Tol};
use crate::reference;

/// Every check, in the order the test image runs them.
pub const ALL: &[Check] = crate::checks![sin_cos, rrp_m_c_g, rp_lambda, rp_tau_d];

/// Tolerance of the f32 models against the f64 references: 1e-5 of the largest entry of each
/// compared vector or matrix (f32 rounding through a few dozen operations stays below 1e-6; a wrong
/// term is off by far more).
const MODEL_TOL: Tol = Tol::rel(1e-5);

/// `firmware::math::sin_cos` against f64 `sin`/`cos`: within 3e-7 absolute (a few ulp of values
/// of magnitude up to 1) over +-4 pi.
fn sin_cos(ctx: &mut Ctx<'_>) -> Outcome {
    let tol = Tol {
        abs: 3e-7,
        rel: 0.0,
    };
    for (case, &(x, s, c)) in reference::SIN_COS.iter().enumerate() {
        let (gs, gc) = firmware::math::sin_cos(x);
        ctx.close(case, "sin", &[gs], &[s], tol)?;
        ctx.close(case, "cos", &[gc], &[c], tol)?;
    }
    Ok(())
}

fn rrp_arm(p: &[f32; 11]) -> rrp::RrpParams {
    let [l, m1, m2, m3, dc1, dc2, dc3, ic1, ic2, ic3, g0] = *p;
    rrp::RrpParams {
        l,
        m1,
        m2,
        m3,
        dc1,
        dc2,
        dc3,
        ic1,
        ic2,
        ic3,
        g0,
    }
}

fn rp_arm(p: &[f32; 5]) -> rp::RpParams {
    let [i1, i2, m2, d, l] = *p;
    rp::RpParams { i1, i2, m2, d, l }
}

/// RRP arm (Ex. 1): `m` (a), `c` (Christoffel) and `g` (3) against Pinocchio (CRBA, RNEA).
fn rrp_m_c_g(ctx: &mut Ctx<'_>) -> Outcome {
    for (case, r) in reference::RRP.iter().enumerate() {
        let arm = ctx.ok(case, "RrpArm::new", rrp::RrpArm::new(rrp_arm(&r.params)))?;
        let (q, qd) = (Vector3::from(r.q), Vector3::from(r.qd));
        let m = ctx.ok(case, "m", arm.m(&q))?.transpose();
        ctx.close(case, "M (row-major)", m.as_slice(), &r.m, MODEL_TOL)?;
        let c = ctx.ok(case, "c", arm.c(&q, &qd))?;
        ctx.close(case, "c", c.as_slice(), &r.c, MODEL_TOL)?;
        let g = ctx.ok(case, "g", arm.g(&q))?;
        ctx.close(case, "g", g.as_slice(), &r.g, MODEL_TOL)?;
    }
    Ok(())
}

/// RP arm (Ex. 3): `lambda` (18) against Pinocchio's KKT solution. The scale of the tolerance is
/// that of the torques involved (lambda itself may be near zero).
fn rp_lambda(ctx: &mut Ctx<'_>) -> Outcome {
    for (case, r) in reference::RP.iter().enumerate() {
        let arm = ctx.ok(case, "RpArm::new", rp::RpArm::new(rp_arm(&r.params)))?;
        let (q, qd, tau) = (
            Vector2::from(r.q),
            Vector2::from(r.qd),
            Vector2::from(r.tau),
        );
        let lambda = ctx.ok(case, "lambda", arm.lambda(&q, &qd, &tau))?;
        let scale = f64::from(tau.amax()).max(r.lambda.abs()).max(1.0);
        let tol = Tol {
            abs: MODEL_TOL.abs * scale,
            rel: 0.0,
        };
        ctx.close(case, "lambda", &[lambda], &[r.lambda], tol)?;
    }
    Ok(())
}

/// RP arm (Ex. 3): `tau_d` (19) against the lambda = 0, du/dt = 0 KKT torque built from
/// Pinocchio's M, c, A, Adot qdot (see build.rs), at u_d = D(q) qdot.
fn rp_tau_d(ctx: &mut Ctx<'_>) -> Outcome {
    for (case, r) in reference::RP.iter().enumerate() {
        let arm = ctx.ok(case, "RpArm::new", rp::RpArm::new(rp_arm(&r.params)))?;
        let (q, qd) = (Vector2::from(r.q), Vector2::from(r.qd));
        let tau_d = ctx.ok(case, "tau_d", arm.tau_d(&q, &qd, r.u_d))?;
        ctx.close(case, "tau_d", tau_d.as_slice(), &r.tau_d, MODEL_TOL)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::string::String;

    #[test]
    fn all_checks_pass_on_the_host() {
        let mut out = String::new();
        let r = crate::check::run_all(&mut out, super::ALL);
        assert!(r.is_ok(), "{out}");
    }
}
