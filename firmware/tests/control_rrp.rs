//! RRP controllers (seed Ex. 1): gravity compensation, rho_g from static poses, self-motion (5).
//! References here are properties that a wrong formula breaks (pseudoinverse identities, the
//! descent of U, finite differences), not the same formulas written twice; the closed loop against
//! the independent plant is in host-sim's tests.
use firmware::control::gravity::{GravityHold, PdGains, RhoGEstimate, RhoGIdentifier};
use firmware::control::limits::TorqueLimit;
use firmware::control::self_motion::{JointTracker, SelfMotion, SelfMotionConfig};
use firmware::model::rrp::{RrpArm, RrpParams};
use firmware::ModelError;
use nalgebra::{Vector2, Vector3};

fn arm() -> RrpArm {
    RrpArm::new(RrpParams::default()).unwrap()
}

/// U(q) evaluated in f64 from the seed's U_i = -m_i g^T r_ci written out from the DH geometry
/// (not from the firmware): used as the descent reference.
fn potential_f64(p: &RrpParams, q: &Vector3<f32>) -> f64 {
    let (q1, q12, q3) = (q.x as f64, (q.x + q.y) as f64, q.z as f64);
    let g0 = p.g0 as f64;
    let y1 = p.dc1 as f64 * q1.sin();
    let y2 = p.l as f64 * q1.sin() + p.dc2 as f64 * q12.cos();
    let y3 = p.l as f64 * q1.sin() - (q3 - p.dc3 as f64) * q12.cos();
    g0 * (p.m1 as f64 * y1 + p.m2 as f64 * y2 + p.m3 as f64 * y3)
}

#[test]
fn self_motion_is_in_the_null_space_and_descends_u() {
    let arm = arm();
    let q = Vector3::new(0.4, -1.9, 1.3);
    let p0 = arm.k(&q).unwrap();
    let cfg = SelfMotionConfig {
        k_p: 0.0,
        ..SelfMotionConfig::default()
    };
    let sm = SelfMotion::new(cfg, p0).unwrap();
    let out = sm.command(&arm, &q).unwrap();
    assert!(!out.damped);
    // J qdot = 0: P does not move (to first order).
    let jq = arm.j(&q).unwrap() * out.qdot;
    assert!(jq.norm() < 1e-5 * out.qdot.norm(), "J qdot = {jq}");
    // A small step along qdot lowers U (independent f64 U).
    let h = 1e-2;
    let u0 = potential_f64(arm.params(), &q);
    let u1 = potential_f64(arm.params(), &(q + out.qdot * h));
    assert!(u1 < u0, "U rose: {u0} -> {u1}");
}

#[test]
fn correction_term_pulls_p_back_to_p0() {
    let arm = arm();
    let q = Vector3::new(0.4, -1.9, 1.3);
    let p = arm.k(&q).unwrap();
    let p0 = p + Vector2::new(1e-3, -2e-3);
    let sm = SelfMotion::new(SelfMotionConfig::default(), p0).unwrap();
    let out = sm.command(&arm, &q).unwrap();
    // J J^# = I away from singularities, so J qdot = k_p (p0 - p).
    let jq = arm.j(&q).unwrap() * out.qdot;
    let want = (p0 - p) * SelfMotionConfig::default().k_p;
    assert!((jq - want).norm() < 1e-3 * want.norm(), "{jq} vs {want}");
}

#[test]
fn singular_jacobian_is_damped_not_divided() {
    let arm = arm();
    // q3 = 0 and q2 = 0: the prismatic axis points along link 1 and P sits on joint 2's axis,
    // J J^T is singular (rank 1).
    let q = Vector3::new(0.3, 0.0, 0.0);
    let sm = SelfMotion::new(SelfMotionConfig::default(), Vector2::new(0.5, 0.0)).unwrap();
    let out = sm.command(&arm, &q).unwrap();
    assert!(out.damped, "det = {}", out.det_jjt);
    assert!(out.qdot.iter().all(|x| x.is_finite()));
}

#[test]
fn rank_deficient_poses_are_reported() {
    let arm = arm();
    let rho = arm.rho_g();
    let mut id = RhoGIdentifier::new().unwrap();
    // q1 + q2 = 0 in every pose: s12 = 0, so the column of rho_g2 vanishes.
    for (i, q1) in [0.1f32, 0.5, 0.9, 1.3, -0.4].iter().enumerate() {
        let q = Vector3::new(*q1, -*q1, 0.3 + 0.2 * i as f32);
        let tau = arm.g(&q).unwrap();
        id.add_pose(&arm, &q, &tau).unwrap();
    }
    match id.estimate() {
        RhoGEstimate::RankDeficient { rank, .. } => assert_eq!(rank, 2),
        RhoGEstimate::Ready(r) => panic!("rank-deficient poses gave {r} (true {rho})"),
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let arm = arm();
    let gains = PdGains {
        kp: Vector3::repeat(10.0),
        kd: Vector3::repeat(1.0),
    };
    let limit = TorqueLimit::new("tau_max", Vector3::repeat(100.0)).unwrap();
    assert!(matches!(
        TorqueLimit::new("tau_max", Vector3::new(1.0, f32::NAN, 1.0)),
        Err(ModelError::InvalidParameter { .. })
    ));
    let bad_gains = PdGains {
        kp: Vector3::new(1.0, -1.0, 1.0),
        ..gains
    };
    assert!(GravityHold::new(arm.rho_g(), bad_gains, limit).is_err());
    let hold = GravityHold::new(arm.rho_g(), gains, limit).unwrap();
    let z = Vector3::zeros();
    let nan = Vector3::new(0.0, f32::NAN, 0.0);
    assert!(hold.step(&arm, &nan, &z, &z, &z).is_err());
    let mut id = RhoGIdentifier::new().unwrap();
    assert!(id.add_pose(&arm, &z, &nan).is_err());
    assert_eq!(id.poses(), 0);
    let mut tr = JointTracker::new(1e-3, gains, limit, arm.rho_g(), &z).unwrap();
    assert!(tr.step(&arm, &z, &z, &nan).is_err());
    assert_eq!(
        *tr.q_ref(),
        z,
        "a refused tick must not advance the reference"
    );
    assert!(JointTracker::new(0.0, gains, limit, arm.rho_g(), &z).is_err());
    assert!(SelfMotion::new(
        SelfMotionConfig {
            alpha: -1.0,
            ..SelfMotionConfig::default()
        },
        Vector2::zeros()
    )
    .is_err());
}

#[test]
fn torque_is_limited_and_finite() {
    let arm = arm();
    let gains = PdGains {
        kp: Vector3::repeat(1e4),
        kd: Vector3::repeat(1e2),
    };
    let limit = TorqueLimit::new("tau_max", Vector3::new(5.0, 5.0, 5.0)).unwrap();
    let hold = GravityHold::new(arm.rho_g(), gains, limit).unwrap();
    let q = Vector3::new(0.2, 0.3, 1.0);
    let far = Vector3::new(2.0, -2.0, 2.0);
    let (tau, sat) = hold
        .step(&arm, &q, &Vector3::zeros(), &far, &Vector3::zeros())
        .unwrap();
    assert!(tau.iter().all(|t| t.abs() <= 5.0));
    assert!(sat.iter().all(|&s| s));
}
