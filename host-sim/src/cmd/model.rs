//! `host-sim model rrp|rp|link`: evaluates the FIRMWARE's closed-form model of one robot at a
//! state and prints it as a table, or as one JSON object with `--json`.
//!
//! Keys of the JSON object (matrices as lists of rows, vectors and 1 x n rows as flat lists):
//! - all: `robot`, `params` (the TOML keys and values used), `q`, `qd`;
//! - `rrp` (Ex. 1): `M`, `C`, `c`, `g`, `U`, `Yg`, `rho_g`, `p`, `J`, `hessian_U`,
//!   `equilibria` (list of `{q, eigenvalues, kind}`);
//! - `rp` (Ex. 3): `M`, `c`, `h`, `A_qdot`, `A`, `D`, `E`, `G`, `u` (= D qd), `Gdot_u` (at that
//!   u), `reduced_inertia`, `tau`, `udot`, `lambda` (at `--tau`, default 0), `tau_d` (with
//!   `--u-d`), `tau_0` (with `--lambda0`). The state must lie on the guide (|h| <= [`GUIDE_TOL`] L)
//!   with qd tangent to it (A qdot = 0 to [`GUIDE_TOL`] of its terms) unless `--unconstrained`;
//!   otherwise the command fails naming the residual.
//! - `link` (Ex. 2): `qdd`, `tau` (inputs), `inertia`, `mass_moment`, `gravity`, `tau_id`
//!   (tau of (7) at qdd), `qdd_fd` (qdd of (7) at tau), `energy`, `Y_p`, `tau_p`, `rho_p` (8),
//!   `Y_p0`, `tau_p0`, `rho_p0` (10), `Y`, `rho` (11), `Y_prime`, `rho_prime`.
use std::path::PathBuf;

use anyhow::{bail, Context};
use firmware::model::rrp::EquilibriumKind;
use nalgebra::{SMatrix, SVector};
use serde_json::{json, Map, Value};

use crate::params;

/// Which robot of the seed to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Robot {
    /// RRP arm in the vertical plane (Ex. 1), q = (q1, q2, q3).
    Rrp,
    /// RP arm on the guide x + y = L (Ex. 3), q = (q1, q2).
    Rp,
    /// Single link with a tip payload (Ex. 2), q = one angle.
    Link,
}

impl Robot {
    fn dof(self) -> usize {
        match self {
            Self::Rrp => 3,
            Self::Rp => 2,
            Self::Link => 1,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Rrp => "rrp",
            Self::Rp => "rp",
            Self::Link => "link",
        }
    }
}

/// Arguments of `host-sim model`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Robot: rrp (Ex. 1), rp (Ex. 3) or link (Ex. 2).
    #[arg(value_enum)]
    pub robot: Robot,
    /// TOML parameter file (the robot's keys of docs/parameters.md, shared with `run`): the
    /// keys it names replace the firmware's defaults; an unknown key or a missing file is an
    /// error.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Joint positions, comma-separated (rad for revolute, m for prismatic joints).
    #[arg(long, allow_hyphen_values = true)]
    pub q: String,
    /// Joint velocities, comma-separated (default 0).
    #[arg(long, allow_hyphen_values = true)]
    pub qd: Option<String>,
    /// Joint torques/forces, comma-separated (rp, link; default 0).
    #[arg(long, allow_hyphen_values = true)]
    pub tau: Option<String>,
    /// Joint acceleration (link only; default 0).
    #[arg(long, allow_hyphen_values = true)]
    pub qdd: Option<String>,
    /// Desired tangent speed u_d on the guide, m/s (rp only): adds tau_d of (19).
    #[arg(long = "u-d", allow_hyphen_values = true)]
    pub u_d: Option<String>,
    /// Normal force lambda0 on the guide, N (rp only): adds the static torque tau_0 of (23).
    #[arg(long, allow_hyphen_values = true)]
    pub lambda0: Option<String>,
    /// rp only: evaluate the raw formulas at any state (no check that q is on the guide and
    /// qdot tangent to it; the reduced model (14)-(19) then means little).
    #[arg(long)]
    pub unconstrained: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `host-sim model`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let out = evaluate(args)?;
    if args.json {
        let object: Map<String, Value> = out.into_iter().collect();
        println!("{}", serde_json::to_string_pretty(&Value::Object(object))?);
    } else {
        print!("{}", table(&out));
    }
    Ok(())
}

/// Named results in evaluation order.
pub type Output = Vec<(String, Value)>;

