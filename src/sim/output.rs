//! Writing a run to disk: `summary.json`, `log.csv`, PNG frames and PNG plots.
//!
//! [`write_run`] writes everything into a fresh temporary folder beside the destination and
//! renames it into place at the end, so a failed write never leaves a half-written output.
//! The plots need no fonts (plotters is built without them): the only text, the panel labels, is
//! drawn from a small built-in bitmap font; the layout is documented in `docs/simulation.md`.

use super::SimError;
use super::run::{LogRow, RunResult};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Plot size (pixels).
const PLOT_W: u32 = 1000;
/// Height of one panel of a stacked plot (pixels).
const PANEL_H: u32 = 160;

/// Colours of the six features `xg, yg, a, alpha, sx, sy` (and of x, y, z in 3-vector plots).
pub const FEATURE_COLOURS: [RGBColor; 6] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// Panel labels of the six features (drawn with [`GLYPHS`]).
const FEATURE_LABELS: [&str; 6] = ["xg", "yg", "a", "alpha", "sx", "sy"];

/// Background tint of each stage (2, 3, 4) in the time plots.
const STAGE_TINT: [RGBColor; 3] = [
    RGBColor(255, 244, 230),
    RGBColor(232, 244, 255),
    RGBColor(236, 252, 236),
];

fn io_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes a run into `out`: first into a temporary folder in `out`'s parent, renamed to `out`
/// once complete. An existing `out` is an error unless `overwrite` is set and it holds a
/// previous run (a `summary.json`), which is then replaced.
pub fn write_run(result: &RunResult, out: &Path, overwrite: bool) -> Result<PathBuf, SimError> {
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if out.exists() {
        let is_empty = std::fs::read_dir(out)
            .map(|mut d| d.next().is_none())
            .unwrap_or(false);
        let previous_run = overwrite && out.join("summary.json").is_file();
        if !is_empty && !previous_run {
            return Err(io_err(
                out,
                "already exists and is not empty (pass --overwrite to replace a previous run)",
            ));
        }
    }
    std::fs::create_dir_all(&parent).map_err(|e| io_err(&parent, e))?;
    let tmp = tempfile::Builder::new()
        .prefix(".ibvs-run-")
        .tempdir_in(&parent)
        .map_err(|e| io_err(&parent, e))?;
    write_all(result, tmp.path())?;
    if out.exists() {
        std::fs::remove_dir_all(out).map_err(|e| io_err(out, e))?;
    }
    let kept = tmp.keep();
    std::fs::rename(&kept, out).map_err(|e| {
        let _ = std::fs::remove_dir_all(&kept);
        io_err(out, e)
    })?;
    Ok(out.to_path_buf())
}

/// Writes every output file into an existing folder.
pub fn write_all(result: &RunResult, dir: &Path) -> Result<(), SimError> {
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
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).map_err(|e| io_err(&plots, e))?;
    plot_errors(result, &plots.join("errors.png"))?;
    plot_velocity(result, &plots.join("velocity.png"))?;
    plot_centroid(result, &plots.join("centroid.png"))?;
    plot_camera_path(result, &plots.join("camera_path.png"))?;
    Ok(())
}

