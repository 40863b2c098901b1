//! Charts with tick values, axis titles, legends and a title, drawn once as PNG and once as SVG
//! from the same description.
//!
//! A [`Figure`] is a grid of [`Panel`]s (stacked time panels, or side-by-side views); each panel
//! has its axis titles, its [`Series`] (lines, dashed lines, markers), shaded [`Band`]s with a
//! name (the stages of a run) and a legend. [`Bars`] is a grouped bar chart. Text goes through
//! plotters' `ab_glyph` renderer with the embedded DejaVu Sans ([`super::register_fonts`]).

use super::register_fonts;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Colours of the first six series of a plot (matplotlib's "tab10").
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A solid line through the points.
    Line,
    /// A dashed line through the points.
    Dashed,
    /// A solid line with a dot at each point.
    LineDots,
    /// Open circles, no line.
    Circles,
    /// Crosses (x), no line.
    Crosses,
}

/// One named series of points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its legend entry.
    pub label: String,
    /// Its colour.
    pub colour: RGBColor,
    /// How it is drawn.
    pub style: Style,
    /// Its points `(x, y)`; non-finite points are left out.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A series.
    pub fn new(label: &str, colour: RGBColor, style: Style, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.to_string(),
            colour,
            style,
            points,
        }
    }
}

/// A shaded x interval with its name written at its top (a stage of a run).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Start and end on the x axis.
    pub from: f64,
    /// End on the x axis.
    pub to: f64,
    /// Its name.
    pub label: String,
    /// Its tint.
    pub colour: RGBColor,
}

/// One plotting area with its axes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Title of the x axis, with its unit.
    pub x_title: String,
    /// Title of the y axis, with its unit.
    pub y_title: String,
    /// The series.
    pub series: Vec<Series>,
    /// Shaded, named x intervals.
    pub bands: Vec<Band>,
    /// Fixed x range (else the data's, with a margin).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (else the data's, with a margin).
    pub y_range: Option<(f64, f64)>,
    /// Log scale on x (positive values only).
    pub x_log: bool,
    /// Tick labels on y show `-y` (image rows drawn downwards).
    pub y_flipped: bool,
    /// Equal scales on both axes (metres against metres, pixels against pixels).
    pub equal_aspect: bool,
    /// A gray horizontal line at `y = 0`.
    pub zero_line: bool,
    /// Where the legend goes; `None`: the corner the data leaves emptiest.
    pub legend: Option<SeriesLabelPosition>,
}

/// A grid of panels with a title.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title at the top, naming the scenario or the study.
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
    /// Width of the whole figure (px).
    pub width: u32,
    /// Height of one row of panels (px).
    pub row_height: u32,
}

/// A grouped bar chart: one group per category, one bar per series in each.
#[derive(Debug, Clone, PartialEq)]
pub struct Bars {
    /// Title at the top.
    pub title: String,
    /// Title of the category axis.
    pub x_title: String,
    /// Title of the value axis, with its unit.
    pub y_title: String,
    /// The category names.
    pub groups: Vec<String>,
    /// `(legend entry, colour, one value per group)`.
    pub series: Vec<(String, RGBColor, Vec<f64>)>,
    /// The value axis' range.
    pub y_range: (f64, f64),
}

const TITLE_H: u32 = 44;

fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&BLACK)
}

/// `(min, max)` of finite values, widened by a margin (and to a non-empty range).
pub fn range_of(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return if log { (1.0, 10.0) } else { (-1.0, 1.0) };
    }
    if log {
        return (lo / 1.5, hi * 1.5);
    }
    let pad = ((hi - lo) * 0.06).max(1e-9 + hi.abs().max(lo.abs()) * 0.05);
    (lo - pad, hi + pad)
}

