//! `robot-tool`: operate a robot controller node over SocketCAN ([`host_sim::tool`],
//! docs/operating.md).
use clap::Parser;
use host_sim::tool::{self, interrupt::Interrupted, Cli};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    match tool::run(&cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<Interrupted>().is_some() => std::process::ExitCode::from(130),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(host_sim::cmd::exit_code(&e))
        }
    }
}
