//! The studies' plots, drawn through the report module's charts: tick values, axis titles with
//! units, a legend naming each method and a title; PNG with an SVG beside it.

use super::StudyError;
use crate::report::chart::{self, Bars, Figure, Panel, Style};
use plotters::prelude::RGBColor;
use std::path::Path;

/// One data series, drawn in one colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its legend entry.
    pub label: String,
    /// RGB colour.
    pub colour: (u8, u8, u8),
    /// Values (bar heights per group, or a sample for a distribution curve; infinite values
    /// count in the sample size but are never reached).
    pub values: Vec<f64>,
}

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

pub(super) fn plot_error(dir: &Path, stem: &str, e: impl ToString) -> StudyError {
    StudyError::Plot {
        path: dir.join(format!("{stem}.png")),
        reason: e.to_string(),
    }
}

/// Titles of a plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Titles<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// Title of the x axis, with its unit.
    pub x: &'a str,
    /// Title of the y axis, with its unit.
    pub y: &'a str,
}

/// Grouped bars `dir/stem.{png,svg}`: one group per name in `groups`, one bar per series in
/// each, on the value range `y_range`.
pub fn bars(
    dir: &Path,
    stem: &str,
    titles: Titles<'_>,
    groups: &[String],
    series: &[Series],
    y_range: (f64, f64),
) -> Result<(), StudyError> {
    let b = Bars {
        title: titles.title.into(),
        x_title: titles.x.into(),
        y_title: titles.y.into(),
        groups: groups.to_vec(),
        series: series
            .iter()
            .map(|s| (s.label.clone(), rgb(s.colour), s.values.clone()))
            .collect(),
        y_range,
    };
    chart::write_bars(&b, dir, stem)
        .map(|_| ())
        .map_err(|e| plot_error(dir, stem, e))
}

/// Empirical distribution curves `dir/stem.{png,svg}`: for each series, the percentage of its
/// sample (infinite values included in the count) at most x. `log_x` puts x on a log scale
/// (positive values only).
pub fn cdf(
    dir: &Path,
    stem: &str,
    titles: Titles<'_>,
    series: &[Series],
    log_x: bool,
) -> Result<(), StudyError> {
    let finite: Vec<f64> = series
        .iter()
        .flat_map(|s| s.values.iter().copied())
        .filter(|v| v.is_finite() && (!log_x || *v > 0.0))
        .collect();
    let (lo, hi) = chart::range_of(finite.iter().copied(), log_x);
    let lo = if log_x { lo } else { lo.min(0.0) };
    let curves = series
        .iter()
        .map(|s| {
            let n = s.values.len().max(1) as f64;
            let mut v: Vec<f64> = s
                .values
                .iter()
                .copied()
                .filter(|v| v.is_finite() && (!log_x || *v > 0.0))
                .collect();
            v.sort_by(f64::total_cmp);
            let mut pts = vec![(lo, 0.0)];
            for (i, &x) in v.iter().enumerate() {
                pts.push((x, 100.0 * i as f64 / n));
                pts.push((x, 100.0 * (i + 1) as f64 / n));
            }
            let last = pts[pts.len() - 1].1;
            pts.push((hi, last));
            chart::Series::new(&s.label, rgb(s.colour), Style::Line, pts)
        })
        .collect();
    let f = Figure {
        title: titles.title.into(),
        panels: vec![Panel {
            x_title: titles.x.into(),
            y_title: titles.y.into(),
            series: curves,
            x_range: Some((lo, hi)),
            y_range: Some((0.0, 100.0)),
            x_log: log_x,
            ..Panel::default()
        }],
        columns: 1,
        width: 900,
        row_height: 520,
    };
    chart::write_figure(&f, dir, stem)
        .map(|_| ())
        .map_err(|e| plot_error(dir, stem, e))
}