/// The CSV header for a log with `n` joints.
pub fn csv_header(n: usize) -> String {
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

fn plot_err<E: std::error::Error + Send + Sync>(
    path: &Path,
    e: DrawingAreaErrorKind<E>,
) -> SimError {
    io_err(path, format!("plot: {e}"))
}

/// `(min, max)` of the values, widened to a non-empty range with a margin.
fn range_of(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(1e-9 + hi.abs().max(lo.abs()) * 1e-6);
    (lo - pad, hi + pad)
}

/// Draws one time panel: stage tints, zero line, switch lines and one curve per series.
fn time_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    result: &RunResult,
    series: &[(Vec<f64>, RGBColor)],
) -> Result<(), String> {
    let t: Vec<f64> = result.log.iter().map(|r| r.time).collect();
    let t1 = t.last().copied().unwrap_or(1.0).max(1e-9);
    let (lo, hi) = range_of(
        series
            .iter()
            .flat_map(|(v, _)| v.iter().copied())
            .chain([0.0]),
    );
    let mut chart = ChartBuilder::on(area)
        .margin(6)
        .build_cartesian_2d(0f64..t1, lo..hi)
        .map_err(|e| e.to_string())?;
    for span in &result.stages {
        if !(2..=4).contains(&span.stage) {
            continue;
        }
        let (a, b) = (
            result.log.get(span.first as usize).map_or(0.0, |r| r.time),
            result.log.get(span.last as usize).map_or(t1, |r| r.time),
        );
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, lo), (b, hi)],
                STAGE_TINT[(span.stage - 2) as usize].filled(),
            )))
            .map_err(|e| e.to_string())?;
    }
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(0.0, 0.0), (t1, 0.0)],
            RGBColor(150, 150, 150),
        )))
        .map_err(|e| e.to_string())?;
    for span in result.stages.iter().skip(1) {
        let a = result.log.get(span.first as usize).map_or(0.0, |r| r.time);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(a, lo), (a, hi)],
                BLACK.stroke_width(2),
            )))
            .map_err(|e| e.to_string())?;
    }
    for (v, c) in series {
        chart
            .draw_series(LineSeries::new(
                t.iter().copied().zip(v.iter().copied()),
                c.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?;
    }
    area.draw(&Rectangle::new(
        [
            (0, 0),
            (
                area.dim_in_pixel().0 as i32 - 1,
                area.dim_in_pixel().1 as i32 - 1,
            ),
        ],
        BLACK,
    ))
    .map_err(|e| e.to_string())?;
    Ok(())
}

/// A 5x7 bitmap font for the few panel labels (plotters is built without fonts): each glyph is
/// seven rows of five bits, most significant bit on the left.
#[rustfmt::skip]
const GLYPHS: &[(char, [u8; 7])] = &[
    ('a', [0b00000, 0b00000, 0b01110, 0b00001, 0b01111, 0b10001, 0b01111]),
    ('g', [0b00000, 0b01111, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110]),
    ('h', [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001]),
    ('l', [0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110]),
    ('p', [0b00000, 0b00000, 0b11110, 0b10001, 0b11110, 0b10000, 0b10000]),
    ('s', [0b00000, 0b00000, 0b01111, 0b10000, 0b01110, 0b00001, 0b11110]),
    ('v', [0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100]),
    ('w', [0b00000, 0b00000, 0b10001, 0b10001, 0b10101, 0b10101, 0b01010]),
    ('x', [0b00000, 0b00000, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001]),
    ('y', [0b00000, 0b00000, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110]),
];

/// Draws `text` (letters of [`GLYPHS`] only) near the top-left corner of a panel, 3 px per dot.
fn draw_label(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    text: &str,
    colour: RGBColor,
) -> Result<(), String> {
    const DOT: i32 = 3;
    let (mut x, y) = (12, 10);
    for ch in text.chars() {
        if let Some((_, rows)) = GLYPHS.iter().find(|(c, _)| *c == ch) {
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0b10000 >> col) != 0 {
                        let (px, py) = (x + col * DOT, y + r as i32 * DOT);
                        area.draw(&Rectangle::new(
                            [(px, py), (px + DOT, py + DOT)],
                            colour.filled(),
                        ))
                        .map_err(|e| e.to_string())?;
                    }
                }
            }
        }
        x += 6 * DOT;
    }
    Ok(())
}

