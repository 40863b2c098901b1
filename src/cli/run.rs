//! `ibvs run`: runs a closed-loop servo simulation of a scenario.

/// Arguments of `ibvs run`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs run`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs run` is not built yet")
}
