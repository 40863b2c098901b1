//! `ibvs scenarios`: lists the built-in scenarios.

use ibvs::sim::{BUILTIN, Scenario};

/// Arguments of `ibvs scenarios`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `ibvs scenarios`: one line per built-in scenario, its name and description.
pub fn run(_args: Args) -> anyhow::Result<()> {
    for (name, _) in BUILTIN {
        let desc = match Scenario::builtin(name) {
            Some(Ok(sc)) => sc.description,
            Some(Err(e)) => format!("(invalid: {e})"),
            None => String::new(),
        };
        outln!("{name:<12} {desc}")?;
    }
    Ok(())
}
