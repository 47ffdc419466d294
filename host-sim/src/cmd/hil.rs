//! `host-sim hil [--robot rp|rrp|link] --can IFACE [--mode lockstep|realtime] [the options of
//! run rp-guide | run rrp | the link's identification run] [--json] [--out DIR] [--bench]`: the one-command
//! hardware-in-the-loop run. The controller node runs in a thread on its own socket, the plant
//! device on another, both on IFACE; the host sets the node's `robot` row, the robot's rows
//! and the set-point over the bus; the summary is the in-process run's plus the bus figures.
//! `host-sim hil --robot rrp --help` lists the flags of that robot's session.
use std::ffi::OsString;
use std::time::Duration;

use anyhow::{bail, Result};
use clap::Parser;

use super::run::{RpGuideArgs, RrpArgs};
use super::usage;
use crate::hil::session::{self, HilOptions, HilRun, HilScenario};
use crate::hil::Mode;

/// The robots a HIL session can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RobotArg {
    /// RP arm on the guide x + y = L, hybrid control (seed Ex. 3; scenarios of `run rp-guide`).
    Rp,
    /// RRP arm: gravity hold, self-motion (5) (seed Ex. 1; scenarios of `run rrp`).
    Rrp,
    /// Single link with a payload: identify on the node, then apply (seed Ex. 2).
    Link,
}

/// Bus and pacing options shared by `hil` and `plant`.
#[derive(Debug, clap::Args)]
pub struct BusArgs {
    /// Which robot the node runs (the `robot` row, set over the bus).
    #[arg(long, value_enum, default_value = "rp")]
    pub robot: RobotArg,
    /// CAN interface.
    #[arg(long = "can", default_value = "vcan0")]
    pub iface: String,
    /// Plant pacing.
    #[arg(long, value_enum, default_value = "lockstep")]
    pub mode: Mode,
    /// The controller's node id.
    #[arg(long, default_value_t = 1)]
    pub node_id: u8,
    /// Watchdog periods to set in the node (default 3 in realtime, 1000 in lockstep).
    #[arg(long)]
    pub watchdog_periods: Option<u32>,
    /// Lockstep: longest wait for one torque answer (s).
    #[arg(long, default_value_t = 5.0)]
    pub timeout: f64,
    /// Print the bus figures only (latency p50/p99/max, frames per tick, bus load).
    #[arg(long)]
    pub bench: bool,
    /// `plant` only: the devices (joints, force sensor) alone at wall-clock rate for the
    /// scenario's duration, no host role, so a host tool (`robot-tool`) configures and runs
    /// the node.
    #[arg(long)]
    pub device_only: bool,
}

/// The RP arm's session: bus options and the scenario (as `run rp-guide`).
#[derive(Debug, clap::Parser)]
pub struct RpSession {
    /// Bus and pacing.
    #[command(flatten)]
    pub bus: BusArgs,
    /// The scenario (as `run rp-guide`).
    #[command(flatten)]
    pub scenario: RpGuideArgs,
}

/// The RRP arm's session: bus options and the scenario (as `run rrp`).
#[derive(Debug, clap::Parser)]
pub struct RrpSession {
    /// Bus and pacing.
    #[command(flatten)]
    pub bus: BusArgs,
    /// The scenario (as `run rrp`: gravity-hold or self-motion).
    #[command(flatten)]
    pub scenario: RrpArgs,
    /// Identify rho_g (4) on the node from static poses it captures (the node's model m2,
    /// m3 off by --model-error), apply it, and compare with the in-process run and the
    /// plant's truth (host_sim::hil::rrp_pose).
    #[arg(long)]
    pub identify_rho_g: bool,
    /// --identify-rho-g: the node's model error, m2 (1 - e) and m3 (1 + e).
    #[arg(long, default_value_t = 0.2)]
    pub model_error: f64,
}

/// The payload link's session: bus options and the identification run (the in-process run
/// of `host_sim::ident::node_run`, `host-sim/tests/link_node_ident.rs`).
#[derive(Debug, clap::Parser)]
pub struct LinkSession {
    /// Bus and pacing.
    #[command(flatten)]
    pub bus: BusArgs,
    /// The identification run.
    #[command(flatten)]
    pub scenario: LinkArgs,
}

