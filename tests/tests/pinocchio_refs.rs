//! The firmware's f32 closed-form models of the RRP arm (seed Ex. 1) and the RP arm on the guide
//! (seed Ex. 3) against independent f64 references computed by Pinocchio from the robots'
//! geometry (`tests/reference/*.json`, written by `tests/reference/gen_pinocchio.py`).
//!
//! Acceptance: for every case and quantity X, ||X_fw - X_ref|| / max(||X_ref||, floor_X) <= 1e-5
//! (Frobenius/Euclidean norms). The absolute floors only matter for near-zero references; they
//! are stated next to each comparison (SI units). The potential energy U is compared relative to
//! the scale (m1 + m2 + m3) g0 L, as U itself crosses zero. Run with `--nocapture` to see the
//! worst relative error of every quantity.
use firmware::model::rp::{RpArm, RpParams};
use firmware::model::rrp::{RrpArm, RrpParams};
use nalgebra::{Vector2, Vector3};
use robot_tests::{flat, load, rel_err, rows_f64, RpCase, RpFile, RrpCase, RrpFile, Worst};

/// Largest accepted relative error.
const TOL: f64 = 1e-5;

/// Absolute floor of ||M|| (kg m^2); M is positive definite, so this never binds in practice.
const FLOOR_M: f64 = 1e-3;
/// Absolute floor of ||c|| and ||g|| (N m or N).
const FLOOR_TORQUE: f64 = 1e-3;
/// Absolute floor of ||p|| (m) and ||J|| (m or 1).
const FLOOR_LENGTH: f64 = 1e-3;
/// Absolute floor of ||A|| (m or 1).
const FLOOR_A: f64 = 1e-3;
/// Absolute floor of |lambda| (N).
const FLOOR_LAMBDA: f64 = 1e-2;
/// Absolute floor of ||qdd|| (rad/s^2, m/s^2).
const FLOOR_QDD: f64 = 1e-2;

fn f32s<const N: usize>(v: &[f64; N]) -> [f32; N] {
    v.map(|x| x as f32)
}

fn rrp_arm(case: &RrpCase) -> RrpArm {
    let p = &case.params;
    let params = RrpParams {
        l: p.L as f32,
        m1: p.m1 as f32,
        m2: p.m2 as f32,
        m3: p.m3 as f32,
        dc1: p.dc1 as f32,
        dc2: p.dc2 as f32,
        dc3: p.dc3 as f32,
        ic1: p.Ic1 as f32,
        ic2: p.Ic2 as f32,
        ic3: p.Ic3 as f32,
        g0: p.g0 as f32,
    };
    RrpArm::new(params).unwrap_or_else(|e| panic!("reference params refused: {e}"))
}

fn rp_arm(case: &RpCase) -> RpArm {
    let p = &case.params;
    let params = RpParams {
        i1: p.I1 as f32,
        i2: p.I2 as f32,
        m2: p.m2 as f32,
        d: p.d as f32,
        l: p.L as f32,
    };
    RpArm::new(params).unwrap_or_else(|e| panic!("reference params refused: {e}"))
}

/// Compares one RRP case, recording the errors in `worst`.
fn check_rrp(k: usize, case: &RrpCase, worst: &mut Worst) {
    let arm = rrp_arm(case);
    let q = Vector3::from(f32s(&case.q));
    let qd = Vector3::from(f32s(&case.qd));
    let fail = |what: &str, e: firmware::error::ModelError| -> ! {
        panic!("case {k}: {what} returned an error: {e}")
    };
    let m = arm.m(&q).unwrap_or_else(|e| fail("M", e));
    let c = arm.c(&q, &qd).unwrap_or_else(|e| fail("c", e));
    let g = arm.g(&q).unwrap_or_else(|e| fail("g", e));
    let u = arm.u(&q).unwrap_or_else(|e| fail("U", e));
    let p = arm.k(&q).unwrap_or_else(|e| fail("k", e));
    let j = arm.j(&q).unwrap_or_else(|e| fail("J", e));
    let pr = &case.params;
    let u_scale = (pr.m1 + pr.m2 + pr.m3) * pr.g0 * pr.L;
    worst.record("M (a)", k, rel_err(&rows_f64(&m), &flat(&case.m), FLOOR_M));
    worst.record(
        "c (Christoffel)",
        k,
        rel_err(&rows_f64(&c), &case.c, FLOOR_TORQUE),
    );
    worst.record("g (3)", k, rel_err(&rows_f64(&g), &case.g, FLOOR_TORQUE));
    worst.record(
        "U / (sum m) g0 L",
        k,
        (f64::from(u) - case.u).abs() / u_scale,
    );
    worst.record("p = k(q)", k, rel_err(&rows_f64(&p), &case.p, FLOOR_LENGTH));
    worst.record(
        "J (6)",
        k,
        rel_err(&rows_f64(&j), &flat(&case.j), FLOOR_LENGTH),
    );
}