/// Evaluates the selected model; the keys are listed in the module documentation. Every number
/// is an `f32` of the firmware, written with the shortest decimal that reads back as that `f32`.
pub fn evaluate(args: &Args) -> anyhow::Result<Output> {
    let robot = args.robot;
    let n = robot.dof();
    if robot != Robot::Link && args.qdd.is_some() {
        bail!("--qdd is only used by `link`");
    }
    if robot != Robot::Rp && args.u_d.is_some() {
        bail!("--u-d is only used by `rp`");
    }
    if robot != Robot::Rp && (args.lambda0.is_some() || args.unconstrained) {
        bail!("--lambda0 and --unconstrained are only used by `rp`");
    }
    if robot == Robot::Rrp && args.tau.is_some() {
        bail!("--tau is not used by `rrp`");
    }
    let q = parse_list("--q", &args.q, n)?;
    let qd = optional_list("--qd", args.qd.as_deref(), n)?;
    let tau = optional_list("--tau", args.tau.as_deref(), n)?;
    let mut out = Output::new();
    out.push(("robot".into(), json!(robot.name())));
    put(&mut out, "q", &q);
    put(&mut out, "qd", &qd);
    let path = args.params.as_deref();
    match robot {
        Robot::Rrp => rrp(&mut out, path, vector(&q), vector(&qd))?,
        Robot::Rp => {
            let scalar = |name: &str, s: Option<&str>| {
                s.map(|s| parse_list(name, s, 1).map(|v| v.first().copied().unwrap_or(0.0)))
                    .transpose()
            };
            let extra = RpExtra {
                u_d: scalar("--u-d", args.u_d.as_deref())?,
                lambda0: scalar("--lambda0", args.lambda0.as_deref())?,
                unconstrained: args.unconstrained,
            };
            rp(&mut out, path, vector(&q), vector(&qd), vector(&tau), extra)?;
        }
        Robot::Link => {
            let qdd = optional_list("--qdd", args.qdd.as_deref(), 1)?;
            let first = |v: &[f32]| v.first().copied().unwrap_or(0.0);
            link(
                &mut out,
                path,
                first(&q),
                first(&qd),
                first(&qdd),
                first(&tau),
            )?;
        }
    }
    Ok(out.into_iter().map(|(k, v)| (k, shortest_f32(v))).collect())
}

/// Rewrites every number as the shortest decimal of its `f32` value (serde_json widens `f32` to
/// `f64`, which would print 2.6f32 as 2.5999999046325684).
fn shortest_f32(v: Value) -> Value {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() => (x as f32)
                .to_string()
                .parse::<f64>()
                .ok()
                .and_then(serde_json::Number::from_f64)
                .map_or(Value::Number(n), Value::Number),
            _ => Value::Number(n),
        },
        Value::Array(items) => Value::Array(items.into_iter().map(shortest_f32).collect()),
        Value::Object(m) => {
            Value::Object(m.into_iter().map(|(k, v)| (k, shortest_f32(v))).collect())
        }
        other => other,
    }
}

fn rrp(
    out: &mut Output,
    path: Option<&std::path::Path>,
    q: SVector<f32, 3>,
    qd: SVector<f32, 3>,
) -> anyhow::Result<()> {
    let (used, arm) = params::rrp_arm(path)?;
    let at = || {
        format!(
            "rrp model at q = {:?}, qd = {:?}",
            q.as_slice(),
            qd.as_slice()
        )
    };
    out.push(("params".into(), serde_json::to_value(used)?));
    put(out, "M", rows(&arm.m(&q).with_context(at)?));
    put(
        out,
        "C",
        rows(&arm.coriolis_matrix(&q, &qd).with_context(at)?),
    );
    put(out, "c", arm.c(&q, &qd).with_context(at)?.as_slice());
    put(out, "g", arm.g(&q).with_context(at)?.as_slice());
    put(out, "U", arm.u(&q).with_context(at)?);
    put(out, "Yg", rows(&arm.y_g(&q).with_context(at)?));
    put(out, "rho_g", arm.rho_g().as_slice());
    put(out, "p", arm.k(&q).with_context(at)?.as_slice());
    put(out, "J", rows(&arm.j(&q).with_context(at)?));
    put(out, "hessian_U", rows(&arm.hessian_u(&q).with_context(at)?));
    let eqs: Vec<Value> = arm
        .equilibria()
        .iter()
        .map(|e| {
            json!({
                "q": e.q.as_slice(),
                "eigenvalues": e.eigenvalues.as_slice(),
                "kind": kind_name(e.kind),
            })
        })
        .collect();
    out.push(("equilibria".into(), Value::Array(eqs)));
    Ok(())
}

