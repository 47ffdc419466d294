//! `host-sim ident`: identify the tip payload of the single link (seed Ex. 2) from simulated,
//! noisy data with both estimators (f64 batch SVD and the firmware's f32 RLS).
//!
//! The run: an exciting Fourier trajectory (designed for minimum condition number of the
//! regressor (8) within |q| <= 1.5 rad, |qd| <= 3 rad/s) is tracked by the independent link plant
//! under computed-torque PD; q is read by a 16-bit encoder, tau with white noise of `--noise`
//! times its RMS; qdd comes from a zero-phase 5 Hz Butterworth and central differences. Defaults:
//! link m = 2 kg, d_c = 0.25 m, I = 1/6 kg m^2, l = 0.5 m, g = 9.81; payload m_p = 1 kg,
//! I_p = 0.05 kg m^2; 20 000 samples at 1 kHz.
//!
//! `--input FILE.csv` runs the same estimators on logged data instead (columns t [s], q [rad],
//! tau [N m], optionally qd [rad/s], qdd [rad/s^2]: `host_sim::ident::logged`); the report is
//! the same, without true values.
//!
//! `--json` prints one JSON object; its keys include `schema`, `true`, `batch`, `rls`,
//! `std_err`, `rank`, `cond` (`null` when rank deficient), `base_params` (see
//! `host_sim::ident::report::Report`; quantity names as keys without spaces,
//! `I_p_plus_m_p_l2`). `--out DIR` writes `DIR/rls.csv` (time, RLS estimates, and for a
//! simulated run the true values and estimate/true), `DIR/rls.png` (estimate/true over time,
//! converging to 1; the estimates themselves for logged data) and, for a simulated run,
//! `DIR/samples.csv`: the recorded channels in the `--input` layout (t, q, tau), so the run can
//! be fed back with `--input`.
use super::usage;
use crate::ident::experiment::{AccelSource, Setup};
use crate::ident::logged;
use crate::ident::regressor::Case;
use crate::ident::report::{self, key_of, Outcome, Report};
use crate::output::{self, PlotSpec, Table};
use crate::params::{self, LinkFile};
use crate::plant::robots::LinkDescription;
use crate::scenario::summary::plain;
use anyhow::{ensure, Result};
use firmware::model::link::{LinkParams, Payload};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `host-sim ident`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Which part of Ex. 2: gravity (a), horizontal (b), all-unknown (c).
    #[arg(long, value_enum, default_value = "gravity")]
    pub case: Case,
    /// Torque noise sigma, relative to the RMS torque of the run.
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub noise: f64,
    /// Number of recorded samples (1 kHz).
    #[arg(long, default_value_t = 20_000)]
    pub samples: usize,
    /// Seed of the torque noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Payload mass m_p of the simulated run (the truth to identify), kg [default: 1, or the
    /// parameter file's m_p].
    #[arg(long)]
    pub m_p: Option<f64>,
    /// Payload barycentric inertia I_p of the simulated run, kg m^2 [default: 0.05, or the
    /// parameter file's I_p].
    #[arg(long)]
    pub i_p: Option<f64>,
    /// The link's parameter file (TOML, the keys of `model link --params`: I, m_dc, l, g0,
    /// m_p, I_p; see examples/link.toml): the known link the regressor uses, with your data
    /// (--input) or in the simulated run, whose payload truth m_p, I_p it also sets. A key left
    /// out keeps this command's default. The horizontal case uses g0 = 0 whatever the file says.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Low-pass cut-off for the acceleration estimate, Hz (0: raw double differencing).
    #[arg(long, default_value_t = 5.0)]
    pub fc: f64,
    /// Identify from logged data: a CSV file with columns t [s], q [rad], tau [N m] and
    /// optionally qd [rad/s], qdd [rad/s^2] (without qdd it is estimated from q, see --fc).
    #[arg(long, conflicts_with_all = ["noise", "samples", "seed", "m_p", "i_p"])]
    pub input: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Directory for rls.csv, rls.png and (simulated runs) samples.csv.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn setup_of(args: &Args) -> Result<Setup> {
    ensure!(
        args.noise >= 0.0 && args.noise.is_finite(),
        "--noise {}: must be finite and >= 0",
        args.noise
    );
    ensure!(
        args.fc >= 0.0 && args.fc.is_finite(),
        "--fc {}: must be finite and >= 0",
        args.fc
    );
    let mut s = Setup {
        case: args.case,
        noise: args.noise,
        samples: args.samples,
        seed: args.seed,
        fc: (args.fc > 0.0).then_some(args.fc),
        ..Setup::default()
    };
    if let Some(path) = &args.params {
        s.link = link_of_file(path, &s.link)?;
    }
    if let Some(m_p) = args.m_p {
        s.link.m_p = m_p;
    }
    if let Some(i_p) = args.i_p {
        s.link.i_p = i_p;
    }
    if args.input.is_none() {
        ensure!(
            s.samples >= min_samples(&s),
            "--samples {}: must be at least {}",
            s.samples,
            min_samples(&s)
        );
    }
    Ok(s)
}