/// Feature errors against time, one panel per feature (`xg, yg, a, alpha, sx, sy` from the top),
/// stages tinted, switches as black vertical lines (thesis Fig. 5-5).
fn plot_errors(result: &RunResult, path: &Path) -> Result<(), SimError> {
    let root = BitMapBackend::new(path, (PLOT_W, 6 * PANEL_H)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let panels = root.split_evenly((6, 1));
    for (i, panel) in panels.iter().enumerate() {
        let v: Vec<f64> = result.log.iter().map(|r| r.errors[i]).collect();
        time_panel(panel, result, &[(v, FEATURE_COLOURS[i])]).map_err(|e| io_err(path, e))?;
        draw_label(panel, FEATURE_LABELS[i], FEATURE_COLOURS[i]).map_err(|e| io_err(path, e))?;
    }
    root.present().map_err(|e| plot_err(path, e))
}

/// Camera velocity against time: top panel `vx, vy, vz`, bottom `wx, wy, wz` (red, green, blue).
fn plot_velocity(result: &RunResult, path: &Path) -> Result<(), SimError> {
    let root = BitMapBackend::new(path, (PLOT_W, 2 * 2 * PANEL_H)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let panels = root.split_evenly((2, 1));
    for (p, panel) in panels.iter().enumerate() {
        let series: Vec<(Vec<f64>, RGBColor)> = (0..3)
            .map(|k| {
                (
                    result.log.iter().map(|r| r.twist[3 * p + k]).collect(),
                    FEATURE_COLOURS[k],
                )
            })
            .collect();
        time_panel(panel, result, &series).map_err(|e| io_err(path, e))?;
        draw_label(panel, ["v", "w"][p], BLACK).map_err(|e| io_err(path, e))?;
    }
    root.present().map_err(|e| plot_err(path, e))
}

/// The centroid's path in the image frame (the full image, `v` down), coloured by stage, with the
/// start (open circle) and the desired centroid (cross).
fn plot_centroid(result: &RunResult, path: &Path) -> Result<(), SimError> {
    let (w, h) = (result.image_size.0 as f64, result.image_size.1 as f64);
    let pw = 800u32;
    let ph = (f64::from(pw) * h / w).round() as u32;
    let root = BitMapBackend::new(path, (pw, ph)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .build_cartesian_2d(-0.5..w - 0.5, -(h - 0.5)..0.5)
        .map_err(|e| plot_err(path, e))?;
    let (u0, v0) = result.principal;
    let frame = [
        (-0.5, 0.5),
        (w - 0.5, 0.5),
        (w - 0.5, -(h - 0.5)),
        (-0.5, -(h - 0.5)),
        (-0.5, 0.5),
    ];
    chart
        .draw_series(std::iter::once(PathElement::new(frame.to_vec(), BLACK)))
        .map_err(|e| plot_err(path, e))?;
    for (a, b) in [((u0, 0.5), (u0, -(h - 0.5))), ((-0.5, -v0), (w - 0.5, -v0))] {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![a, b],
                RGBColor(200, 200, 200),
            )))
            .map_err(|e| plot_err(path, e))?;
    }
    for stage in 2..=4u8 {
        let pts: Vec<(f64, f64)> = result
            .log
            .iter()
            .filter(|r| r.stage == stage)
            .map(|r| (r.features[0] + u0, -(r.features[1] + v0)))
            .collect();
        chart
            .draw_series(LineSeries::new(
                pts,
                FEATURE_COLOURS[(stage - 2) as usize].stroke_width(2),
            ))
            .map_err(|e| plot_err(path, e))?;
    }
    if let Some(r) = result.log.first() {
        chart
            .draw_series(std::iter::once(Circle::new(
                (r.features[0] + u0, -(r.features[1] + v0)),
                6,
                BLACK.stroke_width(2),
            )))
            .map_err(|e| plot_err(path, e))?;
    }
    let d = result.desired;
    chart
        .draw_series(std::iter::once(Cross::new(
            (d[0] + u0, -(d[1] + v0)),
            8,
            BLACK.stroke_width(2),
        )))
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))
}

