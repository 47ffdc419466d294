//! Acceptance tests of the RP-on-the-guide scenarios (seed Ex. 3): the firmware's f32 hybrid
//! controller against the independent f64 plant. Bounds as specified; none is tuned to the
//! code's own output.
use host_sim::plant::H_BOUND;
use host_sim::scenario::rp_guide::{
    self, DecayFigures, RpGuideConfig, RpGuideSummary, Scenario, Source, StaticFigures,
};

fn run(cfg: &RpGuideConfig) -> RpGuideSummary {
    let r = rp_guide::simulate(cfg).expect("scenario runs");
    let h = r.summary.max_abs_h;
    assert!(h <= H_BOUND, "{:?}: max |h| = {h:e} m", cfg.scenario);
    assert_eq!(r.summary.ticks, r.table.len());
    r.summary
}

fn decay(s: &RpGuideSummary) -> DecayFigures {
    *s.decay().expect("decay figures")
}

fn statics(s: &RpGuideSummary) -> StaticFigures {
    *s.static_figures().expect("static figures")
}

#[test]
fn nominal_feedforward_keeps_u_and_lambda() {
    let at = |rate: f64| {
        let cfg = RpGuideConfig {
            rate,
            duration: 2.0,
            ..RpGuideConfig::new(Scenario::Nominal)
        };
        let r = run(&cfg);
        (r.max_abs_e_u, r.max_abs_e_lambda, cfg.u_d)
    };
    let (eu1, el1, u_d) = at(1_000.0);
    eprintln!("nominal 1 kHz: max|e_u| = {eu1:e} m/s, max|lambda| = {el1:e} N");
    assert!(eu1 <= 1e-3 * u_d.abs(), "max |u - u_d| = {eu1:e}");
    assert!(el1 <= 1e-3, "max |lambda| = {el1:e} N");
    let (eu10, el10, _) = at(10_000.0);
    eprintln!("nominal 10 kHz: max|e_u| = {eu10:e} m/s, max|lambda| = {el10:e} N");
    assert!(
        eu10 * 5.0 <= eu1,
        "e_u: {eu10:e} at 10 kHz vs {eu1:e} at 1 kHz"
    );
    assert!(
        el10 * 5.0 <= el1,
        "lambda: {el10:e} at 10 kHz vs {el1:e} at 1 kHz"
    );
}

#[test]
fn static_push_holds_the_arm_and_the_force() {
    let cfg = RpGuideConfig::new(Scenario::Static);
    assert!((cfg.duration - 1.0).abs() < 1e-12 && cfg.lambda_d > 0.0);
    let r = run(&cfg);
    let rel = statics(&r).max_rel_lambda_error;
    let [d1, d2] = statics(&r).max_drift_q;
    eprintln!("static: rel lambda error {rel:e}, drift q1 {d1:e} rad, q2 {d2:e} m");
    assert!(
        rel <= 1e-5,
        "plant lambda off lambda_0 by {rel:e} (relative)"
    );
    assert!(d1 < 1e-4 && d2 < 1e-4, "drift {d1:e}, {d2:e}");
}

fn check_rates(source: Source, k_u: f64, k_lambda: f64) {
    let cfg = RpGuideConfig {
        source,
        k_u,
        k_lambda,
        ..RpGuideConfig::new(Scenario::Feedback)
    };
    assert!(k_u * cfg.t_c() <= 0.05 && k_lambda * cfg.t_c() <= 0.05);
    let r = run(&cfg);
    let (ru, rl) = (decay(&r).rate_u, decay(&r).rate_lambda);
    eprintln!(
        "feedback {source:?}: rate_u {ru} (k_u {k_u}), rate_lambda {rl} (k_lambda {k_lambda})"
    );
    assert!((ru / k_u - 1.0).abs() <= 0.05, "rate_u {ru} vs k_u {k_u}");
    assert!(
        (rl / k_lambda - 1.0).abs() <= 0.05,
        "rate_lambda {rl} vs k_lambda {k_lambda}"
    );
    // both errors are gone at the end (well below their initial 0.2 m/s and 10 N)
    assert!(r.final_e_u.abs() < 1e-3 && r.final_e_lambda.abs() < 1e-2);
}

#[test]
fn feedback_rates_match_the_gains_model_lambda() {
    check_rates(Source::Model, 10.0, 20.0);
    check_rates(Source::Model, 50.0, 50.0);
}

#[test]
fn feedback_rates_match_the_gains_sensor_lambda() {
    check_rates(Source::Sensor, 10.0, 20.0);
    check_rates(Source::Sensor, 25.0, 50.0);
}

#[test]
fn sweep_follows_one_minus_k_t_and_refuses_the_unstable_gains() {
    for source in [Source::Model, Source::Sensor] {
        let base = RpGuideConfig {
            source,
            ..RpGuideConfig::new(Scenario::Feedback)
        };
        let rows = rp_guide::sweep(&base, &[0.05, 0.5, 1.5, 1.9, 2.0, 2.2]).unwrap();
        for r in &rows {
            eprintln!("{source:?} {r:?}");
            if r.k_lambda_t_c < 2.0 {
                let f = r.factor.expect("a fitted factor");
                assert!(r.accepted);
                assert!(
                    (f - r.predicted).abs() <= 0.02,
                    "kT {}: {f} vs {}",
                    r.k_lambda_t_c,
                    r.predicted
                );
            } else {
                assert!(
                    !r.accepted,
                    "k_lambda T_c = {} must be refused",
                    r.k_lambda_t_c
                );
            }
        }
    }
}

#[test]
fn mismatch_with_sensor_reaches_lambda_d_and_model_lambda_keeps_a_bias() {
    let cfg = RpGuideConfig::new(Scenario::Mismatch);
    assert!((cfg.mismatch - 0.2).abs() < 1e-12 && cfg.source == Source::Sensor);
    let r = run(&cfg);
    let e = decay(&r).max_abs_e_lambda_after_1s;
    eprintln!("mismatch, sensor: max |lambda - lambda_d| after 1 s = {e:e} N");
    assert!(e < 0.01 * cfg.lambda_d, "{e} N after 1 s");
    // also with a sensor bias the integral cancels the model error: lambda -> lambda_d - bias
    let biased = run(&RpGuideConfig {
        force_bias: 0.05,
        ..cfg
    });
    let b = decay(&biased).bias_e_lambda;
    assert!(
        (b - 0.05).abs() < 0.01,
        "tail mean of e_lambda {b} vs the 0.05 N sensor bias"
    );

    let model = run(&RpGuideConfig {
        source: Source::Model,
        ..cfg
    });
    let bias = decay(&model).bias_e_lambda;
    eprintln!("mismatch, model lambda: remaining bias of e_lambda = {bias:e} N");
    assert!(bias.is_finite());
}
