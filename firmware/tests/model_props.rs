//! Property tests of the firmware's closed-form models (RRP arm, Ex. 1; RP arm on the guide,
//! Ex. 3) over random valid parameters and states, against independent f64 references:
//! - the RRP arm rebuilt from the DH table (homogeneous transforms, COM positions, COM and
//!   angular-velocity Jacobians by central differences), M from the kinetic energy, c from
//!   Lagrange's equations (differences of that M), U from the COM heights;
//! - the RP arm rebuilt from its geometry (COM position, constraint function h);
//! - the constrained dynamics solved as the KKT system [M A^T; A 0] with nalgebra's LU;
//! - finite differences of the firmware's own functions where the property is a calculus
//!   identity (Mdot - 2C skew, Gdot u = dG/dt u).
use firmware::model::rp::{RpArm, RpParams, Q2_MIN};
use firmware::model::rrp::{EquilibriumKind, RrpArm, RrpParams};
use firmware::ModelError;
use nalgebra::{Matrix2, Matrix3, Matrix4, SMatrix, SVector, Vector2, Vector3, Vector4};
use proptest::prelude::*;

type V3 = Vector3<f64>;
type V2 = Vector2<f64>;

// ---------------------------------------------------------------- generic f64 helpers

/// Central-difference Jacobian of `f` at `x`.
fn fd_jacobian<const N: usize, const M: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, M>,
    x: &SVector<f64, N>,
    h: f64,
) -> SMatrix<f64, M, N> {
    let mut j = SMatrix::<f64, M, N>::zeros();
    for k in 0..N {
        let mut xp = *x;
        let mut xm = *x;
        xp[k] += h;
        xm[k] -= h;
        j.set_column(k, &((f(&xp) - f(&xm)) / (2.0 * h)));
    }
    j
}

/// Central-difference gradient of a scalar `f` at `x`.
fn fd_grad<const N: usize>(
    f: impl Fn(&SVector<f64, N>) -> f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    fd_jacobian(|y| SVector::<f64, 1>::new(f(y)), x, h).transpose()
}

