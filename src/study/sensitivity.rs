//! Tilt sensitivity of the rotation features (thesis Table 3-1): a rectangle seen
//! fronto-parallel, then rotated about the camera's x and y axes through its centre; the errors
//! of the thesis' `sx, sy` (eq. 3.6) and of Chaumette 2004's `Px, Py` against the
//! fronto-parallel view, measured on the rendered image through the vision front end.
//!
//! `Px = I1 / I3^2`, `Py = a I2 / I3^3` with `I1 = c1^2 + s1^2`, `I2 = c2^2 + s2^2`,
//! `I3 = mu20 + mu02` (Chaumette 2004, Tahri and Chaumette 2005, ViSP `vpMomentCInvariant`).
//! Both are even in the third-order moments, so they cannot tell a rotation from its opposite;
//! `sx - 0.1` and `sy` are odd in them.

use super::StudyError;
use super::markdown::{Table, sig};
use super::plot::plot_error;
use crate::features::ThesisFeatures;
use crate::report::chart::{self, Figure, PALETTE, Panel, Style};
use crate::vision::{CentralMoments, Params, RawMoments, preprocess};
use image::{GrayImage, Luma};
use nalgebra::{Point3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The rotation axis of a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// The fronto-parallel reference view.
    None,
    /// Rotation about the camera's x axis (through the rectangle's centre).
    X,
    /// Rotation about the camera's y axis.
    Y,
}

/// The measured set-up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityConfig {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Focal length (px); the principal point is the image centre `((W-1)/2, (H-1)/2)`.
    pub focal: f64,
    /// Rectangle side along the camera's x axis (m).
    pub rect_width_m: f64,
    /// Rectangle side along the camera's y axis (m).
    pub rect_height_m: f64,
    /// Distance of the rectangle's centre on the optical axis (m).
    pub distance_m: f64,
    /// Rotation angles (deg), each used about x and about y.
    pub angles_deg: Vec<f64>,
    /// Gray level of the rectangle and of the background.
    pub object_gray: u8,
    /// Gray level of the background.
    pub background_gray: u8,
}

impl Default for SensitivityConfig {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            focal: 1081.0,
            rect_width_m: 0.10,
            rect_height_m: 0.05,
            distance_m: 0.5,
            angles_deg: vec![10.0, 20.0, 30.0, -10.0, -20.0, -30.0],
            object_gray: 40,
            background_gray: 200,
        }
    }
}

/// The four features of one view.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Features4 {
    /// Thesis `sx` (eq. 3.6).
    pub sx: f64,
    /// Thesis `sy` (eq. 3.6).
    pub sy: f64,
    /// Chaumette's `Px`.
    pub px: f64,
    /// Chaumette's `Py`.
    pub py: f64,
}

/// One view: its features and their errors against the fronto-parallel view.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Rotation axis.
    pub axis: Axis,
    /// Rotation angle (deg).
    pub angle_deg: f64,
    /// Object pixels in the mask.
    pub area_px: f64,
    /// The features.
    pub features: Features4,
    /// `features - features(fronto-parallel)`.
    pub errors: Features4,
    /// The errors the thesis prints for this rotation (Table 3-1), for comparison.
    pub thesis_errors: Option<Features4>,
}

/// Whether the measured errors show the pattern the thesis claims.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pattern {
    /// Under rotation about x, `e_sx` is non-zero, has one sign for positive angles and the
    /// opposite for negative ones, and dominates `e_sy` (|e_sy| <= 0.1 |e_sx|).
    pub sx_follows_x: bool,
    /// The same for `e_sy` under rotation about y.
    pub sy_follows_y: bool,
    /// `|e_sx|` grows with `|angle|` about x, and `|e_sy|` about y.
    pub magnitude_grows: bool,
    /// The sign of `e_sx` (about x) and of `e_sy` (about y) for positive angles is the thesis'.
    pub signs_match_thesis: bool,
    /// `e_Px` or `e_Py` changes sign with the rotation about x or y (the thesis says it does not).
    pub p_sign_follows_rotation: bool,
}

