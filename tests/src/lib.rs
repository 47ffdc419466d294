//! Shared helpers of the cross-crate tests: loading the Pinocchio reference vectors of
//! `tests/reference/*.json` (see `tests/reference/README.md`) and comparing f32 firmware results
//! with their f64 values.
use std::path::PathBuf;

use nalgebra::{Dim, Matrix, RawStorage, Scalar};
use serde::Deserialize;

/// Directory holding the reference JSON files (`tests/reference`).
pub fn reference_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("reference")
}

/// Error while loading a reference file.
#[derive(Debug)]
pub enum LoadError {
    /// The file could not be read.
    Io(PathBuf, std::io::Error),
    /// The file is not the expected JSON.
    Json(PathBuf, serde_json::Error),
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Io(p, e) => write!(f, "cannot read {}: {e}", p.display()),
            Self::Json(p, e) => write!(f, "bad reference JSON {}: {e}", p.display()),
        }
    }
}

impl std::error::Error for LoadError {}

/// Reads and parses one reference file of [`reference_dir`].
pub fn load<T: for<'de> Deserialize<'de>>(file_name: &str) -> Result<T, LoadError> {
    let path = reference_dir().join(file_name);
    let text = std::fs::read_to_string(&path).map_err(|e| LoadError::Io(path.clone(), e))?;
    serde_json::from_str(&text).map_err(|e| LoadError::Json(path, e))
}

/// Provenance shared by every reference file.
#[derive(Debug, Clone, Deserialize)]
pub struct Provenance {
    /// Script that wrote the file.
    pub generator: String,
    /// `pinocchio.__version__` used.
    pub pinocchio_version: String,
    /// RNG seed of the generator.
    pub seed: u64,
}

/// RRP arm parameters (seed Ex. 1) under their TOML keys, SI units.
#[derive(Debug, Clone, Copy, Deserialize)]
#[allow(non_snake_case)]
pub struct RrpParamsRef {
    /// Link-1 length a1 = L, m.
    pub L: f64,
    /// Link masses m_i, kg.
    pub m1: f64,
    /// Mass of link 2, kg.
    pub m2: f64,
    /// Mass of link 3, kg.
    pub m3: f64,
    /// COM distances d_ci (seed Fig. 3), m.
    pub dc1: f64,
    /// COM distance of link 2, m.
    pub dc2: f64,
    /// COM distance of link 3, m.
    pub dc3: f64,
    /// Barycentric inertia 1I_1,zz, kg m^2.
    pub Ic1: f64,
    /// Barycentric inertia 2I_2,yy, kg m^2.
    pub Ic2: f64,
    /// Barycentric inertia 3I_3,yy, kg m^2.
    pub Ic3: f64,
    /// Gravity acceleration g0, m/s^2.
    pub g0: f64,
}

/// One RRP reference case: params, state and Pinocchio's outputs (matrices row-major).
#[derive(Debug, Clone, Deserialize)]
pub struct RrpCase {
    /// Case label (only in `cli_cases`).
    #[serde(default)]
    pub name: Option<String>,
    /// Parameters.
    pub params: RrpParamsRef,
    /// Joint position q (rad, rad, m).
    pub q: [f64; 3],
    /// Joint velocity qdot.
    pub qd: [f64; 3],
    /// Inertia matrix M(q), rows.
    #[serde(rename = "M")]
    pub m: [[f64; 3]; 3],
    /// Coriolis/centrifugal vector c(q, qdot).
    pub c: [f64; 3],
    /// Gravity vector g(q).
    pub g: [f64; 3],
    /// Potential energy U(q), J.
    #[serde(rename = "U")]
    pub u: f64,
    /// End-effector position p = k(q), m.
    pub p: [f64; 2],
    /// Jacobian J(q) of p, rows.
    #[serde(rename = "J")]
    pub j: [[f64; 3]; 2],
}

/// `rrp_pinocchio.json`.
#[derive(Debug, Clone, Deserialize)]
pub struct RrpFile {
    /// Where the numbers come from.
    #[serde(flatten)]
    pub provenance: Provenance,
    /// Random params and states.
    pub cases: Vec<RrpCase>,
    /// Cases used by the `host-sim model` CLI test.
    pub cli_cases: Vec<RrpCase>,
}

/// RP arm parameters (seed Ex. 3) under their TOML keys, SI units.
#[derive(Debug, Clone, Copy, Deserialize)]
#[allow(non_snake_case)]
pub struct RpParamsRef {
    /// Inertia of link 1 about the joint-1 axis, kg m^2.
    pub I1: f64,
    /// Barycentric inertia of link 2, kg m^2.
    pub I2: f64,
    /// Mass of link 2, kg.
    pub m2: f64,
    /// COM offset d of link 2 behind the end-effector, m.
    pub d: f64,
    /// Guide x + y = L, m.
    pub L: f64,
}