fn kind_name(k: EquilibriumKind) -> &'static str {
    match k {
        EquilibriumKind::Minimum => "minimum",
        EquilibriumKind::Maximum => "maximum",
        EquilibriumKind::Saddle => "saddle",
        EquilibriumKind::Degenerate => "degenerate",
    }
}

/// Relative tolerance of the guide checks of `model rp`: |h(q)| <= GUIDE_TOL L and
/// |A qdot| <= GUIDE_TOL (|q2 delta qd1| + |sigma qd2|) (the size of the two terms that cancel).
/// Loose enough for states typed with 4-5 digits, tight enough that the reduced model's lambda
/// is within ~1e-3 of the constrained dynamics.
pub const GUIDE_TOL: f32 = 1e-4;

/// The optional inputs of `model rp`.
struct RpExtra {
    u_d: Option<f32>,
    lambda0: Option<f32>,
    unconstrained: bool,
}

fn rp(
    out: &mut Output,
    path: Option<&std::path::Path>,
    q: SVector<f32, 2>,
    qd: SVector<f32, 2>,
    tau: SVector<f32, 2>,
    extra: RpExtra,
) -> anyhow::Result<()> {
    let (used, arm) = params::rp_arm(path)?;
    let at = || {
        format!(
            "rp model at q = {:?}, qd = {:?}",
            q.as_slice(),
            qd.as_slice()
        )
    };
    out.push(("params".into(), serde_json::to_value(used)?));
    // On the guide (20) and tangent to it (21), unless told otherwise.
    let h = arm.h(&q).with_context(at)?;
    let a = arm.a(&q).with_context(at)?;
    let a_qd = arm.a_qdot(&q, &qd).with_context(at)?;
    if !extra.unconstrained {
        let l = arm.params().l;
        if h.abs() > GUIDE_TOL * l {
            bail!(
                "q = {:?} is off the guide x + y = L: h(q) = q2 (sin q1 + cos q1) - L = {h:e} m (tolerance {GUIDE_TOL:e} L = {:e} m); pass --unconstrained for the raw formulas",
                q.as_slice(),
                GUIDE_TOL * l
            );
        }
        let scale = (a.x * qd.x).abs() + (a.y * qd.y).abs();
        if a_qd.abs() > GUIDE_TOL * scale {
            bail!(
                "qd = {:?} is not tangent to the guide: A qdot = {a_qd:e} m/s (tolerance {GUIDE_TOL:e} x {scale:e}); use qd = G(q) u, or pass --unconstrained for the raw formulas",
                qd.as_slice()
            );
        }
    }
    put(out, "M", rows(&arm.m(&q).with_context(at)?));
    put(out, "c", arm.c(&q, &qd).with_context(at)?.as_slice());
    put(out, "h", h);
    put(out, "A_qdot", a_qd);
    put(out, "A", a.as_slice());
    put(out, "D", arm.d(&q).with_context(at)?.as_slice());
    put(out, "E", arm.e(&q).with_context(at)?.as_slice());
    put(out, "G", arm.g(&q).with_context(at)?.as_slice());
    let u = arm.u(&q, &qd).with_context(at)?;
    put(out, "u", u);
    put(
        out,
        "Gdot_u",
        arm.gdot_u(&q, &qd, u).with_context(at)?.as_slice(),
    );
    put(
        out,
        "reduced_inertia",
        arm.reduced_inertia(&q).with_context(at)?,
    );
    put(out, "tau", tau.as_slice());
    put(out, "udot", arm.udot(&q, &qd, &tau).with_context(at)?);
    put(out, "lambda", arm.lambda(&q, &qd, &tau).with_context(at)?);
    if let Some(u_d) = extra.u_d {
        put(out, "u_d", u_d);
        put(
            out,
            "tau_d",
            arm.tau_d(&q, &qd, u_d).with_context(at)?.as_slice(),
        );
    }
    if let Some(lambda0) = extra.lambda0 {
        put(out, "lambda0", lambda0);
        put(
            out,
            "tau_0",
            arm.tau_0(&q, lambda0).with_context(at)?.as_slice(),
        );
    }
    Ok(())
}