/// The measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityReport {
    /// The command that regenerates this report.
    pub command: String,
    /// The set-up.
    pub config: SensitivityConfig,
    /// The fronto-parallel row, then about x, then about y, in the configured angle order.
    pub rows: Vec<Row>,
    /// The pattern check.
    pub pattern: Pattern,
}

/// Table 3-1 of the thesis: `(axis, angle, e_sx, e_sy, e_Px, e_Py)`.
const THESIS: [(Axis, f64, [f64; 4]); 13] = [
    (Axis::None, 0.0, [0.0, 0.0, 0.15, 0.0]),
    (Axis::X, 10.0, [0.00573, -0.0001376, -0.004811, -0.0004984]),
    (Axis::X, 20.0, [0.006705, 0.0006178, -0.044955, -0.0005398]),
    (Axis::X, 30.0, [0.01255, 0.0006929, -0.09155, -0.001494]),
    (Axis::X, -10.0, [-0.005968, 0.0001572, -0.01208, -0.0005154]),
    (Axis::X, -20.0, [-0.00687, -0.0003059, -0.03754, -0.0005861]),
    (Axis::X, -30.0, [-0.01057, -0.000962, -0.0983, -0.00157]),
    (Axis::Y, 10.0, [0.0005613, 0.007008, 0.005713, -0.001047]),
    (Axis::Y, 20.0, [0.0009638, 0.007273, 0.04022, -0.001166]),
    (Axis::Y, 30.0, [0.001228, 0.007638, 0.0866, -0.002376]),
    (Axis::Y, -10.0, [-0.00007224, -0.007383, 0.0184, -0.0009795]),
    (Axis::Y, -20.0, [0.0006995, -0.007901, 0.04589, -0.001305]),
    (Axis::Y, -30.0, [0.001063, -0.01053, 0.08955, -0.00241]),
];

fn thesis_errors(axis: Axis, angle: f64) -> Option<Features4> {
    THESIS
        .iter()
        .find(|(a, ang, _)| *a == axis && (ang - angle).abs() < 1e-9)
        .map(|(_, _, e)| Features4 {
            sx: e[0],
            sy: e[1],
            px: e[2],
            py: e[3],
        })
}

/// `Px, Py` of central moments (pixels; both are scale invariant).
pub fn chaumette_p(mu: &CentralMoments) -> Result<(f64, f64), StudyError> {
    let (mu20, mu02, mu11) = (mu.get(2, 0), mu.get(0, 2), mu.get(1, 1));
    let (mu30, mu03, mu21, mu12) = (mu.get(3, 0), mu.get(0, 3), mu.get(2, 1), mu.get(1, 2));
    let i3 = mu20 + mu02;
    if i3.is_nan() || i3 <= 0.0 {
        return Err(StudyError::Measurement(
            "Px, Py are undefined: mu20 + mu02 = 0".into(),
        ));
    }
    let i1 = (mu20 - mu02).powi(2) + 4.0 * mu11 * mu11;
    let i2 = (mu03 - 3.0 * mu21).powi(2) + (mu30 - 3.0 * mu12).powi(2);
    Ok((i1 / (i3 * i3), mu.m00 * i2 / (i3 * i3 * i3)))
}

