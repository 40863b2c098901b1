//! `ibvs sensitivity`: sensitivity of rotation features to tilt (thesis Table 3-1).

/// Arguments of `ibvs sensitivity`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs sensitivity`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs sensitivity` is not built yet")
}
