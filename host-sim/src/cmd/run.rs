//! `host-sim run ROBOT ...`: closed-loop scenarios, one subcommand per robot.
//!
//! `host-sim run rp-guide --scenario nominal|static|feedback|mismatch [options]` prints a summary
//! table (or one JSON object with `--json`), `--out DIR` writes `run.csv` and PNG plots, and
//! `--sweep` prints the k_lambda T_c stability table instead of a single run. A robot is added
//! with one variant of [`Robot`] and one match arm in [`run`].
use std::path::PathBuf;

use anyhow::Result;
use clap::Subcommand;

use crate::output;
use crate::scenario::rp_guide::{self, RpGuideConfig, Scenario, Source, SWEEP_KT};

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
}

/// Options of `host-sim run rp-guide`; an option left out takes the scenario's default.
#[derive(Debug, clap::Args)]
pub struct RpGuideArgs {
    /// Scenario to run.
    #[arg(long, value_enum, default_value = "feedback")]
    pub scenario: Scenario,
    /// Desired tangent velocity u_d (m/s).
    #[arg(long, allow_negative_numbers = true)]
    pub u_d: Option<f64>,
    /// Desired normal force lambda_d (N); lambda_0 of (23) in `static`.
    #[arg(long, allow_negative_numbers = true)]
    pub lambda_d: Option<f64>,
    /// Simulated time (s).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Control rate 1/T_c (Hz).
    #[arg(long)]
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
    #[arg(long)]
    pub mismatch: Option<f64>,
    /// Force sensor noise, standard deviation (N).
    #[arg(long)]
    pub force_noise: Option<f64>,
    /// Force sensor bias (N).
    #[arg(long, allow_negative_numbers = true)]
    pub force_bias: Option<f64>,
    /// Seed of the sensor noise.
    #[arg(long)]
    pub seed: Option<u64>,
    /// RK4 sub-steps of the plant per control period (default 4).
    #[arg(long)]
    pub substeps: Option<usize>,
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
    /// The scenario defaults with the given options applied.
    pub fn config(&self) -> RpGuideConfig {
        let mut c = RpGuideConfig::new(self.scenario);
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
        if let Some(n) = self.substeps {
            c.substeps = n;
        }
        c
    }
}

/// Runs `host-sim run`.
pub fn run(args: &Args) -> Result<()> {
    match &args.robot {
        Robot::RpGuide(a) => run_rp_guide(a),
    }
}

fn run_rp_guide(a: &RpGuideArgs) -> Result<()> {
    let cfg = a.config();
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
    let result = rp_guide::simulate(&cfg)?;
    if a.json {
        println!("{}", result.summary.to_json());
    } else {
        print!("{}", result.summary.to_table());
    }
    if let Some(dir) = &a.out {
        let files = output::write_run(&result.table, &rp_guide::plots(), dir)?;
        if !a.json {
            for f in files {
                println!("wrote {}", f.display());
            }
        }
    }
    Ok(())
}
