//! `ibvs study`: Monte-Carlo comparison of servo methods.

use anyhow::Context;
use ibvs::backend::BackendKind;
use ibvs::control::Method;
use ibvs::study::montecarlo::{StudyConfig, run_study, write_report};
use ibvs::study::simulated::SimRunner;
use ibvs::study::{Envelope, OutputDir};
use std::io::IsTerminal;
use std::path::PathBuf;

/// Arguments of `ibvs study`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Number of trials (sampled starts); every method runs from each.
    #[arg(long)]
    pub trials: usize,
    /// Seed of the start sampling and of the image noise.
    #[arg(long)]
    pub seed: u64,
    /// Directory to write the report into (must not exist, or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Replaces the output folder of a previous `ibvs study` (nothing else).
    #[arg(long)]
    pub overwrite: bool,
    /// Methods, comma-separated: thesis, tahri, points.
    #[arg(long, default_value = "thesis,tahri,points")]
    pub methods: String,
    /// Shapes, comma-separated: rectangle (task1), star (task3), datecore (task4).
    #[arg(long, default_value = "rectangle,star,datecore")]
    pub shapes: String,
    /// Which front end processes the frames.
    #[arg(long, value_enum, default_value_t = BackendKind::Cpu)]
    pub backend: BackendKind,
    /// Overrides the scenarios' iteration cap.
    #[arg(long)]
    pub max_iterations: Option<u32>,
    /// Douglas-Peucker tolerance of the point-based method's corner detector (px), overriding the
    /// scenarios' `control.corner_tolerance_px`: the front end's closing (r = 10) chamfers every
    /// corner of the mask by about 10 px, which a 3 px tolerance sees as two corners.
    #[arg(long, default_value_t = 6.0)]
    pub corner_tolerance: f64,
}

/// Parses a comma-separated method list.
pub fn parse_methods(s: &str) -> anyhow::Result<Vec<Method>> {
    s.split(',')
        .map(str::trim)
        .filter(|m| !m.is_empty())
        .map(|m| match m {
            "thesis" => Ok(Method::Thesis),
            "tahri" => Ok(Method::Tahri),
            "points" => Ok(Method::Points),
            other => {
                anyhow::bail!("--methods: unknown method `{other}` (known: thesis, tahri, points)")
            }
        })
        .collect()
}

/// Runs `ibvs study`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let methods = parse_methods(&args.methods)?;
    let shapes: Vec<String> = args
        .shapes
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    if args.max_iterations == Some(0) {
        anyhow::bail!("--max-iterations must be at least 1");
    }
    let config = StudyConfig {
        trials: args.trials,
        seed: args.seed,
        methods,
        shapes: shapes.clone(),
        envelope: Envelope::default(),
        accurate_translation_m: 0.005,
        accurate_rotation_deg: 1.0,
    };
    config.validate()?;
    let mut command = format!(
        "ibvs study --trials {} --seed {} --out {} --methods {} --shapes {} --backend {}",
        args.trials,
        args.seed,
        args.out.display(),
        config
            .methods
            .iter()
            .map(|m| m.name())
            .collect::<Vec<_>>()
            .join(","),
        shapes.join(","),
        format!("{:?}", args.backend).to_lowercase()
    );
    if let Some(n) = args.max_iterations {
        command += &format!(" --max-iterations {n}");
    }
    command += &format!(" --corner-tolerance {}", args.corner_tolerance);
    let out = OutputDir::for_command(&args.out, "study", args.overwrite)?;
    super::report_removed_stale(out.removed_stale());
    let runner = SimRunner::new(
        &shapes,
        args.backend,
        args.max_iterations,
        Some(args.corner_tolerance),
    )?;
    let runs = (config.trials * config.methods.len()) as u64;
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(runs);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} runs, eta {eta}",
        ) {
            b.set_style(style);
        }
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let t0 = std::time::Instant::now();
    let report =
        run_study(&config, &runner, &command, &|| bar.inc(1)).context("running the study")?;
    bar.finish_and_clear();
    write_report(&report, &out)?;
    let dest = out.commit()?;
    for s in report.summary.iter().filter(|s| s.shape == "all") {
        outln!(
            "{:>6}: {}/{} converged ({:.1} %)",
            s.method.name(),
            s.converged,
            s.trials,
            100.0 * s.success_rate
        )?;
    }
    errln!(
        "{} runs in {:.1} s wall time; report in {}",
        runs,
        t0.elapsed().as_secs_f64(),
        super::escaped_path(&dest)
    );
    outln!("report: {}", super::escaped_path(&dest.join("report.html")))?;
    Ok(())
}
