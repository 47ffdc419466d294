//! Shared run output: a run is a [`Table`] of named `f64` columns over time, written as CSV
//! (one header row, one row per tick) and drawn as PNG line plots with `plotters`.
//!
//! Plot text uses the DejaVu Sans font embedded by the `dejavu` crate through plotters'
//! `ab_glyph` backend, so no system font or fontconfig is needed on the machine.
use anyhow::{bail, Context, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// A run's record: named columns of equal length, one value per tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Table {
    /// An empty table with these column names (the first is usually time `t`, s).
    pub fn new<S: AsRef<str>>(names: &[S]) -> Self {
        Self {
            names: names.iter().map(|s| s.as_ref().to_owned()).collect(),
            columns: vec![Vec::new(); names.len()],
        }
    }

    /// Appends one row; its length must equal the number of columns.
    pub fn push(&mut self, row: &[f64]) -> Result<()> {
        if row.len() != self.columns.len() {
            bail!(
                "row has {} values, the table has {} columns",
                row.len(),
                self.columns.len()
            );
        }
        for (col, &v) in self.columns.iter_mut().zip(row) {
            col.push(v);
        }
        Ok(())
    }

    /// Column names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// True when no row has been pushed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The column called `name`, if any.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .and_then(|i| self.columns.get(i))
            .map(Vec::as_slice)
    }

    /// The column called `name`, or an error naming it.
    pub fn require(&self, name: &str) -> Result<&[f64]> {
        self.column(name)
            .with_context(|| format!("no column named {name:?} in the run table"))
    }

    /// Largest |value| of a column (0 for an empty column; NaN if any value is NaN).
    pub fn max_abs(&self, name: &str) -> Result<f64> {
        Ok(self.require(name)?.iter().fold(0.0_f64, |m, v| {
            if v.is_nan() {
                f64::NAN
            } else {
                m.max(v.abs())
            }
        }))
    }

    /// Writes the table as CSV: a header row with the column names, then one row per tick.
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        let mut w = csv::Writer::from_path(path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        w.write_record(&self.names)?;
        let mut record = Vec::with_capacity(self.names.len());
        for i in 0..self.len() {
            record.clear();
            for col in &self.columns {
                record.push(col.get(i).copied().unwrap_or(f64::NAN).to_string());
            }
            w.write_record(&record)?;
        }
        w.flush()
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    }
}

/// Vertical axis of a plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// The values as they are.
    Linear,
    /// log10 of |value| (for errors that decay exponentially); values below 1e-15 are clipped.
    LogAbs,
}

/// One PNG plot: some columns of a table against one of them (usually `t`).
#[derive(Debug, Clone, PartialEq)]
pub struct PlotSpec {
    /// File name inside the output directory, e.g. `"lambda.png"`.
    pub file: String,
    /// Caption drawn above the plot.
    pub title: String,
    /// Column on the horizontal axis.
    pub x: String,
    /// Columns drawn as lines, one colour each, with a legend.
    pub y: Vec<String>,
    /// Label of the vertical axis (with its unit).
    pub y_label: String,
    /// Vertical scale.
    pub scale: Scale,
}

impl PlotSpec {
    /// A linear plot of `y` columns against `t`.
    pub fn over_time(file: &str, title: &str, y: &[&str], y_label: &str) -> Self {
        Self {
            file: file.to_owned(),
            title: title.to_owned(),
            x: "t".to_owned(),
            y: y.iter().map(|s| (*s).to_owned()).collect(),
            y_label: y_label.to_owned(),
            scale: Scale::Linear,
        }
    }

    /// The same plot with a log10 |y| axis.
    pub fn log_abs(mut self) -> Self {
        self.scale = Scale::LogAbs;
        self
    }
}

/// Font family name under which the embedded DejaVu Sans is registered.
const FONT: &str = "sans-serif";
/// Smallest |value| drawn on a [`Scale::LogAbs`] axis.
const LOG_FLOOR: f64 = 1e-15;
/// Line colours, cycled over the series of one plot.
const PALETTE: [RGBColor; 6] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
];

fn register_font() -> Result<()> {
    static ONCE: Once = Once::new();
    let mut ok = true;
    ONCE.call_once(|| {
        ok = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .is_ok();
    });
    if ok {
        Ok(())
    } else {
        bail!("the embedded DejaVu Sans font could not be loaded")
    }
}

