//! The payload identification on the node (seed Ex. 2, issue 15 item 2): the firmware's link
//! robot (f32: trajectory, causal qdd, RLS, verdict) against the independent f64 link plant with
//! the `ident` scenario's sensor noise, on 10 noise seeds: m_p within 1 % and I_p within 3 % of
//! the plant's truth under gravity, I_p + m_p l^2 within 1 % in the horizontal plane; the
//! standard errors are calibrated (the spread over the seeds); Apply switches the feedforward
//! (tracking error drops); a non-exciting trajectory is refused with its reason.
use firmware::config::Described;
use firmware::protocol::{LinkIdentReason, LinkIdentState};
use host_sim::ident::node_run::{run, NodeRunSetup};
use host_sim::ident::regressor::Case;

fn seeds(case: Case) -> Vec<(NodeRunSetup, host_sim::ident::node_run::NodeRun)> {
    (1..=10)
        .map(|seed| {
            let s = NodeRunSetup {
                case,
                seed,
                ..NodeRunSetup::default()
            };
            let r = run(&s).unwrap();
            (s, r)
        })
        .collect()
}

#[test]
fn gravity_case_identifies_m_p_and_i_p_on_ten_seeds() {
    let runs = seeds(Case::Gravity);
    let mut z2 = 0.0;
    for (s, r) in &runs {
        let (m_p, i_p) = s.truth();
        let e_m = (f64::from(r.report.theta_1) - m_p) / m_p;
        let e_i = (f64::from(r.report.theta_2) - i_p) / i_p;
        println!(
            "seed {}: m_p {:.5} ({:+.3} %, se {:.2e}), I_p {:.5} ({:+.3} %, se {:.2e}), {:?}, rms e {:.2e} -> {:.2e}",
            s.seed, r.report.theta_1, 100.0 * e_m, r.report.se_1, r.report.theta_2, 100.0 * e_i,
            r.report.se_2, r.message.state, r.rms_error_before, r.rms_error_after
        );
        assert!(e_m.abs() < 0.01, "seed {}: m_p off by {e_m}", s.seed);
        assert!(e_i.abs() < 0.03, "seed {}: I_p off by {e_i}", s.seed);
        assert_eq!(
            r.message.state,
            LinkIdentState::Converged,
            "seed {}",
            s.seed
        );
        assert!(r.message.applied && !r.message.horizontal);
        assert_eq!(f64::from(r.applied.m_p), f64::from(r.report.theta_1));
        // the identified feedforward tracks better than the bare link's
        assert!(r.rms_error_after < 0.5 * r.rms_error_before, "{r:?}");
        z2 += (f64::from(r.report.theta_1) - m_p).powi(2) / f64::from(r.report.se_1).powi(2);
    }
    // calibration: the errors over the seeds against the stated standard errors (chi^2 of 10
    // draws: between 0.3 and 2.5 times 10 with probability > 0.99 for a right se)
    let ratio = z2 / runs.len() as f64;
    println!("mean (error / se)^2 of m_p: {ratio:.2}");
    assert!(ratio > 0.1 && ratio < 4.0, "standard errors off: {ratio}");
}

#[test]
fn horizontal_case_identifies_only_i_p_plus_m_p_l2() {
    for (s, r) in seeds(Case::Horizontal) {
        let (rho0, _) = s.truth();
        let e = (f64::from(r.report.theta_1) - rho0) / rho0;
        println!(
            "seed {}: I_p + m_p l^2 {:.5} ({:+.3} %), se {:.2e}",
            s.seed,
            r.report.theta_1,
            100.0 * e,
            r.report.se_1
        );
        assert!(e.abs() < 0.01, "seed {}: off by {e}", s.seed);
        assert!(r.message.horizontal && r.message.theta_2 == 0.0);
        assert_eq!(r.message.state, LinkIdentState::Converged);
        // the equivalent payload: the sum as I_p, no mass
        assert_eq!(r.applied.m_p, 0.0);
        assert_eq!(f64::from(r.applied.i_p), f64::from(r.report.theta_1));
    }
}

#[test]
fn a_non_exciting_trajectory_is_refused_with_its_reason() {
    // one small harmonic about the hanging pose: sin q ~ q and qdd = -w^2 q, the two columns
    // of Y_p nearly proportional
    let mut s = NodeRunSetup {
        identify_s: 10.0,
        apply_s: 1.0,
        ..NodeRunSetup::default()
    };
    s.control.set_named("a_1", 0.05).unwrap();
    for n in ["b_1", "a_2", "b_2", "a_3", "b_3"] {
        s.control.set_named(n, 0.0).unwrap();
    }
    let r = run(&s).unwrap();
    println!("{:?}", r.report);
    assert_eq!(r.message.state, LinkIdentState::NotExciting);
    assert_eq!(r.message.reason, LinkIdentReason::IllConditioned);
    assert!(!r.message.applied, "Apply took a non-exciting estimate");
    // standing still: no information at all
    s.control.set_named("a_1", 0.0).unwrap();
    let r = run(&s).unwrap();
    assert_eq!(
        r.message.state,
        LinkIdentState::NotExciting,
        "{:?}",
        r.report
    );
    assert!(!r.message.applied);
}
