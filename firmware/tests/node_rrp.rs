//! The RRP robot's settings on the node (`firmware::node::rrp::RrpControl`, seed Ex. 1) reach its
//! controllers: the self-motion (5) built from them follows the step size alpha and the
//! correction gain k_p that the rows hold. References are properties of (5) that a lost setting
//! breaks (linearity in alpha on the task-space target, J qdot = k_p (p0 - p)), not the law
//! written again.
use firmware::config::Described;
use firmware::model::rrp::{RrpArm, RrpParams};
use firmware::node::rrp::RrpControl;
use nalgebra::{Vector2, Vector3};

fn arm() -> RrpArm {
    RrpArm::new(RrpParams::default()).unwrap()
}

fn control(alpha: f32, k_p: f32) -> RrpControl {
    let mut c = RrpControl::default();
    c.set_named("alpha", alpha).unwrap();
    c.set_named("k_p", k_p).unwrap();
    c
}

/// On the task-space target (p = p0) (5) is -alpha (I - J^# J) g: the command scales with the
/// row `alpha` (two values, neither the self-motion's own default 2e-3).
#[test]
fn the_self_motion_follows_the_alpha_row() {
    let arm = arm();
    let q = Vector3::new(0.4, -1.9, 1.3);
    let p0 = arm.k(&q).unwrap();
    let slow = control(8.0e-3, 40.0).self_motion(p0).unwrap();
    let fast = control(2.0e-2, 40.0).self_motion(p0).unwrap();
    let a = slow.command(&arm, &q).unwrap().qdot;
    let b = fast.command(&arm, &q).unwrap().qdot;
    assert!(a.norm() > 1e-4, "no self-motion at all: {a}");
    let want = a * 2.5;
    assert!((b - want).norm() <= 1e-5 * want.norm(), "{b} vs 2.5 x {a}");
}

/// Off the target, J qdot = k_p (p0 - p) (J J^# = I away from singularities): the row `k_p`
/// sets the rate at which P returns (40 1/s here, neither default).
#[test]
fn the_self_motion_follows_the_k_p_row() {
    let arm = arm();
    let q = Vector3::new(0.4, -1.9, 1.3);
    let p = arm.k(&q).unwrap();
    let p0 = p + Vector2::new(1e-3, -2e-3);
    let out = control(8.0e-3, 40.0).self_motion(p0).unwrap();
    let jq = arm.j(&q).unwrap() * out.command(&arm, &q).unwrap().qdot;
    let want = (p0 - p) * 40.0;
    assert!((jq - want).norm() < 1e-3 * want.norm(), "{jq} vs {want}");
}
