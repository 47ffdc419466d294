//! Consistency of the generic chain: M symmetric PD, Jacobian and gravity by finite differences,
//! Jdot qd by finite differences, Lagrange's Coriolis terms from dM/dq, T = 1/2 qd^T M qd,
//! RNEA = M qdd + b, and off-plane inertias irrelevant for planar robots.
use host_sim::plant::robots::{link, rp, rrp, LinkDescription, RpDescription, RrpDescription};
use host_sim::plant::Chain;
use nalgebra::{SMatrix, SVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const EPS: f64 = 1e-6;

fn random_states<const N: usize>(
    seed: u64,
    count: usize,
) -> Vec<(SVector<f64, N>, SVector<f64, N>)> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let q = SVector::from_fn(|i, _| {
                // keep prismatic coordinates positive and away from zero
                if i == N - 1 {
                    rng.random_range(0.2..2.0)
                } else {
                    rng.random_range(-3.0..3.0)
                }
            });
            let qd = SVector::from_fn(|_, _| rng.random_range(-2.0..2.0));
            (q, qd)
        })
        .collect()
}

fn unit<const N: usize>(k: usize) -> SVector<f64, N> {
    SVector::from_fn(|i, _| if i == k { 1.0 } else { 0.0 })
}

fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol * (1.0 + want.abs()),
        "{what}: got {got}, want {want}"
    );
}

/// All checks on one chain at one state.
fn check_chain<const N: usize>(chain: &Chain<N>, q: &SVector<f64, N>, qd: &SVector<f64, N>) {
    let pose = chain.at(q).unwrap();
    let m = pose.mass_matrix();
    // Symmetric, positive definite.
    assert!((m - m.transpose()).abs().max() < 1e-14);
    let chol = m.cholesky().expect("M not positive definite");
    assert!(chol.l().diagonal().min() > 1e-6, "M nearly singular: {m}");

    // Tool Jacobian by central differences of the tool position.
    let j = pose.tool_jacobian();
    for k in 0..N {
        let e = unit::<N>(k) * EPS;
        let dp = (chain.at(&(q + e)).unwrap().tool_position()
            - chain.at(&(q - e)).unwrap().tool_position())
            / (2.0 * EPS);
        for r in 0..3 {
            assert_close("J_p", j[(r, k)], dp[r], 1e-7);
        }
    }

    // Gravity vector = gradient of the potential energy.
    let g = pose.gravity_torque();
    for k in 0..N {
        let e = unit::<N>(k) * EPS;
        let du = (chain.at(&(q + e)).unwrap().potential_energy()
            - chain.at(&(q - e)).unwrap().potential_energy())
            / (2.0 * EPS);
        assert_close("g = dU/dq", g[k], du, 1e-7);
    }

    // Jdot qd = d/dt (J(q(t)) qd) at fixed qd along q(t) = q + t qd.
    let jd = pose.tool_jdot_qd(qd);
    let fd = (chain.at(&(q + qd * EPS)).unwrap().tool_jacobian()
        - chain.at(&(q - qd * EPS)).unwrap().tool_jacobian())
        / (2.0 * EPS)
        * qd;
    for r in 0..3 {
        assert_close("Jdot qd", jd[r], fd[r], 1e-6);
    }

    // Kinetic energy from link velocities equals 1/2 qd^T M qd.
    assert_close("T", pose.kinetic_energy(qd), 0.5 * qd.dot(&(m * qd)), 1e-12);

    // Lagrange: c_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) qd_j qd_k.
    let dm: Vec<SMatrix<f64, N, N>> = (0..N)
        .map(|k| {
            let e = unit::<N>(k) * EPS;
            (chain.at(&(q + e)).unwrap().mass_matrix() - chain.at(&(q - e)).unwrap().mass_matrix())
                / (2.0 * EPS)
        })
        .collect();
    let c = pose.bias(qd) - g;
    for i in 0..N {
        let mut ci = 0.0;
        for (k, dmk) in dm.iter().enumerate() {
            ci += (dmk.row(i) * qd)[0] * qd[k];
        }
        ci -= 0.5 * qd.dot(&(dm[i] * qd));
        assert_close("c (Lagrange)", c[i], ci, 1e-6);
    }

    // RNEA with acceleration = M qdd + b (two different algorithms).
    let qdd = SVector::<f64, N>::from_fn(|i, _| 0.3 * i as f64 - 0.7);
    let id = pose.inverse_dynamics(qd, &qdd);
    let lhs = m * qdd + pose.bias(qd);
    for i in 0..N {
        assert_close("RNEA", id[i], lhs[i], 1e-12);
    }
}