/// Writes `report.html` into `dir`: the Markdown report `md` as a page, then `plots`.
pub fn write_html(
    dir: &Path,
    title: &str,
    md: &str,
    plots: &[(&'static str, String)],
) -> Result<(), StudyError> {
    let files: Vec<(String, String, String)> = plots
        .iter()
        .map(|(stem, caption)| {
            (
                format!("{stem}.png"),
                caption.clone(),
                format!("{stem}.svg"),
            )
        })
        .collect();
    let refs: Vec<(&str, &str, Option<&str>)> = files
        .iter()
        .map(|(p, c, s)| (p.as_str(), c.as_str(), Some(s.as_str())))
        .collect();
    let html = crate::report::html::markdown_page(title, md, &refs);
    let path = dir.join("report.html");
    std::fs::write(&path, html).map_err(|source| StudyError::Io { path, source })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::chart::svg_texts;

    #[test]
    fn study_plots_have_titles_axis_titles_and_legends() {
        let dir = tempfile::tempdir().unwrap();
        let s = vec![
            Series {
                label: "thesis".into(),
                colour: (255, 0, 0),
                values: vec![0.5, 1.0, f64::INFINITY],
            },
            Series {
                label: "points".into(),
                colour: (0, 0, 255),
                values: vec![0.02, 3.0],
            },
        ];
        let t = Titles {
            title: "study: rates",
            x: "shape",
            y: "success rate (%)",
        };
        bars(
            dir.path(),
            "b",
            t,
            &["a".into(), "b".into()],
            &s,
            (0.0, 100.0),
        )
        .unwrap();
        let t2 = Titles {
            title: "study: errors",
            x: "final position error (mm)",
            y: "runs (%)",
        };
        cdf(dir.path(), "c", t2, &s, true).unwrap();
        cdf(dir.path(), "d", t2, &s, false).unwrap();
        for (stem, t) in [("b", t), ("c", t2), ("d", t2)] {
            let texts = svg_texts(
                &std::fs::read_to_string(dir.path().join(format!("{stem}.svg"))).unwrap(),
            );
            for want in [t.title, t.x, t.y, "thesis", "points"] {
                assert!(
                    texts.iter().any(|x| x == want),
                    "{stem}: {want} missing: {texts:?}"
                );
            }
            assert!(dir.path().join(format!("{stem}.png")).is_file());
        }
    }

    fn assert_labelled(dir: &Path, stem: &str, wants: &[&str]) {
        let texts = svg_texts(&std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap());
        for want in wants {
            assert!(
                texts.iter().any(|t| t == want),
                "{stem}: {want} missing: {texts:?}"
            );
        }
        let numbers = texts.iter().filter(|t| t.parse::<f64>().is_ok()).count();
        assert!(numbers >= 6, "{stem}: {numbers} tick values: {texts:?}");
        assert!(dir.join(format!("{stem}.png")).is_file());
    }

    #[test]
    fn sensitivity_plots_show_ours_beside_the_thesis() {
        let r = crate::study::sensitivity::measure(&Default::default(), "cmd").unwrap();
        let dir = tempfile::tempdir().unwrap();
        let plots = crate::study::sensitivity::sensitivity_plots(&r, dir.path()).unwrap();
        assert_eq!(plots.len(), 2);
        let axes = [
            "rotation about the camera's x axis (deg)",
            "rotation about the camera's y axis (deg)",
            "error against the fronto-parallel view (unitless)",
        ];
        let mut s = axes.to_vec();
        s.extend([
            "e_sx (ours)",
            "e_sx (thesis Table 3-1)",
            "e_sy (ours)",
            "e_sy (thesis Table 3-1)",
        ]);
        assert_labelled(dir.path(), "sensitivity_s", &s);
        let mut p = axes.to_vec();
        p.extend([
            "e_Px (ours)",
            "e_Px (thesis Table 3-1)",
            "e_Py (ours)",
            "e_Py (thesis Table 3-1)",
        ]);
        assert_labelled(dir.path(), "sensitivity_p", &p);
    }

    #[test]
    fn the_comparison_plot_names_each_view() {
        use crate::study::compare::{CompareReport, OcclusionView};
        let view = |dx: f64, n: usize| OcclusionView {
            corners: Ok((0..n)
                .map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / n as f64;
                    [dx + 50.0 * a.cos(), 40.0 * a.sin()]
                })
                .collect()),
            moments: [dx, 0.0, 5000.0, 0.1, 0.1, 0.0],
        };
        let r = CompareReport {
            command: "cmd".into(),
            scenario: "occlusion".into(),
            desired: view(0.0, 4),
            regular: view(-200.0, 4),
            occluded: OcclusionView {
                corners: Err("no mask".into()),
                ..view(-190.0, 5)
            },
            regular_corner_errors: Ok(vec![]),
            occluded_corner_errors: Err("count".into()),
            regular_moment_errors: [0.0; 6],
            occluded_moment_errors: [0.0; 6],
            runs: vec![],
        };
        let dir = tempfile::tempdir().unwrap();
        crate::study::compare::compare_plots(&r, dir.path()).unwrap();
        assert_labelled(
            dir.path(),
            "views",
            &[
                "ibvs compare occlusion: corners and centroids the two methods see",
                "x from the principal point (px)",
                "y from the principal point (px, downwards)",
                "taught view s_d: 4 corners",
                "initial view s_c1, no occluder: 4 corners",
                "initial view s_c2, occluded: centroid",
            ],
        );
    }
}
