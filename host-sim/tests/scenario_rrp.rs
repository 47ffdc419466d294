//! Acceptance of the RRP arm (seed Ex. 1) in closed loop: the firmware's f32 controllers against
//! the independent f64 plant. Run in release (`cargo test --release`): the self-motion runs are
//! 12 s of simulated time each.
use firmware::model::rrp::EquilibriumKind;
use host_sim::plant::robots::{self, RrpDescription};
use host_sim::scenario::rrp::{
    self, firmware_arm, identify_rho_g, random_poses, RhoSource, RrpConfig, Scenario,
};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

#[test]
fn gravity_hold_with_exact_rho_g_holds_any_pose() {
    for q in [
        [0.4, -0.9, 1.2],
        [-2.0, 2.5, 0.3],
        [1.2, 0.3, 2.8],
        [0.0, 1.5, 0.06],
    ] {
        let cfg = RrpConfig {
            q_hold: q,
            ..RrpConfig::new(Scenario::GravityHold)
        };
        let run = rrp::simulate(&cfg).unwrap();
        let s = run.summary.hold().unwrap();
        assert_eq!(run.table.len(), 2000, "2 s at 1 kHz");
        assert_eq!(run.summary.ticks, 2000);
        for (i, d) in s.max_drift_q.iter().enumerate() {
            assert!(*d < 1e-4, "pose {q:?}: drift of q{} = {d}", i + 1);
        }
    }
}

#[test]
fn gravity_hold_with_identified_rho_g() {
    let cfg = RrpConfig {
        rho_source: RhoSource::Identified,
        ..RrpConfig::new(Scenario::GravityHold)
    };
    assert!((cfg.torque_noise - 0.01).abs() < 1e-12, "1 % torque noise");
    let run = rrp::simulate(&cfg).unwrap();
    let s = run.summary.hold().unwrap();
    let rel = s.max_rel_rho_error;
    println!("identified rho_g: max relative error {rel:.3e}");
    assert!(rel < 0.01, "rho_g identified within 1 %: {rel}");
    let drift = s.max_drift_q.iter().copied().fold(0.0_f64, f64::max);
    println!("hold error with identified rho_g: {drift:.3e} (rad or m)");
    // A 1 % coefficient error leaves a PD offset of (Delta g)/K_p: at most a few mrad here.
    assert!(drift < 5e-3, "hold error {drift}");
}

#[test]
fn deficient_pose_set_is_reported() {
    let d = RrpDescription::default();
    // Every pose with q1 + q2 = 0: s12 = 0, so the rho_g2 column of Y_g vanishes.
    let poses: Vec<Vector3<f64>> = (0..20)
        .map(|i| {
            let q1 = -1.5 + 0.15 * f64::from(i);
            Vector3::new(q1, -q1, 0.2 + 0.1 * f64::from(i))
        })
        .collect();
    let id = identify_rho_g(&d, &poses, 0.01, 3).unwrap();
    match id.estimate {
        firmware::control::gravity::RhoGEstimate::RankDeficient { rank, .. } => {
            assert_eq!(rank, 2)
        }
        other => panic!("deficient poses accepted: {other:?}"),
    }
    // And a generic set is accepted.
    let id = identify_rho_g(&d, &random_poses(&d, 30, 3), 0.0, 3).unwrap();
    assert!(matches!(
        id.estimate,
        firmware::control::gravity::RhoGEstimate::Ready(_)
    ));
    // The CLI path refuses the run with a message naming the rank.
    let cfg = RrpConfig {
        rho_source: RhoSource::Identified,
        poses: 0,
        ..RrpConfig::new(Scenario::GravityHold)
    };
    let err = match rrp::simulate(&cfg) {
        Ok(_) => panic!("no poses accepted"),
        Err(e) => e.to_string(),
    };
    assert!(err.contains("determine only"), "{err}");
}

#[test]
fn self_motion_reaches_the_seed_q_m_with_p_fixed() {
    // p_x = 5 L, m1 = 100 m2 = 100 m3 (the defaults of the scenario).
    for q1 in [0.5, -1.0, -2.5, 2.5] {
        let cfg = RrpConfig {
            q1_0: q1,
            ..RrpConfig::new(Scenario::SelfMotion)
        };
        assert!((cfg.px - 5.0 * cfg.params.l).abs() < 1e-12);
        assert!((cfg.params.m1 - 100.0 * cfg.params.m2).abs() < 1e-9);
        assert!((cfg.params.m1 - 100.0 * cfg.params.m3).abs() < 1e-9);
        let run = rrp::simulate(&cfg).unwrap();
        let s = run.summary.self_motion().unwrap();
        let dist = s.dist_to_seed_q_m;
        let p_err = s.max_p_err;
        let rise = s.max_u_rise;
        println!("q1(0) = {q1}: |q - q_m| = {dist:.2e}, max |p - p0| = {p_err:.2e} m, max U rise = {rise:.1e} J");
        assert!(
            dist < 1e-2,
            "q1(0) = {q1}: distance to the seed's q_m {dist}"
        );
        assert!(p_err < 1e-4, "q1(0) = {q1}: |p - p0| reached {p_err}");
        // U never rises, up to the f32 resolution of the command near the minimum: a rise below
        // 1e-8 |U| (2.5e-6 J here; f32 has 1.2e-7 relative resolution) is rounding.
        let scale = s.u_start.abs().max(s.u_final.abs());
        assert!(rise < 1e-8 * scale, "q1(0) = {q1}: U rose by {rise} J");
        assert!(s.u_final < s.u_start);
    }
}