fn link(
    out: &mut Output,
    path: Option<&std::path::Path>,
    q: f32,
    qd: f32,
    qdd: f32,
    tau: f32,
) -> anyhow::Result<()> {
    let (used, l, w) = params::link(path)?;
    let at = || format!("link model at q = {q}, qd = {qd}, qdd = {qdd}, tau = {tau}");
    out.push(("params".into(), serde_json::to_value(used)?));
    put(out, "qdd", qdd);
    put(out, "tau", tau);
    put(out, "inertia", l.inertia(&w).with_context(at)?);
    put(out, "mass_moment", l.mass_moment(&w).with_context(at)?);
    put(out, "gravity", l.gravity(q, &w).with_context(at)?);
    put(out, "tau_id", l.tau(q, qdd, &w).with_context(at)?);
    put(out, "qdd_fd", l.qdd(q, tau, &w).with_context(at)?);
    put(out, "energy", l.energy(q, qd, &w).with_context(at)?);
    put(out, "Y_p", l.y_p(q, qdd).with_context(at)?.as_slice());
    put(out, "tau_p", l.tau_p(tau, q, qdd).with_context(at)?);
    put(out, "rho_p", w.rho_p().as_slice());
    put(out, "Y_p0", l.y_p0(qdd).with_context(at)?.as_slice());
    put(out, "tau_p0", l.tau_p0(tau, qdd).with_context(at)?);
    put(out, "rho_p0", l.rho_p0(&w).with_context(at)?);
    put(out, "Y", l.y(q, qdd).with_context(at)?.as_slice());
    put(out, "rho", l.rho(&w).with_context(at)?.as_slice());
    put(
        out,
        "Y_prime",
        l.y_prime(q, qdd).with_context(at)?.as_slice(),
    );
    put(
        out,
        "rho_prime",
        l.rho_prime(&w).with_context(at)?.as_slice(),
    );
    Ok(())
}

fn put<T: serde::Serialize>(out: &mut Output, key: &str, v: T) {
    // f32 and slices of f32 always serialise (the firmware never returns non-finite values).
    out.push((
        key.to_owned(),
        serde_json::to_value(v).unwrap_or(Value::Null),
    ));
}

/// A matrix as a list of rows.
fn rows<const R: usize, const C: usize>(m: &SMatrix<f32, R, C>) -> Vec<Vec<f32>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

fn vector<const N: usize>(v: &[f32]) -> SVector<f32, N> {
    SVector::from_iterator(v.iter().copied())
}

/// Parses `n` comma-separated numbers given to `flag`.
fn parse_list(flag: &str, s: &str, n: usize) -> anyhow::Result<Vec<f32>> {
    let v = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f32>()
                .with_context(|| format!("{flag}: `{}` is not a number", x.trim()))
        })
        .collect::<anyhow::Result<Vec<f32>>>()?;
    if v.len() != n {
        bail!(
            "{flag}: expected {n} comma-separated value{} for this robot, got {} (`{s}`)",
            if n == 1 { "" } else { "s" },
            v.len()
        );
    }
    Ok(v)
}

fn optional_list(flag: &str, s: Option<&str>, n: usize) -> anyhow::Result<Vec<f32>> {
    s.map_or_else(|| Ok(vec![0.0; n]), |s| parse_list(flag, s, n))
}

/// Human-readable rendering: one `key: value` line per entry, matrices one row per line.
fn table(out: &Output) -> String {
    let mut s = String::new();
    for (k, v) in out {
        match v {
            Value::Array(items) if items.iter().all(Value::is_array) && !items.is_empty() => {
                s += &format!("{k:>16}:\n");
                for row in items {
                    s += &format!("{:>18}{}\n", "", render(row));
                }
            }
            Value::Array(items) if items.iter().all(Value::is_object) && !items.is_empty() => {
                s += &format!("{k:>16}:\n");
                for item in items {
                    s += &format!("{:>18}{}\n", "", render(item));
                }
            }
            _ => s += &format!("{k:>16}: {}\n", render(v)),
        }
    }
    s
}

fn render(v: &Value) -> String {
    match v {
        Value::Number(n) => n
            .as_f64()
            .map_or_else(|| n.to_string(), |x| format!("{x:>12.6}")),
        Value::Array(items) => {
            let parts: Vec<String> = items.iter().map(render).collect();
            format!("[{}]", parts.join(", "))
        }
        Value::Object(m) => {
            let parts: Vec<String> = m
                .iter()
                .map(|(k, v)| format!("{k} = {}", render(v)))
                .collect();
            parts.join("  ")
        }
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}