#[test]
fn rrp_matches_pinocchio() {
    let file: RrpFile = load("rrp_pinocchio.json").unwrap_or_else(|e| panic!("{e}"));
    assert!(file.cases.len() >= 50, "too few reference cases");
    let mut worst = Worst::default();
    for (k, case) in file.cases.iter().chain(&file.cli_cases).enumerate() {
        check_rrp(k, case, &mut worst);
    }
    println!(
        "{}",
        worst.report(&format!(
            "RRP arm vs Pinocchio {} ({} cases)",
            file.provenance.pinocchio_version,
            file.cases.len() + file.cli_cases.len()
        ))
    );
    assert!(
        worst.max() <= TOL,
        "relative error above {TOL:e}:\n{}",
        worst.report("RRP")
    );
}

/// Compares one RP case on the guide, recording the errors in `worst`.
fn check_rp(k: usize, case: &RpCase, worst: &mut Worst) {
    let arm = rp_arm(case);
    let q = Vector2::from(f32s(&case.q));
    let qd = Vector2::from(f32s(&case.qd));
    let tau = Vector2::from(f32s(&case.tau));
    let fail = |what: &str, e: firmware::error::ModelError| -> ! {
        panic!("case {k}: {what} returned an error: {e}")
    };
    let m = arm.m(&q).unwrap_or_else(|e| fail("M", e));
    let c = arm.c(&q, &qd).unwrap_or_else(|e| fail("c", e));
    let a = arm.a(&q).unwrap_or_else(|e| fail("A", e));
    let lambda = arm
        .lambda(&q, &qd, &tau)
        .unwrap_or_else(|e| fail("lambda", e));
    // qdd from the reduced model: G udot + Gdot u, seed (16), with u from (14) and udot from (17).
    let u = arm.u(&q, &qd).unwrap_or_else(|e| fail("u", e));
    let udot = arm.udot(&q, &qd, &tau).unwrap_or_else(|e| fail("udot", e));
    let g = arm.g(&q).unwrap_or_else(|e| fail("G", e));
    let gdot_u = arm.gdot_u(&q, &qd, u).unwrap_or_else(|e| fail("Gdot u", e));
    let qdd = g * udot + gdot_u;
    worst.record("M", k, rel_err(&rows_f64(&m), &flat(&case.m), FLOOR_M));
    worst.record("c", k, rel_err(&rows_f64(&c), &case.c, FLOOR_TORQUE));
    worst.record("A", k, rel_err(&rows_f64(&a), &case.a, FLOOR_A));
    worst.record(
        "lambda (18) vs KKT",
        k,
        rel_err(&[f64::from(lambda)], &[case.lambda], FLOOR_LAMBDA),
    );
    worst.record(
        "G udot + Gdot u vs KKT qdd",
        k,
        rel_err(&rows_f64(&qdd), &case.qdd, FLOOR_QDD),
    );
}

#[test]
fn rp_matches_pinocchio_kkt() {
    let file: RpFile = load("rp_pinocchio.json").unwrap_or_else(|e| panic!("{e}"));
    assert!(file.cases.len() >= 50, "too few reference cases");
    let mut worst = Worst::default();
    for (k, case) in file.cases.iter().enumerate() {
        check_rp(k, case, &mut worst);
    }
    println!(
        "{}",
        worst.report(&format!(
            "RP arm on the guide vs Pinocchio {} + KKT ({} cases)",
            file.provenance.pinocchio_version,
            file.cases.len()
        ))
    );
    assert!(
        worst.max() <= TOL,
        "relative error above {TOL:e}:\n{}",
        worst.report("RP")
    );
}

/// The comparison itself can fail: a perturbed parameter must be caught.
#[test]
fn comparison_detects_a_wrong_parameter() {
    let file: RrpFile = load("rrp_pinocchio.json").unwrap_or_else(|e| panic!("{e}"));
    let mut case = file.cases.first().expect("a case").clone();
    case.params.m3 *= 1.001;
    let mut worst = Worst::default();
    check_rrp(0, &case, &mut worst);
    assert!(worst.max() > TOL, "a 0.1 % error in m3 went unnoticed");
}
