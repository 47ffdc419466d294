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

/// The smallest accepted gain is itself accepted (k >= 1e-6 1/s), half of it refused, for both
/// gains (one check serves both); T_c = 1 s is the top of its range, one ulp above refused.
#[test]
fn the_range_ends_of_the_gains_and_the_period_are_inclusive() {
    let ok = HybridConfig::default();
    for (k_u, k_lambda) in [(1.0e-6, 20.0), (20.0, 1.0e-6)] {
        let cfg = HybridConfig {
            k_u,
            k_lambda,
            ..ok
        };
        assert!(HybridController::new(arm(), cfg).is_ok(), "{cfg:?}");
    }
    refused(HybridConfig { k_u: 0.5e-6, ..ok }, "k_u");
    refused(
        HybridConfig {
            k_lambda: 0.5e-6,
            ..ok
        },
        "k_lambda",
    );
    // k T_c < 2 at T_c = 1 s: gains below 2 1/s
    let slow = HybridConfig {
        t_c: 1.0,
        k_u: 1.0,
        k_lambda: 1.0,
        ..ok
    };
    assert!(HybridController::new(arm(), slow).is_ok());
    refused(
        HybridConfig {
            t_c: f32::from_bits(1.0_f32.to_bits() + 1),
            ..slow
        },
        "T_c",
    );
}

/// The set-point slew (issue 14 item 3): each of u_d and lambda_d moves by at most its rate
/// limit times the sample gap (a gap of 0 counts as one period), in either direction, and
/// arrives exactly; a non-finite target is passed on at once (the law then refuses it).
#[test]
fn the_setpoint_slews_at_its_rates_times_the_gap_and_arrives_exactly() {
    let cfg = HybridConfig {
        u_d_rate_max: 2.0,
        lambda_d_rate_max: 300.0,
        ..HybridConfig::default()
    };
    let (du, dl) = (2.0 * cfg.t_c, 300.0 * cfg.t_c);
    let near = |a: (f32, f32), b: (f32, f32)| {
        assert!(
            (a.0 - b.0).abs() <= 1e-6 && (a.1 - b.1).abs() <= 1e-4,
            "{a:?} vs {b:?}"
        );
    };
    for (periods, n) in [(0_u32, 1.0_f32), (1, 1.0), (3, 3.0)] {
        let (next, done) = cfg.slew((0.1, -2.0), (5.0, 50.0), periods);
        near(next, (0.1 + n * du, -2.0 + n * dl));
        assert!(!done);
        let (next, done) = cfg.slew((0.1, -2.0), (-5.0, -50.0), periods);
        near(next, (0.1 - n * du, -2.0 - n * dl));
        assert!(!done);
    }
    // one component there, the other not: not done
    let (next, done) = cfg.slew((0.1, -2.0), (0.1, 50.0), 1);
    near(next, (0.1, -2.0 + dl));
    assert!(!done);
    // within one step's reach: exactly the target, done
    let target = (0.1 + 0.5 * du, -2.0 - 0.5 * dl);
    assert_eq!(cfg.slew((0.1, -2.0), target, 1), (target, true));
    for bad in [(f32::NAN, 1.0), (1.0, f32::INFINITY)] {
        let (next, done) = cfg.slew((0.1, -2.0), bad, 1);
        assert!(done);
        assert_eq!(next.0.to_bits(), bad.0.to_bits());
        assert_eq!(next.1.to_bits(), bad.1.to_bits());
    }
}

/// Every fault names its own code and a text of its own.
#[test]
fn every_fault_displays_its_code_and_its_own_text() {
    let all = [
        Fault::NonFiniteInput,
        Fault::StaleJoints,
        Fault::StaleForce,
        Fault::Singular,
        Fault::NonFiniteOutput,
        Fault::AngleOutOfRange,
        Fault::OffGuide,
    ];
    let texts: Vec<String> = all.iter().map(|f| f.to_string()).collect();
    for (f, t) in all.iter().zip(&texts) {
        let code = format!("fault {}: ", f.code());
        assert!(t.contains(&code), "{t:?} lacks {code:?}");
        assert!(t.len() > code.len() + 10, "{t:?}");
    }
    for (i, a) in texts.iter().enumerate() {
        for b in &texts[i + 1..] {
            assert_ne!(a, b);
        }
    }
}

