//! `ibvs`: the command line.

mod cli;

use clap::{Parser, Subcommand};

/// Image-based visual servoing with image moments.
#[derive(Parser)]
#[command(name = "ibvs", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs the front end on an image and writes every stage image.
    Preprocess(cli::preprocess::Args),
    /// Prints the moments and features of an image.
    Features(cli::features::Args),
    /// Robot kinematics from a URDF: info, forward and inverse kinematics.
    Robot(cli::robot::Args),
    /// Runs a closed-loop servo simulation of a scenario.
    Run(cli::run::Args),
    /// Lists the built-in scenarios.
    Scenarios(cli::scenarios::Args),
    /// Shows a scenario file.
    Scenario(cli::scenario::Args),
    /// Benchmarks the front end on the CPU and the GPU.
    Bench(cli::bench::Args),
    /// Extracts features from a stream of raw frames on stdin.
    Stream(cli::stream::Args),
    /// Compares servo methods on a scenario.
    Compare(cli::compare::Args),
    /// Sensitivity of rotation features to tilt (thesis Table 3-1).
    Sensitivity(cli::sensitivity::Args),
    /// Monte-Carlo comparison of servo methods.
    Study(cli::study::Args),
}

fn main() -> std::process::ExitCode {
    // Mesa's lavapipe asks libwayland for a display while the GPU backend opens, which prints
    // an error line on stderr when XDG_RUNTIME_DIR is unset (headless machines, CI); any value
    // silences it, and no display is needed for compute.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        // SAFETY: the first statement of `main`, before any other thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir()) };
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Preprocess(a) => cli::preprocess::run(a),
        Command::Features(a) => cli::features::run(a),
        Command::Robot(a) => cli::robot::run(a),
        Command::Run(a) => cli::run::run(a),
        Command::Scenarios(a) => cli::scenarios::run(a),
        Command::Scenario(a) => cli::scenario::run(a),
        Command::Bench(a) => cli::bench::run(a),
        Command::Stream(a) => cli::stream::run(a),
        Command::Compare(a) => cli::compare::run(a),
        Command::Sensitivity(a) => cli::sensitivity::run(a),
        Command::Study(a) => cli::study::run(a),
    };
    // What is still buffered reaches stdout now, so that a failure to write it is reported.
    let result = result.and_then(|()| {
        use std::io::Write;
        std::io::stdout().flush().map_err(cli::stdout_error)
    });
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // One line, with the control characters of user strings (names, paths) escaped. A
            // failing stderr has nowhere to be reported: the exit status still says it.
            use std::io::Write;
            let hint = if cli::is_previous_output(&e) {
                " (pass --overwrite to replace it)"
            } else {
                ""
            };
            let _ = writeln!(
                std::io::stderr(),
                "error: {}{hint}",
                cli::escaped(&cli::shortened(&format!("{e:#}")))
            );
            std::process::ExitCode::FAILURE
        }
    }
}
