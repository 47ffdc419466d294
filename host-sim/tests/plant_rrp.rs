//! The RRP plant of Ex. 1 under gravity: energy conservation without torque (no stop contact),
//! work-energy balance with torque, the hard stop of q3, and a generic tool constraint on N = 3.
use host_sim::plant::robots::{rrp, RrpDescription};
use host_sim::plant::{Constraint, Contact, Plant, H_BOUND};
use nalgebra::Vector3;

const DT: f64 = 1e-3;

/// Default arm with a long stroke: under gravity link 3 slides out, and these tests are about
/// the smooth dynamics (they assert that no stop is touched).
fn long_stroke() -> RrpDescription {
    RrpDescription {
        q3_min: -20.0,
        q3_max: 20.0,
        ..RrpDescription::default()
    }
}

#[test]
fn energy_is_conserved_under_gravity_without_torque() {
    let d = long_stroke();
    let q0 = Vector3::new(-1.2, 0.4, 0.6);
    let qd0 = Vector3::new(0.5, -0.8, 0.3);
    let mut p = Plant::new(rrp(&d).unwrap(), None, (q0, qd0))
        .unwrap()
        .with_substeps(4)
        .unwrap();
    let e0 = p.energy();
    let mut worst: f64 = 0.0;
    let mut kinetic_max: f64 = 0.0;
    for _ in 0..1500 {
        p.step(&Vector3::zeros(), DT).unwrap();
        assert!(
            !p.in_contact(),
            "hit a stop at t = {}: {:?}",
            p.time(),
            p.state()
        );
        let e = p.energy();
        kinetic_max = kinetic_max.max(e.kinetic);
        // Relative to the energy actually exchanged (U alone has an arbitrary zero).
        worst = worst.max((e.total() - e0.total()).abs());
    }
    let scale = kinetic_max.max(e0.kinetic);
    println!("RRP 1.5 s, 4 sub-steps/ms: max |dE| {worst:e} J, max T {kinetic_max} J");
    assert!(
        kinetic_max > 5.0 * e0.kinetic,
        "the arm did not really swing"
    );
    assert!(
        worst <= 1e-8 * scale,
        "energy drift {worst:e} J vs scale {scale}"
    );
}

#[test]
fn work_of_the_torque_equals_the_energy_change() {
    let d = long_stroke();
    let mut p = Plant::new(
        rrp(&d).unwrap(),
        None,
        (Vector3::new(-1.5, 0.2, 1.0), Vector3::zeros()),
    )
    .unwrap()
    .with_substeps(4)
    .unwrap();
    let e0 = p.energy().total();
    let mut work = 0.0;
    for k in 0..2000 {
        let t = k as f64 * DT;
        let tau = Vector3::new(60.0 + 5.0 * (4.0 * t).sin(), 8.0 * (3.0 * t).cos(), -9.0);
        let q_before = p.state().0;
        p.step(&tau, DT).unwrap();
        assert!(!p.in_contact());
        work += tau.dot(&(p.state().0 - q_before));
    }
    let de = p.energy().total() - e0;
    assert!(work.abs() > 1.0, "work {work}");
    assert!(
        (de - work).abs() <= 1e-8 * work.abs(),
        "dE {de} vs work {work}"
    );
}

#[test]
fn prismatic_joint_stops_at_its_stroke() {
    let d = RrpDescription::default();
    // Arm pointing down (q1 = -pi/2 and link 3 along -y), pulled in hard.
    let mut p = Plant::new(
        rrp(&d).unwrap(),
        None,
        (Vector3::new(-1.5, 0.0, 0.3), Vector3::new(0.0, 0.0, -0.5)),
    )
    .unwrap();
    let mut touched = false;
    for _ in 0..500 {
        // Hold joints 1 and 2 roughly with a PD, push q3 in.
        let (q, qd) = p.state();
        let tau = Vector3::new(
            -200.0 * (q[0] + 1.5) - 40.0 * qd[0] + 60.0,
            -200.0 * q[1] - 40.0 * qd[1],
            -30.0,
        );
        p.step(&tau, DT).unwrap();
        let (q, qd) = p.state();
        assert!(q[2] >= d.q3_min, "through the stop: {}", q[2]);
        if p.contact()[2] == Contact::Lower {
            touched = true;
            assert_eq!(q[2], d.q3_min);
            assert!(qd[2] >= 0.0, "velocity into the stop: {}", qd[2]);
        }
    }
    assert!(touched, "never reached the stop");
    assert_eq!(
        p.contact()[2],
        Contact::Lower,
        "pushed in but not resting on the stop"
    );
    // Pull out again: the contact clears.
    for _ in 0..200 {
        p.step(&Vector3::new(0.0, 0.0, 40.0), DT).unwrap();
    }
    assert_eq!(p.contact()[2], Contact::Free);
    assert!(p.state().0[2] > d.q3_min);
}

#[test]
fn tool_on_a_vertical_line_keeps_h_and_energy() {
    // Generic constraint on N = 3: the tool stays on x = 0.8 (n = (1, 0, 0)).
    let d = long_stroke();
    let line = Constraint::line(Vector3::x(), 0.8).unwrap();
    let mut p = Plant::new(
        rrp(&d).unwrap(),
        Some(line),
        (Vector3::new(0.3, -0.2, 0.8), Vector3::new(0.4, -0.3, 0.2)),
    )
    .unwrap()
    .with_substeps(4)
    .unwrap();
    assert!(p.h().unwrap().abs() <= 1e-12);
    let e0 = p.energy().total();
    let mut worst: f64 = 0.0;
    for _ in 0..2000 {
        p.step(&Vector3::zeros(), DT).unwrap();
        assert!(!p.in_contact());
        assert!(p.h().unwrap().abs() <= H_BOUND);
        worst = worst.max((p.energy().total() - e0).abs());
        assert!(p.lambda().is_some_and(f64::is_finite));
    }
    println!("RRP on x = 0.8, 2 s: max |dE| {worst:e} J");
    assert!(worst <= 1e-7, "energy drift {worst:e} J");
}
