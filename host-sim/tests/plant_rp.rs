//! The constrained RP plant of Ex. 3: energy conservation, constraint satisfaction, the static
//! case (23), the work-energy balance, and the KKT solution against a dense LU solve of (12)
//! built from the seed's closed forms.
use host_sim::plant::robots::{rp, rp_guide, RpDescription};
use host_sim::plant::{Plant, H_BOUND};
use nalgebra::{DMatrix, DVector, Vector2};

const DT: f64 = 1e-3;
/// RK4 sub-steps per 1 ms control period used for the energy test.
const SUBSTEPS: usize = 1;

/// A state on the guide x + y = L with tool speed `v` along it (m/s).
fn on_guide(d: &RpDescription, q1: f64, v: f64) -> (Vector2<f64>, Vector2<f64>) {
    let (s, c) = q1.sin_cos();
    let q2 = d.l / (s + c);
    // ker A with A = (q2 (c - s), s + c) (seed, after (12)); p = q2 (c, s).
    let dir = Vector2::new(-(s + c), q2 * (c - s));
    let pdot =
        |qd: Vector2<f64>| Vector2::new(qd[1] * c - q2 * s * qd[0], qd[1] * s + q2 * c * qd[0]);
    let scale = v / pdot(dir).norm();
    (Vector2::new(q1, q2), dir * scale)
}

fn plant(d: &RpDescription, state: (Vector2<f64>, Vector2<f64>), substeps: usize) -> Plant<2> {
    Plant::new(rp(d).unwrap(), Some(rp_guide(d).unwrap()), state)
        .unwrap()
        .with_substeps(substeps)
        .unwrap()
}

#[test]
fn energy_is_conserved_on_the_guide_without_torque() {
    let d = RpDescription::default();
    let mut p = plant(&d, on_guide(&d, 0.0, 1.0), SUBSTEPS);
    let e0 = p.energy().total();
    assert!(e0 > 0.01);
    let mut worst_h: f64 = 0.0;
    let mut worst_drift: f64 = 0.0;
    for _ in 0..10_000 {
        p.step(&Vector2::zeros(), DT).unwrap();
        let h = p.h().unwrap().abs();
        assert!(h <= H_BOUND, "|h| = {h} at t = {}", p.time());
        worst_h = worst_h.max(h);
        worst_drift = worst_drift.max((p.energy().total() / e0 - 1.0).abs());
    }
    println!("RP 10 s, {SUBSTEPS} RK4 sub-steps/ms: max rel energy drift {worst_drift:e}, max |h| {worst_h:e}");
    assert!(worst_drift <= 1e-8, "energy drift {worst_drift:e}");
    // The tool really moved along the guide (not a trivial rest state).
    assert!(p.state().0[0].abs() > 0.5, "q1 = {}", p.state().0[0]);
}

#[test]
fn static_case_23_holds_lambda0_without_motion() {
    let d = RpDescription::default();
    for (q1, lambda0) in [(0.3, 5.0), (-0.5, 0.2), (1.2, 40.0)] {
        let (q, _) = on_guide(&d, q1, 0.0);
        let (s, c) = q1.sin_cos();
        let a = Vector2::new(q[1] * (c - s), s + c);
        let tau = -a * lambda0;
        let mut p = plant(&d, (q, Vector2::zeros()), 4);
        for _ in 0..1000 {
            p.step(&tau, DT).unwrap();
            let lambda = p.lambda().unwrap();
            assert!(
                (lambda / lambda0 - 1.0).abs() <= 1e-9,
                "lambda {lambda} vs {lambda0}"
            );
        }
        let (q_end, qd_end) = p.state();
        assert!((q_end - q).abs().max() < 1e-12, "moved: {q_end} vs {q}");
        assert!(qd_end.abs().max() < 1e-12, "qd = {qd_end}");
    }
}