/// One RP reference case on the guide.
#[derive(Debug, Clone, Deserialize)]
pub struct RpCase {
    /// Parameters.
    pub params: RpParamsRef,
    /// Joint position q (rad, m), on the guide.
    pub q: [f64; 2],
    /// Joint velocity qdot, in ker A(q).
    pub qd: [f64; 2],
    /// Applied joint torque/force tau.
    pub tau: [f64; 2],
    /// Inertia matrix M(q), rows.
    #[serde(rename = "M")]
    pub m: [[f64; 2]; 2],
    /// Coriolis/centrifugal vector c(q, qdot).
    pub c: [f64; 2],
    /// Constraint Jacobian A(q) = dh/dq.
    #[serde(rename = "A")]
    pub a: [f64; 2],
    /// Adot(q, qdot) qdot.
    pub adot_qd: f64,
    /// KKT acceleration qddot.
    pub qdd: [f64; 2],
    /// KKT multiplier lambda (seed (12) sign).
    pub lambda: f64,
}

/// `rp_pinocchio.json`.
#[derive(Debug, Clone, Deserialize)]
pub struct RpFile {
    /// Where the numbers come from.
    #[serde(flatten)]
    pub provenance: Provenance,
    /// States on the guide.
    pub cases: Vec<RpCase>,
}

/// Row-major f64 copy of any nalgebra matrix or vector (e.g. a firmware f32 result).
pub fn rows_f64<T, R, C, S>(m: &Matrix<T, R, C, S>) -> Vec<f64>
where
    T: Scalar + Copy + Into<f64>,
    R: Dim,
    C: Dim,
    S: RawStorage<T, R, C>,
{
    let (nr, nc) = m.shape();
    (0..nr)
        .flat_map(|r| (0..nc).map(move |c| (r, c)))
        .filter_map(|(r, c)| m.get((r, c)).map(|v| (*v).into()))
        .collect()
}

/// Flattens row arrays (as stored in the JSON) to one row-major vector.
pub fn flat<const N: usize>(rows: &[[f64; N]]) -> Vec<f64> {
    rows.iter().flatten().copied().collect()
}

/// Euclidean (Frobenius) norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Relative error ||actual - expected|| / max(||expected||, floor) (Frobenius norms).
///
/// `floor` > 0 is the absolute scale below which the error is measured absolutely, so that a
/// near-zero reference does not turn rounding into a huge relative error. Mismatched lengths
/// give infinity (a failed comparison, never a pass).
pub fn rel_err(actual: &[f64], expected: &[f64], floor: f64) -> f64 {
    if actual.len() != expected.len() {
        return f64::INFINITY;
    }
    let diff: Vec<f64> = actual.iter().zip(expected).map(|(a, e)| a - e).collect();
    let e = norm(&diff) / norm(expected).max(floor);
    if e.is_nan() {
        f64::INFINITY
    } else {
        e
    }
}

/// Worst relative error seen per quantity, for the `--nocapture` summary of a reference test.
#[derive(Debug, Default)]
pub struct Worst {
    entries: Vec<(String, f64, usize)>,
}

impl Worst {
    /// Records `err` for `quantity` in case `case`, keeping the largest per quantity.
    pub fn record(&mut self, quantity: &str, case: usize, err: f64) {
        match self.entries.iter_mut().find(|(q, _, _)| q == quantity) {
            Some(entry) => {
                if err.is_nan() || err > entry.1 {
                    entry.1 = err;
                    entry.2 = case;
                }
            }
            None => self.entries.push((quantity.to_owned(), err, case)),
        }
    }

    /// Largest error recorded over all quantities (0 if none).
    pub fn max(&self) -> f64 {
        self.entries
            .iter()
            .map(|(_, e, _)| if e.is_nan() { f64::INFINITY } else { *e })
            .fold(0.0, f64::max)
    }

    /// One line per quantity: name, worst relative error, case index.
    pub fn report(&self, title: &str) -> String {
        let mut s = format!("{title}: worst relative errors\n");
        for (q, e, c) in &self.entries {
            s.push_str(&format!("  {q:<28} {e:.3e}  (case {c})\n"));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rel_err_uses_floor_and_flags_mismatch() {
        assert_eq!(rel_err(&[1.0, 0.0], &[0.0, 0.0], 0.5), 2.0);
        assert!((rel_err(&[3.0, 4.1], &[3.0, 4.0], 1e-3) - 0.02).abs() < 1e-12);
        assert!(rel_err(&[1.0], &[1.0, 2.0], 1.0).is_infinite());
        assert!(rel_err(&[f64::NAN], &[1.0], 1.0).is_infinite());
    }

    #[test]
    fn rows_f64_is_row_major() {
        let m = nalgebra::Matrix2x3::new(1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0);
        assert_eq!(rows_f64(&m), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn reference_files_load() {
        let rrp: RrpFile = load("rrp_pinocchio.json").expect("rrp reference");
        let rp: RpFile = load("rp_pinocchio.json").expect("rp reference");
        assert!(rrp.cases.len() >= 50 && !rrp.cli_cases.is_empty());
        assert!(rp.cases.len() >= 50);
        assert!(!rrp.provenance.pinocchio_version.is_empty());
    }
}
