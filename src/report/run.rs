//! The pictures and the report of one run: `plots/` (PNG and SVG), `frames/annotated/`,
//! `animation.gif` and `report.html`, written into a run's output folder beside `summary.json`,
//! `log.csv` and the raw `frames/`.

use super::chart::{Band, Figure, PALETTE, Panel, Series, Style, write_figure};
use super::frames::{Annotation, Measured, annotate};
use super::html::{esc, figure, page, table};
use super::thesis::thesis_row;
use crate::sim::run::{LogRow, RunResult};
use image::{GrayImage, RgbImage};
use plotters::prelude::RGBColor;
use std::path::Path;

/// What to write besides the plots, frames and report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReportOptions {
    /// Write `animation.gif`.
    pub animation: bool,
}

impl Default for ReportOptions {
    fn default() -> Self {
        Self { animation: true }
    }
}

/// Line colour of each stage (2, 3, 4) in the path plots.
const STAGE_LINE: [RGBColor; 3] = [
    RGBColor(255, 127, 14),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
];
/// Tint of each stage (2, 3, 4) in the time plots.
const STAGE_TINT: [RGBColor; 3] = [
    RGBColor(255, 238, 220),
    RGBColor(226, 238, 252),
    RGBColor(228, 246, 228),
];
const GRAY: RGBColor = RGBColor(120, 120, 120);
const BLACK: RGBColor = RGBColor(0, 0, 0);

/// Frames of the animation at most (the kept frames are thinned evenly to this).
const MAX_ANIMATION_FRAMES: usize = 60;

fn stage_index(stage: u8) -> Option<usize> {
    (2..=4).contains(&stage).then(|| usize::from(stage - 2))
}

/// The stages as named time bands.
fn stage_bands(r: &RunResult) -> Vec<Band> {
    let t = |i: u32| r.log.get(i as usize).map_or(0.0, |row| row.time);
    let end = r.log.last().map_or(0.0, |row| row.time);
    r.stages
        .iter()
        .enumerate()
        .filter_map(|(k, s)| {
            let i = stage_index(s.stage)?;
            let to = r.stages.get(k + 1).map_or(end, |n| t(n.first));
            Some(Band {
                from: t(s.first),
                to,
                label: format!("stage {}", s.stage),
                colour: STAGE_TINT[i],
            })
        })
        .collect()
}

fn time_series(r: &RunResult, label: &str, c: RGBColor, f: impl Fn(&LogRow) -> f64) -> Series {
    Series::new(
        label,
        c,
        Style::Line,
        r.log.iter().map(|row| (row.time, f(row))).collect(),
    )
}

fn time_panel(r: &RunResult, y_title: &str, series: Vec<Series>) -> Panel {
    let end = r.log.last().map_or(1.0, |row| row.time).max(1e-6);
    Panel {
        x_title: "time (s)".into(),
        y_title: y_title.into(),
        series,
        bands: stage_bands(r),
        x_range: Some((0.0, end)),
        zero_line: true,
        ..Panel::default()
    }
}

fn title(r: &RunResult, what: &str) -> String {
    format!("{} ({} law): {what}", r.scenario, r.law)
}