/// The link of parameter file `path` over `base`. The file holds the firmware's link (I, m_dc,
/// l, g0) and payload (m_p, I_p); the plant's link has m and d_c apart, which enter the single
/// link's dynamics (7) only as m d_c: d_c = min(l / 2, I / m_dc) (so that I >= m d_c^2) and
/// m = m_dc / d_c.
fn link_of_file(path: &std::path::Path, base: &LinkDescription) -> Result<LinkDescription> {
    #[allow(clippy::cast_possible_truncation)]
    let f32_of = |x: f64| x as f32;
    let file = LinkFile {
        link: LinkParams {
            i: f32_of(base.i),
            m_dc: f32_of(base.m * base.dc),
            l: f32_of(base.l),
            g0: f32_of(base.g0),
        },
        payload: Payload {
            m_p: f32_of(base.m_p),
            i_p: f32_of(base.i_p),
        },
    };
    let (f, _, _) = params::link_over(Some(path), &file)?;
    let (i, m_dc, l) = (
        f64::from(f.link.i),
        f64::from(f.link.m_dc),
        f64::from(f.link.l),
    );
    let dc = if m_dc > 0.0 {
        (0.5 * l).min(i / m_dc)
    } else {
        0.0
    };
    Ok(LinkDescription {
        i,
        m: if dc > 0.0 { m_dc / dc } else { 0.0 },
        dc,
        l,
        m_p: f64::from(f.payload.m_p),
        i_p: f64::from(f.payload.i_p),
        g0: f64::from(f.link.g0),
    })
}

/// Fewest samples of a run: both ends are trimmed, and 100 samples remain.
fn min_samples(s: &Setup) -> usize {
    2 * s.trim + 100
}

fn pct(est: f64, truth: f64) -> String {
    if truth.is_finite() && truth.abs() > 0.0 {
        format!("{:+.3}", 100.0 * (est - truth) / truth)
    } else {
        "-".to_owned()
    }
}

