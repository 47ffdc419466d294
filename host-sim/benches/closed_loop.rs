//! Closed-loop speed: the firmware's hybrid controller (f32) against the f64 RP plant with the
//! guide, `feedback` scenario at 1 kHz. Criterion times one simulated second (a whole
//! `simulate` call: set-up, 1000 ticks, summary); from the same samples the bench prints the
//! real-time factor, e.g. `real-time factor: 1234x (1 s simulated in 0.810 ms)`, median over
//! the samples. The first configuration is the CLI's default (`host-sim run rp-guide`: model
//! lambda, default RK4 sub-steps); the others show the force-sensor source and 4 sub-steps.
use std::cell::RefCell;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use host_sim::plant::Plant;
use host_sim::scenario::rp_guide::{real_time_text, simulate, RpGuideConfig, Scenario, Source};

fn config(source: Source, substeps: usize) -> RpGuideConfig {
    RpGuideConfig {
        duration: 1.0,
        source,
        substeps,
        ..RpGuideConfig::new(Scenario::Feedback)
    }
}

/// Median of the per-run times of criterion's samples (each sample: `iters` runs in `elapsed`).
fn median_per_run(samples: &[(u64, Duration)]) -> f64 {
    let mut t: Vec<f64> = samples
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, d)| d.as_secs_f64() / *n as f64)
        .collect();
    t.sort_by(f64::total_cmp);
    match t.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => t[n / 2],
        n => 0.5 * (t[n / 2 - 1] + t[n / 2]),
    }
}

fn closed_loop(c: &mut Criterion) {
    let default_substeps = Plant::<2>::DEFAULT_SUBSTEPS;
    for (source, substeps) in [
        (Source::Model, default_substeps),
        (Source::Sensor, default_substeps),
        (Source::Model, 4),
    ] {
        let cfg = config(source, substeps);
        let samples = RefCell::new(Vec::new());
        let name = format!("rp_guide_feedback_1s_{}_{substeps}substeps", source.name());
        c.bench_function(&name, |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    black_box(simulate(black_box(&cfg)).expect("scenario runs"));
                }
                let elapsed = start.elapsed();
                samples.borrow_mut().push((iters, elapsed));
                elapsed
            });
        });
        let per_run = median_per_run(&samples.borrow());
        println!(
            "closed loop rp-guide feedback ({} lambda, {} Hz, {} RK4 sub-step(s)): real-time factor: {}",
            source.name(),
            cfg.rate,
            cfg.substeps,
            real_time_text(cfg.duration / per_run)
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = closed_loop
}
criterion_main!(benches);
