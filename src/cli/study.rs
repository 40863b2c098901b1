//! `ibvs study`: monte-Carlo comparison of servo methods.

/// Arguments of `ibvs study`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs study`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs study` is not built yet")
}
