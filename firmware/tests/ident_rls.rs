//! Acceptance tests of the f32 U-D RLS (`firmware::ident::rls`) against an independent f64
//! reference: the exponentially weighted least-squares solution written in closed form
//! (`R_n = lambda^n P0^-1 + sum lambda^(n-k) phi phi^T`, `theta_n = R_n^-1 (...)`).
use firmware::ident::{Estimate, IdentError, Rls, RlsConfig};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

/// Small deterministic generator (xorshift64*), uniform in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        (x as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn to_f64<const N: usize>(m: &SMatrix<f32, N, N>) -> SMatrix<f64, N, N> {
    m.map(f64::from)
}

#[test]
fn matches_exponentially_weighted_least_squares() {
    let cfg = RlsConfig {
        lambda: 0.99,
        p0: 100.0,
        ..RlsConfig::default()
    };
    let theta0 = Vector2::new(0.3f32, -0.2);
    let mut rls = Rls::<2>::new(cfg, theta0).unwrap();
    let truth = Vector2::new(2.0f64, 0.5);
    let mut rng = Rng(7);
    let lam = f64::from(cfg.lambda);
    // Reference accumulators in f64.
    let mut r = Matrix2::<f64>::identity() / f64::from(cfg.p0);
    let mut rhs = r * theta0.map(f64::from);
    for _ in 0..300 {
        let phi = Vector2::new(rng.next() * 3.0, rng.next());
        let y = phi.dot(&truth) + 0.05 * rng.next();
        rls.update(&phi.map(|x| x as f32), y as f32).unwrap();
        r = r * lam + phi * phi.transpose();
        rhs = rhs * lam + phi * y;
    }
    let theta_ref = r.cholesky().unwrap().solve(&rhs);
    let theta = rls.theta().map(f64::from);
    assert!(
        (theta - theta_ref).norm() < 1e-4 * theta_ref.norm(),
        "RLS {theta:?} vs batch {theta_ref:?}"
    );
    let p_ref = r.try_inverse().unwrap();
    let p = to_f64(&rls.covariance());
    assert!(
        (p - p_ref).norm() < 1e-3 * p_ref.norm(),
        "P {p:?} vs {p_ref:?}"
    );
}

#[test]
fn non_finite_samples_are_ignored_and_counted() {
    let mut rls = Rls::<2>::new(RlsConfig::default(), Vector2::zeros()).unwrap();
    rls.update(&Vector2::new(1.0, 0.5), 1.0).unwrap();
    let before = rls.clone();
    let e = rls.update(&Vector2::new(f32::NAN, 0.0), 1.0).unwrap_err();
    assert!(matches!(
        e,
        IdentError::NonFiniteSample {
            name: "phi",
            index: 0,
            ..
        }
    ));
    assert!(rls.update(&Vector2::new(1.0, 0.0), f32::INFINITY).is_err());
    // Finite but overflowing: phi^T P phi overflows f32.
    assert_eq!(
        rls.update(&Vector2::new(1e30, 1e30), 1.0),
        Err(IdentError::Overflow)
    );
    assert_eq!(rls.theta(), before.theta());
    assert_eq!(rls.covariance(), before.covariance());
    assert_eq!(rls.stats().rejected, 3);
    assert_eq!(rls.stats().accepted, 1);
}

#[test]
fn collinear_regressors_are_not_excited() {
    let mut rls = Rls::<2>::new(RlsConfig::default(), Vector2::zeros()).unwrap();
    let mut rng = Rng(3);
    // Every regressor along (1, 0.5): rank 1, the orthogonal direction only has the prior.
    for _ in 0..5000 {
        let a = rng.next() as f32 * 2.0;
        rls.update(&Vector2::new(a, 0.5 * a), a).unwrap();
    }
    match rls.estimate() {
        Estimate::NotExcited { cond, .. } => assert!(cond > 1e4, "cond {cond}"),
        Estimate::Ready(t) => panic!("collinear data judged exciting: {t:?}"),
    }
    // Now excite the second direction too.
    for _ in 0..5000 {
        let phi = Vector2::new(rng.next() as f32, rng.next() as f32);
        rls.update(&phi, phi.x + phi.y).unwrap();
    }
    assert!(
        matches!(rls.estimate(), Estimate::Ready(_)),
        "{:?}",
        rls.excitation()
    );
}

