//! Shared run output: a run's rows (named `f64` columns over time) go to [`RowSink`]s: a CSV
//! file streamed to disk ([`CsvStream`], one header row, one row per tick), a bounded
//! [`PlotBuffer`] for the PNG line plots drawn with `plotters`, or a whole in-memory [`Table`].
//! Every file is written atomically ([`AtomicFile`]: a temporary in the same directory, renamed
//! when complete), and errors name the file. The columns of each run and their units are listed
//! in docs/outputs.md (checked against the code by `host-sim/tests/scenario_outputs.rs`).
//!
//! Plot text uses the DejaVu Sans font embedded by the `dejavu` crate through plotters'
//! `ab_glyph` backend, so no system font or fontconfig is needed on the machine.
use anyhow::{bail, Context, Result};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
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

    /// Keeps every other row (rows 0, 2, 4, ...).
    pub fn thin(&mut self) {
        for col in &mut self.columns {
            let mut i = 0;
            col.retain(|_| {
                i += 1;
                i % 2 == 1
            });
        }
    }

    /// Writes the table as CSV (a header row with the column names, then one row per tick),
    /// atomically; returns the path.
    pub fn write_csv(&self, path: &Path) -> Result<PathBuf> {
        let mut w = CsvStream::create(path, &self.names)?;
        let mut row = Vec::with_capacity(self.names.len());
        for i in 0..self.len() {
            row.clear();
            row.extend(
                self.columns
                    .iter()
                    .map(|c| c.get(i).copied().unwrap_or(f64::NAN)),
            );
            w.push(&row)?;
        }
        w.finish()
    }
}

/// One column of a run's CSV: name, unit, meaning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ColumnDoc {
    /// Header name.
    pub name: &'static str,
    /// SI unit (`1` for a pure number).
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
}

impl ColumnDoc {
    /// A column: header name, SI unit, meaning.
    pub const fn new(name: &'static str, unit: &'static str, doc: &'static str) -> Self {
        Self { name, unit, doc }
    }

    /// The first column of every run: time.
    pub const TIME: Self = Self::new("t", "s", "time t_k at the start of the control period");
}

/// The names of a column list, in order.
pub const fn column_names<const N: usize>(docs: &[ColumnDoc; N]) -> [&'static str; N] {
    let mut out = [""; N];
    let mut i = 0;
    while i < N {
        out[i] = docs[i].name;
        i += 1;
    }
    out
}

/// A Markdown table of `columns` (`| column | unit | meaning |`), as docs/outputs.md lists them.
pub fn columns_markdown(columns: &[ColumnDoc]) -> String {
    let mut s = String::from("| column | unit | meaning |\n|---|---|---|\n");
    for c in columns {
        s.push_str(&format!("| `{}` | {} | {} |\n", c.name, c.unit, c.doc));
    }
    s
}

/// Where the rows of a run go, one call per tick: the online analysis, a [`CsvStream`], a
/// [`PlotBuffer`], or a whole in-memory [`Table`].
pub trait RowSink {
    /// Takes one row (the columns of the run, in order).
    fn push(&mut self, row: &[f64]) -> Result<()>;
}

impl RowSink for Table {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        Table::push(self, row)
    }
}

/// A sink that keeps nothing (rows nobody reads: `host-sim plant --device-only`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Discard;

impl RowSink for Discard {
    fn push(&mut self, _row: &[f64]) -> Result<()> {
        Ok(())
    }
}

impl<S: RowSink + ?Sized> RowSink for &mut S {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        (**self).push(row)
    }
}

/// A file written under a temporary name in its destination's directory and renamed onto the
/// destination by [`AtomicFile::commit`]: a failed or interrupted write (a full disk) leaves the
/// previous file or none, never a truncated one. Dropped uncommitted, the temporary is removed.
#[derive(Debug)]
pub struct AtomicFile {
    dest: PathBuf,
    tmp: PathBuf,
    file: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Opens the temporary file of `dest` (`.NAME.tmp-PID` in the same directory).
    pub fn create(dest: &Path) -> Result<Self> {
        let tmp = temporary_of(dest)?;
        let file = File::create(&tmp)
            .with_context(|| format!("cannot create {} (for {})", tmp.display(), dest.display()))?;
        Ok(Self {
            dest: dest.to_owned(),
            tmp,
            file: Some(BufWriter::new(file)),
        })
    }

