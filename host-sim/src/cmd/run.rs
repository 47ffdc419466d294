//! `host-sim run ROBOT ...`: closed-loop scenarios, one subcommand per robot.
//!
//! `host-sim run rp-guide --scenario nominal|static|feedback|mismatch [options]` prints a summary
//! table (values with units) or one JSON object with `--json` (layout in
//! [`crate::scenario::summary`]); `--out DIR` streams `run.csv` to disk as the run goes (its
//! columns and units in docs/outputs.md) and draws the PNG plots at the end from a bounded
//! buffer; `--sweep` prints the k_lambda T_c stability table instead of a single run. `--out`
//! is checked writable before the run; a refused flag value is a usage error (exit 2). A robot is added
//! with one variant of [`Robot`] and one match arm in [`run`].
use std::path::PathBuf;

use anyhow::Result;
use clap::Subcommand;

use super::usage;
use crate::output::RunFiles;
use crate::params::ParamFile;
use crate::plant::Plant;
use crate::scenario::rp_guide::{self, RpGuideConfig, Scenario, Source, SWEEP_KT};
use crate::scenario::{rrp, Summary};

/// Arguments of `host-sim run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Which robot's scenarios.
    #[command(subcommand)]
    pub robot: Robot,
}

/// The robots with closed-loop scenarios.
#[derive(Debug, Subcommand)]
pub enum Robot {
    /// RP arm with its end-effector on the guide x + y = L (seed Ex. 3): hybrid force/velocity
    /// control (19), (23), (24).
    RpGuide(Box<RpGuideArgs>),
    /// RRP arm in the vertical plane (seed Ex. 1): gravity compensation Y_g rho_g (4), the
    /// self-motion (5) towards the constrained minimum of U, and the analysis of parts b), d).
    Rrp(Box<RrpArgs>),
}

/// Options of `host-sim run rrp`; an option left out takes the scenario's default.
#[derive(Debug, clap::Args)]
pub struct RrpArgs {
    /// Scenario to run.
    #[arg(long, value_enum, default_value = "self-motion")]
    pub scenario: rrp::Scenario,
    /// TOML file with the arm's parameters (keys L, m1, m2, m3, dc1, dc2, dc3, Ic1, Ic2, Ic3,
    /// g0, I_off, q3_min, q3_max; docs/parameters.md): the keys it names replace the
    /// scenario's defaults.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// x of the held point p0 = (px, 0) (m).
    #[arg(long, allow_negative_numbers = true)]
    pub px: Option<f64>,
    /// Initial q1 of the self-motion (rad).
    #[arg(long, allow_negative_numbers = true)]
    pub q1: Option<f64>,
    /// Step size alpha of (5).
    #[arg(long)]
    pub alpha: Option<f64>,
    /// Gain of the task-space correction (1/s); 0 = the seed's (5) alone.
    #[arg(long)]
    pub k_p: Option<f64>,
    /// gravity-hold: where rho_g_hat comes from.
    #[arg(long, value_enum)]
    pub rho_source: Option<rrp::RhoSource>,
    /// gravity-hold: relative torque noise of the static poses (0.01 = 1 %).
    #[arg(long, allow_negative_numbers = true)]
    pub torque_noise: Option<f64>,
    /// gravity-hold: number of random static poses for the identification.
    #[arg(long)]
    pub poses: Option<usize>,
    /// gravity-hold: the pose held, q1,q2,q3.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub q_hold: Option<Vec<f64>>,
    /// Simulated time (s).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Control rate 1/T_c (Hz).
    #[arg(long, allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Seed of the noise and of the pose draw.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write run.csv (every tick) and PNG plots into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl RrpArgs {
    /// The scenario defaults with the given options applied.
    pub fn config(&self) -> Result<rrp::RrpConfig> {
        let mut c = rrp::RrpConfig::new(self.scenario);
        if let Some(path) = &self.params {
            c.params = ParamFile::load(path, "rrp")?.overlay(&c.params)?;
        }
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        set(&mut c.px, self.px);
        set(&mut c.q1_0, self.q1);
        set(&mut c.alpha, self.alpha);
        set(&mut c.k_p, self.k_p);
        set(&mut c.torque_noise, self.torque_noise);
        set(&mut c.duration, self.duration);
        set(&mut c.rate, self.rate);
        if let Some(s) = self.rho_source {
            c.rho_source = s;
        }
        if let Some(s) = self.seed {
            c.seed = s;
        }
        if let Some(n) = self.poses {
            c.poses = n;
        }
        if let Some(q) = &self.q_hold {
            c.q_hold = <[f64; 3]>::try_from(q.as_slice()).map_err(|_| {
                usage(anyhow::anyhow!(
                    "--q-hold takes 3 values (q1,q2,q3), got {}",
                    q.len()
                ))
            })?;
        }
        c.check().map_err(usage)?;
        Ok(c)
    }
}

