//! The RRP self-motion (seed (5), Ex. 1 d) on the f64 plant reaches the exact constrained
//! minimum of U with p fixed (the plant-side numerical minimiser,
//! `scenario::rrp::constrained_minimum`) to <= 1e-5 rad within 60 s of simulated time, for
//! m1 / m in {1, 10, 100} (m2 = m3 = m = 1 kg), p_x in {1.2 L, 2 L, 3 L, 20 L}, at 1 kHz and 5 kHz
//! (issue 12, item 4); with the default stroke q3 <= 3 m a minimum beyond it is reported as
//! `stopped_by: q3_max` with how far it lies beyond.
//!
//! Heavy in debug: run it in release (`cargo test --release -p host-sim --test
//! self_motion_grid`).
use host_sim::plant::robots::{self, RrpDescription};
use host_sim::scenario::rrp::{self, RrpConfig, Scenario, StopReason, CONVERGED};

/// One grid point: m1 / m = `ratio`, p0 = (`px_over_l` L, 0), control rate `rate`, stroke long
/// enough for p0 (so the minimum is reachable).
fn grid_config(ratio: f64, px_over_l: f64, rate: f64) -> RrpConfig {
    let base = RrpConfig::new(Scenario::SelfMotion);
    // m2 = m3 = m of the scenario (1 kg), m1 = ratio m
    let params = RrpDescription {
        m1: ratio * base.params.m2,
        q3_max: (1.5 * px_over_l * base.params.l).max(base.params.q3_max),
        ..base.params
    };
    // Start 0.3 rad along the fiber from the minimum (in its basin: U on the fiber can have a
    // second, local minimum, which a gradient flow from elsewhere would reach instead).
    let px = px_over_l * params.l;
    let chain = robots::rrp(&RrpDescription {
        q3_max: 1e6,
        ..params
    })
    .unwrap();
    let qm = rrp::constrained_minimum(&chain, &nalgebra::Vector2::new(px, 0.0)).unwrap();
    RrpConfig {
        params,
        px,
        q1_0: qm.q.x + 0.3,
        // the step size of (5) scaled with the arm: the projected Hessian of U grows with m1
        alpha: base.alpha * 100.0 / ratio,
        rate,
        duration: 60.0,
        // the same plant step (0.25 ms, 0.2 ms) at both rates
        substeps: if rate > 2000.0 { 1 } else { 4 },
        ..base
    }
}

/// The whole grid (2026-12-17, release, 68 s wall on the 2-core dev VM): worst distance
/// 9.6e-7 rad (m1/m = 1, p_x = 20 L, 5 kHz), slowest within 1e-5 rad from t = 11.6 s
/// (m1/m = 100, p_x = 20 L).
#[test]
fn self_motion_reaches_the_exact_minimum_on_the_whole_grid() {
    let mut worst: (f64, String) = (0.0, String::new());
    let mut slowest: (f64, String) = (0.0, String::new());
    let started = std::time::Instant::now();
    let mut failed = Vec::new();
    for ratio in [1.0, 10.0, 100.0] {
        for px_over_l in [1.2, 2.0, 3.0, 20.0] {
            for rate in [1000.0, 5000.0] {
                let cfg = grid_config(ratio, px_over_l, rate);
                let what = format!("m1/m = {ratio}, px = {px_over_l} L, {rate} Hz");
                let run = match rrp::simulate(&cfg) {
                    Ok(r) => r,
                    Err(e) => {
                        println!("{what}: run failed: {e:#}");
                        failed.push(what);
                        continue;
                    }
                };
                let s = run.summary.self_motion().expect("self-motion figures");
                let d = s.dist_to_numeric_q_m;
                // NaN (never within CONVERGED) reads as infinity
                let t = if s.converged_at_s.is_nan() {
                    f64::INFINITY
                } else {
                    s.converged_at_s
                };
                println!(
                    "{what}: distance {d:.2e}, within {CONVERGED:e} from t = {t:.2} s, stopped by {}",
                    s.stopped_by.name()
                );
                if s.stopped_by != StopReason::None || d > CONVERGED || t > 60.0 || !s.converged {
                    failed.push(what.clone());
                }
                for (k, a) in [("final_q_1", s.final_q[0]), ("final_q_2", s.final_q[1])] {
                    if !(a > -std::f64::consts::PI && a <= std::f64::consts::PI) {
                        failed.push(format!("{what}: {k} = {a}"));
                    }
                }
                if d > worst.0 {
                    worst = (d, what.clone());
                }
                if t > slowest.0 {
                    slowest = (t, what);
                }
            }
        }
    }
    println!(
        "worst distance {:.2e} ({}), slowest {:.2} s ({}); {:.1} s wall",
        worst.0,
        worst.1,
        slowest.0,
        slowest.1,
        started.elapsed().as_secs_f64()
    );
    assert!(
        failed.is_empty(),
        "not within {CONVERGED:e} in 60 s: {failed:?}"
    );
}

#[test]
fn a_minimum_beyond_the_stroke_is_reported_and_the_run_succeeds() {
    // m1/m = 10 at p_x = 3 L with the stroke ending 0.15 m short of the q3 the minimum needs,
    // started on the fiber inside the stroke.
    let base = RrpConfig::new(Scenario::SelfMotion);
    let px = 3.0 * base.params.l;
    let params = RrpDescription {
        m1: 10.0 * base.params.m2,
        ..base.params
    };
    let free = robots::rrp(&RrpDescription {
        q3_max: 1e6,
        ..params
    })
    .unwrap();
    let p0 = nalgebra::Vector2::new(px, 0.0);
    let qm = rrp::constrained_minimum(&free, &p0).unwrap().q;
    let q3_max = qm.z - 0.15;
    let q1_0 = (1..60)
        .flat_map(|k| [qm.x + 0.05 * f64::from(k), qm.x - 0.05 * f64::from(k)])
        .find(|&q1| rrp::on_manifold(&free, &p0, q1).is_ok_and(|q| q.z < q3_max - 0.1))
        .expect("a start inside the stroke");
    let cfg = RrpConfig {
        params: RrpDescription { q3_max, ..params },
        px,
        q1_0,
        alpha: base.alpha * 10.0,
        duration: 20.0,
        ..base
    };
    let run = rrp::simulate(&cfg).unwrap();
    let s = run.summary.self_motion().expect("self-motion figures");
    let needed = s.q3_needed;
    let beyond = s.beyond_limit;
    println!("q3 needed {needed:.4} m, {beyond:.4} m beyond the stroke (q3_max = {q3_max:.4})");
    assert_eq!(s.stopped_by, StopReason::Q3Max);
    assert!((needed - qm.z).abs() < 1e-9 && (beyond - 0.15).abs() < 1e-9);
    assert!((s.final_q[2] - q3_max).abs() < 1e-3, "at the stop");
    assert!(!s.converged);
}
