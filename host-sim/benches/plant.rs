//! Cost of the plant: one RK4 step of the constrained RP plant (with projection), one 1 kHz
//! control period of it with the default sub-steps, one forward-dynamics evaluation, and the
//! unconstrained RRP. `cargo bench -p host-sim --bench plant` prints the time per call; the
//! real-time factor of a 1 kHz loop is 1 ms divided by the time per control period.
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use host_sim::plant::robots::{rp, rp_guide, rrp, RpDescription, RrpDescription};
use host_sim::plant::{forward_dynamics, Plant};
use nalgebra::{Vector2, Vector3};
use std::hint::black_box;

const DT: f64 = 1e-3;

fn rp_plant(substeps: usize) -> Plant<2> {
    let d = RpDescription::default();
    let q1: f64 = 0.3;
    let q2 = d.l / (q1.sin() + q1.cos());
    Plant::new(
        rp(&d).unwrap(),
        Some(rp_guide(&d).unwrap()),
        (Vector2::new(q1, q2), Vector2::new(0.2, 0.0)),
    )
    .unwrap()
    .with_substeps(substeps)
    .unwrap()
}

fn benches(c: &mut Criterion) {
    let tau = Vector2::new(0.3, -0.2);
    let one = rp_plant(1);
    c.bench_function("rp_guide/rk4_step (one RK4 step + projection)", |b| {
        b.iter_batched_ref(
            || one.clone(),
            |p| p.step(black_box(&tau), DT / 4.0).unwrap(),
            BatchSize::SmallInput,
        )
    });
    let period = rp_plant(Plant::<2>::DEFAULT_SUBSTEPS);
    c.bench_function("rp_guide/1ms_control_period (default sub-steps)", |b| {
        b.iter_batched_ref(
            || period.clone(),
            |p| p.step(black_box(&tau), DT).unwrap(),
            BatchSize::SmallInput,
        )
    });
    let d = RpDescription::default();
    let (chain, guide) = (rp(&d).unwrap(), rp_guide(&d).unwrap());
    let (q, qd) = one.state();
    c.bench_function("rp_guide/forward_dynamics (KKT)", |b| {
        b.iter(|| forward_dynamics(&chain, Some(&guide), black_box(&q), black_box(&qd), &tau))
    });
    let arm = Plant::new(
        rrp(&RrpDescription::default()).unwrap(),
        None,
        (Vector3::new(-1.2, 0.4, 0.6), Vector3::new(0.5, -0.8, 0.3)),
    )
    .unwrap();
    c.bench_function("rrp/1ms_control_period (default sub-steps)", |b| {
        b.iter_batched_ref(
            || arm.clone(),
            |p| p.step(black_box(&Vector3::zeros()), DT).unwrap(),
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(plant, benches);
criterion_main!(plant);
