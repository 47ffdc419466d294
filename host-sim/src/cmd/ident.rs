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
//! `--json` prints one JSON object; its keys include `true`, `batch`, `rls`, `std_err`, `rank`,
//! `cond` (`null` when rank deficient), `base_params` (see `host_sim::ident::report::Report`).
//! `--out DIR` writes `DIR/rls.csv` (time, RLS estimates, true values, estimate/true) and
//! `DIR/rls.png` (estimate/true over time, converging to 1).
use crate::ident::experiment::Setup;
use crate::ident::regressor::Case;
use crate::ident::report::{self, Outcome, Report};
use crate::output::{self, PlotSpec, Table};
use anyhow::{ensure, Result};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `host-sim ident`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Which part of Ex. 2: gravity (a), horizontal (b), all-unknown (c).
    #[arg(long, value_enum, default_value = "gravity")]
    pub case: Case,
    /// Torque noise sigma, relative to the RMS torque of the run.
    #[arg(long, default_value_t = 0.01)]
    pub noise: f64,
    /// Number of recorded samples (1 kHz).
    #[arg(long, default_value_t = 20_000)]
    pub samples: usize,
    /// Seed of the torque noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Payload mass m_p, kg.
    #[arg(long, default_value_t = 1.0)]
    pub m_p: f64,
    /// Payload barycentric inertia I_p, kg m^2.
    #[arg(long, default_value_t = 0.05)]
    pub i_p: f64,
    /// Low-pass cut-off for the acceleration estimate, Hz (0: raw double differencing).
    #[arg(long, default_value_t = 5.0)]
    pub fc: f64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Directory for rls.csv and rls.png.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn setup_of(args: &Args) -> Result<Setup> {
    ensure!(
        args.noise >= 0.0 && args.noise.is_finite(),
        "--noise must be >= 0"
    );
    ensure!(args.fc >= 0.0 && args.fc.is_finite(), "--fc must be >= 0");
    let mut s = Setup {
        case: args.case,
        noise: args.noise,
        samples: args.samples,
        seed: args.seed,
        fc: (args.fc > 0.0).then_some(args.fc),
        ..Setup::default()
    };
    s.link.m_p = args.m_p;
    s.link.i_p = args.i_p;
    ensure!(
        s.samples > 2 * s.trim + 100,
        "--samples must exceed {}",
        2 * s.trim + 100
    );
    Ok(s)
}

fn pct(est: f64, truth: f64) -> String {
    if truth.abs() > 0.0 {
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
    let _ = writeln!(
        s,
        "data: {} samples at {} Hz, torque noise {:.2} % of RMS, encoder {} counts/rev, qdd: {qdd}",
        st.samples,
        1.0 / st.dt,
        100.0 * st.noise,
        st.encoder_counts
    );
    let tr = &r.trajectory;
    let _ = writeln!(
        s,
        "trajectory: Fourier, K = {}, w_f = {:.4} rad/s, q0 = {}, design cond = {:.3}",
        tr.a.len(),
        tr.wf,
        tr.q0,
        r.trajectory_cond
    );
    let fmt_v = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(s, "  a_k = [{}]\n  b_k = [{}]", fmt_v(&tr.a), fmt_v(&tr.b));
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
            "{:<22} {:>12.6} {:>12} {:>11} {:>9} {:>12} {:>9}",
            k,
            t,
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
    let _ = writeln!(s, "\neffect of the acceleration estimate (batch, err %):");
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

/// Writes `rls.csv` and `rls.png` of a run into `dir`.
pub fn write_out(o: &Outcome, dir: &std::path::Path) -> Result<Vec<PathBuf>> {
    let names = &o.rls.names;
    let truth: Vec<f64> = names
        .iter()
        .map(|n| o.report.truth.get(n).copied().unwrap_or(f64::NAN))
        .collect();
    let slug = |n: &str| {
        n.chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect::<String>()
    };
    let mut cols = vec!["t".to_owned()];
    cols.extend(names.iter().map(|n| format!("{}_hat", slug(n))));
    cols.extend(names.iter().map(|n| format!("{}_true", slug(n))));
    cols.extend(names.iter().map(|n| format!("{}_rel", slug(n))));
    let mut table = Table::new(&cols);
    let st = &o.report.setup;
    for (k, th) in o.rls.history.iter().enumerate() {
        let t = (k + st.trim) as f64 * st.dt;
        let mut row = vec![t];
        row.extend(th.iter().copied());
        row.extend(truth.iter().copied());
        row.extend(th.iter().zip(&truth).map(|(e, t)| e / t));
        table.push(&row)?;
    }
    std::fs::create_dir_all(dir)?;
    let csv = dir.join("rls.csv");
    table.write_csv(&csv)?;
    // The plot shows estimate / true clipped to [0, 2]: the first few samples, while the weak
    // prior dominates, would otherwise set the scale (the CSV keeps the raw values).
    let rel: Vec<String> = names.iter().map(|n| format!("{}_rel", slug(n))).collect();
    let mut plot_cols = vec!["t".to_owned()];
    plot_cols.extend(rel.iter().cloned());
    let mut clipped = Table::new(&plot_cols);
    let rel_cols: Vec<&[f64]> = rel
        .iter()
        .map(|n| table.require(n))
        .collect::<Result<_>>()?;
    for (k, t) in table.require("t")?.iter().enumerate() {
        let mut row = vec![*t];
        row.extend(rel_cols.iter().map(|c| c[k].clamp(0.0, 2.0)));
        clipped.push(&row)?;
    }
    let rel_refs: Vec<&str> = rel.iter().map(String::as_str).collect();
    let spec = PlotSpec::over_time(
        "rls.png",
        "f32 RLS estimates / true value (1 = exact; clipped to [0, 2])",
        &rel_refs,
        "estimate / true",
    );
    let png = dir.join(&spec.file);
    output::plot(&clipped, &spec, &png)?;
    Ok(vec![csv, png])
}

/// Runs `host-sim ident`.
pub fn run(args: &Args) -> Result<()> {
    let setup = setup_of(args)?;
    let outcome = report::run(&setup)?;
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
