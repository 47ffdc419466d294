//! Rendering of a run's summary: the typed summaries of the scenarios ([`super::rp_guide`],
//! [`super::rrp`]) write their fields here once, with units, and get both forms from it:
//!
//! - the human table: one `key  value unit` line per field, numbers in plain decimal notation
//!   (6 significant digits) between 1e-3 and 1e6 and in scientific notation outside
//!   (`rate 1000 Hz`, `max_abs_h 3.1416e-14 m`), then the timing line;
//! - one JSON object: `{"schema": SCHEMA, "summary": KIND, <results>, "timing": {...}}`, keys in
//!   snake_case without spaces, vectors as arrays, enum values in kebab-case (`gravity-hold`,
//!   `saddle`), numbers in SI units (the unit is in the docs, docs/outputs.md), NaN and
//!   infinities as `null`; the run-dependent figures (wall time, real-time factor) only in
//!   `timing`, so two runs of the same settings give the same results object.
use serde_json::{Map, Number, Value};

/// Version of the JSON layout; bumped when a key is renamed or removed.
pub const SCHEMA: u32 = 2;

/// The wall-clock figures of a run (they vary from run to run and machine to machine).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Wall-clock time of set-up and ticks (s).
    pub wall_time_s: f64,
    /// Simulated seconds per wall-clock second.
    pub real_time_factor: f64,
}

impl Timing {
    /// The timing of `simulated` s computed in `wall` s.
    pub fn new(simulated: f64, wall: f64) -> Self {
        Self {
            wall_time_s: wall,
            real_time_factor: simulated / wall,
        }
    }

    /// "1234x (1 s simulated in 0.810 ms)".
    pub fn text(&self) -> String {
        real_time_text(self.real_time_factor)
    }
}

/// "1234.5x (1 s simulated in 0.81 ms)" for a real-time factor (simulated s per wall-clock s).
pub fn real_time_text(factor: f64) -> String {
    format!(
        "{}x (1 s simulated in {} ms)",
        plain(factor),
        plain(1e3 / factor)
    )
}

#[derive(Debug, Clone, PartialEq)]
enum Val {
    Num(f64),
    Vec(Vec<f64>),
    Text(String),
    Flag(bool),
}

#[derive(Debug, Clone, PartialEq)]
struct Entry {
    key: String,
    value: Val,
    unit: &'static str,
}

/// A summary as rendered: fields in insertion order, each with its unit, plus the timing.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    kind: &'static str,
    entries: Vec<Entry>,
    timing: Option<Timing>,
}

impl Default for Summary {
    fn default() -> Self {
        Self::new("summary")
    }
}

impl Summary {
    /// An empty summary of a `kind` (`"rp-guide"`, `"rrp"`, ...).
    pub fn new(kind: &'static str) -> Self {
        Self {
            kind,
            entries: Vec::new(),
            timing: None,
        }
    }

    /// Adds (or replaces) a number with its unit (`""` for none).
    pub fn qty(&mut self, key: &str, value: f64, unit: &'static str) -> &mut Self {
        self.set(key, Val::Num(value), unit)
    }

    /// Adds (or replaces) a number without unit.
    pub fn num(&mut self, key: &str, value: f64) -> &mut Self {
        self.qty(key, value, "")
    }

    /// Adds (or replaces) a vector with its units.
    pub fn vector(&mut self, key: &str, value: &[f64], unit: &'static str) -> &mut Self {
        self.set(key, Val::Vec(value.to_vec()), unit)
    }

    /// Adds (or replaces) a text.
    pub fn text(&mut self, key: &str, value: &str) -> &mut Self {
        self.set(key, Val::Text(value.to_owned()), "")
    }

    /// Adds (or replaces) a yes/no verdict.
    pub fn flag(&mut self, key: &str, value: bool) -> &mut Self {
        self.set(key, Val::Flag(value), "")
    }

    /// Sets the timing.
    pub fn timing(&mut self, timing: Timing) -> &mut Self {
        self.timing = Some(timing);
        self
    }

    fn set(&mut self, key: &str, value: Val, unit: &'static str) -> &mut Self {
        match self.entries.iter_mut().find(|e| e.key == key) {
            Some(e) => {
                e.value = value;
                e.unit = unit;
            }
            None => self.entries.push(Entry {
                key: key.to_owned(),
                value,
                unit,
            }),
        }
        self
    }

    /// The number stored under `key`, if any (for callers that extend a summary, e.g. HIL).
    pub fn get(&self, key: &str) -> Option<f64> {
        self.entries
            .iter()
            .find(|e| e.key == key)
            .and_then(|e| match e.value {
                Val::Num(x) => Some(x),
                _ => None,
            })
    }

    /// The vector stored under `key`, if any.
    pub fn get_vector(&self, key: &str) -> Option<&[f64]> {
        self.entries
            .iter()
            .find(|e| e.key == key)
            .and_then(|e| match &e.value {
                Val::Vec(v) => Some(v.as_slice()),
                _ => None,
            })
    }

