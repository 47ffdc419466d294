//! Large joint angles (issue 12, item 5): within `ANGLE_MAX` the models keep their f32 accuracy
//! against f64 (the sine/cosine reduction is exact), beyond it every entry point refuses the
//! angle with a typed error instead of a silently wrong value (a plain 3-part reduction gave, at
//! q1 = 1e6 rad, p off by 3.4 cm and g off by 1.6 %).
use firmware::control::hybrid::{Fault, HybridConfig, HybridController, HybridInput};
use firmware::math::ANGLE_MAX;
use firmware::model::rp::{RpArm, RpParams};
use firmware::model::rrp::{RrpArm, RrpParams};
use firmware::ModelError;
use nalgebra::{Vector2, Vector3};

/// Angles from 1 rad to ANGLE_MAX, both signs, and the floats next to the bound.
fn large_angles() -> Vec<f32> {
    let mut v: Vec<f32> = (0..=60)
        .flat_map(|k| {
            let x = 10f32.powf(k as f32 * 3.778 / 60.0).min(ANGLE_MAX);
            [x, -x, x * 0.6180, -x * 1.3]
        })
        .filter(|x| x.abs() <= ANGLE_MAX)
        .collect();
    v.push(ANGLE_MAX);
    v.push(-ANGLE_MAX);
    v
}

fn beyond() -> [f32; 5] {
    [ANGLE_MAX + 6.0, -7.0e3, 1.0e6, -3.0e7, f32::MAX]
}

#[test]
fn rrp_position_and_gravity_match_f64_up_to_the_range() {
    let p = RrpParams::default();
    let arm = RrpArm::new(p).unwrap();
    let (l, g0) = (p.l as f64, p.g0 as f64);
    let mut worst_p = 0.0f64;
    for &a in &large_angles() {
        for q in [Vector3::new(a, 0.4, 0.8), Vector3::new(0.3, a, 1.1)] {
            let t = arm.terms(&q).unwrap();
            let pk = t.k().unwrap();
            let (q1, q12, q3) = (q.x as f64, q.x as f64 + q.y as f64, q.z as f64);
            // p = (L c1 + q3 s12, L s1 - q3 c12) (seed (6)), in f64 at the f32 inputs
            let exact = (l * q1.cos() + q3 * q12.sin(), l * q1.sin() - q3 * q12.cos());
            let e = (pk.x as f64 - exact.0)
                .abs()
                .max((pk.y as f64 - exact.1).abs());
            worst_p = worst_p.max(e);
            let g = t.g().unwrap();
            // g3 = -m3 g0 cos(q1 + q2) (3): the prismatic joint along (s12, -c12)
            let g3 = -(p.m3 as f64) * g0 * q12.cos();
            assert!(
                (g.z as f64 - g3).abs() <= 1e-5 * p.m3 as f64 * g0,
                "g3 at q = {q:?}: {} vs {g3}",
                g.z
            );
        }
    }
    println!("p = k(q) at |q| <= {ANGLE_MAX}: worst error {worst_p:.2e} m");
    assert!(worst_p <= 2e-6 * (l + 1.1), "{worst_p:e}");
}

#[test]
fn rrp_refuses_angles_beyond_the_range() {
    let arm = RrpArm::new(RrpParams::default()).unwrap();
    for &a in &beyond() {
        for (i, q) in [Vector3::new(a, 0.4, 0.8), Vector3::new(0.3, a, 0.8)]
            .into_iter()
            .enumerate()
        {
            let name = ["q1", "q2"][i];
            let expect = |r: Result<(), ModelError>| match r {
                Err(ModelError::AngleOutOfRange { name: n, value }) => {
                    assert_eq!((n, value), (name, a))
                }
                other => panic!("q = {q:?}: {other:?}"),
            };
            expect(arm.terms(&q).and_then(|t| t.g()).map(|_| ()));
            expect(arm.terms(&q).and_then(|t| t.k()).map(|_| ()));
            expect(arm.dynamics(&q, &Vector3::zeros()).map(|_| ()));
            // the single-quantity methods that depend on the angle refuse it too (as a
            // non-finite output at worst); M does not depend on q1
            assert!(arm.k(&q).is_err() && arm.g(&q).is_err(), "q = {q:?}");
            assert_eq!(arm.m(&q).is_err(), i == 1, "q = {q:?}");
        }
    }
}

#[test]
fn rp_on_the_guide_after_many_turns_matches_f64() {
    let p = RpParams::default();
    let arm = RpArm::new(p).unwrap();
    for &a in &large_angles() {
        // the same point of the guide as q1 = 0.4, after k whole turns
        let turns = ((a as f64) / std::f64::consts::TAU).round();
        let q1 = (0.4 + turns * std::f64::consts::TAU) as f32;
        if q1.abs() > ANGLE_MAX {
            continue;
        }
        let (s, c) = (q1 as f64).sin_cos();
        let q2 = (p.l as f64 / (s + c)) as f32;
        let q = Vector2::new(q1, q2);
        let h = arm.h(&q).unwrap() as f64;
        let exact_h = q2 as f64 * (s + c) - p.l as f64;
        assert!(
            (h - exact_h).abs() <= 3e-7,
            "h at q1 = {q1}: {h} vs {exact_h}"
        );
        let a_row = arm.a(&q).unwrap();
        let exact_a = (q2 as f64 * (c - s), s + c);
        assert!((a_row.x as f64 - exact_a.0).abs() <= 3e-7 * exact_a.0.abs().max(1.0));
        assert!((a_row.y as f64 - exact_a.1).abs() <= 3e-7);
    }
}

#[test]
fn rp_and_the_hybrid_controller_refuse_angles_beyond_the_range() {
    let arm = RpArm::new(RpParams::default()).unwrap();
    for &a in &beyond() {
        let q = Vector2::new(a, 1.2);
        let qd = Vector2::new(0.1, -0.2);
        let expect = |r: Result<(), ModelError>| {
            assert!(
                matches!(r, Err(ModelError::AngleOutOfRange { name: "q1", value }) if value == a),
                "q1 = {a}: {r:?}"
            )
        };
        expect(arm.terms(&q, &qd).map(|_| ()));
        expect(arm.h(&q).map(|_| ()));
        expect(arm.a(&q).map(|_| ()));
        expect(arm.lambda(&q, &qd, &qd).map(|_| ()));
        expect(arm.udot(&q, &qd, &qd).map(|_| ()));
        expect(arm.tau_d(&q, &qd, 0.1).map(|_| ()));
        expect(arm.tau_0(&q, 1.0).map(|_| ()));
        expect(arm.initial_state(a, 0.1).map(|_| ()));

        let mut ctl = HybridController::new(arm, HybridConfig::default()).unwrap();
        let out = ctl.step(&HybridInput {
            q,
            qd,
            joint_seq: 1,
            u_d: 0.1,
            lambda_d: 0.0,
            force: None,
        });
        assert_eq!(out.fault, Some(Fault::AngleOutOfRange), "q1 = {a}");
        assert_eq!(out.tau, Vector2::zeros());
    }
}
