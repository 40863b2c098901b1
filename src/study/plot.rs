//! Report plots drawn with plotters' bitmap backend and no fonts: plotters' text needs a font
//! library this build leaves out, so tick numbers are drawn with a built-in 3x5 pixel font.

use super::StudyError;
use plotters::prelude::*;
use std::path::Path;

const W: u32 = 800;
const H: u32 = 500;
const LEFT: i32 = 70;
const RIGHT: i32 = 15;
const TOP: i32 = 15;
const BOTTOM: i32 = 35;

/// One data series, drawn in one colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// RGB colour.
    pub colour: (u8, u8, u8),
    /// Values (bar heights per group, or a sample for a distribution curve; infinite values
    /// count in the sample size but are never reached).
    pub values: Vec<f64>,
}

/// 3x5 glyphs, one row per 3-bit number (MSB = left column).
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        '+' => [0, 2, 7, 2, 0],
        'e' => [0, 7, 7, 4, 7],
        _ => return None,
    })
}

const SCALE: i32 = 2;

fn text_width(s: &str) -> i32 {
    s.chars().count() as i32 * 4 * SCALE - SCALE
}

/// Draws `s` with its top-left corner at `(x, y)`; unknown characters are skipped.
fn draw_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    s: &str,
    x: i32,
    y: i32,
) -> Result<(), String> {
    for (i, c) in s.chars().enumerate() {
        let Some(g) = glyph(c) else { continue };
        let x0 = x + i as i32 * 4 * SCALE;
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    let px = x0 + col * SCALE;
                    let py = y + row as i32 * SCALE;
                    area.draw(&Rectangle::new(
                        [(px, py), (px + SCALE - 1, py + SCALE - 1)],
                        BLACK.filled(),
                    ))
                    .map_err(|e| e.to_string())?;
                }
            }
        }
    }
    Ok(())
}

/// A short label for a tick value.
fn tick_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.0e}");
    }
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// About five round tick values covering `[lo, hi]`.
fn linear_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * step {
        out.push(if t.abs() < 1e-12 * step { 0.0 } else { t });
        t += step;
    }
    out
}

struct Frame {
    x0: i32,
    x1: i32,
    y0: i32,
    y1: i32,
}

impl Frame {
    fn new() -> Self {
        Self {
            x0: LEFT,
            x1: W as i32 - RIGHT,
            y0: TOP,
            y1: H as i32 - BOTTOM,
        }
    }
    fn px(&self, t: f64) -> i32 {
        self.x0 + (t.clamp(0.0, 1.0) * f64::from(self.x1 - self.x0)).round() as i32
    }
    fn py(&self, t: f64) -> i32 {
        self.y1 - (t.clamp(0.0, 1.0) * f64::from(self.y1 - self.y0)).round() as i32
    }
}

fn draw_axes<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    f: &Frame,
    y_ticks: &[(f64, String)],
    x_ticks: &[(f64, String)],
) -> Result<(), String> {
    let grey = RGBColor(220, 220, 220);
    for (t, label) in y_ticks {
        let y = f.py(*t);
        area.draw(&PathElement::new(vec![(f.x0, y), (f.x1, y)], grey))
            .map_err(|e| e.to_string())?;
        draw_text(area, label, f.x0 - 8 - text_width(label), y - 5)?;
    }
    for (t, label) in x_ticks {
        let x = f.px(*t);
        area.draw(&PathElement::new(vec![(x, f.y0), (x, f.y1)], grey))
            .map_err(|e| e.to_string())?;
        draw_text(area, label, x - text_width(label) / 2, f.y1 + 8)?;
    }
    area.draw(&PathElement::new(
        vec![(f.x0, f.y0), (f.x0, f.y1), (f.x1, f.y1)],
        BLACK,
    ))
    .map_err(|e| e.to_string())
}

fn unit_ticks() -> Vec<(f64, String)> {
    [0.0, 0.25, 0.5, 0.75, 1.0]
        .iter()
        .map(|&t| (t, tick_label(t)))
        .collect()
}