impl SensitivityConfig {
    fn check(&self) -> Result<(), StudyError> {
        let bad = |key: &str, v: f64, reason: &str| StudyError::Parameter {
            key: key.into(),
            value: v.to_string(),
            reason: reason.into(),
        };
        for (k, v) in [
            ("focal", self.focal),
            ("rect_width_m", self.rect_width_m),
            ("rect_height_m", self.rect_height_m),
            ("distance_m", self.distance_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(k, v, "must be finite and > 0"));
            }
        }
        if self.width == 0 || self.height == 0 {
            return Err(bad("width/height", 0.0, "the image must not be empty"));
        }
        if let Some(a) = self
            .angles_deg
            .iter()
            .find(|a| a.is_nan() || a.abs() >= 80.0)
        {
            return Err(bad("angles_deg", *a, "must be within +-80 deg"));
        }
        Ok(())
    }

    /// The rectangle's corners projected into the image after a rotation about `axis`.
    pub fn projected_corners(&self, axis: Axis, angle_deg: f64) -> [[f64; 2]; 4] {
        let r = match axis {
            Axis::None => Rotation3::identity(),
            Axis::X => Rotation3::from_axis_angle(&Vector3::x_axis(), angle_deg.to_radians()),
            Axis::Y => Rotation3::from_axis_angle(&Vector3::y_axis(), angle_deg.to_radians()),
        };
        let (hw, hh) = (0.5 * self.rect_width_m, 0.5 * self.rect_height_m);
        let (u0, v0) = (
            0.5 * (f64::from(self.width) - 1.0),
            0.5 * (f64::from(self.height) - 1.0),
        );
        let corners = [[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]];
        corners.map(|[x, y]| {
            let p = Point3::new(0.0, 0.0, self.distance_m) + r * Vector3::new(x, y, 0.0);
            [u0 + self.focal * p.x / p.z, v0 + self.focal * p.y / p.z]
        })
    }

    /// The frame of the rectangle rotated about `axis`: pixels whose centre lies inside the
    /// projected quadrilateral (convex: four half-plane tests) take the object's gray level.
    pub fn render(&self, axis: Axis, angle_deg: f64) -> GrayImage {
        let q = self.projected_corners(axis, angle_deg);
        // Orientation-independent inside test: all cross products share a sign.
        let inside = |u: f64, v: f64| {
            let mut pos = 0;
            let mut neg = 0;
            for i in 0..4 {
                let (a, b) = (q[i], q[(i + 1) % 4]);
                let c = (b[0] - a[0]) * (v - a[1]) - (b[1] - a[1]) * (u - a[0]);
                if c > 0.0 {
                    pos += 1;
                } else if c < 0.0 {
                    neg += 1;
                }
            }
            pos == 0 || neg == 0
        };
        GrayImage::from_fn(self.width, self.height, |u, v| {
            if inside(f64::from(u), f64::from(v)) {
                Luma([self.object_gray])
            } else {
                Luma([self.background_gray])
            }
        })
    }

    /// Renders a view, runs the vision front end (default parameters) and computes the
    /// features of its mask.
    pub fn measure_view(&self, axis: Axis, angle_deg: f64) -> Result<(f64, Features4), StudyError> {
        let frame = self.render(axis, angle_deg);
        let stages = preprocess(&frame, &Params::default())
            .map_err(|e| StudyError::Measurement(format!("front end: {e}")))?;
        let raw = RawMoments::of_mask(&stages.mask);
        let mu = raw
            .central()
            .map_err(|e| StudyError::Measurement(format!("moments: {e}")))?;
        let (u0, v0) = (
            0.5 * (f64::from(self.width) - 1.0),
            0.5 * (f64::from(self.height) - 1.0),
        );
        let f = ThesisFeatures::from_central(&mu, u0, v0)
            .map_err(|e| StudyError::Measurement(format!("features: {e}")))?;
        let (px, py) = chaumette_p(&mu)?;
        Ok((
            mu.m00,
            Features4 {
                sx: f.sx,
                sy: f.sy,
                px,
                py,
            },
        ))
    }
}

