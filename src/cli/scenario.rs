//! `ibvs scenario`: shows a scenario file.

/// Arguments of `ibvs scenario`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs scenario`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs scenario` is not built yet")
}