/// Coriolis/centrifugal vector from Lagrange's equations for T = qd^T M(q) qd / 2:
/// c = Mdot qd - grad_q(T), with dM/dq_k by central differences of `m`.
fn lagrange_c<const N: usize>(
    m: impl Fn(&SVector<f64, N>) -> SMatrix<f64, N, N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> SVector<f64, N> {
    let h = 1e-4;
    let mut m_dot = SMatrix::<f64, N, N>::zeros();
    let mut grad_t = SVector::<f64, N>::zeros();
    for k in 0..N {
        let mut qp = *q;
        let mut qm = *q;
        qp[k] += h;
        qm[k] -= h;
        let dmk = (m(&qp) - m(&qm)) / (2.0 * h);
        m_dot += dmk * qd[k];
        grad_t[k] = 0.5 * qd.dot(&(dmk * qd));
    }
    m_dot * qd - grad_t
}

/// `|a - b| <= tol * (scale + 1e-3)`, entry by entry; `scale` is the size of the quantity.
fn assert_close<const R: usize, const C: usize>(
    what: &str,
    a: &SMatrix<f64, R, C>,
    b: &SMatrix<f64, R, C>,
    scale: f64,
    tol: f64,
) -> Result<(), TestCaseError> {
    let err = (a - b).amax();
    prop_assert!(
        err <= tol * (scale + 1e-3),
        "{what}: |a - b| = {err:e} > {tol:e} * {scale:e}\n a = {a}\n b = {b}"
    );
    Ok(())
}

fn close(what: &str, a: f64, b: f64, scale: f64, tol: f64) -> Result<(), TestCaseError> {
    assert_close(
        what,
        &SVector::<f64, 1>::new(a),
        &SVector::<f64, 1>::new(b),
        scale,
        tol,
    )
}

fn f64v<const N: usize>(v: &SVector<f32, N>) -> SVector<f64, N> {
    v.cast::<f64>()
}

fn f32v<const N: usize>(v: &SVector<f64, N>) -> SVector<f32, N> {
    v.map(|x| x as f32)
}

/// A parameter's name, an accessor to it, and whether it must be > 0 (else >= 0 or any sign).
type Field<P> = (&'static str, fn(&mut P) -> &mut f32, bool);

/// Relative tolerance of f32 closed forms against f64 references.
const TOL32: f64 = 2e-4;

// ---------------------------------------------------------------- RRP reference (Ex. 1)

/// Denavit-Hartenberg homogeneous transform.
fn dh(a: f64, alpha: f64, d: f64, theta: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        a * ct,
        st,
        ct * ca,
        -ct * sa,
        a * st,
        0.0,
        sa,
        ca,
        d,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// The RRP arm rebuilt from Table 1 and the link data, in f64, with inertia tensors that
/// have arbitrary off-plane entries (they must not matter).
struct RrpRef {
    p: RrpParams,
    /// Local inertia tensors diag(Ixx, Iyy, Izz) of links 1..3.
    inertia: [Matrix3<f64>; 3],
}

impl RrpRef {
    fn new(p: RrpParams, off_plane: [f64; 6]) -> Self {
        let f = |x: f32| x as f64;
        Self {
            p,
            inertia: [
                Matrix3::from_diagonal(&V3::new(off_plane[0], off_plane[1], f(p.ic1))),
                Matrix3::from_diagonal(&V3::new(off_plane[2], f(p.ic2), off_plane[3])),
                Matrix3::from_diagonal(&V3::new(off_plane[4], f(p.ic3), off_plane[5])),
            ],
        }
    }

    /// World transforms of DH frames 1, 2, 3.
    fn frames(&self, q: &V3) -> [Matrix4<f64>; 3] {
        let l = self.p.l as f64;
        let a1 = dh(l, 0.0, 0.0, q[0]);
        let a2 = dh(0.0, std::f64::consts::FRAC_PI_2, 0.0, q[1]);
        let a3 = dh(0.0, 0.0, q[2], 0.0);
        let t1 = a1;
        let t2 = t1 * a2;
        let t3 = t2 * a3;
        [t1, t2, t3]
    }

    /// World positions of the three link COMs.
    fn coms(&self, q: &V3) -> [V3; 3] {
        let p = &self.p;
        let local = [
            Vector4::new(p.dc1 as f64 - p.l as f64, 0.0, 0.0, 1.0),
            Vector4::new(0.0, 0.0, -(p.dc2 as f64), 1.0),
            Vector4::new(0.0, 0.0, -(p.dc3 as f64), 1.0),
        ];
        let t = self.frames(q);
        [0, 1, 2].map(|i| (t[i] * local[i]).xyz())
    }

    fn masses(&self) -> [f64; 3] {
        [self.p.m1 as f64, self.p.m2 as f64, self.p.m3 as f64]
    }

    /// M from T = sum_i (m_i |Jv_i qd|^2 + (Jw_i qd)^T R_i I_i R_i^T (Jw_i qd)) / 2.
    fn m(&self, q: &V3) -> Matrix3<f64> {
        let h = 1e-6;
        let mut m = Matrix3::zeros();
        for i in 0..3 {
            let jv = fd_jacobian(|x| self.coms(x)[i], q, h);
            // Angular velocity Jacobian: column k = vee(dR/dq_k R^T).
            let r = self.frames(q)[i].fixed_view::<3, 3>(0, 0).into_owned();
            let mut jw = Matrix3::zeros();
            for k in 0..3 {
                let mut qp = *q;
                let mut qm = *q;
                qp[k] += h;
                qm[k] -= h;
                let rp = self.frames(&qp)[i].fixed_view::<3, 3>(0, 0).into_owned();
                let rm = self.frames(&qm)[i].fixed_view::<3, 3>(0, 0).into_owned();
                let w = (rp - rm) / (2.0 * h) * r.transpose();
                jw.set_column(k, &V3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]));
            }
            let iw = r * self.inertia[i] * r.transpose();
            m += jv.transpose() * jv * self.masses()[i] + jw.transpose() * iw * jw;
        }
        m
    }

    /// U = sum_i m_i g0 y_ci.
    fn u(&self, q: &V3) -> f64 {
        let c = self.coms(q);
        let g0 = self.p.g0 as f64;
        (0..3).map(|i| self.masses()[i] * g0 * c[i][1]).sum()
    }

    /// P = (x, y) of the origin of DH frame 3.
    fn k(&self, q: &V3) -> V2 {
        let t = self.frames(q)[2];
        V2::new(t[(0, 3)], t[(1, 3)])
    }
}

fn rrp_params() -> impl Strategy<Value = RrpParams> {
    (
        (0.1f32..2.0, 0.1f32..20.0, 0.1f32..10.0, 0.1f32..10.0),
        (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0),
        (0.01f32..2.0, 0.01f32..2.0, 0.01f32..2.0, 0.0f32..20.0),
    )
        .prop_map(
            |((l, m1, m2, m3), (dc1, dc2, dc3), (ic1, ic2, ic3, g0))| RrpParams {
                l,
                m1,
                m2,
                m3,
                dc1,
                dc2,
                dc3,
                ic1,
                ic2,
                ic3,
                g0,
            },
        )
}

fn off_plane() -> impl Strategy<Value = [f64; 6]> {
    prop::array::uniform6(0.01f64..3.0)
}

fn rrp_q() -> impl Strategy<Value = Vector3<f32>> {
    (-3.2f32..3.2, -3.2f32..3.2, -2.0f32..2.0).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

fn vel3() -> impl Strategy<Value = Vector3<f32>> {
    (-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

/// Size of the inertia terms of the RRP arm (for relative tolerances).
fn rrp_m_scale(r: &RrpRef, q: &V3) -> f64 {
    r.m(q).amax()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn rrp_inertia_matches_dh_kinetic_energy_and_is_spd(p in rrp_params(), op in off_plane(), q in rrp_q()) {
        let arm = RrpArm::new(p).unwrap();
        let r = RrpRef::new(p, op);
        let qf = f64v(&q);
        let m = arm.m(&q).unwrap();
        prop_assert_eq!(m, m.transpose());
        let m64 = m.cast::<f64>();
        assert_close("M", &m64, &r.m(&qf), rrp_m_scale(&r, &qf), TOL32)?;
        prop_assert!(m64.cholesky().is_some(), "M not positive definite: {}", m64);
    }

    #[test]
    fn rrp_coriolis_matches_lagrange_and_christoffel(p in rrp_params(), op in off_plane(), q in rrp_q(), qd in vel3()) {
        let arm = RrpArm::new(p).unwrap();
        let r = RrpRef::new(p, op);
        let (qf, qdf) = (f64v(&q), f64v(&qd));
        let c = f64v(&arm.c(&q, &qd).unwrap());
        let scale = rrp_m_scale(&r, &qf) * qdf.norm_squared();
        assert_close("c vs Lagrange", &c, &lagrange_c(|x| r.m(x), &qf, &qdf), scale, 1e-3)?;
        let cm = arm.coriolis_matrix(&q, &qd).unwrap().cast::<f64>();
        assert_close("C qd vs c", &(cm * qdf), &c, scale, TOL32)?;
        // Mdot by central differences of the firmware's own M along qd, in f32.
        let h = 1e-2f32;
        let m_dot = (arm.m(&(q + qd * h)).unwrap() - arm.m(&(q - qd * h)).unwrap()).cast::<f64>()
            / (2.0 * h as f64);
        let n = m_dot - cm * 2.0;
        assert_close("Mdot - 2C skew", &n, &(-n.transpose()), rrp_m_scale(&r, &qf) * qdf.norm(), 2e-3)?;
    }

    #[test]
    fn rrp_gravity_is_gradient_of_potential(p in rrp_params(), op in off_plane(), q in rrp_q()) {
        let arm = RrpArm::new(p).unwrap();
        let r = RrpRef::new(p, op);
        let qf = f64v(&q);
        let g = f64v(&arm.g(&q).unwrap());
        let g_ref = fd_grad(|x| r.u(x), &qf, 1e-5);
        let scale = (p.g0 as f64) * (r.masses().iter().sum::<f64>()) * (1.0 + qf.z.abs() + p.l as f64);
        assert_close("g vs grad U", &g, &g_ref, scale, TOL32)?;
        close("U", arm.u(&q).unwrap() as f64, r.u(&qf), scale, TOL32)?;
        let yg = arm.y_g(&q).unwrap().cast::<f64>();
        assert_close("Y_g rho_g", &(yg * f64v(&arm.rho_g())), &g, scale, TOL32)?;
        // Hessian against second differences of the reference potential.
        let hess_ref = fd_jacobian(|x| fd_grad(|y| r.u(y), x, 1e-4), &qf, 1e-4);
        let hess = arm.hessian_u(&q).unwrap().cast::<f64>();
        assert_close("Hessian of U", &hess, &hess_ref, scale, 1e-3)?;
        prop_assert_eq!(hess, hess.transpose());
    }

    #[test]
    fn rrp_kinematics_and_jacobian(p in rrp_params(), op in off_plane(), q in rrp_q()) {
        let arm = RrpArm::new(p).unwrap();
        let r = RrpRef::new(p, op);
        let qf = f64v(&q);
        let scale = p.l as f64 + qf.z.abs();
        assert_close("k", &f64v(&arm.k(&q).unwrap()), &r.k(&qf), scale, TOL32)?;
        let j_ref = fd_jacobian(|x| r.k(x), &qf, 1e-6);
        assert_close("J", &arm.j(&q).unwrap().cast::<f64>(), &j_ref, scale, TOL32)?;
    }

    #[test]
    fn rrp_equilibria_are_stationary_saddles(p in rrp_params(), op in off_plane()) {
        let arm = RrpArm::new(p).unwrap();
        let r = RrpRef::new(p, op);
        let eqs = arm.equilibria();
        let scale = (p.g0 as f64) * r.masses().iter().sum::<f64>() * (1.0 + p.l as f64 + 10.0);
        let mut seen = Vec::new();
        for e in &eqs {
            let qf = f64v(&e.q);
            assert_close("g(q_e)", &f64v(&arm.g(&e.q).unwrap()), &V3::zeros(), scale, TOL32)?;
            assert_close("grad U(q_e)", &fd_grad(|x| r.u(x), &qf, 1e-5), &V3::zeros(), scale, TOL32)?;
            let hess_ref = fd_jacobian(|x| fd_grad(|y| r.u(y), x, 1e-4), &qf, 1e-4);
            assert_close("Hessian(q_e)", &e.hessian.cast::<f64>(), &hess_ref, scale, 1e-3)?;
            // Eigenvalues: compare with f64 decomposition and check H v = lambda v there.
            let mut ev_ref: Vec<f64> = hess_ref.symmetric_eigenvalues().iter().copied().collect();
            ev_ref.sort_by(f64::total_cmp);
            assert_close("eigenvalues", &f64v(&e.eigenvalues), &V3::from_column_slice(&ev_ref), scale, 1e-3)?;
            prop_assert!(e.eigenvalues.x <= e.eigenvalues.y && e.eigenvalues.y <= e.eigenvalues.z);
            if p.g0 > 0.05 {
                prop_assert!(e.eigenvalues.x < 0.0 && e.eigenvalues.z > 0.0, "{:?}", e);
                prop_assert_eq!(e.kind, EquilibriumKind::Saddle);
            }
            seen.push(e.q);
        }
        // Four distinct configurations.
        for i in 0..4 {
            for j in 0..i {
                prop_assert!((seen[i] - seen[j]).amax() > 1.0);
            }
        }
    }

    #[test]
    fn rrp_q_m_holds_p_and_is_the_constrained_minimum(p in rrp_params(), op in off_plane(), k in 5.0f32..50.0, sign in prop::bool::ANY) {
        // The seed's regime: m1 >> max(m2, m3), |px| >> L.
        let p = RrpParams { m1: 5.0 * p.m2.max(p.m3) + p.m1, dc1: p.dc1.max(0.1), g0: p.g0.max(1.0), ..p };
        let arm = RrpArm::new(p).unwrap();
        let r = RrpRef::new(p, op);
        let px = if sign { k * p.l } else { -k * p.l };
        let qm = arm.q_m(px).unwrap();
        let qmf = f64v(&qm);
        let l = p.l as f64;
        assert_close("k(q_m)", &r.k(&qmf), &V2::new(px as f64, 0.0), l + (px as f64).abs(), 1e-6)?;
        // Link-1 COM at its lowest.
        close("s1(q_m)", qmf.x.sin(), -1.0, 1.0, 1e-6)?;
        // Exact constrained minimiser along the self-motion manifold through p0, by a dense
        // scan then golden-section search over q1 (for each q1: q3 = +|p0 - O1|, q1 + q2 from
        // the direction of p0 - O1).
        let pxf = px as f64;
        let on_manifold = |q1: f64, branch: f64| {
            let o1 = V2::new(l * q1.cos(), l * q1.sin());
            let v = V2::new(pxf, 0.0) - o1;
            let q3 = branch * v.norm();
            let q12 = (v.x / q3).atan2(-v.y / q3);
            V3::new(q1, q12 - q1, q3)
        };
        let u_at = |q1: f64| r.u(&on_manifold(q1, 1.0));
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..2000 {
            let q1 = -std::f64::consts::PI + i as f64 * std::f64::consts::TAU / 2000.0;
            let u = u_at(q1);
            if u < best.0 { best = (u, q1); }
        }
        let (mut a, mut b) = (best.1 - 0.01, best.1 + 0.01);
        let gr = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..80 {
            let c = b - gr * (b - a);
            let d = a + gr * (b - a);
            if u_at(c) < u_at(d) { b = d } else { a = c }
        }
        let q1_star = 0.5 * (a + b);
        // First-order offset of the true minimiser from q_m (see RrpArm::q_m).
        let (m2, m3) = (p.m2 as f64, p.m3 as f64);
        let kk = m2 * p.dc2 as f64 + m3 * p.dc3 as f64;
        let aa = p.m1 as f64 * p.dc1 as f64 + m2 * l;
        let rr = (l * l + pxf * pxf).sqrt();
        let bound = 2.0 * kk / aa * (l / rr).powi(2) + 1e-4;
        let dq1 = (q1_star - qmf.x + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        prop_assert!(dq1.abs() <= bound, "q1* = {q1_star}, q_m1 = {}, bound {bound}", qmf.x);
        // U at q_m is within second order of the minimum.
        let u_star = best.0.min(u_at(q1_star));
        // (Evaluated on the manifold at q_m's q1: the f32 rounding of q_m itself moves P by ~1e-7 m.)
        let u_m = u_at(qmf.x);
        prop_assert!(u_m <= u_star + aa * p.g0 as f64 * (1e-9 + bound * bound), "U(q_m) = {u_m}, U* = {u_star}, dq1 = {dq1}, bound = {bound}");
        // The other branch q3 = -sqrt(L^2 + px^2) is higher by 2 g0 (m2 dc2 + m3 dc3) L / r.
        let du = r.u(&on_manifold(qmf.x, -1.0)) - u_m;
        close("U(q3 < 0) - U(q_m)", du, 2.0 * p.g0 as f64 * kk * l / rr, aa * p.g0 as f64, 1e-6)?;
    }

    #[test]
    fn rrp_bad_states_give_typed_errors_never_nan(p in rrp_params(), q in rrp_q(), qd in vel3(), which in 0usize..3, bad in prop::sample::select(vec![f32::NAN, f32::INFINITY, f32::NEG_INFINITY])) {
        let arm = RrpArm::new(p).unwrap();
        let mut qb = q;
        qb[which] = bad;
        let mut qdb = qd;
        qdb[which] = bad;
        let nonfinite = |r: Result<(), ModelError>| matches!(r, Err(ModelError::NonFiniteState { .. }));
        prop_assert!(nonfinite(arm.m(&qb).map(|_| ())));
        prop_assert!(nonfinite(arm.c(&qb, &qd).map(|_| ())));
        prop_assert!(nonfinite(arm.c(&q, &qdb).map(|_| ())));
        prop_assert!(nonfinite(arm.coriolis_matrix(&q, &qdb).map(|_| ())));
        prop_assert!(nonfinite(arm.g(&qb).map(|_| ())));
        prop_assert!(nonfinite(arm.u(&qb).map(|_| ())));
        prop_assert!(nonfinite(arm.y_g(&qb).map(|_| ())));
        prop_assert!(nonfinite(arm.k(&qb).map(|_| ())));
        prop_assert!(nonfinite(arm.j(&qb).map(|_| ())));
        prop_assert!(nonfinite(arm.hessian_u(&qb).map(|_| ())));
        prop_assert!(nonfinite(arm.q_m(bad).map(|_| ())));
    }

    #[test]
    fn rrp_huge_finite_states_never_give_nan(p in rrp_params(), q in rrp_q(), qd in vel3(), e1 in -38i32..38, e2 in -38i32..38) {
        let arm = RrpArm::new(p).unwrap();
        let q = Vector3::new(q.x * 10f32.powi(e1 / 4), q.y, q.z * 10f32.powi(e1));
        let qd = qd * 10f32.powi(e2);
        let ok_or_err = |v: Result<Vec<f32>, ModelError>| match v {
            Ok(v) => v.iter().all(|x| x.is_finite()),
            Err(_) => true,
        };
        prop_assert!(ok_or_err(arm.m(&q).map(|m| m.iter().copied().collect())));
        prop_assert!(ok_or_err(arm.c(&q, &qd).map(|m| m.iter().copied().collect())));
        prop_assert!(ok_or_err(arm.coriolis_matrix(&q, &qd).map(|m| m.iter().copied().collect())));
        prop_assert!(ok_or_err(arm.g(&q).map(|m| m.iter().copied().collect())));
        prop_assert!(ok_or_err(arm.u(&q).map(|u| vec![u])));
        prop_assert!(ok_or_err(arm.j(&q).map(|m| m.iter().copied().collect())));
        prop_assert!(ok_or_err(arm.hessian_u(&q).map(|m| m.iter().copied().collect())));
        prop_assert!(ok_or_err(arm.q_m(q.z).map(|m| m.iter().copied().collect())));
    }
}

#[test]
fn rrp_bad_params_name_the_field() {
    let fields: [Field<RrpParams>; 11] = [
        ("L", |p| &mut p.l, true),
        ("m1", |p| &mut p.m1, true),
        ("m2", |p| &mut p.m2, true),
        ("m3", |p| &mut p.m3, true),
        ("dc1", |p| &mut p.dc1, false),
        ("dc2", |p| &mut p.dc2, false),
        ("dc3", |p| &mut p.dc3, false),
        ("Ic1", |p| &mut p.ic1, true),
        ("Ic2", |p| &mut p.ic2, true),
        ("Ic3", |p| &mut p.ic3, true),
        ("g0", |p| &mut p.g0, false),
    ];
    assert!(RrpArm::new(RrpParams::default()).is_ok());
    for (name, field, strictly_positive) in fields {
        let mut bad_values = vec![f32::NAN, f32::INFINITY, -1.0, 2e6];
        if strictly_positive {
            bad_values.push(0.0);
        } else {
            let mut p = RrpParams::default();
            *field(&mut p) = 0.0;
            assert!(RrpArm::new(p).is_ok(), "{name} = 0 must be accepted");
        }
        for v in bad_values {
            let mut p = RrpParams::default();
            *field(&mut p) = v;
            match RrpArm::new(p) {
                Err(ModelError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{name} = {v}: {other:?}"),
            }
        }
    }
}

#[test]
fn rrp_without_gravity_equilibria_are_degenerate() {
    let arm = RrpArm::new(RrpParams {
        g0: 0.0,
        ..RrpParams::default()
    })
    .unwrap();
    for e in arm.equilibria() {
        assert_eq!(e.kind, EquilibriumKind::Degenerate);
        assert_eq!(e.eigenvalues, Vector3::zeros());
    }
}

// ---------------------------------------------------------------- RP reference (Ex. 3)

/// The RP arm rebuilt from its geometry, in f64.
struct RpRef {
    p: RpParams,
}

impl RpRef {
    fn f(x: f32) -> f64 {
        x as f64
    }

    /// Link-2 COM (q2 - d)(cos q1, sin q1).
    fn com2(&self, q: &V2) -> V2 {
        let r = q.y - Self::f(self.p.d);
        V2::new(r * q.x.cos(), r * q.x.sin())
    }

    /// M from T = (I1 + I2) qd1^2 / 2 + m2 |Jv qd|^2 / 2 (link 2 turns with q1).
    fn m(&self, q: &V2) -> Matrix2<f64> {
        let jv = fd_jacobian(|x| self.com2(x), q, 1e-6);
        let jw = SMatrix::<f64, 1, 2>::new(1.0, 0.0);
        jw.transpose() * jw * (Self::f(self.p.i1) + Self::f(self.p.i2))
            + jv.transpose() * jv * Self::f(self.p.m2)
    }

    /// Guide x + y = L for the end-effector q2 (cos q1, sin q1).
    fn h(&self, q: &V2) -> f64 {
        q.y * q.x.cos() + q.y * q.x.sin() - Self::f(self.p.l)
    }

    fn a(&self, q: &V2) -> V2 {
        fd_grad(|x| self.h(x), q, 1e-6)
    }

    /// KKT solution (qdd, lambda) of [M A^T; A 0][qdd; -lambda] = [tau - c; -Adot qd].
    fn kkt(&self, q: &V2, qd: &V2, tau: &V2) -> (V2, f64) {
        let m = self.m(q);
        let c = lagrange_c(|x| self.m(x), q, qd);
        let a = self.a(q);
        let hh = 1e-5;
        let adot_qd = (self.a(&(q + qd * hh)) - self.a(&(q - qd * hh))).dot(qd) / (2.0 * hh);
        let k = Matrix3::new(
            m[(0, 0)],
            m[(0, 1)],
            a.x,
            m[(1, 0)],
            m[(1, 1)],
            a.y,
            a.x,
            a.y,
            0.0,
        );
        let rhs = V3::new(tau.x - c.x, tau.y - c.y, -adot_qd);
        let sol = k.lu().solve(&rhs).expect("KKT matrix is nonsingular");
        (V2::new(sol.x, sol.y), -sol.z)
    }
}

fn rp_params() -> impl Strategy<Value = RpParams> {
    (
        0.01f32..2.0,
        0.01f32..2.0,
        0.1f32..10.0,
        -0.5f32..0.5,
        0.2f32..3.0,
    )
        .prop_map(|(i1, i2, m2, d, l)| RpParams { i1, i2, m2, d, l })
}

/// A configuration on the guide: q1 with sin q1 + cos q1 >= 0.3, q2 = L / (sin q1 + cos q1).
fn rp_on_guide(p: &RpParams, t: f32) -> Vector2<f32> {
    // sin q1 + cos q1 = sqrt(2) sin(q1 + pi/4) >= 0.3 for q1 + pi/4 in [0.214, pi - 0.214].
    let q1 = -std::f32::consts::FRAC_PI_4 + 0.22 + t * (std::f32::consts::PI - 0.44);
    Vector2::new(q1, p.l / (q1.sin() + q1.cos()))
}

fn vel2() -> impl Strategy<Value = Vector2<f32>> {
    (-3.0f32..3.0, -3.0f32..3.0).prop_map(|(a, b)| Vector2::new(a, b))
}

/// Any configuration with |q2| well away from 0 (the identities hold off the guide too).
fn rp_q_any() -> impl Strategy<Value = Vector2<f32>> {
    (-3.2f32..3.2, 0.2f32..3.0, prop::bool::ANY)
        .prop_map(|(a, b, s)| Vector2::new(a, if s { b } else { -b }))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn rp_m_and_c_match_geometry(p in rp_params(), q in rp_q_any(), qd in vel2()) {
        let arm = RpArm::new(p).unwrap();
        let r = RpRef { p };
        let (qf, qdf) = (f64v(&q), f64v(&qd));
        let m = arm.m(&q).unwrap().cast::<f64>();
        let mref = r.m(&qf);
        assert_close("M", &m, &mref, mref.amax(), TOL32)?;
        prop_assert!(m.cholesky().is_some());
        let c = f64v(&arm.c(&q, &qd).unwrap());
        let scale = mref.amax() * qdf.norm_squared();
        assert_close("c", &c, &lagrange_c(|x| r.m(x), &qf, &qdf), scale, 1e-3)?;
        let cm = arm.coriolis_matrix(&q, &qd).unwrap().cast::<f64>();
        assert_close("C qd", &(cm * qdf), &c, scale, TOL32)?;
        let h = 1e-2f32;
        let m_dot = (arm.m(&(q + qd * h)).unwrap() - arm.m(&(q - qd * h)).unwrap()).cast::<f64>() / (2.0 * h as f64);
        let n = m_dot - cm * 2.0;
        assert_close("Mdot - 2C skew", &n, &(-n.transpose()), mref.amax() * qdf.norm(), 2e-3)?;
    }

    #[test]
    fn rp_constraint_and_inverse_columns(p in rp_params(), q in rp_q_any()) {
        let arm = RpArm::new(p).unwrap();
        let r = RpRef { p };
        let qf = f64v(&q);
        close("h", arm.h(&q).unwrap() as f64, r.h(&qf), 1.0 + qf.y.abs(), TOL32)?;
        let a_ref = r.a(&qf);
        let a = arm.a(&q).unwrap().transpose().cast::<f64>();
        assert_close("A = dh/dq", &a, &a_ref, 1.0 + qf.y.abs(), TOL32)?;
        let d = arm.d(&q).unwrap().transpose().cast::<f64>();
        let e = f64v(&arm.e(&q).unwrap());
        let g = f64v(&arm.g(&q).unwrap());
        let s = 1.0 + qf.y.abs() + 1.0 / qf.y.abs();
        close("A G = 0", a_ref.dot(&g), 0.0, s, TOL32)?;
        close("A E = 1", a_ref.dot(&e), 1.0, s, TOL32)?;
        close("D G = 1", d.dot(&g), 1.0, s, TOL32)?;
        close("D E = 0", d.dot(&e), 0.0, s, TOL32)?;
        // Reduced inertia G^T M G against the reference M (the corrected form).
        let rm = g.dot(&(r.m(&qf) * g));
        close("G^T M G", arm.reduced_inertia(&q).unwrap() as f64, rm, rm, TOL32)?;
        prop_assert!(rm > 0.0);
    }

    #[test]
    fn rp_gdot_u_is_time_derivative_of_g(p in rp_params(), q in rp_q_any(), qd in vel2(), u in -3.0f32..3.0) {
        let arm = RpArm::new(p).unwrap();
        // Central difference along qd with a fixed displacement |dq| = 1e-3 (a step in time
        // of 1e-3 s would move q by a few ulp when |qd| is small, and the f32 difference would
        // be rounding noise): dG/dt = |qd| (G(q + e h) - G(q - e h)) / 2h, e = qd / |qd|.
        let speed = qd.norm();
        prop_assume!(speed > 1e-6);
        let h = 1e-3f32;
        let e = qd / speed;
        let dg = (arm.g(&(q + e * h)).unwrap() - arm.g(&(q - e * h)).unwrap()).cast::<f64>()
            * (speed as f64 / (2.0 * h as f64));
        let expected = dg * u as f64;
        let got = f64v(&arm.gdot_u(&q, &qd, u).unwrap());
        let scale = f64v(&qd).norm() * (u.abs() as f64) * (1.0 + 1.0 / (q.y.abs() as f64).powi(2));
        assert_close("Gdot u", &got, &expected, scale, 2e-3)?;
    }

    #[test]
    fn rp_reduced_dynamics_match_kkt(p in rp_params(), t in 0.0f32..1.0, u in -3.0f32..3.0, tau in vel2()) {
        let arm = RpArm::new(p).unwrap();
        let r = RpRef { p };
        let q = rp_on_guide(&p, t);
        // A velocity tangent to the guide: qd in ker A (from the reference A).
        let a_ref = r.a(&f64v(&q));
        let qdf = V2::new(-a_ref.y, a_ref.x) / a_ref.norm() * u as f64;
        let qd = f32v(&qdf);
        let qf = f64v(&q);
        let (qdd_ref, lambda_ref) = r.kkt(&qf, &qdf, &f64v(&tau));
        let scale = r.m(&qf).amax() * (1.0 + qdf.norm_squared() + qdd_ref.norm()) + f64v(&tau).norm();
        let lambda = arm.lambda(&q, &qd, &tau).unwrap() as f64;
        close("lambda (18) vs KKT", lambda, lambda_ref, scale, 1e-3)?;
        // (16)-(17): qdd = G udot + Gdot u with u = D qd.
        let un = arm.u(&q, &qd).unwrap();
        let udot = arm.udot(&q, &qd, &tau).unwrap();
        let qdd = f64v(&(arm.g(&q).unwrap() * udot + arm.gdot_u(&q, &qd, un).unwrap()));
        assert_close("G udot + Gdot u vs KKT qdd", &qdd, &qdd_ref, 1.0 + qdd_ref.norm(), 1e-3)?;
        let lam_acc = arm.lambda_from_accel(&q, &qd, &f32v(&qdd_ref), &tau).unwrap() as f64;
        close("lambda from accel", lam_acc, lambda_ref, scale, 1e-3)?;
    }

    #[test]
    fn rp_tau_d_keeps_u_and_zeroes_lambda(p in rp_params(), t in 0.0f32..1.0, u_d in -3.0f32..3.0) {
        let arm = RpArm::new(p).unwrap();
        let r = RpRef { p };
        let q1 = rp_on_guide(&p, t).x;
        let (q, qd) = arm.initial_state(q1, u_d).unwrap();
        let (qf, qdf) = (f64v(&q), f64v(&qd));
        // (20)-(22) against the reference constraint.
        close("h(q(0))", r.h(&qf), 0.0, 1.0 + qf.y.abs(), TOL32)?;
        close("A qd(0)", r.a(&qf).dot(&qdf), 0.0, 1.0 + qdf.norm() * (1.0 + qf.y.abs()), TOL32)?;
        close("D qd(0) = u_d", arm.u(&q, &qd).unwrap() as f64, u_d as f64, 1.0, TOL32)?;
        let tau_d = arm.tau_d(&q, &qd, u_d).unwrap();
        let (qdd_ref, lambda_ref) = r.kkt(&qf, &qdf, &f64v(&tau_d));
        let scale = r.m(&qf).amax() * (1.0 + qdf.norm_squared());
        close("lambda under tau_d", lambda_ref, 0.0, scale, 1e-3)?;
        // udot = 0: the KKT acceleration is the pure Gdot u_d term, i.e. D qdd + Ddot qd = 0;
        // check it as qdd = Gdot u_d.
        let expected = f64v(&arm.gdot_u(&q, &qd, u_d).unwrap());
        assert_close("qdd under tau_d", &qdd_ref, &expected, 1.0 + expected.norm(), 1e-3)?;
    }

    #[test]
    fn rp_tau_0_holds_still_with_lambda0(p in rp_params(), t in 0.0f32..1.0, lambda0 in 0.01f32..50.0) {
        let arm = RpArm::new(p).unwrap();
        let r = RpRef { p };
        let q = rp_on_guide(&p, t);
        let tau0 = arm.tau_0(&q, lambda0).unwrap();
        let (qdd, lambda) = r.kkt(&f64v(&q), &V2::zeros(), &f64v(&tau0));
        close("lambda(0)", lambda, lambda0 as f64, lambda0 as f64, 1e-3)?;
        assert_close("qdd(0)", &qdd, &V2::zeros(), (lambda0 as f64) / (p.m2.min(p.i1 + p.i2) as f64), 1e-3)?;
    }

    #[test]
    fn rp_refuses_off_guide_and_singular(p in rp_params(), q1 in -3.2f32..3.2, q in rp_q_any(), qd in vel2(), tiny in -0.9e-6f32..0.9e-6) {
        let arm = RpArm::new(p).unwrap();
        let sigma = q1.sin() + q1.cos();
        match arm.initial_state(q1, 1.0) {
            Err(ModelError::OffGuide { .. }) => prop_assert!(sigma <= 1e-6),
            Ok((q0, qd0)) => prop_assert!(sigma > -1e-6 && q0.iter().chain(qd0.iter()).all(|x| x.is_finite())),
            Err(ModelError::NonFiniteState { .. }) => prop_assert!(sigma.abs() < 1e-6),
            Err(e) => prop_assert!(false, "{e:?}"),
        }
        let qs = Vector2::new(q.x, tiny);
        let singular = |r: Result<(), ModelError>| matches!(r, Err(ModelError::Singular { .. }));
        prop_assert!(tiny.abs() < Q2_MIN);
        prop_assert!(singular(arm.e(&qs).map(|_| ())));
        prop_assert!(singular(arm.g(&qs).map(|_| ())));
        prop_assert!(singular(arm.gdot_u(&qs, &qd, 1.0).map(|_| ())));
        prop_assert!(singular(arm.reduced_inertia(&qs).map(|_| ())));
        prop_assert!(singular(arm.udot(&qs, &qd, &qd).map(|_| ())));
        prop_assert!(singular(arm.lambda(&qs, &qd, &qd).map(|_| ())));
        prop_assert!(singular(arm.lambda_from_accel(&qs, &qd, &qd, &qd).map(|_| ())));
        prop_assert!(singular(arm.tau_d(&qs, &qd, 1.0).map(|_| ())));
    }

    #[test]
    fn rp_bad_states_give_typed_errors(p in rp_params(), q in rp_q_any(), qd in vel2(), which in 0usize..2, bad in prop::sample::select(vec![f32::NAN, f32::INFINITY, f32::NEG_INFINITY])) {
        let arm = RpArm::new(p).unwrap();
        let mut qb = q;
        qb[which] = bad;
        let mut qdb = qd;
        qdb[which] = bad;
        let nf = |r: Result<(), ModelError>| matches!(r, Err(ModelError::NonFiniteState { .. }));
        prop_assert!(nf(arm.m(&qb).map(|_| ())));
        prop_assert!(nf(arm.c(&q, &qdb).map(|_| ())));
        prop_assert!(nf(arm.h(&qb).map(|_| ())));
        prop_assert!(nf(arm.a(&qb).map(|_| ())));
        prop_assert!(nf(arm.d(&qb).map(|_| ())));
        prop_assert!(nf(arm.e(&qb).map(|_| ())));
        prop_assert!(nf(arm.g(&qb).map(|_| ())));
        prop_assert!(nf(arm.u(&q, &qdb).map(|_| ())));
        prop_assert!(nf(arm.gdot_u(&q, &qd, bad).map(|_| ())));
        prop_assert!(nf(arm.reduced_inertia(&qb).map(|_| ())));
        prop_assert!(nf(arm.udot(&q, &qd, &qdb).map(|_| ())));
        prop_assert!(nf(arm.lambda(&q, &qdb, &qd).map(|_| ())));
        prop_assert!(nf(arm.lambda_from_accel(&q, &qd, &qdb, &qd).map(|_| ())));
        prop_assert!(nf(arm.tau_d(&q, &qd, bad).map(|_| ())));
        prop_assert!(nf(arm.initial_state(bad, 1.0).map(|_| ())));
        prop_assert!(nf(arm.initial_state(0.3, bad).map(|_| ())));
        prop_assert!(nf(arm.tau_0(&q, bad).map(|_| ())));
    }

    #[test]
    fn rp_huge_finite_states_never_give_nan(p in rp_params(), q in rp_q_any(), qd in vel2(), e1 in -30i32..38, e2 in -38i32..38) {
        let arm = RpArm::new(p).unwrap();
        let q = Vector2::new(q.x, q.y * 10f32.powi(e1));
        let qd = qd * 10f32.powi(e2);
        let fin = |v: Result<Vec<f32>, ModelError>| v.map_or(true, |v| v.iter().all(|x| x.is_finite()));
        prop_assert!(fin(arm.m(&q).map(|m| m.iter().copied().collect())));
        prop_assert!(fin(arm.c(&q, &qd).map(|m| m.iter().copied().collect())));
        prop_assert!(fin(arm.e(&q).map(|m| m.iter().copied().collect())));
        prop_assert!(fin(arm.g(&q).map(|m| m.iter().copied().collect())));
        prop_assert!(fin(arm.gdot_u(&q, &qd, qd.x).map(|m| m.iter().copied().collect())));
        prop_assert!(fin(arm.reduced_inertia(&q).map(|x| vec![x])));
        prop_assert!(fin(arm.udot(&q, &qd, &qd).map(|x| vec![x])));
        prop_assert!(fin(arm.lambda(&q, &qd, &qd).map(|x| vec![x])));
        prop_assert!(fin(arm.tau_d(&q, &qd, qd.y).map(|m| m.iter().copied().collect())));
        prop_assert!(fin(arm.initial_state(q.x, qd.x).map(|(a, b)| a.iter().chain(b.iter()).copied().collect())));
    }
}

#[test]
fn rp_bad_params_name_the_field() {
    let fields: [Field<RpParams>; 5] = [
        ("I1", |p| &mut p.i1, true),
        ("I2", |p| &mut p.i2, true),
        ("m2", |p| &mut p.m2, true),
        ("d", |p| &mut p.d, false),
        ("L", |p| &mut p.l, true),
    ];
    assert!(RpArm::new(RpParams::default()).is_ok());
    for (name, field, positive) in fields {
        let mut bad = vec![f32::NAN, f32::NEG_INFINITY, 2e6];
        if positive {
            bad.extend([0.0, -1.0]);
        } else {
            let mut p = RpParams::default();
            *field(&mut p) = -0.3;
            assert!(RpArm::new(p).is_ok(), "{name} < 0 is allowed");
        }
        for v in bad {
            let mut p = RpParams::default();
            *field(&mut p) = v;
            match RpArm::new(p) {
                Err(ModelError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{name} = {v}: {other:?}"),
            }
        }
    }
}