/// Measures every view of the configuration and checks the pattern.
pub fn measure(config: &SensitivityConfig, command: &str) -> Result<SensitivityReport, StudyError> {
    config.check()?;
    let (a0, f0) = config.measure_view(Axis::None, 0.0)?;
    let zero = Features4 {
        sx: 0.0,
        sy: 0.0,
        px: 0.0,
        py: 0.0,
    };
    let mut rows = vec![Row {
        axis: Axis::None,
        angle_deg: 0.0,
        area_px: a0,
        features: f0,
        errors: zero,
        thesis_errors: thesis_errors(Axis::None, 0.0),
    }];
    for axis in [Axis::X, Axis::Y] {
        for &angle in &config.angles_deg {
            let (area, f) = config.measure_view(axis, angle)?;
            rows.push(Row {
                axis,
                angle_deg: angle,
                area_px: area,
                features: f,
                errors: Features4 {
                    sx: f.sx - f0.sx,
                    sy: f.sy - f0.sy,
                    px: f.px - f0.px,
                    py: f.py - f0.py,
                },
                thesis_errors: thesis_errors(axis, angle),
            });
        }
    }
    let pattern = check_pattern(&rows);
    Ok(SensitivityReport {
        command: command.into(),
        config: config.clone(),
        rows,
        pattern,
    })
}

/// The errors of rows about `axis`, as `(angle, e_main, e_cross, e_p)` where `main` is the
/// feature the thesis pairs with the axis (sx with x, sy with y).
fn axis_errors(rows: &[Row], axis: Axis) -> Vec<(f64, f64, f64, f64, f64)> {
    rows.iter()
        .filter(|r| r.axis == axis)
        .map(|r| {
            let e = r.errors;
            match axis {
                Axis::Y => (r.angle_deg, e.sy, e.sx, e.px, e.py),
                _ => (r.angle_deg, e.sx, e.sy, e.px, e.py),
            }
        })
        .collect()
}

/// Checks the pattern of Table 3-1 (see [`Pattern`]).
pub fn check_pattern(rows: &[Row]) -> Pattern {
    let follows = |axis| {
        let e = axis_errors(rows, axis);
        let pos: Vec<_> = e.iter().filter(|r| r.0 > 0.0).collect();
        let neg: Vec<_> = e.iter().filter(|r| r.0 < 0.0).collect();
        if pos.is_empty() || neg.is_empty() {
            return false;
        }
        let s = pos[0].1.signum();
        s != 0.0
            && pos.iter().all(|r| r.1.signum() == s)
            && neg.iter().all(|r| r.1.signum() == -s)
            && e.iter().all(|r| r.2.abs() <= 0.1 * r.1.abs())
    };
    let grows = |axis| {
        let e = axis_errors(rows, axis);
        [1.0, -1.0].iter().all(|&side| {
            let mut side_rows: Vec<_> = e.iter().filter(|r| r.0 * side > 0.0).collect();
            side_rows.sort_by(|a, b| a.0.abs().total_cmp(&b.0.abs()));
            side_rows.windows(2).all(|w| w[1].1.abs() > w[0].1.abs())
        })
    };
    // Thesis: e_sx > 0 for positive rotations about x, e_sy > 0 for positive rotations about y.
    let thesis_sign = |axis| {
        axis_errors(rows, axis)
            .iter()
            .filter(|r| r.0 > 0.0)
            .all(|r| r.1 > 0.0)
    };
    let p_flips = |axis| {
        let e = axis_errors(rows, axis);
        e.iter().any(|a| {
            e.iter().any(|b| {
                (a.0 + b.0).abs() < 1e-9 && a.0 > 0.0 && (a.3 * b.3 < 0.0 || a.4 * b.4 < 0.0)
            })
        })
    };
    Pattern {
        sx_follows_x: follows(Axis::X),
        sy_follows_y: follows(Axis::Y),
        magnitude_grows: grows(Axis::X) && grows(Axis::Y),
        signs_match_thesis: thesis_sign(Axis::X) && thesis_sign(Axis::Y),
        p_sign_follows_rotation: p_flips(Axis::X) || p_flips(Axis::Y),
    }
}

