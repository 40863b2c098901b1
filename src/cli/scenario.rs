//! `ibvs scenario show NAME`: prints a built-in scenario's TOML, to copy and edit.

use anyhow::Context;
use ibvs::sim::{BUILTIN, Scenario};

/// Arguments of `ibvs scenario`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Prints a built-in scenario's TOML file.
    Show {
        /// The scenario's name (see `ibvs scenarios`).
        name: String,
    },
    /// Checks a scenario file (or built-in name) and prints `ok` or the first error.
    Check {
        /// A scenario file or a built-in name.
        scenario: String,
    },
}

/// Runs `ibvs scenario`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Command::Show { name } => {
            let (_, text) = BUILTIN.iter().find(|(n, _)| *n == name).with_context(|| {
                let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
                format!(
                    "no built-in scenario named `{name}` (built-in: {})",
                    names.join(", ")
                )
            })?;
            super::write_stdout(text)?;
            Ok(())
        }
        Command::Check { scenario } => {
            // Everything `run` does before its first iteration: the robot loaded, the taught and
            // initial poses placed, the taught view seen and taught.
            let sc = Scenario::load(&scenario)?;
            let mut front = ibvs::fast::FastExtractor::with_params(sc.vision);
            ibvs::sim::run::check(&sc, &mut front)?;
            outln!("ok")?;
            Ok(())
        }
    }
}
