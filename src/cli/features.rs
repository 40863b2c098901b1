//! `ibvs features`: prints the moments and features of an image.

/// Arguments of `ibvs features`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs features`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs features` is not built yet")
}
