//! Generic serial-chain rigid-body model in f64: standard Denavit-Hartenberg kinematics, inertia
//! matrix from per-link Jacobians, bias forces from recursive Newton-Euler, energies.
//!
//! Conventions (standard DH, as in the seed's Table 1): the homogeneous transform of row i is
//! `A_i = RotZ(theta_i) TransZ(d_i) TransX(a_i) RotX(alpha_i)`, joint i acts about (revolute,
//! `theta_i = q_i + theta`) or along (prismatic, `d_i = q_i + d`) the axis `z_{i-1}`. Each link
//! carries a [`Body`] (mass, centre of mass and barycentric inertia, both in link frame i).
//! Everything is fixed-size: no heap allocation anywhere in this module.
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::error::{check_finite, PlantError};

/// Kind of a joint: rotation about, or translation along, `z_{i-1}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Revolute joint: q is the angle `theta_i` minus the row's offset (rad).
    Revolute,
    /// Prismatic joint: q is the length `d_i` minus the row's offset (m).
    Prismatic,
}

/// One row of a standard DH table (seed, Table 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    /// Joint kind.
    pub kind: JointKind,
    /// Twist `alpha_i` about `x_i` (rad).
    pub alpha: f64,
    /// Length `a_i` along `x_i` (m).
    pub a: f64,
    /// Offset `d_i` along `z_{i-1}` (m); for a prismatic joint `d_i = q_i + d`.
    pub d: f64,
    /// Angle `theta_i` about `z_{i-1}` (rad); for a revolute joint `theta_i = q_i + theta`.
    pub theta: f64,
}

impl DhRow {
    /// A revolute row: `theta_i = q_i + theta`.
    pub fn revolute(alpha: f64, a: f64, d: f64, theta: f64) -> Self {
        Self {
            kind: JointKind::Revolute,
            alpha,
            a,
            d,
            theta,
        }
    }

    /// A prismatic row: `d_i = q_i + d`.
    pub fn prismatic(alpha: f64, a: f64, d: f64, theta: f64) -> Self {
        Self {
            kind: JointKind::Prismatic,
            alpha,
            a,
            d,
            theta,
        }
    }
}

/// Inertial data of one rigid body, expressed in its link frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Mass m_i (kg), >= 0.
    pub mass: f64,
    /// Centre of mass `^i r_ci` in link frame i (m).
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass in link frame i (kg m^2), symmetric PSD.
    pub inertia: Matrix3<f64>,
}

impl Body {
    /// A body with a diagonal barycentric inertia `diag(ixx, iyy, izz)`.
    pub fn diagonal(mass: f64, com: Vector3<f64>, ixx: f64, iyy: f64, izz: f64) -> Self {
        Self {
            mass,
            com,
            inertia: Matrix3::from_diagonal(&Vector3::new(ixx, iyy, izz)),
        }
    }

    /// The single rigid body made of `self` and `other` welded together (same frame): masses
    /// add, the COM is the mass-weighted mean, inertias move to the new COM by Steiner's theorem
    /// `I_c = sum_k I_k + m_k (|r_k|^2 E - r_k r_k^T)`, `r_k = com_k - com`.
    pub fn combine(&self, other: &Body) -> Body {
        let mass = self.mass + other.mass;
        let com = if mass > 0.0 {
            (self.com * self.mass + other.com * other.mass) / mass
        } else {
            (self.com + other.com) * 0.5
        };
        let steiner = |b: &Body| {
            let r = b.com - com;
            b.inertia + (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * b.mass
        };
        Body {
            mass,
            com,
            inertia: steiner(self) + steiner(other),
        }
    }

    fn validate(&self, link: usize) -> Result<(), PlantError> {
        let bad = |what, value| PlantError::InvalidParameter {
            what,
            link: Some(link),
            value,
        };
        if !(self.mass.is_finite() && self.mass >= 0.0) {
            return Err(bad("mass", self.mass));
        }
        if let Some(&v) = self.com.iter().find(|x| !x.is_finite()) {
            return Err(bad("com", v));
        }
        if let Some(&v) = self.inertia.iter().find(|x| !x.is_finite()) {
            return Err(bad("inertia", v));
        }
        let asym = (self.inertia - self.inertia.transpose()).abs().max();
        if asym > 1e-12 * (1.0 + self.inertia.abs().max()) {
            return Err(bad("inertia (asymmetry)", asym));
        }
        let min_eig = self.inertia.symmetric_eigenvalues().min();
        if min_eig < -1e-12 * (1.0 + self.inertia.abs().max()) {
            return Err(bad("inertia (negative principal moment)", min_eig));
        }
        Ok(())
    }
}

/// Structure of an inertia tensor, found once at construction: `R I R^T` is `I` itself for an
/// isotropic tensor and `sum_k d_k r_k r_k^T` (columns r_k of R) for a diagonal one.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    /// `I = k E`.
    Isotropic(f64),
    /// `I = diag(d)`.
    Diagonal(Vector3<f64>),
    /// Anything else (symmetric).
    General,
}