/// The Markdown report: measured errors beside the thesis' Table 3-1.
pub fn render_markdown(r: &SensitivityReport) -> String {
    let c = &r.config;
    let mut md = String::from("# Sensitivity of the rotation features to tilt (Table 3-1)\n\n");
    md += &format!("Regenerate with:\n\n```sh\n{}\n```\n\n", r.command);
    md += &format!(
        "A {} m x {} m rectangle (sides along the image axes) centred on the optical axis at {} m, \
         {}x{} px camera with f = {} px, principal point at the image centre. It is rotated about \
         the camera's x or y axis through its centre (right-handed, camera frame x right, y down, \
         z forward), rendered (pixel centres inside the projected quadrilateral), passed through \
         the vision front end, and the errors are taken against the fronto-parallel view. Image \
         coordinates are `x = u - u0`, `y = v - v0` (the thesis' eq. 3.14 flips both axes, which \
         flips the sign of `sx - 0.1` and `sy`).\n\n",
        c.rect_width_m, c.rect_height_m, c.distance_m, c.width, c.height, c.focal
    );
    let mut t = Table::new(&[
        "rotation",
        "e_sx",
        "e_sy",
        "e_Px",
        "e_Py",
        "thesis e_sx",
        "thesis e_sy",
        "thesis e_Px",
        "thesis e_Py",
    ]);
    for row in &r.rows {
        let label = match row.axis {
            Axis::None => "none (0 deg)".to_string(),
            Axis::X => format!("about x, {} deg", row.angle_deg),
            Axis::Y => format!("about y, {} deg", row.angle_deg),
        };
        let th = |f: fn(&Features4) -> f64| {
            row.thesis_errors
                .as_ref()
                .map_or("-".into(), |t| sig(f(t), 4))
        };
        t.row(vec![
            label,
            sig(row.errors.sx, 4),
            sig(row.errors.sy, 4),
            sig(row.errors.px, 4),
            sig(row.errors.py, 4),
            th(|t| t.sx),
            th(|t| t.sy),
            th(|t| t.px),
            th(|t| t.py),
        ]);
    }
    md += &t.render();
    let f0 = r.rows[0].features;
    md += &format!(
        "\nFronto-parallel values: sx = {}, sy = {}, Px = {}, Py = {} ({} object pixels).\n\n",
        sig(f0.sx, 6),
        sig(f0.sy, 4),
        sig(f0.px, 6),
        sig(f0.py, 4),
        r.rows[0].area_px
    );
    let p = &r.pattern;
    let yn = |b: bool| if b { "yes" } else { "no" };
    md += "## The thesis' claims, measured\n\n";
    md += &format!(
        "- `sx` follows rotation about x (sign flips with the angle's sign, |e_sy| <= 0.1 |e_sx|): {}\n",
        yn(p.sx_follows_x)
    );
    md += &format!(
        "- `sy` follows rotation about y (the same with x and y swapped): {}\n",
        yn(p.sy_follows_y)
    );
    md += &format!(
        "- the error magnitude grows with the angle: {}\n",
        yn(p.magnitude_grows)
    );
    md += &format!(
        "- positive rotations give positive errors, as in the thesis' table: {}\n",
        yn(p.signs_match_thesis)
    );
    md += &format!(
        "- `Px` or `Py` changes sign between opposite rotations (the thesis says they do not): {}\n",
        yn(p.p_sign_follows_rotation)
    );
    md += "\nThe thesis' 0 deg row gives e_Px = 0.15; against the fronto-parallel view its error is 0 \
           by definition, so that entry is not comparable.\n";
    md
}

