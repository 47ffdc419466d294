//! `robot-tool`: operate any controller node on a SocketCAN interface (the firmware node on a
//! board, or `host-sim controller` on vcan): `scan`, `status`, `param get/set` by the names of
//! the configuration description, `config dump/load` in the simulator's parameter-file TOML,
//! `config save/erase` (the node's flash), `mode`, `setpoint`, `watch` (live view), `log`
//! (CSV), `run` (configure, arm, run, stop, summarise). Ctrl-C ends any of them cleanly: the node is told Stop first (exit status 130).
//! Frames go through hal-socketcan and the protocol crate's codec. docs/operating.md walks
//! through them.
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use firmware::protocol::spec::JointQuantity;
use firmware::protocol::{ModeRequest, NodeState};

pub mod config_file;
pub mod interrupt;
pub mod link;
pub mod log;
pub mod monitor;
pub mod params;
pub mod run;
pub mod scan;
pub mod watch;

use link::Link;
use params::{parse_value, show, NodeParams};

/// The command line.
#[derive(Debug, Parser)]
#[command(
    name = "robot-tool",
    version,
    about = "Operate a robot controller node over SocketCAN: scan, parameters, config files, \
             mode, watch, log, run",
    after_help = "Exit status: 0 on success, 1 on a failure (no answer, a refused value, a \
                  fault during `run`), 2 on a usage error, 130 after Ctrl-C (the node was told \
                  Stop first)."
)]
pub struct Cli {
    /// CAN interface.
    #[arg(long = "can", global = true, default_value = "vcan0")]
    pub iface: String,
    /// The controller's node id.
    #[arg(long, global = true, default_value_t = 1)]
    pub node: u8,
    /// The robot the node runs (its parameter names, joints and units).
    #[arg(long, global = true, default_value = "rp")]
    pub robot: String,
    /// Longest wait for an answer of the node (s).
    #[arg(long, global = true, default_value_t = 2.0)]
    pub timeout: f64,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// List the nodes on the bus from their heartbeats (id, state, fault, protocol version).
    Scan {
        /// How long to listen (s).
        #[arg(long, default_value_t = 0.5)]
        time: f64,
    },
    /// One node's state, fault, refused-frame counters and latest telemetry.
    Status {
        /// How long to listen for telemetry and torques (s).
        #[arg(long, default_value_t = 0.3)]
        time: f64,
    },
    /// Read or write one parameter by name.
    Param {
        /// get or set.
        #[command(subcommand)]
        op: ParamOp,
    },
    /// The node's parameters as the simulator's parameter file (TOML).
    Config {
        /// dump or load.
        #[command(subcommand)]
        op: ConfigOp,
    },
    /// Request a state transition.
    Mode {
        /// The request.
        #[arg(value_enum)]
        request: ModeArg,
    },
    /// Send the set-point (u_d, lambda_d) of the hybrid law (19)/(24).
    Setpoint {
        /// Desired tangent velocity u_d (m/s).
        #[arg(long, allow_negative_numbers = true)]
        u_d: f32,
        /// Desired constraint force lambda_d (N).
        #[arg(long, allow_negative_numbers = true)]
        lambda_d: f32,
    },
    /// Live view: state, faults, counters, telemetry sparklines (q, Esc or Ctrl-C quits).
    Watch {
        /// Listen this long (s) and print one frame as text instead of the live view.
        #[arg(long)]
        once: bool,
        /// With --once: how long to listen (s).
        #[arg(long, default_value_t = 1.0)]
        time: f64,
    },
    /// Record the control traffic to CSV (host-sim ident --input reads it).
    Log {
        /// The CSV file.
        #[arg(long)]
        out: PathBuf,
        /// How long to record (s); default until Ctrl-C.
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Configure, arm, run for a duration, stop and summarise.
    Run {
        /// A parameter file to load first (the simulator's TOML).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Set-point u_d (m/s).
        #[arg(long, allow_negative_numbers = true, default_value_t = 0.1)]
        u_d: f32,
        /// Set-point lambda_d (N).
        #[arg(long, allow_negative_numbers = true, default_value_t = 5.0)]
        lambda_d: f32,
        /// How long to stay in Run (s).
        #[arg(long, default_value_t = 2.0)]
        duration: f64,
    },
}

/// `param get|set`.
#[derive(Debug, Subcommand)]
pub enum ParamOp {
    /// Print a parameter's value.
    Get {
        /// Its name (docs/parameters.md).
        name: String,
    },
    /// Write a parameter (Config only).
    Set {
        /// Its name (docs/parameters.md).
        name: String,
        /// The value (SI units), or a choice's name.
        #[arg(allow_negative_numbers = true)]
        value: String,
    },
}

/// `config dump|load`.
#[derive(Debug, Subcommand)]
pub enum ConfigOp {
    /// Print the parameters as TOML (redirect it to a file).
    Dump {
        /// Every parameter the node serves (node, controller, model), not only the robot's
        /// parameter-file keys.
        #[arg(long)]
        all: bool,
    },
    /// Write every key of a parameter file to the node (puts it in Config).
    Load {
        /// The TOML file (e.g. examples/rp.toml).
        file: PathBuf,
    },
    /// Store the configuration in force in the node's flash (loaded at its next boot; Config
    /// only).
    Save,
    /// Erase the stored configuration (the defaults at the next boot).
    Erase,
}

/// The mode requests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// Enter Config (parameters writable).
    Config,
    /// Enter Run (needs a set-point).
    Run,
    /// Stop: zero torque.
    Stop,
    /// Clear a latched fault (goes to Stopped).
    ClearFault,
}