    /// The destination path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Flushes, syncs and renames the temporary onto the destination.
    pub fn commit(mut self) -> Result<PathBuf> {
        let name = self.dest.display().to_string();
        let w = self.file.take().context("file already committed")?;
        let f = w
            .into_inner()
            .map_err(|e| anyhow::anyhow!("cannot write {name}: {}", e.error()))?;
        f.sync_all()
            .with_context(|| format!("cannot write {name}"))?;
        drop(f);
        std::fs::rename(&self.tmp, &self.dest)
            .with_context(|| format!("cannot rename {} to {name}", self.tmp.display()))?;
        Ok(self.dest.clone())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.file {
            Some(f) => f.write(buf),
            None => Err(std::io::Error::other("file already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.file {
            Some(f) => f.flush(),
            None => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// `.NAME.tmp-PID` next to `dest` (for a plot, `.NAME.tmp-PID.png`: the bitmap encoder picks the
/// format from the extension).
fn temporary_of(dest: &Path) -> Result<PathBuf> {
    let name = dest
        .file_name()
        .with_context(|| format!("{} names no file", dest.display()))?
        .to_string_lossy();
    let ext = dest
        .extension()
        .map_or(String::new(), |e| format!(".{}", e.to_string_lossy()));
    Ok(dest.with_file_name(format!(".{name}.tmp-{}{ext}", std::process::id())))
}

/// Writes `bytes` to `path` atomically ([`AtomicFile`]); errors name the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<PathBuf> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)
        .with_context(|| format!("cannot write {}", path.display()))?;
    f.commit()
}

/// Creates `dir` if needed and checks that a file can be created in it, before any simulation
/// (a run whose outputs cannot be written fails at once, not after the run).
pub fn prepare_out_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("--out {}: cannot create the directory", dir.display()))?;
    let probe = dir.join(format!(".host-sim-probe-{}", std::process::id()));
    File::create(&probe)
        .with_context(|| format!("--out {}: cannot create a file there", dir.display()))?;
    std::fs::remove_file(&probe)
        .with_context(|| format!("--out {}: cannot remove {}", dir.display(), probe.display()))?;
    Ok(())
}

/// The rows of a run streamed to a CSV file (header row of column names, one row per tick,
/// numbers in shortest round-trip form), written atomically: [`CsvStream::finish`] renames the
/// complete file into place.
pub struct CsvStream {
    w: csv::Writer<AtomicFile>,
    record: Vec<String>,
    columns: usize,
    dest: PathBuf,
}

impl CsvStream {
    /// Starts `path` with the header `names`.
    pub fn create<S: AsRef<str>>(path: &Path, names: &[S]) -> Result<Self> {
        let mut w = csv::Writer::from_writer(AtomicFile::create(path)?);
        w.write_record(names.iter().map(AsRef::as_ref))
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Self {
            w,
            record: Vec::with_capacity(names.len()),
            columns: names.len(),
            dest: path.to_owned(),
        })
    }

    /// Flushes and renames the file into place; returns its path.
    pub fn finish(self) -> Result<PathBuf> {
        let dest = self.dest.clone();
        let f = self
            .w
            .into_inner()
            .map_err(|e| anyhow::anyhow!("cannot write {}: {}", dest.display(), e.error()))?;
        f.commit()
    }
}

impl RowSink for CsvStream {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        if row.len() != self.columns {
            bail!(
                "{}: row has {} values, the file has {} columns",
                self.dest.display(),
                row.len(),
                self.columns
            );
        }
        self.record.clear();
        self.record.extend(row.iter().map(f64::to_string));
        self.w
            .write_record(&self.record)
            .with_context(|| format!("cannot write {}", self.dest.display()))
    }
}

