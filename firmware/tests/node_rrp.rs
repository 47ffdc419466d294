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

/// The held command (5) moves p by k_p COMMAND_DIVIDER T_c of its error per sample (J qdot =
/// k_p (p0 - p), held for COMMAND_DIVIDER periods), so the correction diverges from
/// k_p COMMAND_DIVIDER T_c = 2 on: refused there, by the settings and by the robot's set (all
/// or none), refused at it, accepted just below. The error's recursion e' = (1 - k_p N T_c) e, from the
/// command's own J qdot, shrinks below the bound and grows at it.
#[test]
fn a_k_p_that_the_held_command_diverges_with_is_refused() {
    use firmware::control::self_motion::COMMAND_DIVIDER;
    use firmware::node::robot::Robot;
    use firmware::node::rrp::RrpRobot;
    use firmware::protocol::ParamResult;
    let t_c = RrpControl::default().t_c;
    let n = f32::from(COMMAND_DIVIDER);
    let bound = 2.0 / (n * t_c);
    let arm = arm();
    let q = Vector3::new(0.4, -1.9, 1.3);
    let p = arm.k(&q).unwrap();
    let p0 = p + Vector2::new(1e-4, -2e-4);
    // at the bound itself the factor is -1: no convergence, refused
    assert!(control(8.0e-3, bound).self_motion(p0).is_err());
    for (k_p, ok) in [
        (bound * 0.99, true),
        (bound * 1.01, false),
        (bound * 1.5, false),
    ] {
        let c = control(8.0e-3, k_p);
        assert_eq!(c.self_motion(p0).is_ok(), ok, "k_p = {k_p}");
        // the factor of the error per held sample, from the command at the bound's other side
        let cmd = control(8.0e-3, k_p.min(bound * 0.99))
            .self_motion(p0)
            .unwrap();
        let jq = arm.j(&q).unwrap() * cmd.command(&arm, &q).unwrap().qdot;
        let factor = 1.0 - (jq.norm() / (p0 - p).norm()) * (k_p / k_p.min(bound * 0.99)) * n * t_c;
        assert_eq!(factor.abs() < 1.0, ok, "k_p = {k_p}: factor {factor}");
        let mut r = RrpRobot::new(RrpParams::default(), RrpControl::default()).unwrap();
        let id = firmware::config::id_of(RrpControl::FIELDS, "k_p");
        let result = r.set_params(&[(id, k_p)]);
        if ok {
            assert_eq!(result, Ok(()));
            assert_eq!(r.param(id), Some(k_p));
        } else {
            assert_eq!(result, Err((id, ParamResult::OutOfRange)));
            assert_eq!(r.param(id), Some(RrpControl::default().k_p));
        }
    }
}
