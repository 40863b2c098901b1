//! `ibvs robot`: robot kinematics from a URDF: info, forward and inverse kinematics.

/// Arguments of `ibvs robot`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs robot`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs robot` is not built yet")
}
