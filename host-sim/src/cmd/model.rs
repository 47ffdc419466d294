//! `host-sim model` (in progress).

/// Arguments of `host-sim model`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `host-sim model`.
pub fn run(_args: &Args) -> anyhow::Result<()> {
    anyhow::bail!("host-sim model: not available yet")
}
