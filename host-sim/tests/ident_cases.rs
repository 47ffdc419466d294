//! Acceptance tests of the payload identification (seed Ex. 2) on the independent link plant:
//! the three cases, standard-error coverage, the excitation flag, the acceleration estimate's
//! effect, and the host regressor rows against the plant's own inverse dynamics.
use host_sim::ident::experiment::{self, AccelSource, Setup};
use host_sim::ident::regressor::Case;
use host_sim::ident::report::{self, Report, COND_MAX};
use host_sim::plant::robots::{self, LinkDescription};
use nalgebra::SVector;

fn rel(est: f64, truth: f64) -> f64 {
    (est - truth).abs() / truth.abs()
}

fn run(case: Case) -> Report {
    let setup = Setup {
        case,
        ..Setup::default()
    };
    report::run(&setup).expect("run").report
}

#[test]
fn gravity_case_recovers_m_p_and_i_p() {
    let r = run(Case::Gravity);
    assert_eq!(r.rank, 2);
    assert!(r.excited, "cond {}", r.cond_identifiable);
    assert!(r.base_params.is_empty());
    for name in ["m_p", "I_p"] {
        let t = r.truth[name];
        let b = r.batch[name];
        let se = r.std_err[name];
        assert!(rel(b, t) < 0.02, "batch {name}: {b} vs {t}");
        assert!((b - t).abs() <= 3.0 * se, "{name}: |{b} - {t}| > 3 * {se}");
        assert!(se > 0.0 && se < 0.01 * t, "{name}: std err {se}");
        let l = r.rls[name];
        assert!(rel(l, t) < 0.05, "RLS {name}: {l} vs {t}");
    }
    assert!(r.rls_ready);
}

#[test]
fn horizontal_case_is_rank_one_with_the_base_parameter() {
    let r = run(Case::Horizontal);
    assert_eq!(r.rank, 1);
    assert_eq!(r.columns, 2);
    assert!(r.cond.is_none(), "full-column cond must be infinite");
    // No separate payload parameters.
    assert!(!r.batch.contains_key("m_p") && !r.batch.contains_key("I_p"));
    assert_eq!(r.base_params.len(), 1);
    let b = &r.base_params[0];
    let l = r.setup.link.l;
    // Coefficients found from the null space: 1 on I_p, l^2 on m_p.
    assert!((b.base.coeffs[0] - l * l).abs() < 1e-9 && (b.base.coeffs[1] - 1.0).abs() < 1e-12);
    let truth = r.setup.link.i_p + r.setup.link.m_p * l * l;
    assert!((b.truth - truth).abs() < 1e-12);
    assert!(
        rel(b.base.estimate, truth) < 0.02,
        "{} vs {truth}",
        b.base.estimate
    );
    assert!((b.base.estimate - truth).abs() <= 3.0 * b.base.std_err);
    assert!(rel(r.rls["I_p + m_p l^2"], truth) < 0.05);
}

#[test]
fn all_unknown_case_is_rank_two_of_y_prime() {
    let r = run(Case::AllUnknown);
    assert_eq!((r.rank, r.columns), (2, 3));
    assert_eq!(r.base_params.len(), 2);
    let d = r.setup.link;
    let l = d.l;
    let rho1 = d.m * d.dc + d.m_p * l;
    let rho2 = d.i + d.i_p + d.m_p * l * l;
    let (b1, b2) = (&r.base_params[0], &r.base_params[1]);
    // m d_c + l m_p and (I + I_p) + l^2 m_p, coefficients on (m_p, m_dc, I + I_p).
    let c1 = [l, 1.0, 0.0];
    let c2 = [l * l, 0.0, 1.0];
    for (got, want) in [(&b1.base.coeffs, c1), (&b2.base.coeffs, c2)] {
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-9, "coeffs {got:?} vs {want:?}");
        }
    }
    assert!(
        rel(b1.base.estimate, rho1) < 0.02,
        "{} vs {rho1}",
        b1.base.estimate
    );
    assert!(
        rel(b2.base.estimate, rho2) < 0.02,
        "{} vs {rho2}",
        b2.base.estimate
    );
    assert!((b1.base.estimate - rho1).abs() <= 3.0 * b1.base.std_err);
    assert!((b2.base.estimate - rho2).abs() <= 3.0 * b2.base.std_err);
    assert!(rel(r.rls["m_dc + m_p l"], rho1) < 0.05);
    assert!(rel(r.rls["I + I_p + m_p l^2"], rho2) < 0.05);
}

#[test]
fn a_trajectory_that_barely_moves_is_not_exciting() {
    let setup = Setup {
        samples: 8_000,
        ..Setup::default()
    };
    let designed = experiment::design(&setup).unwrap();
    assert!(designed.cond < 5.0, "designed cond {}", designed.cond);
    // The same shape at 0.2 % amplitude, resting near q = 0.3 rad.
    let still = designed.trajectory.scaled(0.002).centred_at(0.3);
    let out = report::run_with(&setup, &still, f64::NAN).unwrap().report;
    assert!(
        out.cond_identifiable > COND_MAX,
        "cond {}",
        out.cond_identifiable
    );
    assert!(!out.excited);
    // And the well-designed one on the same record length is exciting.
    let good = report::run_with(&setup, &designed.trajectory, designed.cond)
        .unwrap()
        .report;
    assert!(good.excited && good.cond_identifiable < 10.0);
}

#[test]
fn filtered_acceleration_beats_raw_double_differencing() {
    let r = run(Case::Gravity);
    let err = |src: AccelSource| {
        let a = r.accel_study.iter().find(|a| a.source == src).unwrap();
        a.rel_err.values().fold(0.0f64, |m, v| m.max(v.abs()))
    };
    let (exact, filtered, raw) = (
        err(AccelSource::Exact),
        err(AccelSource::Filtered),
        err(AccelSource::Raw),
    );
    assert!(
        exact < 0.01 && filtered < 0.02,
        "exact {exact}, filtered {filtered}"
    );
    assert!(raw > 10.0 * filtered, "raw {raw} vs filtered {filtered}");
}

#[test]
fn host_rows_match_the_plant_inverse_dynamics() {
    let d = LinkDescription {
        m_p: 0.8,
        i_p: 0.03,
        ..Setup::default().link
    };
    let chain = robots::link(&d).unwrap();
    let setup = Setup {
        link: d,
        case: Case::AllUnknown,
        ..Setup::default()
    };
    let k = setup.known();
    for case in [Case::Gravity, Case::AllUnknown] {
        let theta = case.truth(&k, d.m_p, d.i_p);
        for (q, qdd) in [(0.3, 2.0), (-1.2, -5.0), (2.5, 0.7)] {
            let tau = chain
                .at(&SVector::from([q]))
                .unwrap()
                .inverse_dynamics(&SVector::zeros(), &SVector::from([qdd]))[0];
            let (row, y) = case.row(&k, q, qdd, tau);
            let pred: f64 = row.iter().zip(&theta).map(|(a, b)| a * b).sum();
            assert!(
                (pred - y).abs() < 1e-9 * (1.0 + tau.abs()),
                "{case:?} q {q}"
            );
        }
    }
}