fn finite(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

/// Left and bottom label areas of a panel (px).
const Y_LABEL_AREA: u32 = 96;
const X_LABEL_AREA: u32 = 58;
const MARGIN: u32 = 14;

fn panel_ranges(p: &Panel, dim: (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let pts = || {
        p.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|q| finite(q))
    };
    let mut xr = p
        .x_range
        .unwrap_or_else(|| range_of(pts().map(|q| q.0), p.x_log));
    let mut yr = p
        .y_range
        .unwrap_or_else(|| range_of(pts().map(|q| q.1).chain(p.zero_line.then_some(0.0)), false));
    if p.equal_aspect && !p.x_log {
        let w = f64::from(dim.0.saturating_sub(Y_LABEL_AREA + 2 * MARGIN).max(10));
        let h = f64::from(dim.1.saturating_sub(X_LABEL_AREA + 2 * MARGIN + 24).max(10));
        let scale = ((xr.1 - xr.0) / w).max((yr.1 - yr.0) / h);
        let (xm, ym) = ((xr.0 + xr.1) / 2.0, (yr.0 + yr.1) / 2.0);
        xr = (xm - scale * w / 2.0, xm + scale * w / 2.0);
        yr = (ym - scale * h / 2.0, ym + scale * h / 2.0);
    }
    (xr, yr)
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Draws the series, bands and legend of a panel on a built chart.
fn panel_body<'a, DB, X>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, RangedCoordf64>>,
    p: &Panel,
    yr: (f64, f64),
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // Tick values within round-off of zero are zero (not -2.8e-17).
    let tiny_y = (yr.1 - yr.0).abs() * 1e-9;
    let flip = |v: &f64| {
        let v = if p.y_flipped { -*v } else { *v };
        trim(if v.abs() < tiny_y { 0.0 } else { v })
    };
    let (x0, x1) = (chart.x_range().start, chart.x_range().end);
    let tiny_x = if p.x_log { 0.0 } else { (x1 - x0).abs() * 1e-9 };
    let xfmt = |v: &f64| trim(if v.abs() < tiny_x { 0.0 } else { *v });
    chart
        .configure_mesh()
        .x_desc(p.x_title.as_str())
        .y_desc(p.y_title.as_str())
        .axis_desc_style(font(17))
        .label_style(font(15))
        .x_label_formatter(&xfmt)
        .y_label_formatter(&flip)
        .x_labels(8)
        .y_labels(6)
        .bold_line_style(RGBColor(222, 222, 222))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(err)?;
    for b in &p.bands {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(b.from, yr.0), (b.to, yr.1)],
                b.colour.filled(),
            )))
            .map_err(err)?;
    }
    for b in &p.bands {
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((b.from, yr.1))
                    + Text::new(
                        b.label.clone(),
                        (5, 4),
                        ("sans-serif", 15)
                            .into_font()
                            .color(&RGBColor(60, 60, 60))
                            .pos(Pos::new(HPos::Left, VPos::Top)),
                    ),
            ))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(b.from, yr.0), (b.from, yr.1)],
                RGBColor(90, 90, 90).stroke_width(1),
            )))
            .map_err(err)?;
    }
    if p.zero_line {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x0, 0.0), (x1, 0.0)],
                RGBColor(140, 140, 140),
            )))
            .map_err(err)?;
    }
    for s in &p.series {
        let c = s.colour;
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(finite).collect();
        let legend_line = move |(x, y): (i32, i32)| {
            PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
        };
        match s.style {
            Style::Line | Style::LineDots => {
                let anno = chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                    .map_err(err)?;
                anno.label(s.label.as_str()).legend(legend_line);
                if s.style == Style::LineDots {
                    chart
                        .draw_series(pts.iter().map(|q| Circle::new(*q, 3, c.filled())))
                        .map_err(err)?;
                }
            }
            Style::Dashed => {
                let anno = chart
                    .draw_series(DashedLineSeries::new(pts, 8, 5, c.stroke_width(2)))
                    .map_err(err)?;
                anno.label(s.label.as_str()).legend(move |(x, y)| {
                    DashedPathElement::new(vec![(x, y), (x + 24, y)], 6, 4, c.stroke_width(2))
                });
            }
            Style::Circles => {
                let anno = chart
                    .draw_series(pts.iter().map(|q| Circle::new(*q, 7, c.stroke_width(2))))
                    .map_err(err)?;
                anno.label(s.label.as_str())
                    .legend(move |(x, y)| Circle::new((x + 12, y), 6, c.stroke_width(2)));
            }
            Style::Crosses => {
                let anno = chart
                    .draw_series(pts.iter().map(|q| Cross::new(*q, 7, c.stroke_width(2))))
                    .map_err(err)?;
                anno.label(s.label.as_str())
                    .legend(move |(x, y)| Cross::new((x + 12, y), 6, c.stroke_width(2)));
            }
        }
    }
    if !p.series.is_empty() {
        chart
            .configure_series_labels()
            .position(
                p.legend
                    .clone()
                    .unwrap_or_else(|| emptiest_corner(p, (x0, x1), yr)),
            )
            .background_style(WHITE.mix(0.88))
            .border_style(RGBColor(160, 160, 160))
            .label_font(font(15))
            .margin(8)
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Where the legend goes: of six places (the four corners, the middle of the top and of the
/// bottom edge), the one whose box (a third of the plot's width, a quarter of its height)
/// holds the least data: lines sampled along their segments, each marker counting as much as
/// a segment. The bands' names stand along the top, so the top places count extra there.
fn emptiest_corner(p: &Panel, xr: (f64, f64), yr: (f64, f64)) -> SeriesLabelPosition {
    let nx = |x: f64| {
        if p.x_log {
            (x.log10() - xr.0.log10()) / (xr.1.log10() - xr.0.log10())
        } else {
            (x - xr.0) / (xr.1 - xr.0)
        }
    };
    let ny = |y: f64| (y - yr.0) / (yr.1 - yr.0);
    use SeriesLabelPosition as L;
    // (place, x range, y range) in plot fractions.
    let places = [
        (L::UpperRight, (0.64, 1.0), (0.74, 1.0)),
        (L::UpperLeft, (0.0, 0.36), (0.74, 1.0)),
        (L::UpperMiddle, (0.32, 0.68), (0.74, 1.0)),
        (L::LowerRight, (0.64, 1.0), (0.0, 0.26)),
        (L::LowerLeft, (0.0, 0.36), (0.0, 0.26)),
        (L::LowerMiddle, (0.32, 0.68), (0.0, 0.26)),
    ];
    let mut counts = [0usize; 6];
    let mut count = |x: f64, y: f64, weight: usize| {
        for (k, (_, (x0, x1), (y0, y1))) in places.iter().enumerate() {
            if (*x0..=*x1).contains(&x) && (*y0..=*y1).contains(&y) {
                counts[k] += weight;
            }
        }
    };
    for s in &p.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|q| finite(q) && (!p.x_log || q.0 > 0.0))
            .map(|q| (nx(q.0), ny(q.1)))
            .collect();
        match s.style {
            Style::Line | Style::Dashed | Style::LineDots => {
                for w in pts.windows(2) {
                    for k in 0..8 {
                        let t = f64::from(k) / 8.0;
                        count(
                            w[0].0 + t * (w[1].0 - w[0].0),
                            w[0].1 + t * (w[1].1 - w[0].1),
                            1,
                        );
                    }
                }
                if let Some(l) = pts.last() {
                    count(l.0, l.1, 1);
                }
            }
            Style::Circles | Style::Crosses => {
                for q in &pts {
                    count(q.0, q.1, 8);
                }
            }
        }
    }
    if !p.bands.is_empty() {
        for k in 0..3 {
            counts[k] += 4;
        }
    }
    let best = (0..places.len()).min_by_key(|&k| counts[k]).unwrap_or(0);
    places[best].0.clone()
}

