//! `host-sim run` (in progress).

/// Arguments of `host-sim run`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `host-sim run`.
pub fn run(_args: &Args) -> anyhow::Result<()> {
    anyhow::bail!("host-sim run: not available yet")
}