/// Lower and upper bounds of the finite values, widened a little (and to a non-empty range).
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-12 * lo.abs().max(hi.abs()) && span > 0.0 {
        0.05 * span
    } else {
        // constant series: open a small window around the value
        0.5 * lo.abs().max(1e-12)
    };
    (lo - pad, hi + pad)
}

/// Draws one plot of `table` as a PNG file at `path` (1000 x 500 pixels).
pub fn plot(table: &Table, spec: &PlotSpec, path: &Path) -> Result<()> {
    register_font()?;
    let x = table.require(&spec.x)?;
    let series: Vec<(&str, Vec<f64>)> = spec
        .y
        .iter()
        .map(|name| {
            let col = table.require(name)?;
            let ys = match spec.scale {
                Scale::Linear => col.to_vec(),
                Scale::LogAbs => col.iter().map(|v| v.abs().max(LOG_FLOOR).log10()).collect(),
            };
            Ok((name.as_str(), ys))
        })
        .collect::<Result<_>>()?;
    let (x0, x1) = padded_range(x.iter().copied());
    let (y0, y1) = padded_range(series.iter().flat_map(|(_, ys)| ys.iter().copied()));
    let y_label = match spec.scale {
        Scale::Linear => spec.y_label.clone(),
        Scale::LogAbs => format!("log10 |{}|", spec.y_label),
    };

    let root = BitMapBackend::new(path, (1000, 500)).into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error + '_>> {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&spec.title, (FONT, 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(if spec.x == "t" {
                "t [s]"
            } else {
                spec.x.as_str()
            })
            .y_desc(y_label.as_str())
            .label_style((FONT, 14))
            .draw()?;
        for (i, (name, ys)) in series.iter().enumerate() {
            let color = PALETTE.get(i % PALETTE.len()).copied().unwrap_or(BLACK);
            let points = x
                .iter()
                .zip(ys)
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .map(|(&a, &b)| (a, b));
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))?
                .label(*name)
                .legend(move |(px, py)| {
                    PathElement::new(vec![(px, py), (px + 20, py)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("plot {}: {e}", path.display()))
}

/// Writes `run.csv` and every plot of `specs` into `dir` (created if missing); returns the
/// paths written.
pub fn write_run(table: &Table, specs: &[PlotSpec], dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut written = Vec::with_capacity(specs.len() + 1);
    let csv = dir.join("run.csv");
    table.write_csv(&csv)?;
    written.push(csv);
    for spec in specs {
        let p = dir.join(&spec.file);
        plot(table, spec, &p)?;
        written.push(p);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_checks_row_length() {
        let mut t = Table::new(&["t", "a"]);
        assert!(t.push(&[0.0, 1.0]).is_ok());
        assert!(t.push(&[0.0]).is_err());
        assert_eq!(t.len(), 1);
        assert_eq!(t.column("a"), Some(&[1.0][..]));
        assert!(t.column("b").is_none());
    }

    #[test]
    fn csv_round_trip() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("host-sim-output-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let mut t = Table::new(&["t", "x"]);
        t.push(&[0.0, -1.5])?;
        t.push(&[0.001, 2.25e-9])?;
        let p = dir.join("t.csv");
        t.write_csv(&p)?;
        let mut r = csv::Reader::from_path(&p)?;
        assert_eq!(r.headers()?.iter().collect::<Vec<_>>(), vec!["t", "x"]);
        let rows: Vec<Vec<f64>> = r
            .records()
            .map(|rec| rec.map(|r| r.iter().map(|v| v.parse().unwrap_or(f64::NAN)).collect()))
            .collect::<Result<_, _>>()?;
        assert_eq!(rows, vec![vec![0.0, -1.5], vec![0.001, 2.25e-9]]);
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn png_is_written_with_text() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("host-sim-plot-{}", std::process::id()));
        let mut t = Table::new(&["t", "e"]);
        for i in 0..200 {
            let ti = f64::from(i) * 0.01;
            t.push(&[ti, (-3.0 * ti).exp()])?;
        }
        let specs = [
            PlotSpec::over_time("e.png", "decay", &["e"], "e"),
            PlotSpec::over_time("loge.png", "decay (log)", &["e"], "e").log_abs(),
        ];
        let files = write_run(&t, &specs, &dir)?;
        assert_eq!(files.len(), 3);
        for f in &files[1..] {
            let bytes = std::fs::read(f)?;
            assert_eq!(bytes.get(..8), Some(&b"\x89PNG\r\n\x1a\n"[..]));
        }
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }
}
