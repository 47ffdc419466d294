//! The payload link model (seed Ex. 2, eq. (7)) and its regressors (8), (10), (11), Y' against an
//! independent reference: the Euler-Lagrange equation evaluated by finite differences of a
//! Lagrangian written here from first principles (tip position, point payload plus its own inertia).
use firmware::ident::link::{all_unknown_sample, horizontal_sample, payload_sample};
use firmware::model::link::{Link, LinkParams, Payload};

struct Truth {
    i: f64,
    m_dc: f64,
    l: f64,
    g: f64,
    m_p: f64,
    i_p: f64,
}

impl Truth {
    /// L(q, qd) = T - U with the tip at p = l (sin q, -cos q) (q = 0 hangs down).
    fn lagrangian(&self, q: f64, qd: f64) -> f64 {
        let pd = (self.l * q.cos() * qd, self.l * q.sin() * qd);
        let t = 0.5 * self.i * qd * qd
            + 0.5 * self.m_p * (pd.0 * pd.0 + pd.1 * pd.1)
            + 0.5 * self.i_p * qd * qd;
        // Heights: link centre of mass at -d_c cos q, payload at -l cos q.
        let u = self.g * (-self.m_dc * q.cos() - self.m_p * self.l * q.cos());
        t - u
    }

    /// tau = d/dt dL/dqd - dL/dq along q(t) = a sin(w t) + b, by central differences.
    fn tau_at(&self, t: f64) -> (f64, f64, f64) {
        let q = |t: f64| 0.9 * (1.3 * t).sin() + 0.4 * (3.1 * t).cos() + 0.2;
        let h = 1e-4;
        let qd = |t: f64| (q(t + h) - q(t - h)) / (2.0 * h);
        let dl_dqd = |t: f64| {
            let e = 1e-5;
            (self.lagrangian(q(t), qd(t) + e) - self.lagrangian(q(t), qd(t) - e)) / (2.0 * e)
        };
        let e = 1e-5;
        let dl_dq =
            (self.lagrangian(q(t) + e, qd(t)) - self.lagrangian(q(t) - e, qd(t))) / (2.0 * e);
        let hh = 1e-3;
        let tau = (dl_dqd(t + hh) - dl_dqd(t - hh)) / (2.0 * hh) - dl_dq;
        let qdd = (q(t + hh) - 2.0 * q(t) + q(t - hh)) / (hh * hh);
        (q(t), qdd, tau)
    }
}

fn setup(g: f64) -> (Truth, Link, Payload) {
    let truth = Truth {
        i: 0.2,
        m_dc: 0.6,
        l: 0.5,
        g,
        m_p: 1.3,
        i_p: 0.02,
    };
    let p = LinkParams::new(
        truth.i as f32,
        truth.m_dc as f32,
        truth.l as f32,
        truth.g as f32,
    )
    .unwrap();
    let payload = Payload::new(truth.m_p as f32, truth.i_p as f32).unwrap();
    (truth, Link::new(p).unwrap(), payload)
}

#[test]
fn model_7_matches_euler_lagrange() {
    let (truth, link, payload) = setup(9.81);
    for k in 0..40 {
        let (q, qdd, tau_ref) = truth.tau_at(0.137 * k as f64);
        let tau = link.tau(q as f32, qdd as f32, &payload).unwrap();
        assert!(
            (f64::from(tau) - tau_ref).abs() < 2e-3 * (1.0 + tau_ref.abs()),
            "q {q}: tau {tau} vs {tau_ref}"
        );
        let qdd_back = link.qdd(q as f32, tau_ref as f32, &payload).unwrap();
        assert!((f64::from(qdd_back) - qdd).abs() < 1e-2 * (1.0 + qdd.abs()));
    }
}

#[test]
fn regressor_rows_reproduce_the_torque() {
    for g in [9.81, 0.0] {
        let (truth, link, payload) = setup(g);
        for k in 0..40 {
            let (q, qdd, tau_ref) = truth.tau_at(0.21 * k as f64);
            let (q32, qdd32, tau32) = (q as f32, qdd as f32, tau_ref as f32);
            let tol = 2e-3 * (1.0 + tau_ref.abs());
            // (8): Y_p (m_p, I_p) = tau_p.
            let (phi, y) = payload_sample(&link, q32, qdd32, tau32).unwrap();
            let lhs = f64::from(phi.dot(&payload.rho_p()));
            assert!((lhs - f64::from(y)).abs() < tol, "(8) at g = {g}");
            // (11): Y rho = tau.
            let (phi, y) = all_unknown_sample(&link, q32, qdd32, tau32).unwrap();
            let rho = link.rho(&payload).unwrap();
            assert!(
                (f64::from(phi.dot(&rho)) - f64::from(y)).abs() < tol,
                "(11)"
            );
            // Y' rho' = tau and its first column is l * second + l^2 * third.
            let yp = link.y_prime(q32, qdd32).unwrap();
            let rho_p = link.rho_prime(&payload).unwrap();
            assert!(
                (f64::from(yp.dot(&rho_p.transpose())) - tau_ref).abs() < tol,
                "Y'"
            );
            let l = truth.l as f32;
            assert!((yp[0] - (l * yp[1] + l * l * yp[2])).abs() < 1e-4 * (1.0 + yp[0].abs()));
            if g == 0.0 {
                // (10): qdd (I_p + m_p l^2) = tau - I qdd, and Y_p^0 has proportional columns.
                let (phi, y) = horizontal_sample(&link, qdd32, tau32).unwrap();
                let rho0 = link.rho_p0(&payload).unwrap();
                assert!((f64::from(phi.x * rho0) - f64::from(y)).abs() < tol, "(10)");
                let y0 = link.y_p0(qdd32).unwrap();
                assert!((y0[0] - l * l * y0[1]).abs() < 1e-6 * (1.0 + y0[0].abs()));
            }
        }
    }
}

#[test]
fn energy_is_conserved_without_torque() {
    // Integrate (7) with tau = 0 using the module's forward dynamics (RK4) and watch T + U.
    let (_, link, payload) = setup(9.81);
    let (mut q, mut qd) = (1.2f32, 0.0f32);
    let e0 = link.energy(q, qd, &payload).unwrap();
    let h = 1e-3f32;
    for _ in 0..3000 {
        let f = |q: f32, qd: f32| (qd, link.qdd(q, 0.0, &payload).unwrap());
        let k1 = f(q, qd);
        let k2 = f(q + 0.5 * h * k1.0, qd + 0.5 * h * k1.1);
        let k3 = f(q + 0.5 * h * k2.0, qd + 0.5 * h * k2.1);
        let k4 = f(q + h * k3.0, qd + h * k3.1);
        q += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        qd += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }
    let e1 = link.energy(q, qd, &payload).unwrap();
    assert!((e1 - e0).abs() < 1e-3 * e0.abs(), "{e0} -> {e1}");
}
