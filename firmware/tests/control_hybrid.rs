//! Unit tests of `firmware::control::hybrid` (seed Ex. 3): validation, faults, anti-windup, the
//! first step, and the laws checked against the RP model's own (17), (18), (19), (23).
use firmware::control::hybrid::{
    Fault, ForceSample, HybridConfig, HybridController, HybridInput, LambdaSource, Law,
};
use firmware::model::rp::{RpArm, RpParams};
use firmware::ModelError;
use nalgebra::Vector2;
use proptest::prelude::*;

fn arm() -> RpArm {
    RpArm::new(RpParams::default()).unwrap()
}

fn input(q: Vector2<f32>, qd: Vector2<f32>, seq: u32) -> HybridInput {
    HybridInput {
        q,
        qd,
        joint_seq: seq,
        u_d: 0.3,
        lambda_d: 5.0,
        force: None,
    }
}

/// A state on the guide moving with tangent speed u (seed (20)-(22)).
fn on_guide(q1: f32, u: f32) -> (Vector2<f32>, Vector2<f32>) {
    arm().initial_state(q1, u).unwrap()
}

fn refused(cfg: HybridConfig, field: &str) {
    match HybridController::new(arm(), cfg) {
        Err(ModelError::InvalidParameter { name, .. }) => assert_eq!(name, field),
        other => panic!("expected a refusal of {field}, got {other:?}"),
    }
}

#[test]
fn validation_names_the_field() {
    let ok = HybridConfig::default();
    assert!(HybridController::new(arm(), ok).is_ok());
    refused(HybridConfig { t_c: 0.0, ..ok }, "T_c");
    refused(
        HybridConfig {
            t_c: f32::NAN,
            ..ok
        },
        "T_c",
    );
    refused(HybridConfig { t_c: 2.0, ..ok }, "T_c");
    refused(HybridConfig { k_u: -1.0, ..ok }, "k_u");
    refused(
        HybridConfig {
            k_u: f32::INFINITY,
            ..ok
        },
        "k_u",
    );
    refused(
        HybridConfig {
            k_lambda: 0.0,
            ..ok
        },
        "k_lambda",
    );
    // k_lambda T_c = 2: the one-step-delay loop is marginally unstable
    refused(
        HybridConfig {
            k_lambda: 2000.0,
            ..ok
        },
        "k_lambda",
    );
    refused(HybridConfig { k_u: 2500.0, ..ok }, "k_u");
    refused(
        HybridConfig {
            tau_max_1: 0.0,
            ..ok
        },
        "tau_max_1",
    );
    refused(
        HybridConfig {
            tau_max_2: f32::NAN,
            ..ok
        },
        "tau_max_2",
    );
    refused(
        HybridConfig {
            max_force_age: 0,
            ..ok
        },
        "max_force_age",
    );
    let mut c = HybridController::new(arm(), ok).unwrap();
    assert!(c.set_initial_lambda(f32::NAN).is_err());
}

