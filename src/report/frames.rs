//! Camera frames annotated with what the controller sees: the measured centroid and orientation
//! axis, the taught object's outline, centroid and axis, the point law's detected and taught
//! corners, a caption (scenario, stage, iteration, time) and a key.

use super::register_fonts;
use image::{GrayImage, RgbImage};
use plotters::prelude::*;

/// Colour of what is measured in the frame (centroid, axis, detected corners).
pub const CURRENT: RGBColor = RGBColor(230, 30, 30);
/// Colour of the taught view (outline, centroid, axis, corners).
pub const TAUGHT: RGBColor = RGBColor(20, 200, 60);
/// Colour of the detected corners.
pub const CORNER: RGBColor = RGBColor(255, 200, 0);
/// Every colour an annotation uses besides grays (the animation's palette).
pub const COLOURS: [RGBColor; 3] = [CURRENT, TAUGHT, CORNER];

/// The measured object in one frame: centroid (px), orientation (rad, image axes, `v` down) and
/// area (px), from the thesis features.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Centroid `(u, v)` in pixels.
    pub centroid: (f64, f64),
    /// Orientation of the principal axis (rad).
    pub alpha: f64,
    /// Area (px), which sets the drawn axis' length.
    pub area: f64,
}

/// What to draw on one frame (pixel coordinates of the full-size frame).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Annotation {
    /// The first caption line (scenario and frame name).
    pub title: String,
    /// The second caption line (stage, iteration, time).
    pub subtitle: String,
    /// The object measured in this frame, if the front end found it.
    pub current: Option<Measured>,
    /// The taught object.
    pub taught: Option<Measured>,
    /// The taught object's outline (closed polygon).
    pub taught_outline: Vec<[f64; 2]>,
    /// Corners detected in this frame (point law).
    pub corners: Vec<[f64; 2]>,
    /// Corners of the taught view (point law).
    pub taught_corners: Vec<[f64; 2]>,
}

fn axis_ends(m: &Measured, s: f64) -> [(i32, i32); 2] {
    let half = 0.75 * m.area.max(1.0).sqrt() * s;
    let (c, d) = (m.alpha.cos() * half, m.alpha.sin() * half);
    let (u, v) = (m.centroid.0 * s, m.centroid.1 * s);
    [
        ((u - c).round() as i32, (v - d).round() as i32),
        ((u + c).round() as i32, (v + d).round() as i32),
    ]
}

fn pt(p: (f64, f64), s: f64) -> (i32, i32) {
    ((p.0 * s).round() as i32, (p.1 * s).round() as i32)
}

/// Draws the annotation on `frame`, first shrunk by `shrink` (1: full size; 2: half size, for
/// the animation). Returns an RGB image.
pub fn annotate(frame: &GrayImage, a: &Annotation, shrink: u32) -> Result<RgbImage, String> {
    register_fonts();
    let shrink = shrink.max(1);
    let (w, h) = (frame.width() / shrink, frame.height() / shrink);
    let small = if shrink == 1 {
        frame.clone()
    } else {
        image::imageops::thumbnail(frame, w, h)
    };
    let mut buf: Vec<u8> = Vec::with_capacity(small.as_raw().len() * 3);
    for &v in small.as_raw() {
        buf.extend_from_slice(&[v, v, v]);
    }
    let s = 1.0 / f64::from(shrink);
    let big = shrink == 1;
    let (lw, font_px, mark) = if big { (2, 17, 7) } else { (1, 12, 4) };
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let e = |e: DrawingAreaErrorKind<_>| e.to_string();
        if a.taught_outline.len() >= 2 {
            let mut poly: Vec<(i32, i32)> = a
                .taught_outline
                .iter()
                .map(|p| pt((p[0], p[1]), s))
                .collect();
            poly.push(poly[0]);
            root.draw(&PathElement::new(poly, TAUGHT.stroke_width(lw)))
                .map_err(e)?;
        }
        if let Some(t) = &a.taught {
            root.draw(&PathElement::new(
                axis_ends(t, s).to_vec(),
                TAUGHT.stroke_width(1),
            ))
            .map_err(e)?;
            root.draw(&Cross::new(
                pt(t.centroid, s),
                mark + 2,
                TAUGHT.stroke_width(lw),
            ))
            .map_err(e)?;
        }
        for c in &a.taught_corners {
            root.draw(&Cross::new(
                pt((c[0], c[1]), s),
                mark,
                TAUGHT.stroke_width(lw),
            ))
            .map_err(e)?;
        }
        for c in &a.corners {
            let (x, y) = pt((c[0], c[1]), s);
            root.draw(&Rectangle::new(
                [(x - mark, y - mark), (x + mark, y + mark)],
                CORNER.stroke_width(lw),
            ))
            .map_err(e)?;
        }
        if let Some(m) = &a.current {
            root.draw(&PathElement::new(
                axis_ends(m, s).to_vec(),
                CURRENT.stroke_width(lw),
            ))
            .map_err(e)?;
            root.draw(&Circle::new(pt(m.centroid, s), mark - 1, CURRENT.filled()))
                .map_err(e)?;
        }
        // Caption, top right: white on black.
        let text = |size: u32| ("sans-serif", size).into_font().color(&WHITE);
        let lines: Vec<&str> = [a.title.as_str(), a.subtitle.as_str()]
            .into_iter()
            .filter(|l| !l.is_empty())
            .collect();
        let line_h = font_px as i32 + 5;
        let longest = lines
            .iter()
            .map(|l| {
                root.estimate_text_size(l, &text(font_px))
                    .map_or(0, |d| d.0)
            })
            .max()
            .unwrap_or(0) as i32;
        if !lines.is_empty() {
            let left = w as i32 - longest - 12;
            root.draw(&Rectangle::new(
                [(left, 0), (w as i32, line_h * lines.len() as i32 + 6)],
                BLACK.filled(),
            ))
            .map_err(e)?;
            for (i, l) in lines.iter().enumerate() {
                root.draw(&Text::new(
                    l.to_string(),
                    (left + 6, 4 + i as i32 * line_h),
                    text(font_px),
                ))
                .map_err(e)?;
            }
        }
        // Key, bottom right (full-size frames only).
        if big {
            let mut key: Vec<(RGBColor, &str)> = vec![
                (CURRENT, "measured centroid and axis"),
                (TAUGHT, "taught outline, centroid and axis"),
            ];
            if !a.corners.is_empty() || !a.taught_corners.is_empty() {
                key.push((CORNER, "detected corners"));
                key.push((TAUGHT, "taught corners (x)"));
            }
            let kh = 22;
            let top = h as i32 - kh * key.len() as i32 - 8;
            let width = key
                .iter()
                .map(|(_, l)| root.estimate_text_size(l, &text(15)).map_or(0, |d| d.0))
                .max()
                .unwrap_or(0) as i32
                + 44;
            let left = w as i32 - width;
            root.draw(&Rectangle::new(
                [(left, top), (w as i32, h as i32)],
                BLACK.filled(),
            ))
            .map_err(e)?;
            for (i, (c, l)) in key.iter().enumerate() {
                let y = top + 6 + i as i32 * kh;
                root.draw(&Rectangle::new(
                    [(left + 8, y + 3), (left + 28, y + 13)],
                    c.filled(),
                ))
                .map_err(e)?;
                root.draw(&Text::new(l.to_string(), (left + 36, y), text(15)))
                    .map_err(e)?;
            }
        }
        root.present().map_err(e)?;
    }
    RgbImage::from_raw(w, h, buf).ok_or_else(|| "annotated frame: bad buffer".to_string())
}