/// The camera's path in the world: left a top view (x right, y up), right an axonometric view
/// (world x red, y green, z blue axes from the target's centre); the target outline in gray, the
/// path coloured by stage, the start as an open circle, the taught pose as a cross.
fn plot_camera_path(result: &RunResult, path: &Path) -> Result<(), SimError> {
    let root = BitMapBackend::new(path, (PLOT_W + 200, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let halves = root.split_evenly((1, 2));
    let c = result.target_centre;
    // Top view and axonometric projection (30 degrees) of a world point.
    let top = |p: [f64; 3]| (p[0], p[1]);
    let (ca, sa) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let axo = move |p: [f64; 3]| {
        let (x, y, z) = (p[0] - c[0], p[1] - c[1], p[2] - c[2]);
        ((x - y) * ca, (x + y) * sa + z)
    };
    let projections: [&dyn Fn([f64; 3]) -> (f64, f64); 2] = [&top, &axo];
    for (k, half) in halves.iter().enumerate() {
        let proj = projections[k];
        let mut pts3: Vec<[f64; 3]> = result.log.iter().map(|r| r.camera_position).collect();
        pts3.extend(result.target_outline.iter().copied());
        pts3.push(result.taught_position);
        pts3.push(c);
        let xy: Vec<(f64, f64)> = pts3.iter().map(|p| proj(*p)).collect();
        let (xl, xh) = range_of(xy.iter().map(|p| p.0));
        let (yl, yh) = range_of(xy.iter().map(|p| p.1));
        // Equal scales on both axes.
        let (dim_w, dim_h) = half.dim_in_pixel();
        let scale = ((xh - xl) / f64::from(dim_w)).max((yh - yl) / f64::from(dim_h));
        let (xm, ym) = ((xl + xh) / 2.0, (yl + yh) / 2.0);
        let (hw, hh) = (
            scale * f64::from(dim_w) / 2.0,
            scale * f64::from(dim_h) / 2.0,
        );
        let mut chart = ChartBuilder::on(half)
            .margin(10)
            .build_cartesian_2d(xm - hw..xm + hw, ym - hh..ym + hh)
            .map_err(|e| plot_err(path, e))?;
        let mut outline: Vec<(f64, f64)> = result.target_outline.iter().map(|p| proj(*p)).collect();
        if let Some(f) = outline.first().copied() {
            outline.push(f);
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                outline,
                RGBColor(120, 120, 120).stroke_width(2),
            )))
            .map_err(|e| plot_err(path, e))?;
        if k == 1 {
            let len = 0.1;
            for (a, col) in [
                ([len, 0.0, 0.0], FEATURE_COLOURS[0]),
                ([0.0, len, 0.0], FEATURE_COLOURS[1]),
                ([0.0, 0.0, len], FEATURE_COLOURS[2]),
            ] {
                let end = [c[0] + a[0], c[1] + a[1], c[2] + a[2]];
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![proj(c), proj(end)],
                        col.stroke_width(2),
                    )))
                    .map_err(|e| plot_err(path, e))?;
            }
        }
        for stage in 2..=4u8 {
            let pts: Vec<(f64, f64)> = result
                .log
                .iter()
                .filter(|r| r.stage == stage)
                .map(|r| proj(r.camera_position))
                .collect();
            chart
                .draw_series(LineSeries::new(
                    pts,
                    FEATURE_COLOURS[(stage - 2) as usize].stroke_width(2),
                ))
                .map_err(|e| plot_err(path, e))?;
        }
        if let Some(r) = result.log.first() {
            chart
                .draw_series(std::iter::once(Circle::new(
                    proj(r.camera_position),
                    6,
                    BLACK.stroke_width(2),
                )))
                .map_err(|e| plot_err(path, e))?;
        }
        chart
            .draw_series(std::iter::once(Cross::new(
                proj(result.taught_position),
                8,
                BLACK.stroke_width(2),
            )))
            .map_err(|e| plot_err(path, e))?;
        half.draw(&Rectangle::new(
            [(0, 0), (dim_w as i32 - 1, dim_h as i32 - 1)],
            BLACK,
        ))
        .map_err(|e| plot_err(path, e))?;
    }
    root.present().map_err(|e| plot_err(path, e))
}