#[test]
fn nan_input_gives_zero_torque_and_a_latched_fault() {
    let mut c = HybridController::new(arm(), HybridConfig::default()).unwrap();
    let (q, qd) = on_guide(0.4, 0.3);
    assert!(c.step(&input(q, qd, 0)).fault.is_none());
    for bad in [
        HybridInput {
            q: Vector2::new(f32::NAN, q.y),
            ..input(q, qd, 1)
        },
        HybridInput {
            qd: Vector2::new(qd.x, f32::INFINITY),
            ..input(q, qd, 1)
        },
        HybridInput {
            u_d: f32::NAN,
            ..input(q, qd, 1)
        },
        HybridInput {
            lambda_d: f32::NEG_INFINITY,
            ..input(q, qd, 1)
        },
    ] {
        c.reset();
        assert!(c.step(&input(q, qd, 0)).fault.is_none());
        let out = c.step(&bad);
        assert_eq!(out.fault, Some(Fault::NonFiniteInput));
        assert_eq!(out.tau, Vector2::zeros());
        // latched: a good input does not clear it
        let out = c.step(&input(q, qd, 2));
        assert_eq!(out.fault, Some(Fault::NonFiniteInput));
        assert_eq!(out.tau, Vector2::zeros());
        assert!(out.tau.iter().all(|x| x.is_finite()));
    }
    c.reset();
    assert!(c.step(&input(q, qd, 3)).fault.is_none());

    // The force sample is an input only with the sensor source: a NaN there faults, with the
    // model source it is ignored.
    let nan_force = HybridInput {
        force: Some(ForceSample {
            lambda: f32::NAN,
            seq: 9,
        }),
        ..input(q, qd, 4)
    };
    let out = c.step(&nan_force);
    assert_eq!(out.fault, None);
    assert!(out.tau.iter().all(|x| x.is_finite()));
    let cfg = HybridConfig {
        lambda_source: LambdaSource::Sensor,
        ..HybridConfig::default()
    };
    let mut c = HybridController::new(arm(), cfg).unwrap();
    let good = HybridInput {
        force: Some(ForceSample {
            lambda: 1.0,
            seq: 8,
        }),
        ..input(q, qd, 0)
    };
    assert!(c.step(&good).fault.is_none());
    let out = c.step(&HybridInput {
        joint_seq: 1,
        ..nan_force
    });
    assert_eq!(out.fault, Some(Fault::NonFiniteInput));
    assert_eq!(out.tau, Vector2::zeros());
}

#[test]
fn overflowing_state_never_gives_nan() {
    // on the guide (q2 = L / (sin q1 + cos q1)), velocities that overflow the torque
    let q2 = 1.0 / (0.3f32.sin() + 0.3f32.cos());
    let mut c = HybridController::new(arm(), HybridConfig::default()).unwrap();
    let out = c.step(&input(Vector2::new(0.3, q2), Vector2::new(1e30, 1e30), 0));
    assert!(out.tau.iter().all(|x| x.is_finite()));
    assert_eq!(out.fault, Some(Fault::NonFiniteOutput));
    // 1e30 m off the guide: the residual bound
    let mut c = HybridController::new(arm(), HybridConfig::default()).unwrap();
    let out = c.step(&input(Vector2::new(0.3, 1e30), Vector2::new(1e30, 1e30), 0));
    assert_eq!(
        (out.fault, out.tau),
        (Some(Fault::OffGuide), Vector2::zeros())
    );
    let mut c = HybridController::new(arm(), HybridConfig::default()).unwrap();
    let out = c.step(&input(Vector2::new(0.3, 0.0), Vector2::zeros(), 0));
    assert_eq!(
        (out.fault, out.tau),
        (Some(Fault::Singular), Vector2::zeros())
    );
}

#[test]
fn stale_joint_sample_faults() {
    let mut c = HybridController::new(arm(), HybridConfig::default()).unwrap();
    let (q, qd) = on_guide(0.4, 0.3);
    assert!(c.step(&input(q, qd, u32::MAX)).fault.is_none());
    // wrapping sequence numbers are fine
    assert!(c.step(&input(q, qd, 0)).fault.is_none());
    let out = c.step(&input(q, qd, 0));
    assert_eq!(out.fault, Some(Fault::StaleJoints));
    assert_eq!(out.tau, Vector2::zeros());
}

#[test]
fn stale_force_sample_faults() {
    let cfg = HybridConfig {
        lambda_source: LambdaSource::Sensor,
        max_force_age: 3,
        ..HybridConfig::default()
    };
    let (q, qd) = on_guide(0.4, 0.3);
    // no sample at all
    let mut c = HybridController::new(arm(), cfg).unwrap();
    assert_eq!(c.step(&input(q, qd, 0)).fault, Some(Fault::StaleForce));
    // a sample that stops advancing: fine for 3 periods, a fault at the 4th
    let mut c = HybridController::new(arm(), cfg).unwrap();
    let f = Some(ForceSample {
        lambda: 4.0,
        seq: 7,
    });
    for k in 0..4 {
        let out = c.step(&HybridInput {
            force: f,
            ..input(q, qd, k)
        });
        assert!(out.fault.is_none(), "step {k}");
    }
    let out = c.step(&HybridInput {
        force: f,
        ..input(q, qd, 4)
    });
    assert_eq!(out.fault, Some(Fault::StaleForce));
    assert_eq!(out.tau, Vector2::zeros());
    assert_eq!(Fault::StaleForce.code(), 3);
}

