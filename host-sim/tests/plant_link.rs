//! The payload link of Ex. 2 simulated by the generic plant, against physics written here.
use host_sim::plant::robots::{link, LinkDescription};
use host_sim::plant::Plant;
use nalgebra::Vector1;

/// Small-oscillation period 2 pi sqrt(I_tot / (m_tot d_c g)) of a compound pendulum, with
/// `I_tot = I + I_p + m_p l^2` about the pivot and `m_tot d_c = m dc + m_p l` (Steiner).
fn pendulum_period(d: &LinkDescription) -> f64 {
    let i_tot = d.i + d.i_p + d.m_p * d.l * d.l;
    let mdc = d.m * d.dc + d.m_p * d.l;
    2.0 * std::f64::consts::PI * (i_tot / (mdc * d.g0)).sqrt()
}

#[test]
fn small_oscillation_period_matches_compound_pendulum() {
    for d in [
        LinkDescription::default(),
        LinkDescription {
            m_p: 0.0,
            i_p: 0.0,
            ..LinkDescription::default()
        },
        LinkDescription {
            i: 1.2,
            m: 3.0,
            dc: 0.4,
            l: 0.9,
            m_p: 1.5,
            i_p: 0.05,
            g0: 9.81,
        },
    ] {
        let amp = 1e-3;
        let mut plant = Plant::new(
            link(&d).unwrap(),
            None,
            (Vector1::new(amp), Vector1::zeros()),
        )
        .unwrap();
        let dt = 1e-3;
        let expected = pendulum_period(&d);
        let mut crossings = Vec::new();
        let mut prev = plant.state().0[0];
        while plant.time() < 12.0 * expected {
            plant.step(&Vector1::zeros(), dt).unwrap();
            let q = plant.state().0[0];
            if prev < 0.0 && q >= 0.0 {
                // Linear interpolation of the upward zero crossing.
                crossings.push(plant.time() - dt * q / (q - prev));
            }
            prev = q;
        }
        assert!(
            crossings.len() >= 10,
            "too few crossings: {}",
            crossings.len()
        );
        let first = crossings.first().unwrap();
        let last = crossings.last().unwrap();
        let period = (last - first) / (crossings.len() - 1) as f64;
        let rel = (period / expected - 1.0).abs();
        // Finite-amplitude correction is amp^2 / 16 ~ 6e-8.
        assert!(rel < 1e-6, "period {period} vs {expected} (rel {rel:e})");
    }
}

#[test]
fn gravity_and_inertia_match_model_7() {
    let d = LinkDescription::default();
    let chain = link(&d).unwrap();
    let i_tot = d.i + d.i_p + d.m_p * d.l * d.l;
    let mdc = d.m * d.dc + d.m_p * d.l;
    for q in [-2.5, -0.7, 0.0, 0.3, 1.9] {
        let pose = chain.at(&Vector1::new(q)).unwrap();
        let m = pose.mass_matrix()[(0, 0)];
        assert!((m - i_tot).abs() < 1e-12, "M {m} vs {i_tot}");
        let g = pose.gravity_torque()[0];
        assert!((g - mdc * d.g0 * q.sin()).abs() < 1e-12, "g {g}");
        // U = -(m dc + m_p l) g cos q (hanging down at q = 0).
        let u = pose.potential_energy();
        assert!((u + mdc * d.g0 * q.cos()).abs() < 1e-12, "U {u}");
        // Tip at distance l, straight down at q = 0.
        let p = pose.tool_position();
        assert!((p.x - d.l * q.sin()).abs() < 1e-12 && (p.y + d.l * q.cos()).abs() < 1e-12);
    }
}

#[test]
fn horizontal_link_accelerates_as_model_9() {
    let d = LinkDescription {
        g0: 0.0,
        ..LinkDescription::default()
    };
    let mut plant = Plant::new(
        link(&d).unwrap(),
        None,
        (Vector1::new(0.4), Vector1::zeros()),
    )
    .unwrap();
    let tau = 0.7;
    let i_tot = d.i + d.i_p + d.m_p * d.l * d.l;
    for _ in 0..1000 {
        plant.step(&Vector1::new(tau), 1e-3).unwrap();
    }
    let (q, qd) = plant.state();
    let t = plant.time();
    let qdd = tau / i_tot;
    assert!((qd[0] - qdd * t).abs() < 1e-10, "qd {}", qd[0]);
    assert!((q[0] - 0.4 - 0.5 * qdd * t * t).abs() < 1e-10, "q {}", q[0]);
}

#[test]
fn invalid_description_is_rejected() {
    let bad = LinkDescription {
        i: 0.01, // below m dc^2 = 0.125
        ..LinkDescription::default()
    };
    assert!(link(&bad).is_err());
    let nan = LinkDescription {
        l: f64::NAN,
        ..LinkDescription::default()
    };
    assert!(link(&nan).is_err());
}