/// A lost joint sample (the sequence number advances by 2): the model-based lambda_{k-1}
/// uses the gap's length, 2 T_c, for qdd: after two periods of the model's own motion the
/// estimate still equals (18) at the sample before the gap, as for one period.
#[test]
fn model_lambda_estimate_after_a_lost_sample_uses_the_gap() {
    let a = arm();
    // the feedback law with u_d far from u: udot = k_u (u_d - u), so qdd carries lambda
    let cfg = HybridConfig::default();
    for (q1, u, l0) in [
        (0.6_f32, 0.3_f32, 4.0_f32),
        (1.4, -0.4, -7.0),
        (-0.3, 0.1, 12.0),
    ] {
        let u_d = -u - 0.5;
        let (q, qd) = on_guide(q1, u);
        for gap in [2_u32, 3] {
            let mut c = HybridController::new(a, cfg).unwrap();
            let out = c.step(&HybridInput {
                u_d,
                lambda_d: l0,
                ..input(q, qd, 0)
            });
            let lambda_true = a.lambda(&q, &qd, &out.tau).unwrap();
            #[allow(clippy::cast_precision_loss)]
            let t = cfg.t_c * gap as f32;
            let udot = a.udot(&q, &qd, &out.tau).unwrap();
            assert!(udot.abs() > 1.0, "udot {udot}");
            let qdd = a.g(&q).unwrap() * udot + a.gdot_u(&q, &qd, u).unwrap();
            let qn = q + qd * t + qdd * (0.5 * t * t);
            let qdn = qd + qdd * t;
            let out2 = c.step(&HybridInput {
                u_d,
                lambda_d: l0,
                ..input(qn, qdn, gap)
            });
            assert!(
                (out2.lambda_fb - lambda_true).abs() <= 2e-2 * (1.0 + lambda_true.abs()),
                "gap {gap}: estimate {} vs (18) {lambda_true}",
                out2.lambda_fb
            );
        }
    }
}

/// `z()` and `fault()` report the state the steps leave: z as the output says, the latched
/// fault until reset.
#[test]
fn z_and_the_latched_fault_are_read_back() {
    let (q, qd) = on_guide(0.6, 0.1);
    let mut c = HybridController::new(arm(), HybridConfig::default()).unwrap();
    let mut out = c.step(&input(q, qd, 0));
    for k in 1..20 {
        out = c.step(&input(q, qd, k));
    }
    assert!(out.z != 0.0 && c.z() == out.z, "z {} vs {}", c.z(), out.z);
    assert_eq!(c.fault(), None);
    let out = c.step(&input(q, qd, 19)); // the same sequence number again
    assert_eq!(out.fault, Some(Fault::StaleJoints));
    assert_eq!(c.fault(), Some(Fault::StaleJoints));
    c.reset();
    assert_eq!(c.fault(), None);
}

/// A switch of the lambda source takes effect at the next step: to the sensor, a step without
/// a sample is a stale-force fault; back to the model, it runs without one.
#[test]
fn the_lambda_source_switches_at_the_next_step() {
    let (q, qd) = on_guide(0.6, 0.1);
    let mut c = HybridController::new(arm(), HybridConfig::default()).unwrap();
    assert!(c.step(&input(q, qd, 0)).fault.is_none());
    c.set_lambda_source(LambdaSource::Sensor);
    assert_eq!(c.config().lambda_source, LambdaSource::Sensor);
    assert_eq!(c.step(&input(q, qd, 1)).fault, Some(Fault::StaleForce));
    c.reset();
    c.set_lambda_source(LambdaSource::Model);
    assert_eq!(c.config().lambda_source, LambdaSource::Model);
    assert!(c.step(&input(q, qd, 0)).fault.is_none());
}