/// The run's charts: `(file stem, caption)` and the figure.
pub fn figures(r: &RunResult) -> Vec<(&'static str, String, Figure)> {
    let mut out = Vec::new();
    // Feature errors (thesis Fig. 5-5).
    let names = [
        "xg − xg*",
        "yg − yg*",
        "a − a*",
        "α − α*",
        "sx − sx*",
        "sy − sy*",
    ];
    let units = [
        "error (px)",
        "error (px)",
        "error (px²)",
        "error (deg)",
        "error (unitless)",
        "error (unitless)",
    ];
    let panels = (0..6)
        .map(|i| {
            let s = time_series(r, names[i], PALETTE[i], |row| {
                if i == 3 {
                    row.errors[i].to_degrees()
                } else {
                    row.errors[i]
                }
            });
            time_panel(r, units[i], vec![s])
        })
        .collect();
    out.push((
        "errors",
        "Feature errors s − s* against time, one panel per feature, stages shaded (like thesis Fig. 5-5)."
            .to_string(),
        Figure {
            title: title(r, "feature errors s − s* against time"),
            panels,
            columns: 2,
            width: 1200,
            row_height: 300,
        },
    ));
    // Camera velocity.
    let lin = (0..3)
        .map(|k| time_series(r, ["vx", "vy", "vz"][k], PALETTE[k], |row| row.twist[k]))
        .collect();
    let ang = (0..3)
        .map(|k| time_series(r, ["wx", "wy", "wz"][k], PALETTE[k], |row| row.twist[3 + k]))
        .collect();
    out.push((
        "velocity",
        "Camera twist commanded by the law, in the camera frame.".to_string(),
        Figure {
            title: title(r, "camera velocity (camera frame)"),
            panels: vec![
                time_panel(r, "linear velocity (m/s)", lin),
                time_panel(r, "angular velocity (rad/s)", ang),
            ],
            columns: 1,
            width: 1200,
            row_height: 340,
        },
    ));
    // Pose error and depth.
    let depth = vec![
        time_series(r, "estimate (eq. 3.54)", PALETTE[2], |row| {
            row.depth_estimate
        }),
        Series::new(
            "true depth of the target centre",
            PALETTE[0],
            Style::Dashed,
            r.log.iter().map(|row| (row.time, row.depth_true)).collect(),
        ),
    ];
    let mut depth_panel = time_panel(r, "depth (m)", depth);
    depth_panel.zero_line = false;
    out.push((
        "pose_depth",
        "Camera pose error against the nearest taught pose, and the depth estimate against the true depth."
            .to_string(),
        Figure {
            title: title(r, "pose error and depth"),
            panels: vec![
                time_panel(
                    r,
                    "position error (mm)",
                    vec![time_series(r, "camera position error", PALETTE[4], |row| {
                        row.pose_error.0 * 1e3
                    })],
                ),
                time_panel(
                    r,
                    "rotation error (deg)",
                    vec![time_series(r, "camera rotation error", PALETTE[3], |row| {
                        row.pose_error.1
                    })],
                ),
                depth_panel,
            ],
            columns: 1,
            width: 1200,
            row_height: 300,
        },
    ));
    // Centroid in the image.
    let (w, h) = (f64::from(r.image_size.0), f64::from(r.image_size.1));
    let (u0, v0) = r.principal;
    let mut series = vec![Series::new(
        "image border",
        GRAY,
        Style::Line,
        vec![(0.0, 0.0), (w, 0.0), (w, -h), (0.0, -h), (0.0, 0.0)],
    )];
    for stage in 2..=4u8 {
        let pts: Vec<(f64, f64)> = r
            .log
            .iter()
            .filter(|row| row.stage == stage)
            .map(|row| (row.features[0] + u0, -(row.features[1] + v0)))
            .collect();
        if !pts.is_empty() {
            let i = usize::from(stage - 2);
            series.push(Series::new(
                &format!("stage {stage}"),
                STAGE_LINE[i],
                Style::LineDots,
                pts,
            ));
        }
    }
    if let Some(row) = r.log.first() {
        series.push(Series::new(
            "start",
            BLACK,
            Style::Circles,
            vec![(row.features[0] + u0, -(row.features[1] + v0))],
        ));
    }
    series.push(Series::new(
        "taught centroid",
        BLACK,
        Style::Crosses,
        vec![(r.desired[0] + u0, -(r.desired[1] + v0))],
    ));
    out.push((
        "centroid",
        "The object's centroid in the image (v downwards), coloured by stage.".to_string(),
        Figure {
            title: title(r, "centroid path in the image"),
            panels: vec![Panel {
                x_title: "u (px)".into(),
                y_title: "v (px, downwards)".into(),
                series,
                y_flipped: true,
                equal_aspect: true,
                ..Panel::default()
            }],
            columns: 1,
            width: 1000,
            row_height: 760,
        },
    ));
    // Camera path: top view and side view.
    let views: [(&str, usize, usize); 2] = [("y (m)", 0, 1), ("z (m)", 0, 2)];
    let panels = views
        .iter()
        .map(|&(y_title, a, b)| {
            let mut outline: Vec<(f64, f64)> =
                r.target_outline.iter().map(|p| (p[a], p[b])).collect();
            if let Some(f) = outline.first().copied() {
                outline.push(f);
            }
            let mut series = vec![Series::new("target", GRAY, Style::Line, outline)];
            for stage in 2..=4u8 {
                let pts: Vec<(f64, f64)> = r
                    .log
                    .iter()
                    .filter(|row| row.stage == stage)
                    .map(|row| (row.camera_position[a], row.camera_position[b]))
                    .collect();
                if !pts.is_empty() {
                    series.push(Series::new(
                        &format!("stage {stage}"),
                        STAGE_LINE[usize::from(stage - 2)],
                        Style::LineDots,
                        pts,
                    ));
                }
            }
            if let Some(row) = r.log.first() {
                series.push(Series::new(
                    "start",
                    BLACK,
                    Style::Circles,
                    vec![(row.camera_position[a], row.camera_position[b])],
                ));
            }
            series.push(Series::new(
                "taught camera position",
                BLACK,
                Style::Crosses,
                vec![(r.taught_position[a], r.taught_position[b])],
            ));
            Panel {
                x_title: "world x (m)".into(),
                y_title: format!("world {y_title}"),
                series,
                equal_aspect: true,
                ..Panel::default()
            }
        })
        .collect();
    out.push((
        "camera_path",
        "The camera's position in the world (robot base frame): left seen from above, right from the side."
            .to_string(),
        Figure {
            title: title(r, "camera path, top view (left) and side view (right)"),
            panels,
            columns: 2,
            width: 1400,
            row_height: 640,
        },
    ));
    out
}

