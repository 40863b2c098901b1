//! The occlusion comparison (thesis Table 5-4): the desired and the initial features of the
//! point-based and the moment-based methods, without and with the occluder, then a full servo
//! run of every method in both situations.

use super::StudyError;
use super::markdown::{Table, sig};
use super::montecarlo::Outcome;
use super::plot::plot_error;
use crate::control::Method;
use crate::report::chart::{self, Figure, PALETTE, Panel, Style};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What the point-based and the moment-based methods see in one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OcclusionView {
    /// Corners found in the mask, relative to the principal point (px), or why none were.
    pub corners: Result<Vec<[f64; 2]>, String>,
    /// The thesis' moment features `[xg, yg, a, alpha, sx, sy]` (px, px, px, rad, -, -).
    pub moments: [f64; 6],
}

/// What an occlusion comparison needs from the simulator.
pub trait OcclusionBench: Sync {
    /// The scenario's name.
    fn scenario(&self) -> String;
    /// The view at the taught pose (the occluder is out of the way there).
    fn desired(&self) -> Result<OcclusionView, StudyError>;
    /// The view at the initial pose, with or without the occluder.
    fn initial(&self, occluded: bool) -> Result<OcclusionView, StudyError>;
    /// A full servo run of `method` from the initial pose, with or without the occluder.
    fn run(&self, method: Method, occluded: bool) -> Outcome;
}

/// One method's run in one situation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The method.
    pub method: Method,
    /// With the occluder.
    pub occluded: bool,
    /// How the run ended.
    #[serde(flatten)]
    pub outcome: Outcome,
}

/// The comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareReport {
    /// The command that regenerates this report.
    pub command: String,
    /// Scenario name.
    pub scenario: String,
    /// `s_d`.
    pub desired: OcclusionView,
    /// `s_c1`: the initial view without the occluder.
    pub regular: OcclusionView,
    /// `s_c2`: the initial view with the occluder.
    pub occluded: OcclusionView,
    /// `e_1 = s_c1 - s_d` for the corners (matched in order), or why it cannot be formed.
    pub regular_corner_errors: Result<Vec<[f64; 2]>, String>,
    /// `e_2 = s_c2 - s_d` for the corners, or why it cannot be formed (a count mismatch).
    pub occluded_corner_errors: Result<Vec<[f64; 2]>, String>,
    /// `s_c1 - s_d` for the moment features (alpha wrapped into (-pi/2, pi/2]).
    pub regular_moment_errors: [f64; 6],
    /// `s_c2 - s_d` for the moment features.
    pub occluded_moment_errors: [f64; 6],
    /// Every method's full run, without then with the occluder.
    pub runs: Vec<RunRecord>,
}

/// Wraps an orientation difference into (-pi/2, pi/2] (alpha is defined modulo pi).
fn wrap_alpha(d: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let mut d = d % pi;
    if d <= -pi / 2.0 {
        d += pi;
    } else if d > pi / 2.0 {
        d -= pi;
    }
    d
}

fn moment_errors(current: &[f64; 6], desired: &[f64; 6]) -> [f64; 6] {
    let mut e = [0.0; 6];
    for i in 0..6 {
        e[i] = current[i] - desired[i];
    }
    e[3] = wrap_alpha(e[3]);
    e
}

/// Corner errors, in the order the corners are given; a different count cannot be matched.
pub fn corner_errors(
    current: &OcclusionView,
    desired: &OcclusionView,
) -> Result<Vec<[f64; 2]>, String> {
    let d = desired
        .corners
        .as_ref()
        .map_err(|e| format!("no taught corners: {e}"))?;
    let c = current.corners.as_ref().map_err(|e| e.clone())?;
    if c.len() != d.len() {
        return Err(format!(
            "numbers do not match: {} corners found where {} were taught",
            c.len(),
            d.len()
        ));
    }
    Ok(c.iter()
        .zip(d)
        .map(|(a, b)| [a[0] - b[0], a[1] - b[1]])
        .collect())
}

/// Measures the views and runs every method in both situations (the runs in parallel).
pub fn compare(
    bench: &dyn OcclusionBench,
    methods: &[Method],
    command: &str,
) -> Result<CompareReport, StudyError> {
    use rayon::prelude::*;
    let desired = bench.desired()?;
    let regular = bench.initial(false)?;
    let occluded = bench.initial(true)?;
    let jobs: Vec<(Method, bool)> = [false, true]
        .iter()
        .flat_map(|&o| methods.iter().map(move |&m| (m, o)))
        .collect();
    let runs = jobs
        .par_iter()
        .map(|&(method, occluded)| RunRecord {
            method,
            occluded,
            outcome: bench.run(method, occluded),
        })
        .collect();
    Ok(CompareReport {
        command: command.into(),
        scenario: bench.scenario(),
        regular_corner_errors: corner_errors(&regular, &desired),
        occluded_corner_errors: corner_errors(&occluded, &desired),
        regular_moment_errors: moment_errors(&regular.moments, &desired.moments),
        occluded_moment_errors: moment_errors(&occluded.moments, &desired.moments),
        desired,
        regular,
        occluded,
        runs,
    })
}

fn corners_cell(c: &Result<Vec<[f64; 2]>, String>) -> String {
    match c {
        Ok(v) => v
            .iter()
            .map(|p| format!("[{}, {}]", sig(p[0], 4), sig(p[1], 4)))
            .collect::<Vec<_>>()
            .join("<br>"),
        Err(e) => format!("FAILED: {e}"),
    }
}