/// Options of the payload link's run: `Identify` for `--identify-s`, then `Apply` for
/// `--apply-s`, against the f64 link plant with the `ident` scenario's link, payload and noise.
#[derive(Debug, clap::Args)]
pub struct LinkArgs {
    /// Gravity (seed (8): m_p and I_p) or horizontal (seed (10): I_p + m_p l^2 only).
    #[arg(long, value_enum, default_value = "gravity")]
    pub case: crate::ident::regressor::Case,
    /// Seed of the torque noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Torque noise sigma, relative to the RMS torque of the noiseless run.
    #[arg(long, default_value_t = 0.01)]
    pub noise: f64,
    /// Seconds of `Identify` before `Apply`.
    #[arg(long, default_value_t = 20.0)]
    pub identify_s: f64,
    /// Seconds after `Apply` (on the trajectory, with the identified feedforward).
    #[arg(long, default_value_t = 5.0)]
    pub apply_s: f64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

impl LinkArgs {
    /// The run these options describe.
    pub fn config(&self) -> Result<crate::hil::link::LinkHil> {
        if self.case == crate::ident::regressor::Case::AllUnknown {
            return Err(usage(anyhow::anyhow!(
                "--case all-unknown: the node identifies the payload (gravity or horizontal)"
            )));
        }
        crate::hil::link::LinkHil::new(crate::ident::node_run::NodeRunSetup {
            case: self.case,
            seed: self.seed,
            noise: self.noise,
            identify_s: self.identify_s,
            apply_s: self.apply_s,
            ..Default::default()
        })
    }
}

/// Arguments of `host-sim hil` and `host-sim plant`: every flag goes to the chosen robot's
/// session ([`RpSession`], [`RrpSession`]), so each robot keeps the flags of its `run`
/// subcommand.
#[derive(Debug, clap::Args)]
#[command(disable_help_flag = true)]
pub struct Args {
    /// [--robot rp|rrp|link] then the session's flags (bus, pacing, scenario); `--robot rrp --help`
    /// lists them.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub flags: Vec<String>,
}

/// A parsed session.
#[derive(Debug)]
pub enum Session {
    /// The RP arm.
    Rp(RpSession),
    /// The RRP arm.
    Rrp(RrpSession),
    /// The payload link.
    Link(LinkSession),
}

impl Args {
    /// The robot named by `--robot` (default rp), then its session parsed from every flag.
    pub fn session(&self, command: &str) -> Result<Session> {
        let mut robot = "rp";
        let mut it = self.flags.iter();
        while let Some(f) = it.next() {
            if f == "--robot" {
                robot = it.next().map_or("", String::as_str);
            } else if let Some(v) = f.strip_prefix("--robot=") {
                robot = v;
            }
        }
        let argv = std::iter::once(OsString::from(format!("host-sim {command}")))
            .chain(self.flags.iter().map(OsString::from));
        Ok(match robot {
            "rrp" => Session::Rrp(RrpSession::try_parse_from(argv).unwrap_or_else(|e| e.exit())),
            "link" => Session::Link(LinkSession::try_parse_from(argv).unwrap_or_else(|e| e.exit())),
            _ => Session::Rp(RpSession::try_parse_from(argv).unwrap_or_else(|e| e.exit())),
        })
    }
}

/// Runs `host-sim hil`.
pub fn run(a: &Args) -> Result<()> {
    let session = a.session("hil")?;
    let device_only = match &session {
        Session::Rp(s) => s.bus.device_only,
        Session::Rrp(s) => s.bus.device_only,
        Session::Link(s) => s.bus.device_only,
    };
    if device_only {
        return Err(usage(anyhow::anyhow!(
            "--device-only: a flag of `host-sim plant` (hil runs the node and the host too)"
        )));
    }
    run_session(&session, true)
}

fn options(
    s: &BusArgs,
    spawn_controller: bool,
    out: Option<&std::path::Path>,
) -> Result<HilOptions> {
    Ok(HilOptions {
        iface: s.iface.clone(),
        mode: s.mode,
        node_id: s.node_id,
        watchdog_periods: s.watchdog_periods,
        timeout: Duration::try_from_secs_f64(s.timeout).map_err(|e| usage(e.into()))?,
        spawn_controller,
        out: out.map(std::path::Path::to_path_buf),
        keep_rows: false,
    })
}

/// One run of `session` (the node in this process when `spawn_controller`), printed like the
/// robot's `run` subcommand (table or `--json`, `--out DIR` for CSV and plots), or the bus
/// figures with `--bench`.
pub fn run_session(session: &Session, spawn_controller: bool) -> Result<()> {
    match session {
        Session::Rp(s) => {
            if s.scenario.sweep {
                bail!("--sweep runs in-process only (host-sim run rp-guide --sweep)");
            }
            let cfg = s.scenario.config()?;
            let r = session::run(
                &cfg,
                &options(&s.bus, spawn_controller, s.scenario.out.as_deref())?,
            )?;
            report(&s.bus, &cfg, &r, s.scenario.json, s.scenario.out.as_deref())
        }
        Session::Rrp(s) if s.identify_rho_g => identify_rho_g(s, spawn_controller),
        Session::Rrp(s) => {
            let cfg = s.scenario.config()?;
            let r = session::run(
                &cfg,
                &options(&s.bus, spawn_controller, s.scenario.out.as_deref())?,
            )?;
            report(&s.bus, &cfg, &r, s.scenario.json, s.scenario.out.as_deref())
        }
        Session::Link(s) => {
            let cfg = s.scenario.config()?;
            let r = session::run(&cfg, &options(&s.bus, spawn_controller, None)?)?;
            report(&s.bus, &cfg, &r, s.scenario.json, None)
        }
    }
}

fn report<S: HilScenario>(
    bus: &BusArgs,
    cfg: &S,
    r: &HilRun,
    json: bool,
    out: Option<&std::path::Path>,
) -> Result<()> {
    if bus.bench {
        return bench(bus, cfg, r);
    }
    if json {
        println!("{}", r.summary.to_json());
    } else {
        print!("{}", r.summary.to_table());
    }
    if out.is_some() && !json {
        for f in &r.written {
            println!("wrote {}", f.display());
        }
    }
    Ok(())
}

fn bench<S: HilScenario>(s: &BusArgs, cfg: &S, r: &HilRun) -> Result<()> {
    let g = |k: &str| r.summary.get(k).unwrap_or(f64::NAN);
    let place = r.summary.get_text("where").unwrap_or("native");
    println!(
        "HIL bench over {} ({place}, {} mode, {} ticks, {:.2} s wall)",
        s.iface,
        s.mode.name(),
        g("ticks"),
        g("wall_s")
    );
    println!(
        "round-trip state -> torque: p50 {:.1} us, p99 {:.1} us, max {:.1} us",
        g("latency_p50_us"),
        g("latency_p99_us"),
        g("latency_max_us")
    );
    println!("frames per control tick: {:.3}", g("frames_per_tick"));
    println!(
        "worst-case bus load of the {} schedule on CAN FD 1/5 Mbit/s at 1 kHz: {:.2} %",
        cfg.profile().name.to_uppercase(),
        100.0 * g("bus_load_canfd_1khz")
    );
    println!("missed deadlines: {}", g("missed_deadlines"));
    Ok(())
}

/// `--identify-rho-g`: the HIL run of [`crate::hil::rrp_pose`], the in-process run of the same
/// schedule, both summaries and their largest relative difference of the identified rho_g.
fn identify_rho_g(s: &RrpSession, spawn_controller: bool) -> Result<()> {
    let cfg = s.scenario.config()?;
    let run = crate::hil::rrp_pose::RrpPoseHil {
        model_error: s.model_error,
        ..crate::hil::rrp_pose::RrpPoseHil::default()
    };
    let run = crate::hil::rrp_pose::RrpPoseHil {
        cfg: crate::scenario::rrp::RrpConfig {
            params: cfg.params,
            ..run.cfg
        },
        ..run
    };
    let local = run.in_process()?;
    let hil = session::run(&run, &options(&s.bus, spawn_controller, None)?)?;
    let diff = crate::hil::rrp_pose::max_rel_difference(&local, &hil.summary, "rho_g_hat");
    if s.scenario.json {
        println!("{}", local.to_json());
        println!("{}", hil.summary.to_json());
    } else {
        println!("in-process (the same schedule on the firmware's robot, no CAN):");
        print!("{}", local.to_table());
        println!("over {} ({}):", s.bus.iface, s.bus.mode.name());
        print!("{}", hil.summary.to_table());
    }
    println!("rho_g_hat HIL vs in-process: largest relative difference {diff:.3e}");
    Ok(())
}