/// Snaps every pixel to a small palette: grays to `levels` evenly spaced levels, any other
/// colour to the nearest of [`COLOURS`] (or gray when nearer). At most `levels + 3` colours
/// remain, so a GIF encoder keeps them exactly and compresses the noise away.
pub fn posterize(img: &mut RgbImage, levels: u8) {
    let step = 255.0 / f64::from(levels.max(2) - 1);
    let lut: Vec<u8> = (0..=255u8)
        .map(|v| ((f64::from(v) / step).round() * step).round() as u8)
        .collect();
    for p in img.pixels_mut() {
        let [r, g, b] = p.0;
        let spread = r.max(g).max(b) - r.min(g).min(b);
        if spread < 40 {
            let gray = (u16::from(r) + u16::from(g) + u16::from(b)) / 3;
            let v = lut[usize::from(gray as u8)];
            p.0 = [v, v, v];
            continue;
        }
        let d = |c: &RGBColor| {
            let (dr, dg, db) = (
                i32::from(r) - i32::from(c.0),
                i32::from(g) - i32::from(c.1),
                i32::from(b) - i32::from(c.2),
            );
            dr * dr + dg * dg + db * db
        };
        if let Some(c) = COLOURS.iter().min_by_key(|c| d(c)) {
            p.0 = [c.0, c.1, c.2];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Annotation {
        Annotation {
            title: "task1 initial".into(),
            subtitle: "stage 2, iteration 0".into(),
            current: Some(Measured {
                centroid: (100.0, 80.0),
                alpha: 0.5,
                area: 2000.0,
            }),
            taught: Some(Measured {
                centroid: (160.0, 120.0),
                alpha: 0.78,
                area: 4000.0,
            }),
            taught_outline: vec![[120.0, 90.0], [200.0, 90.0], [200.0, 150.0], [120.0, 150.0]],
            corners: vec![[90.0, 70.0]],
            taught_corners: vec![[120.0, 90.0]],
        }
    }

    #[test]
    fn annotations_land_where_they_belong() {
        let frame = GrayImage::from_pixel(320, 240, image::Luma([200]));
        let img = annotate(&frame, &sample(), 1).unwrap();
        assert_eq!(img.dimensions(), (320, 240));
        // The measured centroid is a red dot, the taught outline green.
        assert_eq!(img.get_pixel(100, 80).0, [CURRENT.0, CURRENT.1, CURRENT.2]);
        assert_eq!(img.get_pixel(160, 90).0, [TAUGHT.0, TAUGHT.1, TAUGHT.2]);
        // Half size for the animation: the dot moves with the scale.
        let half = annotate(&frame, &sample(), 2).unwrap();
        assert_eq!(half.dimensions(), (160, 120));
        assert_eq!(half.get_pixel(50, 40).0, [CURRENT.0, CURRENT.1, CURRENT.2]);
    }

    #[test]
    fn posterized_frames_have_few_colours() {
        let frame = GrayImage::from_fn(320, 240, |x, y| {
            image::Luma([((x * 7 + y * 3) % 256) as u8])
        });
        let mut img = annotate(&frame, &sample(), 2).unwrap();
        posterize(&mut img, 16);
        let colours: std::collections::BTreeSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        assert!(colours.len() <= 19, "{} colours", colours.len());
        assert!(colours.contains(&[CURRENT.0, CURRENT.1, CURRENT.2]));
    }
}
