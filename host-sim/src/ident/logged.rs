//! Logged data for `host-sim ident --input FILE.csv`: a CSV file with a header row naming the
//! columns (any order, extra columns ignored) and one row per sample at a uniform rate:
//!
//! | column | unit | required | meaning |
//! |---|---|---|---|
//! | `t` | s | yes | sample time, strictly increasing, uniform step |
//! | `q` | rad | yes | joint position (the encoder reading) |
//! | `tau` | N m | yes | joint torque (the measured or commanded torque) |
//! | `qd` | rad/s | no | joint velocity (read and checked; the regressors do not use it) |
//! | `qdd` | rad/s^2 | no | joint acceleration; when absent it is estimated from q as for a simulated run (zero-phase Butterworth at `--fc`, central differences) |
//!
//! `host-sim ident --out DIR` writes `DIR/samples.csv` in this layout (t, q as read by the
//! encoder, tau with its noise), so a simulated run can be fed back. Errors name the file, the
//! line (1 = the header) and the column.
use std::path::Path;

use anyhow::{bail, Context, Result};

/// Columns a logged file must have.
pub const REQUIRED: [&str; 3] = ["t", "q", "tau"];
/// Columns a logged file may have.
pub const OPTIONAL: [&str; 2] = ["qd", "qdd"];
/// Largest relative deviation of a time step from the mean step.
pub const STEP_TOLERANCE: f64 = 1e-6;

/// The channels of a logged file.
#[derive(Debug, Clone, PartialEq)]
pub struct Logged {
    /// Time (s).
    pub t: Vec<f64>,
    /// Position (rad).
    pub q: Vec<f64>,
    /// Torque (N m).
    pub tau: Vec<f64>,
    /// Velocity (rad/s), if logged.
    pub qd: Option<Vec<f64>>,
    /// Acceleration (rad/s^2), if logged.
    pub qdd: Option<Vec<f64>>,
    /// The sampling period (s): the mean step of t.
    pub dt: f64,
}

/// Reads `path` (module doc for the layout); at least `min_samples` rows.
pub fn read(path: &Path, min_samples: usize) -> Result<Logged> {
    let name = path.display();
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot read {name}"))?;
    let header = r
        .headers()
        .with_context(|| format!("{name}: line 1: cannot read the header"))?
        .clone();
    let index = |col: &str| header.iter().position(|h| h == col);
    let mut required = [0usize; 3];
    for (slot, col) in required.iter_mut().zip(REQUIRED) {
        *slot = index(col).with_context(|| {
            format!(
                "{name}: line 1: no column `{col}` (the header has {}; needed: t [s], q [rad], \
                 tau [N m]; optional: qd [rad/s], qdd [rad/s^2])",
                header.iter().collect::<Vec<_>>().join(", ")
            )
        })?;
    }
    let optional = OPTIONAL.map(index);
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); 5];
    let wanted: Vec<(usize, usize, &str)> = required
        .iter()
        .zip(REQUIRED)
        .map(|(&i, c)| (i, c))
        .chain(
            optional
                .iter()
                .zip(OPTIONAL)
                .filter_map(|(i, c)| i.map(|i| (i, c))),
        )
        .enumerate()
        .map(|(slot, (i, c))| (slot, i, c))
        .collect();
    for (k, rec) in r.records().enumerate() {
        let line = k + 2;
        let rec = rec.with_context(|| format!("{name}: line {line}: not a CSV row"))?;
        for &(slot, i, col) in &wanted {
            let text = rec.get(i).with_context(|| {
                format!("{name}: line {line}: column `{col}` is missing from the row")
            })?;
            let v: f64 = text.parse().map_err(|_| {
                anyhow::anyhow!("{name}: line {line}, column `{col}`: {text:?} is not a number")
            })?;
            if !v.is_finite() {
                bail!("{name}: line {line}, column `{col}`: {v} (NaN or infinite samples are refused)");
            }
            if let Some(c) = cols.get_mut(slot) {
                c.push(v);
            }
        }
    }
    let mut it = cols.into_iter();
    let (t, q, tau) = (
        it.next().unwrap_or_default(),
        it.next().unwrap_or_default(),
        it.next().unwrap_or_default(),
    );
    let mut rest = it;
    let mut take = |present: bool| present.then(|| rest.next().unwrap_or_default());
    let qd = take(optional[0].is_some());
    let qdd = take(optional[1].is_some());
    let n = t.len();
    if n < min_samples {
        bail!("{name}: {n} samples, at least {min_samples} are needed (the estimators trim both ends)");
    }
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    for (k, w) in t.windows(2).enumerate() {
        let step = w[1] - w[0];
        if step <= 0.0 || (step - dt).abs() > STEP_TOLERANCE * dt {
            bail!(
                "{name}: line {}, column `t`: step {step} s from the previous sample; the \
                 samples must be uniform (mean step {dt} s, tolerance {STEP_TOLERANCE:e} relative)",
                k + 3
            );
        }
    }
    Ok(Logged {
        t,
        q,
        tau,
        qd,
        qdd,
        dt,
    })
}