fn assert_healthy(rls: &Rls<3>, step: usize) {
    let cfg = rls.config();
    assert!(rls.theta().iter().all(|x| x.is_finite()), "step {step}");
    assert!(
        rls.d().iter().all(|&d| d >= cfg.d_min && d <= cfg.d_max),
        "step {step}: D {:?}",
        rls.d()
    );
    // Independent PD check in f64 from the stored factors (the state is U and D, not P):
    // U must be unit upper triangular, and P = U D U^T must have only positive eigenvalues.
    let u = rls.u().map(f64::from);
    for i in 0..3 {
        assert_eq!(u[(i, i)], 1.0);
        for j in 0..i {
            assert_eq!(u[(i, j)], 0.0);
        }
    }
    let p = u * SMatrix::<f64, 3, 3>::from_diagonal(&rls.d().map(f64::from)) * u.transpose();
    let pf = rls.covariance();
    assert_eq!(pf, pf.transpose(), "f32 covariance not symmetric");
    let ev = p.symmetric_eigenvalues();
    assert!(
        ev.min() > 0.0,
        "step {step}: P not positive definite: {ev:?}"
    );
}

/// 10^6 updates in f32 with phases of rich excitation, no excitation (wind-up), collinear
/// excitation, huge and tiny regressors, and injected NaNs: the covariance stays positive definite,
/// the estimate finite, and after a final rich phase the estimate is right again.
#[test]
fn million_updates_keep_p_positive_definite() {
    let cfg = RlsConfig {
        lambda: 0.995,
        ..RlsConfig::default()
    };
    let truth = SVector::<f64, 3>::new(1.0, -2.0, 0.5);
    let mut rls = Rls::<3>::new(cfg, SVector::zeros()).unwrap();
    let mut rng = Rng(11);
    let mut injected = 0u32;
    const STEPS: usize = 1_000_000;
    for k in 0..STEPS {
        let phase = (k / 50_000) % 5;
        let a = rng.next();
        let phi = match phase {
            0 => SVector::<f64, 3>::new(a, rng.next(), rng.next()) * 5.0,
            1 => SVector::zeros(),
            2 => SVector::<f64, 3>::new(a, 2.0 * a, -a),
            3 => SVector::<f64, 3>::new(a * 1e3, rng.next() * 1e-3, rng.next()),
            _ => SVector::<f64, 3>::new(a, rng.next(), rng.next()) * 1e-4,
        };
        let y = phi.dot(&truth) + 0.01 * rng.next();
        let (phi32, y32) = if k % 9973 == 0 {
            injected += 1;
            (phi.map(|x| x as f32), f32::NAN)
        } else {
            (phi.map(|x| x as f32), y as f32)
        };
        let _ = rls.update(&phi32, y32);
        if k % 10_000 == 0 {
            assert_healthy(&rls, k);
        }
    }
    assert_healthy(&rls, STEPS);
    assert_eq!(rls.stats().rejected, injected);
    assert!(
        rls.stats().clamped > 0,
        "the wind-up phase should hit d_max"
    );
    // Final rich phase: estimate recovers.
    for _ in 0..5_000 {
        let phi = SVector::<f64, 3>::new(rng.next(), rng.next(), rng.next()) * 3.0;
        let y = phi.dot(&truth);
        rls.update(&phi.map(|x| x as f32), y as f32).unwrap();
    }
    let err = (rls.theta().map(f64::from) - truth).norm();
    assert!(err < 1e-3, "theta {:?}", rls.theta());
    // Memory ~ 200 samples of E[phi^2] = 3: information ~ 600 > info_min = 100.
    assert!(
        matches!(rls.estimate(), Estimate::Ready(_)),
        "{:?}",
        rls.excitation()
    );
}