fn measured(f: &[f64; 6], principal: (f64, f64)) -> Option<Measured> {
    f.iter().all(|x| x.is_finite()).then(|| Measured {
        centroid: (f[0] + principal.0, f[1] + principal.1),
        alpha: f[3],
        area: f[2],
    })
}

/// The iteration a named frame was rendered at (`None` for the taught frame).
fn frame_iteration(r: &RunResult, name: &str) -> Option<u32> {
    match name {
        "taught" => None,
        "initial" => Some(0),
        "final" => r.pictures.last_iteration,
        n => n.rsplit('_').next().and_then(|i| i.parse().ok()),
    }
}

fn row_at(r: &RunResult, it: u32) -> Option<&LogRow> {
    r.log.get(it as usize).filter(|row| row.iteration == it)
}

/// The annotation of the frame rendered at `it` (`None`: the taught frame).
fn annotation(r: &RunResult, name: &str, it: Option<u32>) -> Annotation {
    let taught = measured(&r.desired, r.principal);
    let p = &r.pictures;
    let mut a = Annotation {
        taught,
        taught_outline: p.taught_outline.clone(),
        taught_corners: p.taught_corners.clone(),
        ..Annotation::default()
    };
    let what = match name {
        "taught" => "taught view".to_string(),
        "initial" => "initial view".to_string(),
        "final" => "final view".to_string(),
        n => match n.strip_prefix("stage").and_then(|t| t.split('_').next()) {
            Some(stage) => format!("stage {stage} starts"),
            None => n.to_string(),
        },
    };
    match it {
        None => {
            a.title = format!("{}: {what}", r.scenario);
            a.subtitle = "stage 1 (teaching): the goal view".into();
            a.current = taught;
        }
        Some(it) => {
            a.title = format!("{}: {what}", r.scenario);
            let row = row_at(r, it);
            a.subtitle = match row {
                Some(row) => format!("stage {}, iteration {it}, t = {:.2} s", row.stage, row.time),
                None => format!("iteration {it}: stopped ({})", r.reason.cause.label()),
            };
            a.current = row.and_then(|row| measured(&row.features, r.principal));
            if let Some((_, c)) = p.corners.iter().find(|(i, _)| *i == it) {
                a.corners = c.clone();
            }
        }
    }
    a
}