impl Shape {
    fn of(i: &Matrix3<f64>) -> Self {
        let d = i.diagonal();
        if *i == Matrix3::from_diagonal(&d) {
            if d.x == d.y && d.y == d.z {
                Self::Isotropic(d.x)
            } else {
                Self::Diagonal(d)
            }
        } else {
            Self::General
        }
    }

    /// `R I R^T` of the tensor `i` of this shape, exactly symmetric.
    fn rotate(&self, r: &Matrix3<f64>, i: &Matrix3<f64>) -> Matrix3<f64> {
        match self {
            Self::Isotropic(_) => *i,
            Self::Diagonal(d) => {
                let e = |a: usize, b: usize| {
                    d.x * r[(a, 0)] * r[(b, 0)]
                        + d.y * r[(a, 1)] * r[(b, 1)]
                        + d.z * r[(a, 2)] * r[(b, 2)]
                };
                symmetric(e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2))
            }
            Self::General => {
                let ri = r * i;
                let e = |a: usize, b: usize| {
                    ri[(a, 0)] * r[(b, 0)] + ri[(a, 1)] * r[(b, 1)] + ri[(a, 2)] * r[(b, 2)]
                };
                symmetric(e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2))
            }
        }
    }
}

/// The symmetric 3 x 3 matrix with upper triangle `(xx, xy, xz; yy, yz; zz)`.
fn symmetric(xx: f64, xy: f64, xz: f64, yy: f64, yz: f64, zz: f64) -> Matrix3<f64> {
    #[rustfmt::skip]
    let m = Matrix3::new(
        xx, xy, xz,
        xy, yy, yz,
        xz, yz, zz,
    );
    m
}

/// One link of the chain: the DH row of the joint that moves it, and its body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// DH row i.
    pub dh: DhRow,
    /// Inertial data of link i in frame i.
    pub body: Body,
}

/// Stroke of a joint, `lower <= q <= upper` (rad or m); enforced by the plant as a hard stop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimit {
    /// Lower stop.
    pub lower: f64,
    /// Upper stop.
    pub upper: f64,
}

/// A validated serial chain of N links with gravity and a tool point.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain<const N: usize> {
    links: [Link; N],
    sin_alpha: [f64; N],
    cos_alpha: [f64; N],
    /// `(sin theta, cos theta)` of the constant angle of prismatic rows.
    fixed_theta: [(f64, f64); N],
    /// Whether joint i is revolute.
    revolute: [bool; N],
    /// Whether `o_i = o_{i-1}` for every q (revolute row with `a_i = d_i = 0`).
    coincident: [bool; N],
    /// Structure of each body's inertia tensor (for a cheaper `R I R^T`).
    shape: [Shape; N],
    gravity: Vector3<f64>,
    tool: Vector3<f64>,
    limits: [Option<JointLimit>; N],
}