/// A bounded copy of a run for its plots: every `stride`-th row, at most `2 * cap` rows; when
/// full it drops every other row and doubles the stride. The last row is always kept, so a
/// plot ends where the run ends. Memory is O(cap) whatever the run's length.
#[derive(Debug, Clone)]
pub struct PlotBuffer {
    table: Table,
    last: Option<Vec<f64>>,
    stride: usize,
    seen: usize,
    cap: usize,
}

impl PlotBuffer {
    /// Rows kept per plot by default (a plot is 1000 pixels wide).
    pub const DEFAULT_CAP: usize = 4000;

    /// A buffer with these columns keeping between `cap` and `2 cap` rows.
    pub fn new<S: AsRef<str>>(names: &[S], cap: usize) -> Self {
        Self {
            table: Table::new(names),
            last: None,
            stride: 1,
            seen: 0,
            cap: cap.max(2),
        }
    }

    /// The kept rows (with the run's last row).
    pub fn table(&self) -> Result<Table> {
        let mut t = self.table.clone();
        if let Some(last) = &self.last {
            t.push(last)?;
        }
        Ok(t)
    }
}

impl RowSink for PlotBuffer {
    fn push(&mut self, row: &[f64]) -> Result<()> {
        if self.seen.is_multiple_of(self.stride) {
            self.table.push(row)?;
            self.last = None;
            if self.table.len() >= 2 * self.cap {
                self.table.thin();
                self.stride *= 2;
            }
        } else {
            match &mut self.last {
                Some(l) => {
                    l.clear();
                    l.extend_from_slice(row);
                }
                None => self.last = Some(row.to_vec()),
            }
        }
        self.seen += 1;
        Ok(())
    }
}

/// Vertical axis of a plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// The values as they are.
    Linear,
    /// |value| on a logarithmic axis (for errors that decay exponentially); values below 1e-15
    /// are clipped.
    LogAbs,
}

/// One curve of a plot: a column minus an offset, with its legend label.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Column of the table.
    pub column: String,
    /// Legend label.
    pub label: String,
    /// Subtracted from every value (e.g. the hold pose, for a drift).
    pub offset: f64,
}

/// A horizontal reference line (a set-point, a target), drawn dashed.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Legend label.
    pub label: String,
    /// Its value.
    pub value: f64,
    /// Index of the series whose colour it takes.
    pub colour_of: usize,
    /// An angle (rad): drawn in the turn (value + 2 pi k) nearest the last value of that series,
    /// so a joint that ends one turn away from its wrapped target is seen to reach it.
    pub angle: bool,
}

/// One PNG plot: some columns of a table against one of them (usually `t`), with reference
/// lines.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotSpec {
    /// File name inside the output directory, e.g. `"lambda.png"`.
    pub file: String,
    /// Caption drawn above the plot.
    pub title: String,
    /// Column on the horizontal axis.
    pub x: String,
    /// Curves, one colour each, with a legend beside the plot.
    pub series: Vec<Series>,
    /// Dashed reference lines.
    pub references: Vec<Reference>,
    /// Label of the vertical axis (with its unit).
    pub y_label: String,
    /// Vertical scale.
    pub scale: Scale,
}

impl PlotSpec {
    /// A linear plot of the `y` columns (labelled by their names) against `t`.
    pub fn over_time(file: &str, title: &str, y: &[&str], y_label: &str) -> Self {
        Self {
            file: file.to_owned(),
            title: title.to_owned(),
            x: "t".to_owned(),
            series: y
                .iter()
                .map(|s| Series {
                    column: (*s).to_owned(),
                    label: (*s).to_owned(),
                    offset: 0.0,
                })
                .collect(),
            references: Vec::new(),
            y_label: y_label.to_owned(),
            scale: Scale::Linear,
        }
    }

    /// The same plot with a logarithmic |y| axis.
    pub fn log_abs(mut self) -> Self {
        self.scale = Scale::LogAbs;
        self
    }

    /// Adds a curve: `column - offset`, labelled `label`.
    pub fn with(mut self, column: &str, label: &str, offset: f64) -> Self {
        self.series.push(Series {
            column: column.to_owned(),
            label: label.to_owned(),
            offset,
        });
        self
    }

