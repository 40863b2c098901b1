//! Writing a run to disk: `summary.json`, `log.csv`, the raw PNG frames, and through
//! `report::run` the plots (PNG and SVG), the annotated frames, the animation and
//! `report.html`.
//!
//! [`write_run`] writes everything into a temporary folder beside the destination and moves it
//! into place at the end through [`crate::outdir`], so a failed write never leaves a
//! half-written output and nothing that was there is replaced unless it is a previous run. To
//! check the destination before simulating, prepare it first with [`prepare`] and finish with
//! [`write_prepared`]. The layout is documented in `docs/simulation.md`.

use crate::outdir::Staging;
use crate::report;
use crate::sim::SimError;
use crate::sim::run::{LogRow, RunResult};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The command a run's output folder belongs to (its marker names it).
pub(crate) const COMMAND: &str = "run";

fn io_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes a run into `out` with every picture (the animation included); see [`write_run_with`].
pub fn write_run(result: &RunResult, out: &Path, overwrite: bool) -> Result<PathBuf, SimError> {
    write_run_with(result, out, overwrite, &report::ReportOptions::default())
}

/// Writes a run into `out`: [`prepare`] then [`write_prepared`]. `out` must be absent, an empty
/// folder, or with `overwrite` a previous run's output, which is then replaced. `pictures` says
/// whether the animation is written.
pub fn write_run_with(
    result: &RunResult,
    out: &Path,
    overwrite: bool,
    pictures: &report::ReportOptions,
) -> Result<PathBuf, SimError> {
    write_prepared(result, prepare(out, overwrite)?, pictures)
}

/// Checks `out` for a run's output and creates the temporary folder beside it (the rules of
/// [`crate::outdir`]), before anything is simulated.
pub fn prepare(out: &Path, overwrite: bool) -> Result<Staging, SimError> {
    Ok(Staging::prepare(out, COMMAND, overwrite)?)
}

/// Writes a run into a prepared folder and publishes it; returns the destination.
pub fn write_prepared(
    result: &RunResult,
    staging: Staging,
    pictures: &report::ReportOptions,
) -> Result<PathBuf, SimError> {
    write_all(result, staging.dir(), pictures)?;
    Ok(staging.publish()?)
}

/// Writes every output file into an existing folder.
pub(crate) fn write_all(
    result: &RunResult,
    dir: &Path,
    pictures: &report::ReportOptions,
) -> Result<(), SimError> {
    let summary = dir.join("summary.json");
    let text = serde_json::to_string_pretty(&result.summary()).map_err(|e| io_err(&summary, e))?;
    std::fs::write(&summary, text + "\n").map_err(|e| io_err(&summary, e))?;
    write_csv(&result.log, &dir.join("log.csv"))?;
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).map_err(|e| io_err(&frames, e))?;
    for (name, img) in &result.frames {
        let p = frames.join(format!("{name}.png"));
        img.save(&p).map_err(|e| io_err(&p, e))?;
    }
    report::run::write(result, dir, pictures).map_err(|e| io_err(dir, e))
}

/// The CSV header for a log with `n` joints.
pub(crate) fn csv_header(n: usize) -> String {
    let mut h: Vec<String> = [
        "iteration",
        "time_s",
        "stage",
        "xg",
        "yg",
        "area",
        "alpha_deg",
        "sx",
        "sy",
        "e_xg",
        "e_yg",
        "e_area",
        "e_alpha_deg",
        "e_sx",
        "e_sy",
        "law_error_norm",
        "vx",
        "vy",
        "vz",
        "wx",
        "wy",
        "wz",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    h.extend((1..=n).map(|i| format!("q{i}")));
    h.extend(
        [
            "depth_estimate_m",
            "depth_true_m",
            "camera_x",
            "camera_y",
            "camera_z",
            "pose_error_m",
            "pose_error_deg",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    h.join(",")
}

fn write_csv(log: &[LogRow], path: &Path) -> Result<(), SimError> {
    let f = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
    let mut w = std::io::BufWriter::new(f);
    let n = log.first().map_or(0, |r| r.joints.len());
    let mut body = csv_header(n);
    body.push('\n');
    for r in log {
        let mut cells: Vec<String> = vec![
            r.iteration.to_string(),
            format!("{:.6}", r.time),
            r.stage.to_string(),
        ];
        let deg = |i: usize, x: f64| if i == 3 { x.to_degrees() } else { x };
        cells.extend(
            r.features
                .iter()
                .enumerate()
                .map(|(i, x)| format!("{}", deg(i, *x))),
        );
        cells.extend(
            r.errors
                .iter()
                .enumerate()
                .map(|(i, x)| format!("{}", deg(i, *x))),
        );
        cells.push(format!("{}", r.law_error_norm));
        cells.extend(r.twist.iter().map(|x| format!("{x}")));
        cells.extend(r.joints.iter().map(|x| format!("{x}")));
        cells.push(format!("{}", r.depth_estimate));
        cells.push(format!("{}", r.depth_true));
        cells.extend(r.camera_position.iter().map(|x| format!("{x}")));
        cells.push(format!("{}", r.pose_error.0));
        cells.push(format!("{}", r.pose_error.1));
        body.push_str(&cells.join(","));
        body.push('\n');
    }
    w.write_all(body.as_bytes()).map_err(|e| io_err(path, e))?;
    w.flush().map_err(|e| io_err(path, e))
}