fn moments_cell(m: &[f64; 6]) -> String {
    format!(
        "xg {}<br>yg {}<br>a {}<br>alpha {} deg<br>sx {}<br>sy {}",
        sig(m[0], 4),
        sig(m[1], 4),
        sig(m[2], 4),
        sig(m[3].to_degrees(), 4),
        sig(m[4], 4),
        sig(m[5], 4)
    )
}

/// The Markdown report: a Table 5-4-like table, then the runs.
pub fn render_markdown(r: &CompareReport) -> String {
    let mut md = format!(
        "# Point-based and moment-based methods under occlusion (`{}`, Table 5-4)\n\n",
        r.scenario
    );
    md += &format!("Regenerate with:\n\n```sh\n{}\n```\n\n", r.command);
    md += "Corners are relative to the principal point (px), listed in the order the detector \
           gives them; errors are current minus desired.\n\n";
    let mut t = Table::new(&["", "point-based", "moment-based"]);
    t.row(vec![
        "s_d: desired".into(),
        corners_cell(&r.desired.corners),
        moments_cell(&r.desired.moments),
    ]);
    t.row(vec![
        "s_c1: initial, regular".into(),
        corners_cell(&r.regular.corners),
        moments_cell(&r.regular.moments),
    ]);
    t.row(vec![
        "e_1 = s_c1 - s_d".into(),
        corners_cell(&r.regular_corner_errors),
        moments_cell(&r.regular_moment_errors),
    ]);
    t.row(vec![
        "s_c2: initial, occluded".into(),
        corners_cell(&r.occluded.corners),
        moments_cell(&r.occluded.moments),
    ]);
    t.row(vec![
        "e_2 = s_c2 - s_d".into(),
        corners_cell(&r.occluded_corner_errors),
        moments_cell(&r.occluded_moment_errors),
    ]);
    md += &t.render();
    md += "\n## Full servo runs\n\n";
    let mut t = Table::new(&[
        "method",
        "occluder",
        "converged",
        "reason",
        "iterations",
        "sim. time s",
        "final error mm",
        "final error deg",
    ]);
    for run in &r.runs {
        let o = &run.outcome;
        t.row(vec![
            run.method.name().into(),
            if run.occluded { "yes" } else { "no" }.into(),
            if o.converged { "yes" } else { "no" }.into(),
            o.reason.clone(),
            o.iterations.to_string(),
            sig(o.sim_time_s, 3),
            o.final_translation_m
                .map_or("-".into(), |t| sig(t * 1e3, 3)),
            o.final_rotation_deg.map_or("-".into(), |d| sig(d, 3)),
        ]);
    }
    md += &t.render();
    md
}

/// The plots of an occlusion comparison: `views.{png,svg}`, the corners and centroids of the
/// taught view and of the initial view without and with the occluder. Returns `(stem,
/// caption)` of each plot.
pub fn compare_plots(
    r: &CompareReport,
    dir: &Path,
) -> Result<Vec<(&'static str, String)>, StudyError> {
    let views = [
        ("taught view s_d", &r.desired, PALETTE[1]),
        ("initial view s_c1, no occluder", &r.regular, PALETTE[2]),
        ("initial view s_c2, occluded", &r.occluded, PALETTE[0]),
    ];
    let mut series = Vec::new();
    for (label, v, c) in views {
        if let Ok(corners) = &v.corners {
            let mut pts: Vec<(f64, f64)> = corners.iter().map(|p| (p[0], -p[1])).collect();
            if let Some(f) = pts.first().copied() {
                pts.push(f);
            }
            series.push(chart::Series::new(
                &format!("{label}: {} corners", corners.len()),
                c,
                Style::LineDots,
                pts,
            ));
        }
        series.push(chart::Series::new(
            &format!("{label}: centroid"),
            c,
            Style::Crosses,
            vec![(v.moments[0], -v.moments[1])],
        ));
    }
    let f = Figure {
        title: format!(
            "ibvs compare {}: corners and centroids the two methods see",
            r.scenario
        ),
        panels: vec![Panel {
            x_title: "x from the principal point (px)".into(),
            y_title: "y from the principal point (px, downwards)".into(),
            series,
            y_flipped: true,
            equal_aspect: true,
            ..Panel::default()
        }],
        columns: 1,
        width: 1000,
        row_height: 760,
    };
    chart::write_figure(&f, dir, "views").map_err(|e| plot_error(dir, "views", e))?;
    Ok(vec![(
        "views",
        "Corners (joined in contour order) and moment centroids of the taught view and of the \
         initial view without and with the occluder (thesis Table 5-4)."
            .into(),
    )])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fifth_corner_cannot_be_matched() {
        let d = OcclusionView {
            corners: Ok(vec![[0.0, 0.0]; 4]),
            moments: [0.0; 6],
        };
        let c = OcclusionView {
            corners: Ok(vec![[1.0, 2.0]; 5]),
            moments: [0.0; 6],
        };
        let e = corner_errors(&c, &d).unwrap_err();
        assert!(
            e.contains("5 corners") && e.contains("4 were taught"),
            "{e}"
        );
        let c4 = OcclusionView {
            corners: Ok(vec![[1.0, 2.0]; 4]),
            moments: [0.0; 6],
        };
        assert_eq!(corner_errors(&c4, &d).unwrap()[3], [1.0, 2.0]);
    }

    #[test]
    fn alpha_errors_wrap_modulo_pi() {
        let pi = std::f64::consts::PI;
        assert!((wrap_alpha(0.75 * pi) + 0.25 * pi).abs() < 1e-12);
        assert!((wrap_alpha(-0.75 * pi) - 0.25 * pi).abs() < 1e-12);
        assert!((wrap_alpha(0.5 * pi) - 0.5 * pi).abs() < 1e-12);
    }
}
