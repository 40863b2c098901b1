//! `ibvs scenarios`: lists the built-in scenarios.

/// Arguments of `ibvs scenarios`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs scenarios`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs scenarios` is not built yet")
}
