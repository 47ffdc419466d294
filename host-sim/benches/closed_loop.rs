//! Closed-loop speed: the firmware's hybrid controller (f32) against the f64 RP plant with the
//! guide (4 RK4 sub-steps per 1 kHz tick). Prints the real-time factor (simulated seconds per
//! wall-clock second) and lets criterion time one simulated second.
use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use host_sim::scenario::rp_guide::{simulate, RpGuideConfig, Scenario, Source};

fn config(source: Source, substeps: usize) -> RpGuideConfig {
    RpGuideConfig {
        duration: 1.0,
        source,
        substeps,
        ..RpGuideConfig::new(Scenario::Feedback)
    }
}

/// Simulated seconds per wall-clock second over `runs` runs of `cfg`.
fn real_time_factor(cfg: &RpGuideConfig, runs: u32) -> f64 {
    let start = Instant::now();
    for _ in 0..runs {
        black_box(simulate(cfg).expect("scenario runs"));
    }
    cfg.duration * f64::from(runs) / start.elapsed().as_secs_f64()
}

fn closed_loop(c: &mut Criterion) {
    for (source, substeps) in [(Source::Model, 4), (Source::Sensor, 4), (Source::Model, 1)] {
        let cfg = config(source, substeps);
        let rtf = real_time_factor(&cfg, 5);
        println!(
            "closed loop rp-guide feedback ({} lambda, {} Hz, {} RK4 sub-steps): real-time factor {rtf:.0} (simulated s per wall s)",
            source.name(),
            cfg.rate,
            cfg.substeps
        );
        let name = format!("rp_guide_feedback_1s_{}_{substeps}substeps", source.name());
        c.bench_function(&name, |b| {
            b.iter(|| simulate(black_box(&cfg)).expect("scenario runs"));
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = closed_loop
}
criterion_main!(benches);
