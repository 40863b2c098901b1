//! `ibvs bench`: benchmarks the front end on the CPU and the GPU.

/// Arguments of `ibvs bench`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs bench`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs bench` is not built yet")
}