/// The plots of the tilt sensitivity (thesis Table 3-1): `sensitivity_s` (errors of `sx, sy`)
/// and `sensitivity_p` (errors of `Px, Py`) against the rotation angle about x and about y,
/// ours as lines, the thesis' as crosses. Returns `(stem, caption)` of each plot.
pub fn sensitivity_plots(
    r: &SensitivityReport,
    dir: &Path,
) -> Result<Vec<(&'static str, String)>, StudyError> {
    type Pick = fn(&Features4) -> f64;
    type Set<'a> = (&'static str, &'a str, [(&'a str, Pick); 2]);
    let sets: [Set<'_>; 2] = [
        (
            "sensitivity_s",
            "thesis features sx, sy",
            [("sx", |f| f.sx), ("sy", |f| f.sy)],
        ),
        (
            "sensitivity_p",
            "Chaumette's Px, Py",
            [("Px", |f| f.px), ("Py", |f| f.py)],
        ),
    ];
    let mut out = Vec::new();
    for (stem, what, feats) in sets {
        let panels = [(Axis::X, "x"), (Axis::Y, "y")]
            .iter()
            .map(|&(axis, name)| {
                let mut rows: Vec<_> = r
                    .rows
                    .iter()
                    .filter(|row| row.axis == axis || row.axis == Axis::None)
                    .collect();
                rows.sort_by(|a, b| a.angle_deg.total_cmp(&b.angle_deg));
                let mut series = Vec::new();
                for (k, (f, pick)) in feats.iter().enumerate() {
                    let c = PALETTE[2 * k];
                    series.push(chart::Series::new(
                        &format!("e_{f} (ours)"),
                        c,
                        Style::LineDots,
                        rows.iter()
                            .map(|row| (row.angle_deg, pick(&row.errors)))
                            .collect(),
                    ));
                    series.push(chart::Series::new(
                        &format!("e_{f} (thesis Table 3-1)"),
                        c,
                        Style::Crosses,
                        rows.iter()
                            .filter_map(|row| row.thesis_errors.map(|t| (row.angle_deg, pick(&t))))
                            .collect(),
                    ));
                }
                Panel {
                    x_title: format!("rotation about the camera's {name} axis (deg)"),
                    y_title: "error against the fronto-parallel view (unitless)".into(),
                    series,
                    zero_line: true,
                    ..Panel::default()
                }
            })
            .collect();
        let f = Figure {
            title: format!("ibvs sensitivity: errors of {what} under tilt"),
            panels,
            columns: 2,
            width: 1400,
            row_height: 560,
        };
        chart::write_figure(&f, dir, stem).map_err(|e| plot_error(dir, stem, e))?;
        out.push((
            stem,
            format!(
                "Errors of {what} against the rotation angle, ours (lines) beside the thesis' \
                 Table 3-1 (crosses); left about x, right about y."
            ),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn px_py_of_a_centred_rectangle_match_their_closed_form() {
        // Continuous w x h rectangle: mu20 = w^3 h / 12, mu02 = w h^3 / 12, third order 0.
        let (w, h) = (8.0, 4.0);
        let mut mu = [[0.0; 7]; 7];
        mu[0][0] = w * h;
        mu[2][0] = w * w * w * h / 12.0;
        mu[0][2] = w * h * h * h / 12.0;
        let c = CentralMoments {
            mu,
            centroid: (0.0, 0.0),
            m00: w * h,
        };
        let (px, py) = chaumette_p(&c).unwrap();
        let expect = ((w * w - h * h) / (w * w + h * h)).powi(2);
        assert!((px - expect).abs() < 1e-12 && py == 0.0);
    }

    #[test]
    fn rotated_rectangle_projects_to_a_symmetric_trapezoid() {
        let c = SensitivityConfig::default();
        let q = c.projected_corners(Axis::X, 20.0);
        // Symmetric about the vertical line through the principal point.
        let u0 = 319.5;
        assert!(((q[0][0] - u0) + (q[1][0] - u0)).abs() < 1e-9);
        // The edge tilted towards the camera (y < 0 rotates to z < Z for a positive angle
        // about x: z = Z + y sin) is the longer one.
        assert!((q[1][0] - q[0][0]) > (q[2][0] - q[3][0]));
    }
}