/// A number for a tick label: rounded to what a tick needs, without trailing zeros.
fn trim(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
    let (xr, yr) = panel_ranges(p, area.dim_in_pixel());
    let mut b = ChartBuilder::on(area);
    b.margin(MARGIN)
        .margin_top(MARGIN + 10)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    if p.x_log {
        // Ticks at 1, 2 and 5 times each power of ten in the range.
        let (d0, d1) = (xr.0.log10().floor() as i32, xr.1.log10().ceil() as i32);
        let ticks: Vec<f64> = (d0..=d1)
            .flat_map(|d| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(d)))
            .filter(|v| (xr.0..=xr.1).contains(v))
            .collect();
        let mut chart = b
            .build_cartesian_2d((xr.0..xr.1).log_scale().with_key_points(ticks), yr.0..yr.1)
            .map_err(err)?;
        panel_body(&mut chart, p, yr)
    } else {
        let mut chart = b.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(err)?;
        panel_body(&mut chart, p, yr)
    }
}

fn draw_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, f: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let (body, rest) = {
        let (w, _) = root.dim_in_pixel();
        root.titled(&f.title, font(22).pos(Pos::new(HPos::Center, VPos::Top)))
            .map(|a| (a, w))
            .map_err(err)?
    };
    let _ = rest;
    let cols = f.columns.max(1);
    let rows = f.panels.len().div_ceil(cols);
    let cells = body.split_evenly((rows, cols));
    for (cell, p) in cells.iter().zip(&f.panels) {
        draw_panel(cell, p)?;
    }
    root.present().map_err(err)
}