/// (24) evaluated with the RP model's public methods (not the controller's own terms).
fn law24_reference(
    q: &Vector2<f32>,
    qd: &Vector2<f32>,
    u_d: f32,
    k_u: f32,
    lambda_cmd: f32,
) -> Vector2<f32> {
    let a = arm();
    let u = a.u(q, qd).unwrap();
    let m = a.m(q).unwrap();
    m * a.g(q).unwrap() * (k_u * (u_d - u)) + m * a.gdot_u(q, qd, u).unwrap() + a.c(q, qd).unwrap()
        - a.a(q).unwrap().transpose() * lambda_cmd
}

#[test]
fn first_step_has_no_jump() {
    // sensor source: lambda(0) = 2 N measured while lambda_d = 5 N
    let cfg = HybridConfig {
        lambda_source: LambdaSource::Sensor,
        ..HybridConfig::default()
    };
    let (q, qd) = on_guide(0.6, 0.25);
    let mut c = HybridController::new(arm(), cfg).unwrap();
    let inp = HybridInput {
        force: Some(ForceSample {
            lambda: 2.0,
            seq: 0,
        }),
        ..input(q, qd, 0)
    };
    let out = c.step(&inp);
    assert!(out.fault.is_none());
    let reference = law24_reference(&q, &qd, inp.u_d, cfg.k_u, 2.0);
    assert!((out.tau - reference).norm() <= 1e-5 * reference.norm().max(1.0));
    // the model's (18) with this torque gives back lambda(0): the force does not jump
    let lambda = arm().lambda(&q, &qd, &out.tau).unwrap();
    assert!(
        (lambda - 2.0).abs() < 1e-4,
        "lambda after the first step {lambda}"
    );
    assert!((out.z - (-(5.0 - 2.0) / cfg.k_lambda)).abs() < 1e-6);

    // model source: lambda(0^-) given by set_initial_lambda
    let mut c = HybridController::new(arm(), HybridConfig::default()).unwrap();
    c.set_initial_lambda(-1.5).unwrap();
    let out = c.step(&input(q, qd, 0));
    let lambda = arm().lambda(&q, &qd, &out.tau).unwrap();
    assert!(
        (lambda + 1.5).abs() < 1e-4,
        "lambda after the first step {lambda}"
    );
}

/// `reset` starts the history again but keeps lambda(0^-): after steps far from it and a fault's
/// reset, the first step continues lambda(0^-) again (the RP model's (18) with the torque sent,
/// not the controller's own terms), as a fresh controller's first step does.
#[test]
fn reset_keeps_the_initial_lambda() {
    let (q, qd) = on_guide(0.6, 0.25);
    let mut c = HybridController::new(arm(), HybridConfig::default()).unwrap();
    c.set_initial_lambda(-1.5).unwrap();
    for k in 0..50 {
        let out = c.step(&input(q, qd, k));
        assert!(out.fault.is_none());
    }
    c.reset();
    assert_eq!(c.z(), 0.0);
    let out = c.step(&input(q, qd, 0));
    assert!(out.fault.is_none());
    let lambda = arm().lambda(&q, &qd, &out.tau).unwrap();
    assert!(
        (lambda + 1.5).abs() < 1e-4,
        "lambda after the first step after reset {lambda} (lambda(0^-) = -1.5 N, lambda_d = 5 N)"
    );
}