fn save_rgb(img: &RgbImage, path: &Path) -> Result<(), String> {
    img.save(path)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The animation's frames: the taught view, every kept frame (thinned to at most
/// [`MAX_ANIMATION_FRAMES`]) and the final frame, each annotated at half size.
fn animation_frames(r: &RunResult) -> Result<Vec<(RgbImage, u32)>, String> {
    let p = &r.pictures;
    let mut out = Vec::new();
    if let Some((_, img)) = r.frames.iter().find(|(n, _)| n == "taught") {
        out.push((annotate(img, &annotation(r, "taught", None), 2)?, 1200));
    }
    let step = p.frames.len().div_ceil(MAX_ANIMATION_FRAMES).max(1);
    let mut chosen: Vec<(u32, &GrayImage)> = p
        .frames
        .iter()
        .step_by(step)
        .map(|(i, img)| (*i, img))
        .collect();
    if let (Some(last), Some((_, img))) = (
        p.last_iteration,
        r.frames.iter().find(|(n, _)| n == "final"),
    ) && chosen.last().is_none_or(|(i, _)| *i != last)
    {
        chosen.push((last, img));
    }
    let n = chosen.len();
    use rayon::prelude::*;
    let servo: Vec<(RgbImage, u32)> = chosen
        .into_par_iter()
        .enumerate()
        .map(|(k, (it, img))| {
            let mut a = annotation(r, "servoing", Some(it));
            a.title = r.scenario.clone();
            let ms = if k + 1 == n { 2000 } else { 150 };
            annotate(img, &a, 2).map(|f| (f, ms))
        })
        .collect::<Result<_, String>>()?;
    out.extend(servo);
    Ok(out)
}

fn f6(f: &[f64; 6]) -> Vec<String> {
    f.iter()
        .enumerate()
        .map(|(i, x)| {
            let s = match i {
                0 | 1 => format!("{x:.1}"),
                2 => format!("{x:.0}"),
                3 => format!("{:.1}", x.to_degrees()),
                _ => format!("{x:.4}"),
            };
            // No "-0.0": a value that rounds to zero is written without a sign.
            match s.strip_prefix('-') {
                Some(rest) if rest.parse::<f64>() == Ok(0.0) => rest.to_string(),
                _ => s,
            }
        })
        .collect()
}

fn thesis6(f: &[f64; 6]) -> Vec<String> {
    f.iter().map(|x| format!("{x}")).collect()
}

fn labelled(label: &str, cells: Vec<String>) -> Vec<String> {
    std::iter::once(label.to_string()).chain(cells).collect()
}

/// The run's `report.html` body.
fn report_body(
    r: &RunResult,
    plots: &[(&str, String)],
    frames: &[(String, String)],
    animation: bool,
) -> String {
    let mut b = format!(
        "<h1>ibvs run: {}</h1>\n<p>Scenario <code>{}</code> from {}, {} law, {} front end.</p>\n",
        esc(&r.scenario),
        esc(&r.scenario),
        esc(&r.source),
        esc(&r.law),
        esc(&r.backend)
    );
    let stages = r
        .stages
        .iter()
        .map(|s| format!("{} (iterations {}–{})", s.stage, s.first, s.last))
        .collect::<Vec<_>>()
        .join(" → ");
    let pe = r.final_pose_error;
    let summary = vec![
        vec![
            "converged".into(),
            if r.converged { "yes" } else { "no" }.into(),
        ],
        vec!["reason".into(), r.reason.detail.clone()],
        vec!["stages".into(), stages],
        vec!["iterations".into(), r.iterations.to_string()],
        vec!["simulated time".into(), format!("{:.2} s", r.sim_time)],
        vec![
            "final camera pose error".into(),
            format!(
                "{:.2} mm, {:.3} deg (against the nearest of the {} taught poses that see the taught image)",
                pe.translation_m * 1e3,
                pe.rotation_deg,
                r.target_symmetry
            ),
        ],
        vec![
            "final depth: estimate (eq. 3.54) / true".into(),
            format!("{:.4} m / {:.4} m", r.final_depth.0, r.final_depth.1),
        ],
        vec![
            "taught depth: estimate / true".into(),
            format!("{:.4} m / {:.4} m", r.taught_depth.0, r.taught_depth.1),
        ],
    ];
    b.push_str("<h2 id=\"summary\">Summary</h2>\n");
    b.push_str(&super::html::text_table(&["", "value"], &summary));
    b.push_str("<h2 id=\"features\">Features</h2>\n");
    let thesis = thesis_row(&r.scenario);
    let mut rows = vec![labelled("desired (ours)", f6(&r.desired))];
    if let Some(t) = &thesis {
        rows.push(labelled(
            &format!("desired (thesis, {})", t.table),
            thesis6(&t.desired),
        ));
    }
    if let Some(f) = &r.initial {
        rows.push(labelled("initial (ours)", f6(f)));
    }
    if let Some(t) = &thesis {
        rows.push(labelled(
            &format!("initial (thesis, {})", t.table),
            thesis6(&t.initial),
        ));
    }
    if let Some(f) = &r.final_features {
        rows.push(labelled("final (ours)", f6(f)));
    }
    if let Some(row) = r.log.last() {
        rows.push(labelled("final error (ours)", f6(&row.errors)));
    }
    b.push_str(&table(
        &["", "xg (px)", "yg (px)", "a (px²)", "α (deg)", "sx", "sy"],
        &rows,
    ));
    match &thesis {
        Some(t) if !t.note.is_empty() => {
            b.push_str(&format!("<p>{}.</p>\n", esc(t.note)));
        }
        Some(_) => {}
        None => b.push_str("<p>This scenario reproduces no table of the thesis.</p>\n"),
    }
    b.push_str("<h2 id=\"plots\">Plots</h2>\n");
    for (stem, caption) in plots {
        b.push_str(&figure(
            &format!("plots/{stem}.png"),
            caption,
            caption,
            Some(&format!("plots/{stem}.svg")),
        ));
    }
    b.push_str(
        "<h2 id=\"frames\">Frames</h2>\n<p>Red: the centroid and orientation axis measured in the frame. \
         Green: the taught object's outline (projected from the taught pose), its centroid (cross) \
         and axis. Point law: detected corners as yellow squares, taught corners as green \
         crosses. Raw frames in <code>frames/</code>.</p>\n<div class=\"frames\">\n",
    );
    for (file, caption) in frames {
        b.push_str(&figure(file, caption, caption, None));
    }
    b.push_str("</div>\n");
    if animation {
        b.push_str("<h2 id=\"animation\">Animation</h2>\n<div class=\"anim\">");
        b.push_str(&figure(
            "animation.gif",
            "camera view",
            "The camera view during the run (every second frame at half the resolution, shown \
             at full size), starting with the taught view.",
            None,
        ));
        b.push_str("</div>\n");
    }
    b.push_str(
        "<h2 id=\"files\">Files</h2>\n<p><a href=\"summary.json\">summary.json</a>, \
         <a href=\"log.csv\">log.csv</a> (one row per iteration).</p>\n",
    );
    b
}

/// Writes the plots, annotated frames, animation and `report.html` of `r` into `dir` (which
/// already holds `summary.json`, `log.csv` and `frames/`).
pub fn write(r: &RunResult, dir: &Path, opts: &ReportOptions) -> Result<(), String> {
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&plots_dir).map_err(|e| format!("{}: {e}", plots_dir.display()))?;
    let mut plots = Vec::new();
    for (stem, caption, fig) in figures(r) {
        write_figure(&fig, &plots_dir, stem)?;
        plots.push((stem, caption));
    }
    let ann_dir = dir.join("frames").join("annotated");
    std::fs::create_dir_all(&ann_dir).map_err(|e| format!("{}: {e}", ann_dir.display()))?;
    let mut frames = Vec::new();
    for (name, img) in &r.frames {
        let it = frame_iteration(r, name);
        let a = annotation(r, name, it);
        let file = format!("frames/annotated/{name}.png");
        save_rgb(&annotate(img, &a, 1)?, &dir.join(&file))?;
        frames.push((file, format!("{name}: {}", a.subtitle)));
    }
    let animation = opts.animation && !r.pictures.frames.is_empty();
    if animation {
        super::animation::write_gif(&dir.join("animation.gif"), animation_frames(r)?)?;
    }
    let html = page(
        &format!("ibvs run {}", r.scenario),
        &report_body(r, &plots, &frames, animation),
    );
    let path = dir.join("report.html");
    std::fs::write(&path, html).map_err(|e| format!("{}: {e}", path.display()))
}