fn draw_bars<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, b: &Bars) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let body = root
        .titled(&b.title, font(22).pos(Pos::new(HPos::Center, VPos::Top)))
        .map_err(err)?;
    let groups = b.groups.len().max(1);
    let n = b.series.len().max(1);
    let names = b.groups.clone();
    let mut chart = ChartBuilder::on(&body)
        .margin(MARGIN)
        .margin_top(MARGIN + 10)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(0f64..groups as f64, b.y_range.0..b.y_range.1)
        .map_err(err)?;
    let yfmt = |v: &f64| trim(*v);
    let blank = |_: &f64| String::new();
    chart
        .configure_mesh()
        .x_desc(b.x_title.as_str())
        .y_desc(b.y_title.as_str())
        .axis_desc_style(font(17))
        .label_style(font(15))
        .x_label_formatter(&blank)
        .y_label_formatter(&yfmt)
        .disable_x_mesh()
        .bold_line_style(RGBColor(222, 222, 222))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(err)?;
    // The group names under the middle of each group.
    let plot_origin = body.get_base_pixel();
    for (g, name) in names.iter().enumerate() {
        let (x, y) = chart.backend_coord(&(g as f64 + 0.5, b.y_range.0));
        body.draw(&Text::new(
            name.clone(),
            (x - plot_origin.0, y - plot_origin.1 + 8),
            font(15).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(err)?;
    }
    let w = 0.8 / n as f64;
    for (k, (label, c, values)) in b.series.iter().enumerate() {
        let c = *c;
        let anno = chart
            .draw_series(values.iter().enumerate().take(groups).map(|(g, v)| {
                let left = g as f64 + 0.1 + k as f64 * w;
                Rectangle::new(
                    [(left + 0.01, b.y_range.0), (left + w - 0.01, *v)],
                    c.filled(),
                )
            }))
            .map_err(err)?;
        anno.label(label.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], c.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.88))
        .border_style(RGBColor(160, 160, 160))
        .label_font(font(15))
        .margin(8)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

fn figure_size(f: &Figure) -> (u32, u32) {
    let rows = f.panels.len().div_ceil(f.columns.max(1)) as u32;
    (f.width, TITLE_H + rows.max(1) * f.row_height)
}

/// A chart that could not be drawn or written: the file, and why in one plain phrase (the OS
/// error of a failed write, "No space left on device (os error 28)").
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: {reason}", path.display())]
pub struct ChartError {
    /// The file.
    pub path: std::path::PathBuf,
    /// Why.
    pub reason: String,
}

impl From<ChartError> for String {
    fn from(e: ChartError) -> String {
        e.to_string()
    }
}

/// Draws into memory with `draw` and writes the bitmap to `png` and the SVG text to `svg`
/// ourselves: a failed write is then the OS error alone, not the drawing backend's nested
/// debug text.
fn write_both(
    png: &Path,
    svg: &Path,
    size: (u32, u32),
    draw_png: impl FnOnce(DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
    draw_svg: impl FnOnce(DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String>,
) -> Result<(), ChartError> {
    let fail = |path: &Path| {
        let path = path.to_path_buf();
        move |reason: String| ChartError { path, reason }
    };
    let mut pixels = vec![0u8; size.0 as usize * size.1 as usize * 3];
    draw_png(BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area())
        .map_err(fail(png))?;
    let image = image::RgbImage::from_raw(size.0, size.1, pixels)
        .ok_or_else(|| fail(png)("the bitmap has the wrong size".into()))?;
    image
        .save_with_format(png, image::ImageFormat::Png)
        .map_err(|e| match e {
            image::ImageError::IoError(io) => io.to_string(),
            other => other.to_string(),
        })
        .map_err(fail(png))?;
    let mut text = String::new();
    draw_svg(SVGBackend::with_string(&mut text, size).into_drawing_area()).map_err(fail(svg))?;
    std::fs::write(svg, text).map_err(|e| fail(svg)(e.to_string()))
}

/// Writes a figure as `stem.png` and `stem.svg` in `dir`; returns the PNG's path.
pub fn write_figure(f: &Figure, dir: &Path, stem: &str) -> Result<std::path::PathBuf, ChartError> {
    register_fonts();
    let size = figure_size(f);
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    write_both(
        &png,
        &svg,
        size,
        |a| draw_figure(a, f),
        |a| draw_figure(a, f),
    )?;
    Ok(png)
}

/// Writes a bar chart as `stem.png` and `stem.svg` in `dir`; returns the PNG's path.
pub fn write_bars(b: &Bars, dir: &Path, stem: &str) -> Result<std::path::PathBuf, ChartError> {
    register_fonts();
    let size = (900, 560);
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    write_both(&png, &svg, size, |a| draw_bars(a, b), |a| draw_bars(a, b))?;
    Ok(png)
}

/// The text of every non-empty `<text>` element of an SVG file (trimmed, entities decoded),
/// for checks.
pub fn svg_texts(svg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        rest = &rest[i..];
        let Some(open_end) = rest.find('>') else {
            break;
        };
        let Some(close) = rest.find("</text>") else {
            break;
        };
        let text = rest[open_end + 1..close].trim();
        if close > open_end && !text.is_empty() {
            out.push(
                text.replace("&lt;", "<")
                    .replace("&gt;", ">")
                    .replace("&quot;", "\"")
                    .replace("&apos;", "'")
                    .replace("&amp;", "&"),
            );
        }
        rest = &rest[close + 7..];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Figure {
        Figure {
            title: "demo".into(),
            columns: 1,
            width: 800,
            row_height: 300,
            panels: vec![Panel {
                x_title: "time (s)".into(),
                y_title: "error (px)".into(),
                series: vec![
                    Series::new(
                        "e_xg",
                        PALETTE[0],
                        Style::Line,
                        vec![(0.0, 1.0), (1.0, 0.5), (2.0, f64::NAN)],
                    ),
                    Series::new("goal", PALETTE[1], Style::Crosses, vec![(1.5, 0.0)]),
                ],
                bands: vec![Band {
                    from: 0.0,
                    to: 1.0,
                    label: "stage 2".into(),
                    colour: RGBColor(255, 240, 220),
                }],
                zero_line: true,
                ..Panel::default()
            }],
        }
    }

    #[test]
    fn a_figure_has_its_title_axis_titles_legend_and_tick_values() {
        let dir = tempfile::tempdir().unwrap();
        let png = write_figure(&sample(), dir.path(), "demo").unwrap();
        let svg = std::fs::read_to_string(dir.path().join("demo.svg")).unwrap();
        let texts = svg_texts(&svg);
        for want in ["demo", "time (s)", "error (px)", "e_xg", "goal", "stage 2"] {
            assert!(
                texts.iter().any(|t| t == want),
                "{want} missing in {texts:?}"
            );
        }
        // Tick values: at least three numbers on each axis.
        let numbers = texts.iter().filter(|t| t.parse::<f64>().is_ok()).count();
        assert!(numbers >= 6, "{texts:?}");
        // The PNG carries text too: black glyph pixels in the title row.
        let img = image::open(png).unwrap().to_rgb8();
        let dark = (0..800)
            .flat_map(|x| (0..TITLE_H).map(move |y| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0[0] < 100)
            .count();
        assert!(dark > 20, "no title drawn ({dark} dark pixels)");
    }

    #[test]
    fn bars_and_log_axes_draw() {
        let dir = tempfile::tempdir().unwrap();
        let b = Bars {
            title: "rates".into(),
            x_title: "shape".into(),
            y_title: "success rate (%)".into(),
            groups: vec!["rectangle".into(), "all".into()],
            series: vec![("thesis".into(), PALETTE[0], vec![50.0, 70.0])],
            y_range: (0.0, 100.0),
        };
        write_bars(&b, dir.path(), "b").unwrap();
        let texts = svg_texts(&std::fs::read_to_string(dir.path().join("b.svg")).unwrap());
        for want in [
            "rates",
            "shape",
            "success rate (%)",
            "thesis",
            "rectangle",
            "all",
        ] {
            assert!(
                texts.iter().any(|t| t == want),
                "{want} missing in {texts:?}"
            );
        }
        let mut f = sample();
        f.panels[0].x_log = true;
        f.panels[0].series[0].points = vec![(0.01, 1.0), (10.0, 2.0)];
        write_figure(&f, dir.path(), "log").unwrap();
    }

    #[test]
    fn tick_numbers_are_short() {
        assert_eq!(trim(0.25), "0.25");
        assert_eq!(trim(-0.0001), "-1e-4");
        assert_eq!(trim(300.0), "300");
        assert_eq!(trim(0.30000000000000004), "0.3");
    }
}