/// The residual bound is inclusive (|h| = h_max runs, one ulp more is off the guide), and
/// |q2| = Q2_MIN is off the guide, not singular (singular is |q2| < Q2_MIN). At q1 = 0,
/// h = q2 - L exactly.
#[test]
fn the_residual_and_singularity_bounds_are_exact() {
    let cfg = HybridConfig {
        h_max: 0.25,
        law: Law::Feedforward,
        ..HybridConfig::default()
    };
    let l = arm().params().l;
    assert_eq!(l, 1.0);
    let at = |q2: f32| {
        let mut c = HybridController::new(arm(), cfg).unwrap();
        c.step(&input(Vector2::new(0.0, q2), Vector2::zeros(), 0))
            .fault
    };
    assert_eq!(at(1.25), None);
    assert_eq!(at(0.75), None);
    assert_eq!(
        at(f32::from_bits(1.25_f32.to_bits() + 1)),
        Some(Fault::OffGuide)
    );
    assert_eq!(
        at(f32::from_bits(0.75_f32.to_bits() - 1)),
        Some(Fault::OffGuide)
    );
    assert_eq!(at(firmware::model::rp::Q2_MIN), Some(Fault::OffGuide));
    assert_eq!(
        at(f32::from_bits(firmware::model::rp::Q2_MIN.to_bits() - 1)),
        Some(Fault::Singular)
    );
    assert_eq!(at(0.0), Some(Fault::Singular));
}

/// The first step's command has z_old = z_new = z(0): saturated, it holds nothing (the hold
/// is for a command that moved further past the limit), and each joint's flag says whether
/// that joint was clamped.
#[test]
fn a_saturated_first_step_flags_the_clamped_joint_and_holds_nothing() {
    let (q, qd) = on_guide(0.6, 0.0);
    // the first step of a sensor-source controller with limits `cfg`, the sensor reading 0 N
    let first = |cfg: HybridConfig| {
        HybridController::new(
            arm(),
            HybridConfig {
                lambda_source: LambdaSource::Sensor,
                ..cfg
            },
        )
        .unwrap()
        .step(&HybridInput {
            force: Some(ForceSample {
                lambda: 0.0,
                seq: 0,
            }),
            ..input(q, qd, 0)
        })
    };
    let free = first(HybridConfig::default());
    assert!(free.fault.is_none() && free.saturated == [false, false]);
    let n = free.tau.abs();
    for (which, tau_max_1, tau_max_2) in [
        (0, 0.5 * n.x, 2.0 * n.y),
        (1, 2.0 * n.x, 0.5 * n.y),
        (2, 0.5 * n.x, 0.5 * n.y),
    ] {
        let out = first(HybridConfig {
            tau_max_1,
            tau_max_2,
            ..HybridConfig::default()
        });
        assert!(out.fault.is_none());
        assert_eq!(out.saturated, [which != 1, which != 0], "case {which}");
        assert!(!out.windup_hold, "case {which}");
        assert_eq!(out.z, free.z);
        assert!(out.tau.x.abs() <= tau_max_1 && out.tau.y.abs() <= tau_max_2);
    }
}