impl<const N: usize> Chain<N> {
    /// Builds a chain from its links, the gravity acceleration vector `^0 g` in frame 0
    /// (m/s^2, e.g. `(0, -g0, 0)` in the seed's Ex. 1) and the tool point in frame N (m).
    pub fn new(
        links: [Link; N],
        gravity: Vector3<f64>,
        tool: Vector3<f64>,
    ) -> Result<Self, PlantError> {
        for (i, l) in links.iter().enumerate() {
            for (what, value) in [
                ("alpha", l.dh.alpha),
                ("a", l.dh.a),
                ("d", l.dh.d),
                ("theta", l.dh.theta),
            ] {
                if !value.is_finite() {
                    return Err(PlantError::InvalidParameter {
                        what,
                        link: Some(i),
                        value,
                    });
                }
            }
            l.body.validate(i)?;
        }
        check_finite("gravity", gravity.iter())?;
        check_finite("tool point", tool.iter())?;
        Ok(Self {
            links,
            sin_alpha: links.map(|l| l.dh.alpha.sin()),
            cos_alpha: links.map(|l| l.dh.alpha.cos()),
            fixed_theta: links.map(|l| l.dh.theta.sin_cos()),
            revolute: links.map(|l| l.dh.kind == JointKind::Revolute),
            coincident: links
                .map(|l| l.dh.kind == JointKind::Revolute && l.dh.a == 0.0 && l.dh.d == 0.0),
            shape: links.map(|l| Shape::of(&l.body.inertia)),
            gravity,
            tool,
            limits: [None; N],
        })
    }

    /// Sets the joint strokes (hard stops enforced by [`super::Plant`]).
    pub fn with_limits(mut self, limits: [Option<JointLimit>; N]) -> Result<Self, PlantError> {
        for (i, l) in limits.iter().enumerate() {
            if let Some(l) = l {
                if !(l.lower.is_finite() && l.upper.is_finite() && l.lower < l.upper) {
                    return Err(PlantError::InvalidParameter {
                        what: "joint limit (need finite lower < upper)",
                        link: Some(i),
                        value: l.upper - l.lower,
                    });
                }
            }
        }
        self.limits = limits;
        Ok(self)
    }

    /// The links.
    pub fn links(&self) -> &[Link; N] {
        &self.links
    }

    /// Gravity acceleration `^0 g` in frame 0 (m/s^2).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Tool point in frame N (m).
    pub fn tool(&self) -> Vector3<f64> {
        self.tool
    }

    /// Joint strokes.
    pub fn limits(&self) -> &[Option<JointLimit>; N] {
        &self.limits
    }

    /// Kinematics at configuration q (forward kinematics of every frame, world COMs and
    /// inertias); all configuration-dependent quantities are methods of the returned [`Pose`].
    pub fn at(&self, q: &SVector<f64, N>) -> Result<Pose<'_, N>, PlantError> {
        check_finite("joint position q", q.iter())?;
        Ok(self.pose_unchecked(q))
    }

    /// Forward kinematics without the finiteness check (the caller guarantees finite q).
    pub(crate) fn pose_unchecked(&self, q: &SVector<f64, N>) -> Pose<'_, N> {
        let mut pose = self.frames_unchecked(q);
        pose.add_inertia();
        pose
    }

    /// Frames and tool only (no COMs or world inertias): enough for the tool position, its
    /// Jacobian and the constraint; [`Pose::add_inertia`] adds the rest for the dynamics.
    ///
    /// One pass down the chain: `R_i = R_{i-1} RotZ(theta_i) RotX(alpha_i)` as column
    /// combinations (sin/cos of each joint angle once, of the constant angles never) and
    /// `o_i = o_{i-1} + a_i x_i + d_i z_{i-1}`.
    pub(crate) fn frames_unchecked(&self, q: &SVector<f64, N>) -> Pose<'_, N> {
        let mut pose = Pose {
            chain: self,
            axis: [Vector3::z(); N],
            axis_origin: [Vector3::zeros(); N],
            origin: [Vector3::zeros(); N],
            rot: [Matrix3::identity(); N],
            com: [Vector3::zeros(); N],
            inertia: [Matrix3::zeros(); N],
            tool: self.tool,
            inertial: false,
        };
        // Columns x, y, z of the running rotation, and the running origin.
        let (mut x, mut y, mut z) = (Vector3::x(), Vector3::y(), Vector3::z());
        let mut org = Vector3::zeros();
        for i in 0..N {
            let link = &self.links[i];
            let ((st, ct), d) = match link.dh.kind {
                JointKind::Revolute => ((q[i] + link.dh.theta).sin_cos(), link.dh.d),
                JointKind::Prismatic => (self.fixed_theta[i], q[i] + link.dh.d),
            };
            let (sa, ca) = (self.sin_alpha[i], self.cos_alpha[i]);
            pose.axis[i] = z;
            pose.axis_origin[i] = org;
            // R RotZ(theta): x' = x c + y s, y' = y c - x s; then RotX(alpha) turns (y', z).
            let xn = x * ct + y * st;
            let yz = y * ct - x * st;
            let yn = yz * ca + z * sa;
            let zn = z * ca - yz * sa;
            org += xn * link.dh.a + z * d;
            (x, y, z) = (xn, yn, zn);
            pose.origin[i] = org;
            pose.rot[i] = Matrix3::from_columns(&[x, y, z]);
        }
        if N > 0 {
            pose.tool = org + x * self.tool.x + y * self.tool.y + z * self.tool.z;
        }
        pose
    }
}