fn plot_error(path: &Path, e: impl ToString) -> StudyError {
    StudyError::Plot {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Grouped bars: `groups` groups, one bar per series in each, heights mapped from
/// `[y_min, y_max]`.
pub fn bars(
    path: &Path,
    groups: usize,
    series: &[Series],
    y_min: f64,
    y_max: f64,
) -> Result<(), StudyError> {
    let root = BitMapBackend::new(path, (W, H)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
    let f = Frame::new();
    let ticks: Vec<(f64, String)> = linear_ticks(y_min, y_max)
        .into_iter()
        .map(|v| ((v - y_min) / (y_max - y_min), tick_label(v)))
        .collect();
    draw_axes(&root, &f, &ticks, &[]).map_err(|e| plot_error(path, e))?;
    let gw = f64::from(f.x1 - f.x0) / groups.max(1) as f64;
    let bw = gw * 0.8 / series.len().max(1) as f64;
    for (k, s) in series.iter().enumerate() {
        let c = RGBColor(s.colour.0, s.colour.1, s.colour.2);
        for (g, &v) in s.values.iter().enumerate().take(groups) {
            let left = f64::from(f.x0) + g as f64 * gw + 0.1 * gw + k as f64 * bw;
            let top = f.py((v - y_min) / (y_max - y_min));
            root.draw(&Rectangle::new(
                [
                    (left.round() as i32 + 1, top),
                    ((left + bw).round() as i32 - 1, f.y1),
                ],
                c.filled(),
            ))
            .map_err(|e| plot_error(path, e))?;
        }
    }
    root.present().map_err(|e| plot_error(path, e))
}

/// Empirical distribution curves: for each series, the fraction of its sample (infinite values
/// included in the count) at most x. `log_x` puts x on a log scale (positive values only).
pub fn cdf(path: &Path, series: &[Series], log_x: bool) -> Result<(), StudyError> {
    let finite: Vec<f64> = series
        .iter()
        .flat_map(|s| s.values.iter().copied())
        .filter(|v| v.is_finite() && (!log_x || *v > 0.0))
        .collect();
    let (mut lo, mut hi) = finite
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        (lo, hi) = if log_x { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    let map: Box<dyn Fn(f64) -> f64> = if log_x {
        let (l, h) = (
            lo.log10().floor(),
            hi.log10().ceil().max(lo.log10().floor() + 1.0),
        );
        (lo, hi) = (10f64.powf(l), 10f64.powf(h));
        Box::new(move |v: f64| (v.log10() - l) / (h - l))
    } else {
        lo = lo.min(0.0);
        if hi <= lo {
            hi = lo + 1.0;
        }
        let (l, h) = (lo, hi);
        Box::new(move |v: f64| (v - l) / (h - l))
    };
    let x_ticks: Vec<(f64, String)> = if log_x {
        let (a, b) = (lo.log10().round() as i32, hi.log10().round() as i32);
        (a..=b)
            .map(|k| (map(10f64.powi(k)), tick_label(10f64.powi(k))))
            .collect()
    } else {
        linear_ticks(lo, hi)
            .into_iter()
            .map(|v| (map(v), tick_label(v)))
            .collect()
    };
    let root = BitMapBackend::new(path, (W, H)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
    let f = Frame::new();
    draw_axes(&root, &f, &unit_ticks(), &x_ticks).map_err(|e| plot_error(path, e))?;
    for s in series {
        let n = s.values.len();
        if n == 0 {
            continue;
        }
        let mut v: Vec<f64> = s.values.iter().copied().filter(|v| v.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let c = RGBColor(s.colour.0, s.colour.1, s.colour.2);
        let mut pts = vec![(f.x0, f.py(0.0))];
        for (i, &x) in v.iter().enumerate() {
            let xp = f.px(map(x));
            pts.push((xp, f.py(i as f64 / n as f64)));
            pts.push((xp, f.py((i + 1) as f64 / n as f64)));
        }
        let last = pts[pts.len() - 1].1;
        pts.push((f.x1, last));
        root.draw(&PathElement::new(pts, c.stroke_width(2)))
            .map_err(|e| plot_error(path, e))?;
    }
    root.present().map_err(|e| plot_error(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(
            linear_ticks(0.0, 1.0),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(1e-4), "1e-4");
        assert_eq!(tick_label(300.0), "300");
    }

    #[test]
    fn plots_render_without_fonts() {
        let dir = tempfile::tempdir().unwrap();
        let s = vec![
            Series {
                colour: (255, 0, 0),
                values: vec![0.5, 1.0, f64::INFINITY],
            },
            Series {
                colour: (0, 0, 255),
                values: vec![0.02, 3.0],
            },
        ];
        bars(&dir.path().join("b.png"), 3, &s, 0.0, 1.0).unwrap();
        cdf(&dir.path().join("c.png"), &s, true).unwrap();
        cdf(&dir.path().join("d.png"), &s, false).unwrap();
        let img = image::open(dir.path().join("c.png")).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (W, H));
        // Some red curve pixels exist.
        assert!(img.pixels().any(|p| p.0 == [255, 0, 0]));
    }
}
