//! `host-sim ident` (in progress).

/// Arguments of `host-sim ident`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `host-sim ident`.
pub fn run(_args: &Args) -> anyhow::Result<()> {
    anyhow::bail!("host-sim ident: not available yet")
}