/// Configuration-dependent quantities of a [`Chain`] at one q, all in frame 0.
#[derive(Debug, Clone)]
pub struct Pose<'a, const N: usize> {
    chain: &'a Chain<N>,
    /// Joint axis `z_{i-1}` of joint i (index i-1).
    axis: [Vector3<f64>; N],
    /// Origin `o_{i-1}` of the frame joint i acts in.
    axis_origin: [Vector3<f64>; N],
    /// Origin `o_i` of frame i.
    origin: [Vector3<f64>; N],
    /// Centre of mass of link i in frame 0.
    com: [Vector3<f64>; N],
    /// Barycentric inertia of link i in frame 0, `R_i I_i R_i^T`.
    inertia: [Matrix3<f64>; N],
    /// Rotation `R_i` of frame i.
    rot: [Matrix3<f64>; N],
    /// Tool point in frame 0.
    tool: Vector3<f64>,
    /// Whether `com` and `inertia` are filled in.
    inertial: bool,
}

/// Angular velocities/accelerations and COM accelerations of every link from the forward
/// Newton-Euler pass, and the tool acceleration.
struct Motion<const N: usize> {
    omega: [Vector3<f64>; N],
    omega_dot: [Vector3<f64>; N],
    a_com: [Vector3<f64>; N],
    a_tool: Vector3<f64>,
}