#[test]
fn rrp_chain_is_consistent() {
    let chain = rrp(&RrpDescription::default()).unwrap();
    for (q, qd) in random_states::<3>(1, 40) {
        check_chain(&chain, &q, &qd);
    }
}

#[test]
fn rp_chain_is_consistent() {
    let chain = rp(&RpDescription::default()).unwrap();
    for (q, qd) in random_states::<2>(2, 40) {
        check_chain(&chain, &q, &qd);
    }
}

#[test]
fn link_chain_is_consistent() {
    let chain = link(&LinkDescription::default()).unwrap();
    let mut rng = StdRng::seed_from_u64(3);
    for _ in 0..20 {
        let q = SVector::<f64, 1>::new(rng.random_range(-3.0..3.0));
        let qd = SVector::<f64, 1>::new(rng.random_range(-3.0..3.0));
        check_chain(&chain, &q, &qd);
    }
}

#[test]
fn off_plane_inertia_does_not_matter_for_planar_rrp() {
    let a = rrp(&RrpDescription {
        i_off: 0.01,
        ..RrpDescription::default()
    })
    .unwrap();
    let b = rrp(&RrpDescription {
        i_off: 3.7,
        ..RrpDescription::default()
    })
    .unwrap();
    for (q, qd) in random_states::<3>(4, 30) {
        let (pa, pb) = (a.at(&q).unwrap(), b.at(&q).unwrap());
        assert!((pa.mass_matrix() - pb.mass_matrix()).abs().max() < 1e-12);
        assert!((pa.bias(&qd) - pb.bias(&qd)).abs().max() < 1e-12);
    }
    // ... while an in-plane inertia does matter (the check can fail).
    let c = rrp(&RrpDescription {
        ic2: 0.07,
        ..RrpDescription::default()
    })
    .unwrap();
    let q = SVector::<f64, 3>::new(0.1, 0.2, 0.5);
    assert!(
        (a.at(&q).unwrap().mass_matrix() - c.at(&q).unwrap().mass_matrix())
            .abs()
            .max()
            > 1e-3
    );
}

#[test]
fn rrp_matches_seed_closed_forms() {
    // Seed Ex. 1: M(q) of part a), g(q) of (3), k(q) and J(q) of (6), written from the text.
    let d = RrpDescription::default();
    let chain = rrp(&d).unwrap();
    for (q, _) in random_states::<3>(5, 30) {
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let r3 = q[2] - d.dc3;
        let m22 = d.ic2 + d.m2 * d.dc2.powi(2) + d.ic3 + d.m3 * r3 * r3;
        let m11 = d.ic1 + d.m1 * d.dc1.powi(2) + (d.m2 + d.m3) * d.l * d.l + m22
            - 2.0 * d.m2 * d.l * d.dc2 * s2
            + 2.0 * d.m3 * d.l * r3 * s2;
        let m12 = m22 - d.m2 * d.l * d.dc2 * s2 + d.m3 * d.l * r3 * s2;
        let m13 = -d.m3 * d.l * c2;
        #[rustfmt::skip]
        let m_ref = SMatrix::<f64, 3, 3>::new(
            m11, m12, m13,
            m12, m22, 0.0,
            m13, 0.0, d.m3,
        );
        let k = d.m3 * r3 - d.m2 * d.dc2;
        let g_ref = SVector::<f64, 3>::new(
            d.g0 * ((d.m1 * d.dc1 + (d.m2 + d.m3) * d.l) * c1 + k * s12),
            d.g0 * k * s12,
            -d.g0 * d.m3 * c12,
        );
        let pose = chain.at(&q).unwrap();
        assert!((pose.mass_matrix() - m_ref).abs().max() < 1e-12);
        assert!((pose.gravity_torque() - g_ref).abs().max() < 1e-12);
        let p = pose.tool_position();
        assert!((p.x - (d.l * c1 + q[2] * s12)).abs() < 1e-12);
        assert!((p.y - (d.l * s1 - q[2] * c12)).abs() < 1e-12);
        let j = pose.tool_jacobian();
        #[rustfmt::skip]
        let j_ref = SMatrix::<f64, 2, 3>::new(
            -d.l * s1 + q[2] * c12, q[2] * c12, s12,
            d.l * c1 + q[2] * s12, q[2] * s12, -c12,
        );
        assert!((j.fixed_rows::<2>(0) - j_ref).abs().max() < 1e-12);
    }
}