/// The human-readable table of a report.
pub fn table(r: &Report) -> String {
    let mut s = String::new();
    let case = match r.case {
        Case::Gravity => "gravity (seed Ex. 2 a, regressor Y_p of (8))",
        Case::Horizontal => "horizontal (seed Ex. 2 b, Y_p^0 of (10))",
        Case::AllUnknown => "all unknown (seed Ex. 2 c, Y' after (11))",
    };
    let st = &r.setup;
    let qdd = match st.fc {
        Some(fc) => format!("zero-phase Butterworth, fc = {fc} Hz, central differences"),
        None => "raw double differencing".to_owned(),
    };
    let _ = writeln!(s, "case: {case}");
    match &r.input {
        Some(file) => {
            let qdd = if r.accel == AccelSource::Logged {
                "the file's qdd column".to_owned()
            } else {
                qdd
            };
            let _ = writeln!(
                s,
                "data: {} samples at {} Hz logged in {file}, qdd: {qdd}",
                st.samples,
                plain(1.0 / st.dt),
            );
        }
        None => {
            let _ = writeln!(
                s,
                "data: {} samples at {} Hz, torque noise {:.2} % of RMS, encoder {} counts/rev, \
                 qdd: {qdd}",
                st.samples,
                plain(1.0 / st.dt),
                100.0 * st.noise,
                st.encoder_counts
            );
        }
    }
    let fmt_v = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let (Some(tr), Some(cond)) = (&r.trajectory, r.trajectory_cond) {
        let _ = writeln!(
            s,
            "trajectory: Fourier, K = {}, w_f = {:.4} rad/s, q0 = {}, design cond = {:.3}",
            tr.a.len(),
            tr.wf,
            tr.q0,
            cond
        );
        let _ = writeln!(s, "  a_k = [{}]\n  b_k = [{}]", fmt_v(&tr.a), fmt_v(&tr.b));
    }
    let cond = r.cond.map_or("inf".to_owned(), |c| format!("{c:.3}"));
    let _ = writeln!(
        s,
        "stacked regressor: rank {} of {} (tol {:.3e}), singular values [{}], cond {} \
         (identifiable part {:.3}) -> {}",
        r.rank,
        r.columns,
        r.rank_tol,
        r.singular_values
            .iter()
            .map(|x| format!("{x:.4e}"))
            .collect::<Vec<_>>()
            .join(", "),
        cond,
        r.cond_identifiable,
        if r.excited {
            "exciting"
        } else {
            "NOT exciting"
        }
    );
    let _ = writeln!(
        s,
        "\n{:<22} {:>12} {:>12} {:>11} {:>9} {:>12} {:>9}",
        "quantity", "true", "batch", "std err", "err %", "RLS (f32)", "err %"
    );
    let mut keys: Vec<&String> = r.batch.keys().collect();
    for k in r.rls.keys() {
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for k in keys {
        let t = r.truth.get(k).copied().unwrap_or(f64::NAN);
        let b = r.batch.get(k);
        let e = r.std_err.get(k);
        let l = r.rls.get(k);
        let _ = writeln!(
            s,
            "{:<22} {:>12} {:>12} {:>11} {:>9} {:>12} {:>9}",
            k,
            if t.is_nan() {
                "-".to_owned()
            } else {
                format!("{t:.6}")
            },
            b.map_or("-".into(), |v| format!("{v:.6}")),
            e.map_or("-".into(), |v| format!("{v:.2e}")),
            b.map_or("-".into(), |v| pct(*v, t)),
            l.map_or("-".into(), |v| format!("{v:.6}")),
            l.map_or("-".into(), |v| pct(*v, t)),
        );
    }
    let _ = writeln!(
        s,
        "RLS excitation monitor: {} (cond of the information matrix {:.3e})",
        if r.rls_ready { "ready" } else { "NOT excited" },
        r.rls_cond
    );
    if !r.base_params.is_empty() {
        let _ = writeln!(
            s,
            "\nrank deficient: the separate parameters are not identifiable. Base parameters \
             found from the null space (coefficients on {:?}):",
            st.case.names()
        );
        for b in &r.base_params {
            let _ = writeln!(
                s,
                "  {:<22} coeffs [{}]  true {:.6}  estimate {:.6} +- {:.2e}  ({} %)",
                b.name,
                fmt_v(&b.base.coeffs),
                b.truth,
                b.base.estimate,
                b.base.std_err,
                pct(b.base.estimate, b.truth)
            );
        }
    }
    if !r.accel_study.is_empty() {
        let _ = writeln!(s, "\neffect of the acceleration estimate (batch, err %):");
    }
    for a in &r.accel_study {
        let errs: Vec<String> = a
            .rel_err
            .iter()
            .map(|(k, v)| format!("{k}: {:+.3}", 100.0 * v))
            .collect();
        let _ = writeln!(s, "  {:<9} {}", format!("{:?}", a.source), errs.join("  "));
    }
    s
}

/// Writes `rls.csv`, `rls.png` and (simulated runs) `samples.csv` of a run into `dir`.
pub fn write_out(o: &Outcome, dir: &std::path::Path) -> Result<Vec<PathBuf>> {
    let names = &o.rls.names;
    let known = !o.report.truth.is_empty();
    let truth: Vec<f64> = names
        .iter()
        .map(|n| o.report.truth.get(n).copied().unwrap_or(f64::NAN))
        .collect();
    let mut cols = vec!["t".to_owned()];
    cols.extend(names.iter().map(|n| format!("{}_hat", key_of(n))));
    if known {
        cols.extend(names.iter().map(|n| format!("{}_true", key_of(n))));
        cols.extend(names.iter().map(|n| format!("{}_rel", key_of(n))));
    }
    let st = &o.report.setup;
    let mut table = Table::new(&cols);
    // The plot shows estimate / true clipped to [0, 2]: the first few samples, while the weak
    // prior dominates, would otherwise set the scale (the CSV keeps the raw values). For logged
    // data (no true values) it shows the estimates.
    let plotted: Vec<String> = names
        .iter()
        .map(|n| format!("{}_{}", key_of(n), if known { "rel" } else { "hat" }))
        .collect();
    let mut plot_cols = vec!["t".to_owned()];
    plot_cols.extend(plotted.iter().cloned());
    let mut shown = Table::new(&plot_cols);
    for (k, th) in o.rls.history.iter().enumerate() {
        let t = o.record.t.get(k + st.trim).copied().unwrap_or(f64::NAN);
        let mut row = vec![t];
        row.extend(th.iter().copied());
        let mut plot_row = vec![t];
        if known {
            row.extend(truth.iter().copied());
            let rel: Vec<f64> = th.iter().zip(&truth).map(|(e, t)| e / t).collect();
            row.extend(rel.iter().copied());
            plot_row.extend(rel.iter().map(|r| r.clamp(0.0, 2.0)));
        } else {
            plot_row.extend(th.iter().copied());
        }
        table.push(&row)?;
        shown.push(&plot_row)?;
    }
    let mut written = vec![table.write_csv(&dir.join("rls.csv"))?];
    let plotted_refs: Vec<&str> = plotted.iter().map(String::as_str).collect();
    let labels: Vec<String> = names
        .iter()
        .map(|n| {
            let n = if n.contains(' ') {
                format!("({n})")
            } else {
                n.clone()
            };
            if known {
                format!("{n} / true")
            } else {
                n
            }
        })
        .collect();
    let label_refs: Vec<&str> = labels.iter().map(String::as_str).collect();
    let spec = if known {
        PlotSpec::over_time(
            "rls.png",
            "f32 RLS estimates / true value (1 = exact; clipped to [0, 2])",
            &plotted_refs,
            "estimate / true",
        )
        .reference("1 (exact)", 1.0, 5)
    } else {
        PlotSpec::over_time(
            "rls.png",
            "f32 RLS estimates from the logged data",
            &plotted_refs,
            "estimate [SI]",
        )
    }
    .labels(&label_refs);
    let png = dir.join(&spec.file);
    output::plot(&shown, &spec, &png)?;
    written.push(png);
    if o.report.input.is_none() {
        let mut samples = Table::new(&logged::REQUIRED);
        let r = &o.record;
        for ((t, q), tau) in r.t.iter().zip(&r.q_meas).zip(&r.tau_meas) {
            samples.push(&[*t, *q, *tau])?;
        }
        written.push(samples.write_csv(&dir.join("samples.csv"))?);
    }
    Ok(written)
}

/// Runs `host-sim ident`.
pub fn run(args: &Args) -> Result<()> {
    let setup = setup_of(args).map_err(usage)?;
    if let Some(dir) = &args.out {
        output::prepare_out_dir(dir)?;
    }
    let outcome = match &args.input {
        Some(path) => {
            let data = logged::read(path, min_samples(&setup))?;
            report::run_logged(&setup, &data, &path.display().to_string())?
        }
        None => report::run(&setup)?,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&outcome.report)?);
    } else {
        print!("{}", table(&outcome.report));
    }
    if let Some(dir) = &args.out {
        let written = write_out(&outcome, dir)?;
        if !args.json {
            for p in written {
                println!("wrote {}", p.display());
            }
        }
    }
    Ok(())
}