impl ModeArg {
    fn request(self) -> (ModeRequest, NodeState) {
        match self {
            Self::Config => (ModeRequest::Config, NodeState::Config),
            Self::Run => (ModeRequest::Run, NodeState::Run),
            Self::Stop => (ModeRequest::Stop, NodeState::Stopped),
            Self::ClearFault => (ModeRequest::ClearFault, NodeState::Stopped),
        }
    }
}

/// The torque units of a robot's joints (N m or N; "" beyond its joints).
fn torque_units(p: &NodeParams) -> [&'static str; 3] {
    let mut u = [""; 3];
    for (slot, k) in u.iter_mut().zip(p.profile.joints) {
        *slot = JointQuantity::Effort.unit(*k);
    }
    u
}

fn secs(s: f64, what: &str) -> Result<Duration> {
    Duration::try_from_secs_f64(s).with_context(|| format!("--{what} {s}: not a duration"))
}

/// Runs the command line; the text to print on success.
pub fn run(cli: &Cli) -> Result<()> {
    interrupt::install();
    let p = NodeParams::of(&cli.robot)?;
    if let Command::Scan { time } = cli.command {
        let found = scan::scan(&cli.iface, secs(time, "time")?)?;
        print!("{}", scan::scan_table(&found));
        return Ok(());
    }
    let mut link = Link::open(&cli.iface, cli.node, secs(cli.timeout, "timeout")?)?;
    if !matches!(cli.command, Command::Watch { .. } | Command::Log { .. }) {
        link.only_controller()?;
    }
    let result = on_node(cli, &p, &mut link);
    if result
        .as_ref()
        .err()
        .is_some_and(|e| e.downcast_ref::<interrupt::Interrupted>().is_some())
    {
        // Ctrl-C: the node is told Stop before the tool ends
        link.stop_now()?;
        eprintln!("interrupted: node {} told Stop", cli.node);
    }
    result
}

fn on_node(cli: &Cli, p: &NodeParams, link: &mut Link) -> Result<()> {
    let units = torque_units(p);
    match &cli.command {
        Command::Scan { .. } => unreachable!("handled before"),
        Command::Status { time } => print!("{}", scan::status(link, secs(*time, "time")?)?),
        Command::Param {
            op: ParamOp::Get { name },
        } => {
            let f = p.field(name)?;
            println!("{} = {}", f.name, show(f, link.get(f)?));
        }
        Command::Param {
            op: ParamOp::Set { name, value },
        } => {
            let f = p.field(name)?;
            let v = parse_value(f, value)?;
            println!("{} = {}", f.name, show(f, link.set(f, v)?));
        }
        Command::Config {
            op: ConfigOp::Dump { all },
        } => {
            let rows = config_file::dump_rows(p, *all);
            print!("{}", config_file::dump(link, p, &rows)?);
        }
        Command::Config {
            op: ConfigOp::Load { file },
        } => {
            let loaded = config_file::read(file, p)?;
            for l in config_file::load(link, &loaded)? {
                println!("{l}");
            }
            println!("loaded {} into node {}", file.display(), cli.node);
        }
        Command::Config {
            op: op @ (ConfigOp::Save | ConfigOp::Erase),
        } => {
            let erase = matches!(op, ConfigOp::Erase);
            let v = link.store(erase)?;
            if erase {
                println!("node {}: stored configuration erased", cli.node);
            } else {
                println!("node {}: configuration saved ({v} values)", cli.node);
            }
        }
        Command::Mode { request } => {
            let (req, want) = request.request();
            let s = link.mode(req, Some(want))?;
            println!("node {}: {s:?}", cli.node);
        }
        Command::Setpoint { u_d, lambda_d } => {
            link.setpoint(*u_d, *lambda_d)?;
            println!(
                "node {}: set-point u_d = {u_d} m/s, lambda_d = {lambda_d} N",
                cli.node
            );
        }
        Command::Watch { once: true, time } => {
            let mut m = monitor::Monitor::new();
            watch::pump(link, &mut m, secs(*time, "time")?)?;
            print!("{}", watch::render_text(&m, cli.node, &cli.iface, &units)?);
        }
        Command::Watch { once: false, .. } => watch::interactive(link, &cli.iface, &units)?,
        Command::Log { out, duration } => {
            let t_c = match p.field("T_c") {
                Ok(f) => params::shortest(link.get(f)?),
                Err(_) => 1e-3,
            };
            let d = duration.map(|d| secs(d, "duration")).transpose()?;
            let s = log::record(link, p.profile, t_c, d, out)?;
            println!(
                "wrote {}: {} rows ({} with telemetry, {} torques without a whole sample)",
                out.display(),
                s.rows,
                s.telemetry,
                s.incomplete
            );
            let cols = log::columns(p.profile);
            let units: Vec<String> = cols
                .iter()
                .map(|(n, u)| {
                    if u.is_empty() {
                        n.clone()
                    } else {
                        format!("{n} [{u}]")
                    }
                })
                .collect();
            println!("columns: {}", units.join(", "));
        }
        Command::Run {
            config,
            u_d,
            lambda_d,
            duration,
        } => {
            let plan = run::RunPlan {
                config: config
                    .as_ref()
                    .map(|f| config_file::read(f, p))
                    .transpose()?,
                u_d: *u_d,
                lambda_d: *lambda_d,
                duration: secs(*duration, "duration")?,
            };
            let r = run::run(link, &plan, &units)?;
            for l in &r.lines {
                println!("{l}");
            }
            if let Some(f) = r.fault {
                anyhow::bail!("node {} faulted during the run: {f:?}", cli.node);
            }
        }
    }
    Ok(())
}
