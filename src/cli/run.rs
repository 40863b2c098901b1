//! `ibvs run NAME|FILE --out DIR`: runs a closed-loop servo simulation of a scenario.

use ibvs::backend::{self, BackendKind};
use ibvs::report;
use ibvs::report::output;
use ibvs::sim::{RunOptions, Scenario, simulate};
use std::io::IsTerminal;
use std::path::PathBuf;

/// Arguments of `ibvs run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in scenario's name (see `ibvs scenarios`) or a scenario TOML file.
    scenario: String,
    /// Output folder (written whole at the end: report.html, summary.json, log.csv, frames/,
    /// plots/, animation.gif). It must not exist, or be empty; checked before simulating.
    #[arg(long)]
    out: PathBuf,
    /// Which front end processes the frames.
    #[arg(long, value_enum, default_value_t = BackendKind::Auto)]
    backend: BackendKind,
    /// Overrides the scenario's iteration cap.
    #[arg(long)]
    max_iterations: Option<u32>,
    /// Replaces the output folder of a previous `ibvs run` (nothing else).
    #[arg(long)]
    overwrite: bool,
    /// Writes no animation of the camera view (animation.gif).
    #[arg(long)]
    no_animation: bool,
}

/// Runs `ibvs run`. A run that stops without converging still writes its outputs, then exits
/// with an error naming the reason.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.max_iterations == Some(0) {
        anyhow::bail!("--max-iterations must be at least 1");
    }
    let sc = Scenario::load(&args.scenario)?;
    let staging = output::prepare(&args.out, args.overwrite)?;
    super::report_removed_stale(staging.removed_stale());
    let opened = backend::open(args.backend, sc.vision)?;
    if let Some(n) = &opened.notice {
        errln!("{n}");
    }
    let mut extractor = opened.extractor;
    let cap = u64::from(args.max_iterations.unwrap_or(sc.sim.max_iterations));
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(cap);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} {msg} [{bar:30}] {pos}/{len} iterations ({elapsed})",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let opts = RunOptions {
        max_iterations: args.max_iterations,
        skip_frames: false,
    };
    let shown_name = super::escaped(&sc.name).into_owned();
    let result = simulate(&sc, extractor.as_mut(), &opts, &mut |it, stage, err| {
        bar.set_position(u64::from(it) + 1);
        bar.set_message(format!("{shown_name} stage {stage} |e| {err:.4}"));
    });
    bar.finish_and_clear();
    let result = result?;
    let pictures = report::ReportOptions {
        animation: !args.no_animation,
    };
    let out = output::write_prepared(&result, staging, &pictures)?;
    let pe = result.final_pose_error;
    let scenario = super::escaped(&result.scenario);
    outln!(
        "{}: {} after {} iterations ({:.2} s simulated); stages {}; final pose error {:.2} mm, {:.3} deg",
        scenario,
        if result.converged {
            "converged"
        } else {
            "stopped"
        },
        result.iterations,
        result.sim_time,
        result
            .stages
            .iter()
            .map(|s| s.stage.to_string())
            .collect::<Vec<_>>()
            .join(" -> "),
        pe.translation_m * 1e3,
        pe.rotation_deg,
    )?;
    outln!("outputs written to {}", super::escaped_path(&out))?;
    outln!("report: {}", super::escaped_path(&out.join("report.html")))?;
    if !result.converged {
        anyhow::bail!(
            "{} did not converge: {}",
            result.scenario,
            result.reason.detail
        );
    }
    Ok(())
}
