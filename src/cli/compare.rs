//! `ibvs compare`: compares servo methods on a scenario.

/// Arguments of `ibvs compare`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs compare`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs compare` is not built yet")
}