    /// The text stored under `key`, if any.
    pub fn get_text(&self, key: &str) -> Option<&str> {
        self.entries
            .iter()
            .find(|e| e.key == key)
            .and_then(|e| match &e.value {
                Val::Text(t) => Some(t.as_str()),
                _ => None,
            })
    }

    /// The keys, in order (results only).
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.entries.iter().map(|e| e.key.as_str())
    }

    /// One JSON value (module doc for the layout).
    pub fn to_value(&self) -> Value {
        let mut m = Map::new();
        m.insert("schema".into(), Value::from(SCHEMA));
        m.insert("summary".into(), Value::from(self.kind));
        for e in &self.entries {
            let v = match &e.value {
                Val::Num(x) => number(*x),
                Val::Vec(v) => Value::Array(v.iter().map(|x| number(*x)).collect()),
                Val::Text(t) => Value::from(t.as_str()),
                Val::Flag(b) => Value::Bool(*b),
            };
            m.insert(e.key.clone(), v);
        }
        if let Some(t) = &self.timing {
            let mut tm = Map::new();
            tm.insert("wall_time_s".into(), number(t.wall_time_s));
            tm.insert("real_time_factor".into(), number(t.real_time_factor));
            m.insert("timing".into(), Value::Object(tm));
        }
        Value::Object(m)
    }

    /// One JSON object on one line (module doc for the layout).
    pub fn to_json(&self) -> String {
        self.to_value().to_string()
    }

    /// The human table (module doc).
    pub fn to_table(&self) -> String {
        let w = self.entries.iter().map(|e| e.key.len()).max().unwrap_or(0);
        let mut s = String::new();
        for e in &self.entries {
            let v = match &e.value {
                Val::Num(x) => plain(*x),
                Val::Vec(v) => format!(
                    "[{}]",
                    v.iter().map(|x| plain(*x)).collect::<Vec<_>>().join(", ")
                ),
                Val::Text(t) => t.clone(),
                Val::Flag(b) => (if *b { "yes" } else { "no" }).to_owned(),
            };
            let line = match (e.unit, &e.value) {
                ("", _) => format!("{:<w$}  {v}", e.key),
                (u, Val::Vec(_)) if u.contains(',') => format!("{:<w$}  {v} ({u})", e.key),
                (u, _) => format!("{:<w$}  {v} {u}", e.key),
            };
            s.push_str(line.trim_end());
            s.push('\n');
        }
        if let Some(t) = &self.timing {
            s.push_str(&format!(
                "{:<w$}  {} (wall time {})\n",
                "real_time",
                t.text(),
                plain(t.wall_time_s) + " s"
            ));
        }
        s
    }
}

fn number(x: f64) -> Value {
    Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// A number for people: plain decimal with 6 significant digits (trailing zeros dropped) when
/// 1e-3 <= |x| < 1e6 or x = 0, scientific (`1.2346e-14`) otherwise, `-` for NaN.
pub fn plain(x: f64) -> String {
    if x.is_nan() {
        return "-".to_owned();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.to_owned();
    }
    if x == 0.0 {
        return "0".to_owned();
    }
    let a = x.abs();
    if (1e-3..1e6).contains(&a) {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    } else {
        format!("{x:.4e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_numbers() {
        assert_eq!(plain(1000.0), "1000");
        assert_eq!(plain(0.2), "0.2");
        assert_eq!(plain(-12.345_678_9), "-12.3457");
        assert_eq!(plain(3.141_592_653_5e-14), "3.1416e-14");
        assert_eq!(plain(2.5e7), "2.5000e7");
        assert_eq!(plain(0.0), "0");
        assert_eq!(plain(f64::NAN), "-");
        assert_eq!(plain(0.001), "0.001");
    }

    #[test]
    fn summary_layout() {
        let mut s = Summary::new("test");
        s.text("scenario", "x")
            .qty("b", 2.0, "m")
            .num("a", f64::NAN)
            .qty("b", 3.0, "m")
            .vector("q", &[0.5, -1.0, 2.0], "rad, rad, m")
            .flag("ok", true)
            .timing(Timing::new(2.0, 0.001));
        let v: Value = serde_json::from_str(&s.to_json()).unwrap();
        assert_eq!(v["schema"], SCHEMA);
        assert_eq!(v["b"], 3.0);
        assert!(v["a"].is_null());
        assert_eq!(v["q"], serde_json::json!([0.5, -1.0, 2.0]));
        assert_eq!(v["ok"], true);
        assert_eq!(v["timing"]["real_time_factor"], 2000.0);
        assert_eq!(s.get("b"), Some(3.0));
        let t = s.to_table();
        assert!(t.contains("b         3 m\n"), "{t}");
        assert!(t.contains("[0.5, -1, 2] (rad, rad, m)"), "{t}");
        assert!(t.contains("2000x"), "{t}");
    }
}
