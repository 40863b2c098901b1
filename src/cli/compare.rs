//! `ibvs compare occlusion --out DIR`: the point-based and moment-based methods on the
//! occlusion scenario, without and with the occluder (thesis Table 5-4).

use super::study::parse_methods;
use anyhow::Context;
use ibvs::backend::BackendKind;
use ibvs::study::OutputDir;
use ibvs::study::compare::{compare, render_markdown};
use ibvs::study::simulated::SimOcclusion;
use std::path::PathBuf;

/// Arguments of `ibvs compare`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario: `occlusion` (built in) or a scenario file with an `[occluder]`.
    pub scenario: String,
    /// Directory to write `compare.md`, `compare.json`, `views.png` and `report.html` into (must not exist, or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Replaces the output folder of a previous `ibvs compare` (nothing else).
    #[arg(long)]
    pub overwrite: bool,
    /// Methods to run, comma-separated: thesis, tahri, points, points-ideal.
    #[arg(long, default_value = "thesis,tahri,points,points-ideal")]
    pub methods: String,
    /// Which front end processes the frames.
    #[arg(long, value_enum, default_value_t = BackendKind::Cpu)]
    pub backend: BackendKind,
    /// Overrides the scenario's iteration cap.
    #[arg(long)]
    pub max_iterations: Option<u32>,
    /// How far (px) the object's contour may lie from the point method's fitted polygon,
    /// overriding the scenario's `control.corner_tolerance_px`.
    #[arg(long, default_value_t = 2.5)]
    pub corner_tolerance: f64,
}

/// Runs `ibvs compare`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let methods = parse_methods(&args.methods)?;
    if args.max_iterations == Some(0) {
        anyhow::bail!("--max-iterations must be at least 1");
    }
    let mut command = format!(
        "ibvs compare {} --out {} --methods {} --backend {}",
        args.scenario,
        args.out.display(),
        args.methods,
        format!("{:?}", args.backend).to_lowercase()
    );
    if let Some(n) = args.max_iterations {
        command += &format!(" --max-iterations {n}");
    }
    command += &format!(" --corner-tolerance {}", args.corner_tolerance);
    let out = OutputDir::for_command(&args.out, "compare", args.overwrite)?;
    super::report_removed_stale(out.removed_stale());
    let bench = SimOcclusion::new(
        &args.scenario,
        args.backend,
        args.max_iterations,
        Some(args.corner_tolerance),
    )?;
    let report = compare(&bench, &methods, &command).context("running the comparison")?;
    out.write_json("compare.json", &report)?;
    let md = render_markdown(&report);
    out.write("compare.md", &md)?;
    let plots = ibvs::study::compare::compare_plots(&report, out.dir())?;
    ibvs::study::plot::write_html(
        out.dir(),
        &format!("ibvs compare {}", report.scenario),
        &md,
        &plots,
    )?;
    let dest = out.commit()?;
    for r in &report.runs {
        outln!(
            "{:>6} {:>10}: {}",
            r.method.name(),
            if r.occluded { "occluded" } else { "regular" },
            super::escaped(&r.outcome.reason)
        )?;
    }
    outln!("report: {}", super::escaped_path(&dest.join("report.html")))?;
    Ok(())
}