#[test]
fn equal_masses_move_the_minimum_away_from_the_seed_q_m() {
    let base = RrpConfig::new(Scenario::SelfMotion);
    let equal = RrpDescription {
        m1: 1.0,
        m2: 1.0,
        m3: 1.0,
        ..base.params
    };
    let rows = rrp::mass_sweep(&equal, base.px, &[1.0]).unwrap();
    let row = rows.first().unwrap();
    println!(
        "equal masses: numerical q_m = {:?}, seed q_m = {:?}, distance {:.3e}, U(seed) - U(min) = {:.3e} J",
        row.numeric.as_slice(),
        row.seed.as_slice(),
        row.distance,
        row.u_gap
    );
    assert!(
        row.distance > 5e-3,
        "the seed's q_m is only exact for m1 >> m2, m3"
    );
    assert!(row.u_gap > 0.0, "the numerical minimum is lower");
    // The self-motion on the plant converges to the numerical minimum, not the seed's.
    let cfg = RrpConfig {
        params: equal,
        alpha: 0.1,
        duration: 20.0,
        ..base
    };
    let run = rrp::simulate(&cfg).unwrap();
    let s = run.summary.self_motion().unwrap();
    let d_num = s.dist_to_numeric_q_m;
    let d_seed = s.dist_to_seed_q_m;
    println!("equal masses, self-motion: to numerical min {d_num:.2e}, to seed q_m {d_seed:.2e}");
    assert!(d_num < d_seed, "{d_num} vs {d_seed}");
    assert!(d_num < 5e-3);
    // The distance grows as m2, m3 grow relative to m1.
    let sweep = rrp::mass_sweep(&base.params, base.px, &rrp::MASS_RATIOS).unwrap();
    for w in sweep.windows(2) {
        assert!(w[1].distance > w[0].distance, "{:?}", sweep);
    }
}

#[test]
fn equilibria_are_saddles_of_the_plants_potential() {
    let d = RrpDescription {
        q3_max: 1e3,
        ..RrpDescription::default()
    };
    let chain = robots::rrp(&d).unwrap();
    let arm = firmware_arm(&d).unwrap();
    for e in arm.equilibria() {
        let q = e.q.map(f64::from);
        // g(q_e) = 0 on the independent plant.
        let g = chain.at(&q).unwrap().gravity_torque();
        assert!(g.norm() < 1e-4, "g(q_e) = {g} at {q}");
        // Hessian of U by central differences of the plant's gravity torque (g = grad U).
        let h = 1e-5;
        let mut hess = Matrix3::zeros();
        for j in 0..3 {
            let mut dq = Vector3::zeros();
            dq[j] = h;
            let gp = chain.at(&(q + dq)).unwrap().gravity_torque();
            let gm = chain.at(&(q - dq)).unwrap().gravity_torque();
            hess.set_column(j, &((gp - gm) / (2.0 * h)));
        }
        let ev = SymmetricEigen::new(0.5 * (hess + hess.transpose())).eigenvalues;
        assert!(
            ev.max() > 1e-3 && ev.min() < -1e-3,
            "eigenvalues {ev} at {q}"
        );
        assert_eq!(e.kind, EquilibriumKind::Saddle);
        // The firmware's eigenvalues agree with the plant's.
        let mut a: Vec<f64> = ev.iter().copied().collect();
        a.sort_by(f64::total_cmp);
        for (x, y) in a.iter().zip(e.eigenvalues.iter()) {
            assert!(
                (x - f64::from(*y)).abs() < 1e-3 * (1.0 + x.abs()),
                "{a:?} vs {}",
                e.eigenvalues
            );
        }
    }
    // The analysis scenario reports the four saddles.
    let run = rrp::simulate(&RrpConfig::new(Scenario::Analysis)).unwrap();
    let a = run.summary.analysis().unwrap();
    assert_eq!(a.equilibria.len(), 4);
    for e in &a.equilibria {
        assert_eq!(e.kind, EquilibriumKind::Saddle);
    }
    let json: serde_json::Value = serde_json::from_str(&run.report().to_json()).unwrap();
    for k in 1..=4 {
        assert_eq!(json[format!("eq{k}_kind")], "saddle");
    }
}