/// Options of `host-sim run rp-guide`; an option left out takes the scenario's default.
#[derive(Debug, clap::Args)]
pub struct RpGuideArgs {
    /// Scenario to run.
    #[arg(long, value_enum, default_value = "feedback")]
    pub scenario: Scenario,
    /// TOML file with the arm's parameters (keys I1, I2, m2, d, L; docs/parameters.md): the
    /// keys it names replace the scenario's defaults (the controller's model; `mismatch`
    /// perturbs the plant's copy).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Desired tangent velocity u_d (m/s).
    #[arg(long, allow_negative_numbers = true)]
    pub u_d: Option<f64>,
    /// Desired normal force lambda_d (N); lambda_0 of (23) in `static`.
    #[arg(long, allow_negative_numbers = true)]
    pub lambda_d: Option<f64>,
    /// Simulated time (s).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Control rate 1/T_c (Hz).
    #[arg(long, allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Velocity gain k_u (1/s).
    #[arg(long)]
    pub k_u: Option<f64>,
    /// Force gain k_lambda (1/s).
    #[arg(long)]
    pub k_lambda: Option<f64>,
    /// Source of lambda_{k-1} in (24).
    #[arg(long, value_enum)]
    pub lambda_source: Option<Source>,
    /// Initial tangent velocity u(0) in `feedback`/`mismatch` (m/s).
    #[arg(long, allow_negative_numbers = true)]
    pub u0: Option<f64>,
    /// Initial joint angle q1(0) (rad).
    #[arg(long, allow_negative_numbers = true)]
    pub q1: Option<f64>,
    /// Relative parameter error of the plant (0.2 = 20 %).
    #[arg(long, allow_negative_numbers = true)]
    pub mismatch: Option<f64>,
    /// Force sensor noise, standard deviation (N).
    #[arg(long, allow_negative_numbers = true)]
    pub force_noise: Option<f64>,
    /// Force sensor bias (N).
    #[arg(long, allow_negative_numbers = true)]
    pub force_bias: Option<f64>,
    /// Seed of the sensor noise.
    #[arg(long)]
    pub seed: Option<u64>,
    /// RK4 sub-steps of the plant per control period.
    #[arg(long, default_value_t = Plant::<2>::DEFAULT_SUBSTEPS)]
    pub substeps: usize,
    /// Sweep k_lambda T_c over 0.01 ... 2.2 and print where the loop becomes unstable.
    #[arg(long)]
    pub sweep: bool,
    /// Print the summary as one JSON object (the sweep as a JSON array).
    #[arg(long)]
    pub json: bool,
    /// Write run.csv (every tick) and PNG plots into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl RpGuideArgs {
    /// The scenario defaults with the given options applied, checked
    /// ([`RpGuideConfig::check`]; an error names the flag and is a [`UsageError`]).
    pub fn config(&self) -> Result<RpGuideConfig> {
        let mut c = RpGuideConfig::new(self.scenario);
        if let Some(path) = &self.params {
            c.params = ParamFile::load(path, "rp")?.overlay(&c.params)?;
        }
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        set(&mut c.u_d, self.u_d);
        set(&mut c.lambda_d, self.lambda_d);
        set(&mut c.duration, self.duration);
        set(&mut c.rate, self.rate);
        set(&mut c.k_u, self.k_u);
        set(&mut c.k_lambda, self.k_lambda);
        set(&mut c.u_0, self.u0);
        set(&mut c.q1_0, self.q1);
        set(&mut c.mismatch, self.mismatch);
        set(&mut c.force_noise, self.force_noise);
        set(&mut c.force_bias, self.force_bias);
        if let Some(s) = self.lambda_source {
            c.source = s;
        }
        if let Some(s) = self.seed {
            c.seed = s;
        }
        c.substeps = self.substeps;
        c.check().map_err(usage)?;
        Ok(c)
    }
}

/// Runs `host-sim run`.
pub fn run(args: &Args) -> Result<()> {
    match &args.robot {
        Robot::RpGuide(a) => run_rp_guide(a),
        Robot::Rrp(a) => run_rrp(a),
    }
}

