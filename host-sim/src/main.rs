//! `host-sim`: evaluate the firmware's models, run closed-loop scenarios on the simulated plants,
//! identify payloads.
use clap::{Parser, Subcommand};
use host_sim::cmd;

#[derive(Parser)]
#[command(
    name = "host-sim",
    version,
    about,
    after_help = "Exit status: 0 on success, 1 on a run-time failure (a file that cannot be \
                  written, a simulation that fails), 2 on a usage error (an unknown flag, or a \
                  flag value refused before the run; the message names the flag)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate the firmware's closed-form model of one robot at a state.
    Model(cmd::model::Args),
    /// Run a closed-loop scenario: firmware controller against the independent plant.
    Run(cmd::run::Args),
    /// Identify a tip payload (Exercise 2) from simulated, noisy data.
    Ident(cmd::ident::Args),
    /// Run the firmware controller node on a SocketCAN interface.
    Controller(cmd::controller::Args),
    /// Run the plant as a CAN device against a controller node on the bus.
    Plant(cmd::plant::Args),
    /// Hardware-in-the-loop run over SocketCAN: controller node and plant on one interface.
    Hil(cmd::hil::Args),
    /// Print the protocol's DBC or the generated tables of docs/protocol.md.
    Gen(cmd::gen::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Model(a) => cmd::model::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Ident(a) => cmd::ident::run(a),
        Command::Controller(a) => cmd::controller::run(a),
        Command::Plant(a) => cmd::plant::run(a),
        Command::Hil(a) => cmd::hil::run(a),
        Command::Gen(a) => cmd::gen::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(cmd::exit_code(&e))
        }
    }
}