impl<const N: usize> Pose<'_, N> {
    /// Adds the world COMs `o_i + R_i ^i r_ci` and inertias `R_i I_i R_i^T` to kinematics-only
    /// frames (idempotent).
    pub(crate) fn add_inertia(&mut self) {
        if !self.inertial {
            for i in 0..N {
                let (body, rot) = (&self.chain.links[i].body, &self.rot[i]);
                self.com[i] = self.origin[i] + rot * body.com;
                self.inertia[i] = self.chain.shape[i].rotate(rot, &body.inertia);
            }
            self.inertial = true;
        }
    }

    fn is_revolute(&self, i: usize) -> bool {
        self.chain.revolute[i]
    }

    /// Column j of the linear Jacobian of a point p fixed to link i >= j.
    fn jv_column(&self, j: usize, p: &Vector3<f64>) -> Vector3<f64> {
        if self.is_revolute(j) {
            self.axis[j].cross(&(p - self.axis_origin[j]))
        } else {
            self.axis[j]
        }
    }

    /// Position of the tool point in frame 0 (m); for the RRP the seed's k(q) of (6).
    pub fn tool_position(&self) -> Vector3<f64> {
        self.tool
    }

    /// `I_i^0 v`: the world inertia of link i times v (no product for an isotropic body).
    fn inertia_mul(&self, i: usize, v: &Vector3<f64>) -> Vector3<f64> {
        match self.chain.shape[i] {
            Shape::Isotropic(k) => v * k,
            _ => self.inertia[i] * v,
        }
    }

    /// Linear Jacobian of the tool point, `J_p = d p / d q` (3 x N); seed (6) for the RRP.
    pub fn tool_jacobian(&self) -> SMatrix<f64, 3, N> {
        let mut jp = SMatrix::<f64, 3, N>::zeros();
        for j in 0..N {
            jp.set_column(j, &self.jv_column(j, &self.tool));
        }
        jp
    }

    /// Inertia matrix `M(q) = sum_i m_i J_vi^T J_vi + J_wi^T R_i I_i R_i^T J_wi` (kg, kg m,
    /// kg m^2), from the per-link Jacobians of the COM; seed Ex. 1 a) and Ex. 3.
    ///
    /// Only the columns j <= i of link i's Jacobians are nonzero (`J_vi` column j is
    /// `z_{j-1} x (r_ci - o_{j-1})` or `z_{j-1}`, `J_wi` column j is `z_{j-1}` for revolute j),
    /// so the upper triangle is summed entry by entry and mirrored (exactly symmetric).
    pub fn mass_matrix(&self) -> SMatrix<f64, N, N> {
        let mut m = SMatrix::<f64, N, N>::zeros();
        for i in 0..N {
            let mass = self.chain.links[i].body.mass;
            let mut jv = [Vector3::zeros(); N];
            if mass != 0.0 {
                for (j, col) in jv.iter_mut().enumerate().take(i + 1) {
                    *col = self.jv_column(j, &self.com[i]);
                }
            }
            for k in 0..=i {
                let iz = self
                    .is_revolute(k)
                    .then(|| self.inertia_mul(i, &self.axis[k]));
                for j in 0..=k {
                    let mut e = mass * jv[j].dot(&jv[k]);
                    if let (Some(iz), true) = (&iz, self.is_revolute(j)) {
                        e += self.axis[j].dot(iz);
                    }
                    m[(j, k)] += e;
                }
            }
        }
        for k in 0..N {
            for j in 0..k {
                m[(k, j)] = m[(j, k)];
            }
        }
        m
    }

    /// Forward pass of Newton-Euler: angular velocity/acceleration and COM acceleration of
    /// every link, and the tool acceleration, with base acceleration `a0`.
    fn motion(&self, qd: &SVector<f64, N>, qdd: &SVector<f64, N>, a0: &Vector3<f64>) -> Motion<N> {
        let mut out = Motion {
            omega: [Vector3::zeros(); N],
            omega_dot: [Vector3::zeros(); N],
            a_com: [Vector3::zeros(); N],
            a_tool: *a0,
        };
        let (mut w, mut wd, mut a) = (Vector3::zeros(), Vector3::zeros(), *a0);
        for i in 0..N {
            let z = &self.axis[i];
            let r = self.origin[i] - self.axis_origin[i];
            if self.is_revolute(i) {
                wd += z * qdd[i] + w.cross(z) * qd[i];
                w += z * qd[i];
                if !self.chain.coincident[i] {
                    a += wd.cross(&r) + w.cross(&w.cross(&r));
                }
            } else {
                // w x (w x r) + 2 qd w x z in one cross product
                a += wd.cross(&r) + w.cross(&(w.cross(&r) + z * (2.0 * qd[i]))) + z * qdd[i];
            }
            out.omega[i] = w;
            out.omega_dot[i] = wd;
            // a massless link (a pure rotor) needs no COM acceleration
            if self.chain.links[i].body.mass != 0.0 {
                let rc = self.com[i] - self.origin[i];
                out.a_com[i] = a + wd.cross(&rc) + w.cross(&w.cross(&rc));
            }
        }
        out.a_tool = a;
        if let Some(o) = self.origin.last() {
            let rt = self.tool - o;
            if rt != Vector3::zeros() {
                out.a_tool += wd.cross(&rt) + w.cross(&w.cross(&rt));
            }
        }
        out
    }

    /// Backward pass of Newton-Euler: joint forces/torques balancing the given motion.
    fn backward(&self, mo: &Motion<N>) -> SVector<f64, N> {
        let mut tau = SVector::<f64, N>::zeros();
        let (mut f, mut mu) = (Vector3::zeros(), Vector3::zeros());
        for i in (0..N).rev() {
            let mass = self.chain.links[i].body.mass;
            let (w, wd) = (&mo.omega[i], &mo.omega_dot[i]);
            // moment about o_{i-1}: (o_i - c_i) x f_next + (c_i - o_{i-1}) x f with
            // f = f_next + m a_c, i.e. (o_i - o_{i-1}) x f_next + (c_i - o_{i-1}) x m a_c
            if !self.chain.coincident[i] {
                mu += (self.origin[i] - self.axis_origin[i]).cross(&f);
            }
            if mass != 0.0 {
                let fc = mo.a_com[i] * mass;
                mu += (self.com[i] - self.axis_origin[i]).cross(&fc);
                f += fc;
            }
            mu += self.inertia_mul(i, wd);
            if !matches!(self.chain.shape[i], Shape::Isotropic(_)) {
                // gyroscopic term; zero for an isotropic body (I w parallel to w)
                mu += w.cross(&(self.inertia[i] * w));
            }
            tau[i] = self.axis[i].dot(if self.is_revolute(i) { &mu } else { &f });
        }
        tau
    }

    /// Inverse dynamics by recursive Newton-Euler, `tau = M(q) qdd + c(q, qd) + g(q)`
    /// (seed (2), (12) without constraint force).
    pub fn inverse_dynamics(&self, qd: &SVector<f64, N>, qdd: &SVector<f64, N>) -> SVector<f64, N> {
        self.backward(&self.motion(qd, qdd, &-self.chain.gravity))
    }

    /// Bias forces `b(q, qd) = c(q, qd) + g(q)` (RNEA with qdd = 0).
    pub fn bias(&self, qd: &SVector<f64, N>) -> SVector<f64, N> {
        self.inverse_dynamics(qd, &SVector::zeros())
    }

    /// Bias forces and the tool's velocity-product acceleration `Jdot qd` from one
    /// Newton-Euler pass (the base acceleration `-g` is a uniform translation, removed again).
    pub fn bias_and_tool_jdot_qd(&self, qd: &SVector<f64, N>) -> (SVector<f64, N>, Vector3<f64>) {
        let a0 = -self.chain.gravity;
        let mo = self.motion(qd, &SVector::zeros(), &a0);
        (self.backward(&mo), mo.a_tool - a0)
    }

    /// Gravity vector `g(q) = dU/dq` (seed (3) for the RRP; zero for horizontal robots).
    pub fn gravity_torque(&self) -> SVector<f64, N> {
        self.inverse_dynamics(&SVector::zeros(), &SVector::zeros())
    }

    /// `Jdot(q, qd) qd` of the tool point: its acceleration when qdd = 0 and without gravity.
    pub fn tool_jdot_qd(&self, qd: &SVector<f64, N>) -> Vector3<f64> {
        self.bias_and_tool_jdot_qd(qd).1
    }

    /// Kinetic energy `T = sum_i 1/2 m_i |v_ci|^2 + 1/2 w_i^T I_i w_i` (J), from the link
    /// velocities of the Newton-Euler pass (independent of [`Self::mass_matrix`]).
    pub fn kinetic_energy(&self, qd: &SVector<f64, N>) -> f64 {
        let (mut w, mut v, mut t) = (Vector3::zeros(), Vector3::zeros(), 0.0);
        for i in 0..N {
            let z = self.axis[i];
            let r = self.origin[i] - self.axis_origin[i];
            if self.is_revolute(i) {
                w += z * qd[i];
                v += w.cross(&r);
            } else {
                v += w.cross(&r) + z * qd[i];
            }
            let v_com = v + w.cross(&(self.com[i] - self.origin[i]));
            let m = self.chain.links[i].body.mass;
            t += 0.5 * m * v_com.norm_squared() + 0.5 * w.dot(&(self.inertia[i] * w));
        }
        t
    }

    /// Potential energy of gravity `U = -sum_i m_i g^T r_ci` (J), seed Ex. 1 b).
    pub fn potential_energy(&self) -> f64 {
        (0..N)
            .map(|i| -self.chain.links[i].body.mass * self.chain.gravity.dot(&self.com[i]))
            .sum()
    }

    /// Centre of mass of link i in frame 0 (m), `None` if i >= N.
    pub fn link_com(&self, i: usize) -> Option<Vector3<f64>> {
        self.com.get(i).copied()
    }
}
