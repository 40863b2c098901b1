//! `ibvs stream`: extracts features from a stream of raw frames on stdin.

/// Arguments of `ibvs stream`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs stream`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs stream` is not built yet")
}