fn run_rp_guide(a: &RpGuideArgs) -> Result<()> {
    let cfg = a.config()?;
    if a.sweep {
        let rows = rp_guide::sweep(&cfg, &SWEEP_KT)?;
        if a.json {
            let items: Vec<String> = rows
                .iter()
                .map(|r| {
                    serde_json::json!({
                        "k_lambda_t_c": r.k_lambda_t_c,
                        "fitted_factor": r.factor,
                        "predicted_factor": r.predicted,
                        "accepted": r.accepted,
                    })
                    .to_string()
                })
                .collect();
            println!("[{}]", items.join(","));
        } else {
            println!(
                "k_lambda sweep at {} Hz, lambda source {}: per-step factor of e_lambda",
                cfg.rate,
                cfg.source.name()
            );
            println!(
                "{:>12}  {:>14}  {:>14}  status",
                "k_lambda*T_c", "fitted |e+/e|", "|1 - k T_c|"
            );
            for r in &rows {
                let (fitted, status) = match (r.accepted, r.factor) {
                    (false, _) => ("-".to_owned(), "refused by the controller (diverges)"),
                    (true, None) => ("-".to_owned(), "error gone within a step"),
                    (true, Some(f)) if f < 1.0 && r.k_lambda_t_c > 1.0 => {
                        (format!("{f:.4}"), "stable, sign alternates")
                    }
                    (true, Some(f)) if f < 1.0 => (format!("{f:.4}"), "stable"),
                    (true, Some(f)) => (format!("{f:.4}"), "UNSTABLE"),
                };
                println!(
                    "{:>12.3}  {fitted:>14}  {:>14.4}  {status}",
                    r.k_lambda_t_c, r.predicted
                );
            }
        }
        return Ok(());
    }
    let mut files = a
        .out
        .as_deref()
        .map(|d| RunFiles::start(d, &rp_guide::COLUMNS))
        .transpose()?;
    let (summary, timing) = rp_guide::simulate_to(&cfg, &mut RunFiles::sinks(&mut files))?;
    let mut report = summary.to_summary();
    report.timing(timing);
    print_summary(&report, a.json);
    if let Some(f) = files {
        print_written(&f.finish(&rp_guide::plots(&cfg))?, a.json);
    }
    Ok(())
}

/// Prints a summary as the human table or as one JSON object.
pub fn print_summary(s: &Summary, json: bool) {
    if json {
        println!("{}", s.to_json());
    } else {
        print!("{}", s.to_table());
    }
}

/// Lists the files written (not with `--json`, whose stdout is the JSON object alone).
pub fn print_written(files: &[PathBuf], json: bool) {
    if !json {
        for f in files {
            println!("wrote {}", f.display());
        }
    }
}

fn run_rrp(a: &RrpArgs) -> Result<()> {
    let cfg = a.config()?;
    if a.out.is_some() && cfg.scenario == rrp::Scenario::Analysis {
        return Err(usage(anyhow::anyhow!(
            "--out: the analysis scenario has no time series"
        )));
    }
    let mut files = a
        .out
        .as_deref()
        .map(|d| RunFiles::start(d, &rrp::COLUMNS))
        .transpose()?;
    let (summary, timing) = rrp::simulate_to(&cfg, &mut RunFiles::sinks(&mut files))?;
    let mut report = summary.to_summary();
    if let Some(t) = timing {
        report.timing(t);
    }
    print_summary(&report, a.json);
    if cfg.scenario == rrp::Scenario::Analysis && !a.json {
        println!("\nseed q_m vs the numerical constrained minimum as m2 = m3 = m1/ratio grow:");
        println!(
            "{:>8}  {:>32}  {:>12}  {:>12}",
            "m1/m2", "numerical q_m", "distance", "U gap [J]"
        );
        let rows = rrp::mass_sweep(&cfg.params, cfg.px, &rrp::MASS_RATIOS)?;
        for r in rows {
            println!(
                "{:>8.1}  ({:>8.5}, {:>8.5}, {:>8.5})  {:>12.3e}  {:>12.3e}",
                r.ratio, r.numeric.x, r.numeric.y, r.numeric.z, r.distance, r.u_gap
            );
        }
    }
    if let Some(f) = files {
        print_written(&f.finish(&rrp::plots(&cfg, &summary))?, a.json);
    }
    Ok(())
}
