//! `ibvs sensitivity`: sensitivity of rotation features to tilt (thesis Table 3-1).

use anyhow::Context;
use ibvs::study::OutputDir;
use ibvs::study::sensitivity::{SensitivityConfig, measure, render_markdown};
use std::path::PathBuf;

/// Arguments of `ibvs sensitivity`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Directory to write `sensitivity.md`, `sensitivity.json`, the plots and `report.html` into (must not exist, or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Replaces the output folder of a previous `ibvs sensitivity` (nothing else).
    #[arg(long)]
    pub overwrite: bool,
}

/// Runs `ibvs sensitivity`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let command = format!("ibvs sensitivity --out {}", args.out.display());
    let out = OutputDir::for_command(&args.out, "sensitivity", args.overwrite)?;
    super::report_removed_stale(out.removed_stale());
    let report = measure(&SensitivityConfig::default(), &command).context("measuring Table 3-1")?;
    out.write_json("sensitivity.json", &report)?;
    let md = render_markdown(&report);
    out.write("sensitivity.md", &md)?;
    let plots = ibvs::study::sensitivity::sensitivity_plots(&report, out.dir())?;
    ibvs::study::plot::write_html(
        out.dir(),
        "ibvs sensitivity (thesis Table 3-1)",
        &md,
        &plots,
    )?;
    let dest = out.commit()?;
    let p = report.pattern;
    outln!(
        "sx follows rotation about x: {}; sy follows rotation about y: {}; report: {}",
        p.sx_follows_x,
        p.sy_follows_y,
        super::escaped_path(&dest.join("report.html"))
    )?;
    Ok(())
}
