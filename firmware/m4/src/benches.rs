//! The benchmark list. To add one, add a line to [`run_all`]:
//! `b.run("name", input, |x| firmware_call(x));` — `input` is black-boxed before every call and
//! the result after it; build anything the call needs (models, states) outside the line.
use nalgebra::{Vector2, Vector3};

use crate::bench::Bench;
use crate::board;

/// Runs every benchmark once, in table order. Model parameters are the documented defaults.
pub fn run_all(b: &mut Bench<'_>) {
    b.run("sin_cos", 0.7_f32, firmware::math::sin_cos);
    b.run("libm sinf+cosf", 0.7_f32, |x| {
        (libm::sinf(x), libm::cosf(x))
    });

    let Ok(robots) = board::Robots::with_defaults() else {
        return b.missing("models (default parameters refused)");
    };
    let (arm, rp_arm) = (&robots.rrp, &robots.rp);
    let q = Vector3::new(0.3_f32, -0.7, 0.9);
    let qd = Vector3::new(0.2_f32, 0.1, -0.4);
    b.run("rrp m+c+g", (q, qd), |(q, qd)| {
        (arm.m(&q), arm.c(&q, &qd), arm.g(&q))
    });

    let Ok(s) = board::Sensors::sample(rp_arm) else {
        return b.missing("rp initial_state");
    };
    let tau = Vector2::new(0.5_f32, -0.2);
    b.run("rp lambda", (s.rp_q, s.rp_qd, tau), |(q, qd, tau)| {
        rp_arm.lambda(&q, &qd, &tau)
    });
    b.run("rp tau_d", (s.rp_q, s.rp_qd, s.u_d), |(q, qd, u_d)| {
        rp_arm.tau_d(&q, &qd, u_d)
    });
    b.run("board tick", s, |s| board::tick(&robots, &s));
}
