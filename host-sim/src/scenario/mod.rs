//! Closed-loop scenarios: the firmware's `f32` controllers against the independent `f64` plants.
//!
//! The generic pieces live here:
//! - [`ClosedLoop`] and [`run`]: the loop "plant state -> sensors -> firmware controller ->
//!   torque -> plant", one control period per tick, recorded as an [`output::Table`];
//! - [`Summary`]: the scalar results of a run (final errors, fitted rates, max |h|, ...), printed
//!   as a table or as one JSON object;
//! - [`fit_decay`]: the exponential decay rate of an error signal by log-linear least squares.
//!
//! One module per robot scenario family: [`rp_guide`] (seed Ex. 3), [`rrp`] (seed Ex. 1).
use anyhow::Result;
use serde_json::Value;

use crate::output::Table;

pub mod rp_guide;
pub mod rrp;

/// One closed loop, split into the stages of a control tick.
pub trait ClosedLoop {
    /// What the sensors deliver to the controller.
    type Sample;
    /// What the controller commands (torques and diagnostics).
    type Command;

    /// Names of the columns [`Self::record`] fills (the first is `t`).
    fn columns(&self) -> Vec<&'static str>;
    /// Plant state -> sensors, at the current time.
    fn sense(&mut self) -> Result<Self::Sample>;
    /// Sensors -> firmware controller -> command.
    fn control(&mut self, sample: &Self::Sample) -> Result<Self::Command>;
    /// Command -> plant: applies the torque and records the row of this tick into `row`
    /// (cleared by the caller), then advances the plant by one control period.
    fn actuate(&mut self, command: &Self::Command, row: &mut Vec<f64>) -> Result<()>;
}

/// Runs `ticks` control periods of `lp` and returns the table of every tick.
pub fn run<L: ClosedLoop>(lp: &mut L, ticks: usize) -> Result<Table> {
    let mut table = Table::new(&lp.columns());
    let mut row = Vec::with_capacity(table.names().len());
    for _ in 0..ticks {
        let sample = lp.sense()?;
        let command = lp.control(&sample)?;
        row.clear();
        lp.actuate(&command, &mut row)?;
        table.push(&row)?;
    }
    Ok(table)
}

/// Scalar results of one run, in insertion order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    entries: Vec<(String, Value)>,
}

impl Summary {
    /// An empty summary.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds (or replaces) a number.
    pub fn num(&mut self, key: &str, value: f64) -> &mut Self {
        // JSON has no NaN/inf: such values become null.
        self.set(
            key,
            serde_json::Number::from_f64(value).map_or(Value::Null, Value::Number),
        )
    }

    /// Adds (or replaces) a text.
    pub fn text(&mut self, key: &str, value: &str) -> &mut Self {
        self.set(key, Value::String(value.to_owned()))
    }

    fn set(&mut self, key: &str, value: Value) -> &mut Self {
        match self.entries.iter_mut().find(|(k, _)| k == key) {
            Some(e) => e.1 = value,
            None => self.entries.push((key.to_owned(), value)),
        }
        self
    }

    /// The number stored under `key`, if any.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.entries
            .iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, v)| v.as_f64())
    }

    /// The text stored under `key`, if any.
    pub fn get_text(&self, key: &str) -> Option<&str> {
        self.entries
            .iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, v)| v.as_str())
    }

    /// One JSON object, keys in insertion order.
    pub fn to_json(&self) -> String {
        let body: Vec<String> = self
            .entries
            .iter()
            .map(|(k, v)| format!("{}:{v}", Value::String(k.clone())))
            .collect();
        format!("{{{}}}", body.join(","))
    }

    /// A two-column text table (`key  value`), numbers in `%.6e`-like form.
    pub fn to_table(&self) -> String {
        let w = self.entries.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
        let mut s = String::new();
        for (k, v) in &self.entries {
            let v = match v {
                Value::Number(n) => n
                    .as_f64()
                    .map_or_else(|| n.to_string(), |x| format!("{x:.6e}")),
                Value::String(t) => t.clone(),
                other => other.to_string(),
            };
            s.push_str(&format!("{k:<w$}  {v}\n"));
        }
        s
    }
}

/// Result of [`fit_decay`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecayFit {
    /// Fitted rate r (1/s) in |e(t)| ~ C exp(-r t).
    pub rate: f64,
    /// Coefficient of determination of the log-linear fit (1 = exactly exponential).
    pub r2: f64,
    /// Number of samples used.
    pub samples: usize,
    /// Time window used (s).
    pub window: (f64, f64),
}

/// Fits |e(t)| = C exp(-r t) by least squares on ln |e| over the samples with `t0 <= t <= t1`,
/// stopping at the first sample whose |e| is below `floor` (below it rounding and noise dominate).
/// `None` with fewer than 3 usable samples.
pub fn fit_decay(t: &[f64], e: &[f64], t0: f64, t1: f64, floor: f64) -> Option<DecayFit> {
    let mut pts = Vec::new();
    for (&ti, &ei) in t.iter().zip(e) {
        if ti < t0 {
            continue;
        }
        if ti > t1 || ei.is_nan() || ei.abs() <= floor {
            break;
        }
        pts.push((ti, ei.abs().ln()));
    }
    if pts.len() < 3 {
        return None;
    }
    #[allow(clippy::cast_precision_loss)]
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx.is_nan() || sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    Some(DecayFit {
        rate: -slope,
        r2,
        samples: pts.len(),
        window: (
            pts.first().map_or(t0, |p| p.0),
            pts.last().map_or(t1, |p| p.0),
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_known_rate() {
        let t: Vec<f64> = (0..1000).map(|k| f64::from(k) * 1e-3).collect();
        let e: Vec<f64> = t.iter().map(|&ti| -3.0 * (-7.5 * ti).exp()).collect();
        let f = fit_decay(&t, &e, 0.0, 1.0, 1e-12).unwrap();
        assert!((f.rate - 7.5).abs() < 1e-9, "{f:?}");
        assert!(f.r2 > 0.999_999);
        // the floor cuts the window
        let f = fit_decay(&t, &e, 0.1, 1.0, 3.0 * (-7.5_f64 * 0.5).exp()).unwrap();
        assert!(f.window.1 <= 0.5 && f.window.0 >= 0.1);
        assert!(fit_decay(&t, &e, 2.0, 3.0, 0.0).is_none());
    }

    #[test]
    fn summary_keeps_order_and_writes_json() {
        let mut s = Summary::new();
        s.text("scenario", "x")
            .num("b", 2.0)
            .num("a", f64::NAN)
            .num("b", 3.0);
        assert_eq!(s.to_json(), r#"{"scenario":"x","b":3.0,"a":null}"#);
        let v: Value = serde_json::from_str(&s.to_json()).unwrap();
        assert_eq!(v["b"], 3.0);
        assert_eq!(s.get("b"), Some(3.0));
        assert!(s.to_table().contains("scenario  x"));
    }
}