#[test]
fn anti_windup_keeps_z_bounded_under_saturation() {
    // The sensor keeps reading 0 N while lambda_d = 5 N and joint 2 is limited to 1 N:
    // without anti-windup z would grow by T_c * 5 N every step (50 N s in 10 s).
    let cfg = HybridConfig {
        lambda_source: LambdaSource::Sensor,
        tau_max_1: 1.0,
        tau_max_2: 1.0,
        ..HybridConfig::default()
    };
    let (q, qd) = on_guide(0.6, 0.0);
    let mut c = HybridController::new(arm(), cfg).unwrap();
    let mut held = 0;
    // z(0) = -e_lambda(0) / k_lambda = -5 / 20 N s (the first torque applies the measured 0 N)
    let z0 = -0.25_f32;
    let mut drift = 0.0_f32;
    for k in 0..10_000 {
        let out = c.step(&HybridInput {
            force: Some(ForceSample {
                lambda: 0.0,
                seq: k,
            }),
            u_d: 0.0,
            ..input(q, qd, k)
        });
        assert!(out.fault.is_none());
        assert!(out.tau.x.abs() <= 1.0 && out.tau.y.abs() <= 1.0);
        held += usize::from(out.windup_hold);
        drift = drift.max((out.z - z0).abs());
    }
    assert!(held > 9_000, "integration held on {held} steps");
    // from z(0), |A^T k_lambda (z - z0)| reaches the 1 N limit after |z - z0| ~ 1 / (k_lambda |A|)
    // ~ 0.05 N s; then the integral is held
    assert!(drift < 0.1, "z drifted by {drift} from z(0)");
}

#[test]
fn integral_accumulates_without_saturation() {
    let cfg = HybridConfig {
        lambda_source: LambdaSource::Sensor,
        ..HybridConfig::default()
    };
    let (q, qd) = on_guide(0.6, 0.0);
    let mut c = HybridController::new(arm(), cfg).unwrap();
    let mut z = 0.0;
    for k in 0..100 {
        let out = c.step(&HybridInput {
            force: Some(ForceSample {
                lambda: 4.0,
                seq: k,
            }),
            u_d: 0.0,
            ..input(q, qd, k)
        });
        assert!(!out.windup_hold && out.saturated == [false, false]);
        z = out.z;
    }
    // z(0) = -1/20, then 99 steps of T_c * 1 N
    assert!((z - (-0.05 + 0.099)).abs() < 1e-5, "z = {z}");
}

