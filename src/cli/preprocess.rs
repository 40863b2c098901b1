//! `ibvs preprocess`: runs the front end on an image and writes every stage image.

/// Arguments of `ibvs preprocess`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs preprocess`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`ibvs preprocess` is not built yet")
}