/// Conditional integration (the anti-windup) against its definition, on thousands of second
/// steps from a free first one: with n the command of z_new and o the one of z_old (both at
/// this step's state: o = n + A^T k_lambda (z_new - z_old)), z is held iff some joint's |n|
/// lies beyond its limit and beyond |o|; each joint is clamped, its flag set iff clamped.
/// The limits are drawn around |n| and |o|, and include |n| itself (a command exactly at its
/// limit is inside it). The cases that tell the rule's parts apart must all occur.
#[test]
fn conditional_integration_holds_z_exactly_when_a_joint_moves_further_past_its_limit() {
    let a = arm();
    let mut seed = 0x2545_f491_u32;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        #[allow(clippy::cast_precision_loss)]
        let x = (seed >> 8) as f32 / (1 << 24) as f32;
        x
    };
    let base = HybridConfig {
        lambda_source: LambdaSource::Sensor,
        k_lambda: 500.0,
        tau_max_1: 30.0,
        tau_max_2: 30.0,
        ..HybridConfig::default()
    };
    let (mut edge, mut shrinking, mut held, mut free_of_hold) = (0, 0, 0, 0);
    for _ in 0..4000 {
        let (q1, u) = (-0.5 + 2.5 * next(), -0.5 + next());
        let (q, qd) = on_guide(q1, u);
        let (q1b, ub) = (q1 + 0.4 * (next() - 0.5), -0.5 + next());
        let (qb, qdb) = on_guide(q1b, ub);
        let lambda_d = 10.0 * (next() - 0.5);
        let step1 = HybridInput {
            lambda_d,
            u_d: u,
            force: Some(ForceSample {
                lambda: lambda_d + 2.0 * (next() - 0.5),
                seq: 0,
            }),
            ..input(q, qd, 0)
        };
        let step2 = HybridInput {
            lambda_d,
            u_d: ub + 2.0 * (next() - 0.5),
            force: Some(ForceSample {
                lambda: lambda_d + 40.0 * (next() - 0.5),
                seq: 1,
            }),
            ..input(qb, qdb, 1)
        };
        let mut c = HybridController::new(a, base).unwrap();
        let o1 = c.step(&step1);
        let o2 = c.step(&step2);
        if o1.fault.is_some() || o2.fault.is_some() || o1.saturated != [false, false] {
            continue;
        }
        if o2.saturated != [false, false] {
            continue; // beyond the wire's range already
        }
        let n = o2.tau;
        let at = a.a(&qb).unwrap();
        let o = n + at.transpose() * (base.k_lambda * (o2.z - o1.z));
        let (n_abs, o_abs, t1) = (n.abs(), o.abs(), o1.tau.abs());
        // keep clear of rounding in |n| vs |o|
        if (0..2).any(|i| (n_abs[i] - o_abs[i]).abs() < 1e-3 * (1.0 + n_abs[i])) {
            continue;
        }
        let choices = |i: usize| {
            [
                n_abs[i],
                0.5 * (n_abs[i] + o_abs[i]),
                0.7 * n_abs[i],
                0.9 * o_abs[i],
            ]
        };
        for m1 in choices(0) {
            for m2 in choices(1) {
                let max = Vector2::new(m1, m2);
                if (0..2).any(|i| !(max[i] > 1e-3 && max[i] <= 30.0 && t1[i] <= max[i])) {
                    continue;
                }
                let cfg = HybridConfig {
                    tau_max_1: m1,
                    tau_max_2: m2,
                    ..base
                };
                let mut c = HybridController::new(a, cfg).unwrap();
                let p1 = c.step(&step1);
                assert_eq!(p1.tau, o1.tau);
                let p2 = c.step(&step2);
                assert!(p2.fault.is_none());
                let past = |i: usize| n_abs[i] > max[i] && n_abs[i] > o_abs[i];
                let hold = past(0) || past(1);
                let clamped = [n_abs[0] > max[0], n_abs[1] > max[1]];
                let want_z = if hold { o1.z } else { o2.z };
                assert_eq!(p2.windup_hold, hold, "n {n:?} o {o:?} max {max:?}");
                assert_eq!(p2.saturated, clamped, "n {n:?} max {max:?}");
                assert_eq!(p2.z, want_z);
                for i in 0..2 {
                    let want = n[i].clamp(-max[i], max[i]);
                    assert_eq!(p2.tau[i], want, "joint {i}: n {n:?} max {max:?}");
                }
                if clamped[0] || clamped[1] {
                    held += usize::from(hold);
                    free_of_hold += usize::from(!hold);
                    // a joint exactly at its limit and growing, no joint past: not held
                    if !hold && (0..2).any(|i| n_abs[i] == max[i] && n_abs[i] > o_abs[i]) {
                        edge += 1;
                    }
                    // a joint beyond its limit but shrinking, the other inside and growing
                    if !hold
                        && (0..2).any(|i| {
                            let j = 1 - i;
                            clamped[i] && !clamped[j] && n_abs[j] > o_abs[j]
                        })
                    {
                        shrinking += 1;
                    }
                }
            }
        }
    }
    assert!(
        held > 100 && free_of_hold > 100 && edge > 10 && shrinking > 10,
        "held {held}, saturated without hold {free_of_hold}, edge {edge}, shrinking {shrinking}"
    );
}