proptest! {
    /// Feedforward law = the model's tau_d (19) - A^T lambda_d; (23) at rest.
    #[test]
    fn feedforward_matches_the_model(q1 in -0.7f32..2.2, u_d in -1.0f32..1.0, lambda_d in -20.0f32..20.0) {
        let a = arm();
        let (q, qd) = on_guide(q1, u_d);
        let cfg = HybridConfig {
            law: Law::Feedforward, tau_max_1: 8000.0, tau_max_2: 8000.0, ..HybridConfig::default()
        };
        let mut c = HybridController::new(a, cfg).unwrap();
        let out = c.step(&HybridInput { u_d, lambda_d, ..input(q, qd, 0) });
        let reference = a.tau_d(&q, &qd, u_d).unwrap() + a.tau_0(&q, lambda_d).unwrap();
        prop_assert!((out.tau - reference).norm() <= 1e-5 * reference.norm().max(1.0));
        let mut c = HybridController::new(a, cfg).unwrap();
        let out = c.step(&HybridInput { u_d: 0.0, lambda_d, ..input(q, Vector2::zeros(), 0) });
        let tau0 = a.tau_0(&q, lambda_d).unwrap();
        prop_assert!((out.tau - tau0).norm() <= 1e-5 * tau0.norm().max(1.0));
    }

    /// Law (24) in the model's reduced dynamics (17) and multiplier (18):
    /// udot = k_u e_u and lambda = lambda_d + k_lambda z.
    #[test]
    fn feedback_gives_the_linear_error_dynamics(
        q1 in -0.7f32..2.2, u in -1.0f32..1.0, u_d in -1.0f32..1.0, l0 in -20.0f32..20.0,
    ) {
        let a = arm();
        let (q, qd) = on_guide(q1, u);
        let cfg = HybridConfig { tau_max_1: 8000.0, tau_max_2: 8000.0, ..HybridConfig::default() };
        let mut c = HybridController::new(a, cfg).unwrap();
        c.set_initial_lambda(l0).unwrap();
        let out = c.step(&HybridInput { u_d, ..input(q, qd, 0) });
        let udot = a.udot(&q, &qd, &out.tau).unwrap();
        prop_assert!((udot - cfg.k_u * (u_d - u)).abs() <= 1e-4 * (1.0 + cfg.k_u * (u_d - u).abs()));
        let lambda = a.lambda(&q, &qd, &out.tau).unwrap();
        prop_assert!((lambda - (5.0 + cfg.k_lambda * out.z)).abs() <= 1e-4 * (1.0 + lambda.abs()));
    }

    /// Model-based lambda_{k-1}: after one period of the model's own motion under tau_{k-1}, the
    /// estimate equals the model's (18) at t_{k-1} to O(T_c).
    #[test]
    fn model_lambda_estimate_tracks_eq_18(q1 in -0.5f32..2.0, u in -0.5f32..0.5, l0 in -10.0f32..10.0) {
        let a = arm();
        let (q, qd) = on_guide(q1, u);
        let cfg = HybridConfig { law: Law::Feedforward, ..HybridConfig::default() };
        let mut c = HybridController::new(a, cfg).unwrap();
        let out = c.step(&HybridInput { u_d: u, lambda_d: l0, ..input(q, qd, 0) });
        let lambda_true = a.lambda(&q, &qd, &out.tau).unwrap();
        // one period of motion: qdd = G udot + Gdot u (16)
        let t = cfg.t_c;
        let udot = a.udot(&q, &qd, &out.tau).unwrap();
        let qdd = a.g(&q).unwrap() * udot + a.gdot_u(&q, &qd, u).unwrap();
        let q1n = q + qd * t + qdd * (0.5 * t * t);
        let qd1n = qd + qdd * t;
        let out2 = c.step(&HybridInput { u_d: u, lambda_d: l0, ..input(q1n, qd1n, 1) });
        prop_assert!((out2.lambda_fb - lambda_true).abs() <= 2e-2 * (1.0 + lambda_true.abs()),
            "estimate {} vs (18) {}", out2.lambda_fb, lambda_true);
    }
}

proptest! {
    /// Any one non-finite q, qdot, u_d or lambda_d, on any state, under either law and either
    /// lambda source, at the first step or later: the step faults with `NonFiniteInput` and zero
    /// torque (the controller classifies it off the nominal path, after the torque turned out
    /// non-finite, so this checks that every such input reaches the torque).
    #[test]
    fn any_non_finite_input_is_a_typed_fault(
        q1 in -0.7f32..2.2, u in -1.0f32..1.0, which in 0usize..6, bad in 0usize..3,
        feedback in any::<bool>(), sensor in any::<bool>(), later in any::<bool>(),
        zero_state in any::<bool>(),
    ) {
        let (q, qd) = if zero_state {
            (on_guide(q1, u).0, Vector2::zeros())
        } else {
            on_guide(q1, u)
        };
        let cfg = HybridConfig {
            law: if feedback { Law::Feedback } else { Law::Feedforward },
            lambda_source: if sensor { LambdaSource::Sensor } else { LambdaSource::Model },
            ..HybridConfig::default()
        };
        let mut c = HybridController::new(arm(), cfg).unwrap();
        let force = |seq| Some(ForceSample { lambda: 0.5, seq });
        let mut seq = 0;
        if later {
            let first = c.step(&HybridInput { force: force(0), ..input(q, qd, 0) });
            prop_assert!(first.fault.is_none());
            seq = 1;
        }
        let x = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][bad];
        let mut inp = HybridInput { u_d: u, force: force(seq), ..input(q, qd, seq) };
        match which {
            0 => inp.q.x = x,
            1 => inp.q.y = x,
            2 => inp.qd.x = x,
            3 => inp.qd.y = x,
            4 => inp.u_d = x,
            _ => inp.lambda_d = x,
        }
        let out = c.step(&inp);
        prop_assert_eq!(out.fault, Some(Fault::NonFiniteInput));
        prop_assert_eq!(out.tau, Vector2::zeros());
    }
}