#[test]
fn work_of_the_torque_equals_the_energy_change() {
    // With ZOH torque the work over a period is exactly tau_k . (q_{k+1} - q_k); the guide
    // force does no work (A qd = 0).
    let d = RpDescription::default();
    let mut p = plant(&d, on_guide(&d, -0.3, 0.2), 4);
    let e0 = p.energy().total();
    let mut work = 0.0;
    for k in 0..3000 {
        let t = k as f64 * DT;
        let tau = Vector2::new(0.4 * (3.0 * t).sin(), 1.5 * (2.0 * t).cos() - 0.5);
        let q_before = p.state().0;
        p.step(&tau, DT).unwrap();
        work += tau.dot(&(p.state().0 - q_before));
    }
    let de = p.energy().total() - e0;
    assert!(work.abs() > 0.05, "work too small to be a test: {work}");
    assert!(
        (de - work).abs() <= 1e-8 * (1.0 + work.abs()),
        "dE {de} vs work {work}"
    );
}

#[test]
fn kkt_solution_matches_dense_solve_of_12() {
    let d = RpDescription::default();
    for (i, q1) in [-0.6, -0.1, 0.4, 0.9, 1.5].into_iter().enumerate() {
        let (q, qd) = on_guide(&d, q1, 0.3 + 0.2 * i as f64);
        let tau = Vector2::new(1.0 - 0.4 * i as f64, 0.5 + 0.3 * i as f64);
        let p = plant(&d, (q, qd), 1);
        let (q, qd) = p.state();
        let acc = p.accel(&tau).unwrap();
        // Seed Ex. 3: M, c, A; Adot qd differentiated by hand from A.
        let (s, c) = q[0].sin_cos();
        let r = q[1] - d.d;
        let m = [d.i1 + d.i2 + d.m2 * r * r, d.m2];
        let cv = [2.0 * d.m2 * r * qd[0] * qd[1], -d.m2 * r * qd[0] * qd[0]];
        let a = [q[1] * (c - s), s + c];
        let adot_qd = (qd[1] * (c - s) - q[1] * (s + c) * qd[0]) * qd[0] + (c - s) * qd[0] * qd[1];
        #[rustfmt::skip]
        let kkt = DMatrix::from_row_slice(3, 3, &[
            m[0], 0.0, a[0],
            0.0, m[1], a[1],
            a[0], a[1], 0.0,
        ]);
        let rhs = DVector::from_vec(vec![tau[0] - cv[0], tau[1] - cv[1], -adot_qd]);
        let x = kkt.lu().solve(&rhs).unwrap();
        assert!((acc.qdd[0] - x[0]).abs() < 1e-10 && (acc.qdd[1] - x[1]).abs() < 1e-10);
        assert!(
            (acc.lambda.unwrap() + x[2]).abs() < 1e-10,
            "lambda {:?} vs {}",
            acc.lambda,
            -x[2]
        );
    }
}

#[test]
fn initial_state_off_the_guide_is_projected() {
    let d = RpDescription::default();
    let (q, qd) = on_guide(&d, 0.2, 0.3);
    let p = plant(
        &d,
        (q + Vector2::new(0.01, -0.02), qd + Vector2::new(0.1, 0.1)),
        1,
    );
    assert!(p.h().unwrap().abs() <= 1e-12);
    let (q, qd) = p.state();
    let (s, c) = q[0].sin_cos();
    assert!(
        (q[1] * (c - s) * qd[0] + (s + c) * qd[1]).abs() < 1e-12,
        "A qd != 0"
    );
}

#[test]
fn bad_inputs_are_errors_and_leave_the_state() {
    let d = RpDescription::default();
    let mut p = plant(&d, on_guide(&d, 0.2, 0.3), 2);
    let before = p.state();
    assert!(p.step(&Vector2::new(f64::NAN, 0.0), DT).is_err());
    assert!(p.step(&Vector2::zeros(), 0.0).is_err());
    assert!(p.step(&Vector2::zeros(), f64::INFINITY).is_err());
    assert_eq!(p.state(), before);
    assert!(p.clone().with_substeps(0).is_err());
}