    /// Relabels the curves (in order).
    pub fn labels(mut self, labels: &[&str]) -> Self {
        for (s, l) in self.series.iter_mut().zip(labels) {
            (*l).clone_into(&mut s.label);
        }
        self
    }

    /// Adds a dashed reference line at `value` in the colour of series `colour_of`.
    pub fn reference(mut self, label: &str, value: f64, colour_of: usize) -> Self {
        self.references.push(Reference {
            label: label.to_owned(),
            value,
            colour_of,
            angle: false,
        });
        self
    }

    /// As [`PlotSpec::reference`] for an angle: drawn in the turn of the series' last value.
    pub fn angle_reference(mut self, label: &str, value: f64, colour_of: usize) -> Self {
        self = self.reference(label, value, colour_of);
        if let Some(r) = self.references.last_mut() {
            r.angle = true;
        }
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
/// Size of a plot and width of the legend panel on its right (pixels).
const SIZE: (u32, u32) = (1100, 500);
const LEGEND_W: u32 = 250;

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

/// Tick label of `v` on a linear axis spanning (lo, hi): plain decimals with as many digits as
/// the span needs, scientific notation when the values are below 1e-3 or above 1e5 (so an axis
/// of |h| ~ 1e-14 reads 1.0e-14, 2.0e-14, ... rather than 0.0 everywhere).
pub fn tick_label(v: f64, lo: f64, hi: f64) -> String {
    let span = (hi - lo).abs();
    let m = lo.abs().max(hi.abs());
    if v == 0.0 || v.abs() <= 1e-9 * span {
        return "0".to_owned();
    }
    if !(span > 0.0 && m > 0.0) {
        return format!("{v}");
    }
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    if !(1e-3..1e5).contains(&m) {
        let digits = ((m / span).log10().ceil() as i32 + 1).clamp(1, 8) as usize;
        format!("{v:.digits$e}")
    } else {
        let decimals = ((-(span / 10.0).log10()).ceil() as i32 + 1).clamp(0, 12) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    }
}

/// Tick label of a point `e` of a log10 axis spanning `span` decades: `1e-14` at a decade, else
/// the value (`3.2e-14`) with the digits that tell neighbouring ticks apart.
fn log_tick_label(e: f64, span: f64) -> String {
    if (e - e.round()).abs() < 1e-9 {
        return format!("1e{}", e.round());
    }
    // ticks about span / 10 decades apart differ by a relative 2.3 span / 10
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let digits = ((-(0.23 * span).log10()).ceil() as i32).clamp(1, 8) as usize;
    format!("{:.digits$e}", 10f64.powf(e))
}

/// How the vertical axis shows a plot's values. A [`Scale::LogAbs`] plot whose values span less
/// than [`MIN_LOG_DECADES`] is drawn linear in |value| (a log axis over 1e-6 decades labels
/// every tick 2.6e-9); a linear axis whose values differ by much less than their size shows
/// them less an offset named in the axis title (10 +- 2.5e-9 N would read 9.9999999975).
#[derive(Debug, Clone, Copy, PartialEq)]
struct YAxis {
    /// Values taken as |value| (a [`Scale::LogAbs`] plot).
    abs: bool,
    /// A log10 axis.
    log: bool,
    /// Subtracted from every value of a linear axis (0 for none).
    offset: f64,
    /// A linear axis shows (value - offset) / factor: a power of ten that brings values far
    /// from 1 (|h| ~ 1e-16 m) to plain tick labels, named in the unit (`[x1e-16 m]`); 1 for none.
    factor: f64,
}

/// A log axis over fewer decades than this is drawn linear.
const MIN_LOG_DECADES: f64 = 0.3;
/// Values spread over less than this fraction of their size are drawn less an offset.
const OFFSET_BELOW: f64 = 1e-4;

impl YAxis {
    /// The axis for these curves and reference lines.
    fn of(spec: &PlotSpec, series: &[(&str, Vec<f64>)], refs: &[(&str, f64, usize)]) -> Self {
        let abs = spec.scale == Scale::LogAbs;
        let values = || {
            series
                .iter()
                .flat_map(|(_, ys)| ys.iter().copied())
                .chain(refs.iter().map(|r| r.1))
                .filter(|v| v.is_finite())
                .map(move |v| if abs { v.abs() } else { v })
        };
        let range = |f: fn(f64) -> f64| {
            values()
                .map(f)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        };
        let (dlo, dhi) = range(|v| v.max(LOG_FLOOR).log10());
        let log = abs && dhi - dlo >= MIN_LOG_DECADES;
        let (lo, hi) = range(|v| v);
        let size = lo.abs().max(hi.abs());
        let offset = if !log && lo.is_finite() && hi - lo < OFFSET_BELOW * size {
            // a reference line's value if one lies near, else the middle rounded to 10x the
            // spread's order of magnitude
            let step = 10f64.powf((hi - lo).max(size * 1e-15).log10().ceil() + 1.0);
            refs.iter()
                .map(|r| r.1)
                .find(|v| (lo - step..=hi + step).contains(v))
                .unwrap_or_else(|| {
                    // the middle with the digits down to `step`, so the title shows it exactly
                    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                    let digits = (size / step).log10().ceil().clamp(0.0, 15.0) as usize;
                    let mid = 0.5 * (lo + hi);
                    format!("{mid:.digits$e}").parse().unwrap_or(mid)
                })
        } else {
            0.0
        };
        let m = (lo - offset).abs().max((hi - offset).abs());
        let factor = if !log && m.is_finite() && m > 0.0 && !(1e-3..1e5).contains(&m) {
            10f64.powf(m.log10().floor())
        } else {
            1.0
        };
        Self {
            abs,
            log,
            offset,
            factor,
        }
    }

    /// A value in axis coordinates.
    fn map(&self, v: f64) -> f64 {
        let v = if self.abs { v.abs() } else { v };
        if self.log {
            v.max(LOG_FLOOR).log10()
        } else {
            (v - self.offset) / self.factor
        }
    }

    /// The axis title for values labelled `y_label` (`name [unit]`).
    fn label(&self, y_label: &str) -> String {
        let (name, unit) = match y_label.split_once(" [") {
            Some((n, u)) => (n.to_owned(), u.trim_end_matches(']').to_owned()),
            None => (y_label.to_owned(), String::new()),
        };
        let unit = match (self.factor == 1.0, unit.is_empty()) {
            (true, true) => String::new(),
            (true, false) => format!(" [{unit}]"),
            (false, true) => format!(" [x{:e}]", self.factor),
            (false, false) => format!(" [x{:e} {unit}]", self.factor),
        };
        let name = if self.abs && !name.starts_with('|') {
            format!("|{name}|")
        } else {
            name
        };
        let number = |o: f64| {
            if (1e-3..1e5).contains(&o) {
                format!("{o}")
            } else {
                format!("{o:e}")
            }
        };
        let name = match self.offset {
            o if o > 0.0 => format!("{name} - {}", number(o)),
            o if o < 0.0 => format!("{name} + {}", number(-o)),
            _ => name,
        };
        if self.log {
            format!("{name}{unit}, log scale")
        } else {
            format!("{name}{unit}")
        }
    }
}

/// The reference lines of `spec` as drawn next to the curves `raw`: (label, value, colour);
/// an angle reference moved to the turn (value + 2 pi k) nearest its series' last value.
fn placed_references<'a>(
    spec: &'a PlotSpec,
    raw: &[(&str, Vec<f64>)],
) -> Vec<(&'a str, f64, usize)> {
    spec.references
        .iter()
        .map(|r| {
            let end = raw
                .get(r.colour_of)
                .and_then(|(_, ys)| ys.iter().rev().find(|v| v.is_finite()));
            let value = match end {
                Some(end) if r.angle => {
                    let turn = std::f64::consts::TAU;
                    end + (r.value - end + 0.5 * turn).rem_euclid(turn) - 0.5 * turn
                }
                _ => r.value,
            };
            (r.label.as_str(), value, r.colour_of)
        })
        .collect()
}

/// Draws one plot of `table` as a PNG file at `path` (1100 x 500 pixels, the legend in a panel
/// on the right), written atomically.
pub fn plot(table: &Table, spec: &PlotSpec, path: &Path) -> Result<()> {
    register_font()?;
    let x = table.require(&spec.x)?;
    // the curves' values (column - the series' offset) and the reference lines, before scaling
    let raw: Vec<(&str, Vec<f64>)> = spec
        .series
        .iter()
        .map(|s| {
            let col = table.require(&s.column)?;
            Ok((s.label.as_str(), col.iter().map(|v| v - s.offset).collect()))
        })
        .collect::<Result<_>>()?;
    let raw_refs = placed_references(spec, &raw);
    let axis = YAxis::of(spec, &raw, &raw_refs);
    let map = |v: f64| axis.map(v);
    let series: Vec<(&str, Vec<f64>)> = raw
        .iter()
        .map(|(l, ys)| (*l, ys.iter().map(|&v| map(v)).collect()))
        .collect();
    let refs: Vec<(&str, f64, usize)> = raw_refs.iter().map(|&(l, v, c)| (l, map(v), c)).collect();
    let (x0, x1) = padded_range(x.iter().copied());
    let (y0, y1) = padded_range(
        series
            .iter()
            .flat_map(|(_, ys)| ys.iter().copied())
            .chain(refs.iter().map(|r| r.1)),
    );
    let y_label = axis.label(&spec.y_label);
    let colour = |i: usize| PALETTE.get(i % PALETTE.len()).copied().unwrap_or(BLACK);
    let y_fmt = |v: &f64| {
        if axis.log {
            log_tick_label(*v, y1 - y0)
        } else {
            tick_label(*v, y0, y1)
        }
    };
    let x_fmt = |v: &f64| tick_label(*v, x0, x1);

    let tmp = temporary_of(path)?;
    let root = BitMapBackend::new(&tmp, SIZE).into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error + '_>> {
        root.fill(&WHITE)?;
        let (main, legend) = root.split_horizontally(SIZE.0 - LEGEND_W);
        let mut chart = ChartBuilder::on(&main)
            .caption(&spec.title, (FONT, 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(95)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(if spec.x == "t" {
                "t [s]"
            } else {
                spec.x.as_str()
            })
            .y_desc(y_label.as_str())
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .draw()?;
        for (i, (_, ys)) in series.iter().enumerate() {
            let points: Vec<(f64, f64)> = x
                .iter()
                .zip(ys)
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .map(|(&a, &b)| (a, b))
                .collect();
            // one path per segment: plotters joins a 2-px polyline with miters, which shoot far
            // out of the chart where a dense curve turns back (plotters-rs/plotters#549)
            let style = colour(i).stroke_width(2);
            chart.draw_series(
                points
                    .windows(2)
                    .map(|w| PathElement::new(w.to_vec(), style)),
            )?;
            if let [only] = points.as_slice() {
                chart.draw_series(std::iter::once(Circle::new(*only, 2, style.filled())))?;
            }
        }
        for &(_, v, c) in &refs {
            chart.draw_series(DashedLineSeries::new(
                [(x0, v), (x1, v)],
                10,
                6,
                colour(c).stroke_width(2),
            ))?;
        }
        // the legend, beside the plot (never over a curve)
        let mut y = 50;
        let entries = series
            .iter()
            .enumerate()
            .map(|(i, (l, _))| (*l, i, false))
            .chain(refs.iter().map(|&(l, _, c)| (l, c, true)));
        for (label, c, dashed) in entries {
            let style = colour(c).stroke_width(2);
            if dashed {
                legend.draw(&DashedPathElement::new(vec![(8, y), (38, y)], 6, 4, style))?;
            } else {
                legend.draw(&PathElement::new(vec![(8, y), (38, y)], style))?;
            }
            legend.draw(&Text::new(
                label.to_owned(),
                (46, y - 8),
                (FONT, 15).into_font(),
            ))?;
            y += 24;
        }
        root.present()?;
        Ok(())
    };
    let result = draw().map_err(|e| anyhow::anyhow!("plot {}: {e}", path.display()));
    drop(root);
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
}

/// Draws every plot of `specs` from `table` into `dir`; returns the paths written.
pub fn write_plots(table: &Table, specs: &[PlotSpec], dir: &Path) -> Result<Vec<PathBuf>> {
    specs
        .iter()
        .map(|spec| {
            let p = dir.join(&spec.file);
            plot(table, spec, &p)?;
            Ok(p)
        })
        .collect()
}

/// Writes `run.csv` and every plot of `specs` into `dir` (created if missing) from a whole
/// table; returns the paths written.
pub fn write_run(table: &Table, specs: &[PlotSpec], dir: &Path) -> Result<Vec<PathBuf>> {
    prepare_out_dir(dir)?;
    let mut written = vec![table.write_csv(&dir.join("run.csv"))?];
    written.extend(write_plots(table, specs, dir)?);
    Ok(written)
}

/// The files of `--out DIR`: `run.csv` streamed as the run goes ([`CsvStream`]) and the plots,
/// drawn at the end from a bounded [`PlotBuffer`]. [`RunFiles::start`] checks the directory
/// before any simulation.
pub struct RunFiles {
    dir: PathBuf,
    /// The streamed `run.csv`.
    pub csv: CsvStream,
    /// The rows kept for the plots.
    pub plots: PlotBuffer,
}

impl RunFiles {
    /// Prepares `dir` ([`prepare_out_dir`]) and starts `run.csv` with these columns.
    pub fn start<S: AsRef<str>>(dir: &Path, columns: &[S]) -> Result<Self> {
        prepare_out_dir(dir)?;
        Ok(Self {
            dir: dir.to_owned(),
            csv: CsvStream::create(&dir.join("run.csv"), columns)?,
            plots: PlotBuffer::new(columns, PlotBuffer::DEFAULT_CAP),
        })
    }

    /// The sinks of `files` for a run: the CSV stream and the plot buffer (none without
    /// `--out`).
    pub fn sinks(files: &mut Option<Self>) -> Vec<&mut dyn RowSink> {
        match files {
            Some(f) => vec![&mut f.csv, &mut f.plots],
            None => Vec::new(),
        }
    }

    /// Completes `run.csv` and draws `specs`; returns the paths written.
    pub fn finish(self, specs: &[PlotSpec]) -> Result<Vec<PathBuf>> {
        let mut written = vec![self.csv.finish()?];
        written.extend(write_plots(&self.plots.table()?, specs, &self.dir)?);
        Ok(written)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plot_buffer_stays_bounded_and_keeps_the_last_row() -> Result<()> {
        let mut b = PlotBuffer::new(&["t", "x"], 100);
        for k in 0..100_000_u32 {
            RowSink::push(&mut b, &[f64::from(k), -f64::from(k)])?;
        }
        let t = b.table()?;
        assert!(t.len() >= 100 && t.len() <= 201, "{} rows", t.len());
        assert_eq!(t.column("t").and_then(|c| c.last()), Some(&99_999.0));
        assert_eq!(t.column("t").and_then(|c| c.first()), Some(&0.0));
        // rows kept at a uniform stride (a power of two)
        let c = t.column("t").unwrap_or_default();
        let stride = c[1] - c[0];
        assert!(c[..c.len() - 1].windows(2).all(|w| w[1] - w[0] == stride));
        Ok(())
    }

    #[test]
    fn atomic_files_appear_only_when_complete() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("host-sim-atomic-{}", std::process::id()));
        prepare_out_dir(&dir)?;
        let p = dir.join("run.csv");
        {
            let mut w = CsvStream::create(&p, &["t", "x"])?;
            w.push(&[0.0, 1.0])?;
            // dropped unfinished (an error mid-run): neither the file nor its temporary remain
        }
        assert!(!p.exists());
        assert_eq!(std::fs::read_dir(&dir)?.count(), 0);
        let mut w = CsvStream::create(&p, &["t", "x"])?;
        w.push(&[0.0, 1.0])?;
        assert!(w.push(&[0.0]).is_err());
        w.finish()?;
        assert_eq!(std::fs::read_to_string(&p)?, "t,x\n0,1\n");
        assert_eq!(std::fs::read_dir(&dir)?.count(), 1);
        // a directory that cannot hold files is refused up front, naming it
        let not_dir = p.join("sub");
        let e = prepare_out_dir(&not_dir).unwrap_err().to_string();
        assert!(e.contains("--out") && e.contains("sub"), "{e}");
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn tick_labels_show_small_values() {
        assert_eq!(tick_label(2.0e-14, 0.0, 3.0e-14), "2.0e-14");
        assert_eq!(tick_label(0.25, 0.0, 1.0), "0.25");
        assert_eq!(tick_label(1e-25, -1e-8, 2e-8), "0");
        assert_eq!(tick_label(3.0, 0.0, 10.0), "3");
        assert_eq!(log_tick_label(-14.0, 3.0), "1e-14");
        assert_eq!(log_tick_label(-8.5, 3.0), "3.2e-9");
        // ticks 0.01 decades apart are told apart
        assert_ne!(log_tick_label(-8.5, 0.1), log_tick_label(-8.49, 0.1));
    }

    #[test]
    fn narrow_axes_get_an_offset_or_turn_linear() {
        let spec = PlotSpec::over_time("l.png", "l", &["lambda"], "lambda [N]");
        let near_10 = vec![("lambda", vec![10.0 - 2.5e-9, 10.0 - 2.6e-9])];
        let refs = [("lambda_d", 10.0, 0)];
        let a = YAxis::of(&spec, &near_10, &refs);
        assert_eq!((a.log, a.offset), (false, 10.0));
        assert_eq!(a.label(&spec.y_label), "lambda - 10 [x1e-9 N]");
        assert!((a.map(10.0 - 2.5e-9) + 2.5).abs() < 1e-6);
        // tiny values: plain ticks in a scaled unit
        let h = vec![("h", vec![-9.3e-16, -3.3e-17])];
        let a = YAxis::of(&spec, &h, &[]);
        assert_eq!((a.offset, a.factor), (0.0, 1e-16));
        assert_eq!(a.label("h [m]"), "h [x1e-16 m]");
        // no reference: the middle rounded to 10x the spread's magnitude
        let a = YAxis::of(&spec, &near_10, &[]);
        assert!((a.offset - 10.0).abs() < 1e-7, "{}", a.offset);
        // a wide linear axis keeps its values
        let wide = vec![("lambda", vec![0.0, 10.0])];
        assert_eq!(YAxis::of(&spec, &wide, &refs).offset, 0.0);

        let log = spec.clone().log_abs();
        let narrow = vec![("e", vec![2.5553e-9, -2.5554e-9])];
        let a = YAxis::of(&log, &narrow, &[]);
        assert!(a.abs && !a.log);
        assert!(a.map(-2.5554e-9).abs() < 10.0, "|v| less an offset, scaled");
        assert_eq!(a.label("e [N]"), "|e| - 2.555e-9 [x1e-13 N]");
        let decades = vec![("e", vec![1e-3, -1e-9])];
        let a = YAxis::of(&log, &decades, &[]);
        assert!(a.abs && a.log && a.offset == 0.0);
        assert_eq!(a.label("e_u [m/s]"), "|e_u| [m/s], log scale");
    }

    #[test]
    fn angle_references_follow_the_curve_into_its_turn() {
        let spec = PlotSpec::over_time("q.png", "q", &["q1", "q2"], "q [rad]")
            .angle_reference("q_m2", -2.944, 1)
            .reference("q_m1", -2.944, 0);
        let raw = vec![("q1", vec![0.0, -1.0]), ("q2", vec![0.9, 3.339])];
        let placed = placed_references(&spec, &raw);
        assert!((placed[0].1 - (-2.944 + std::f64::consts::TAU)).abs() < 1e-12);
        assert_eq!(placed[1].1, -2.944, "a plain reference stays");
    }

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
