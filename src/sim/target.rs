//! Target outlines: rectangle, n-point star, date core and polygon, as planar polygons.
//!
//! Every outline lies in the `z = 0` plane of the target frame (metres) and runs
//! counter-clockwise (positive signed area), so vertex order never flips a moment's sign.

use nalgebra::Point2;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The target's shape, in its own plane (`z = 0` of the target frame, metres).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// A rectangle centred on the origin, sides along x and y.
    Rectangle {
        /// Extent along x (m).
        width: f64,
        /// Extent along y (m).
        height: f64,
    },
    /// An n-point star centred on the origin, the first tip on +x.
    Star {
        /// Number of tips (>= 3).
        points: u32,
        /// Radius of the tips (m).
        outer_radius: f64,
        /// Radius of the notches (m).
        inner_radius: f64,
        /// Scale of y against x (1 = regular). A regular star has an undefined orientation
        /// (`mu20 = mu02`, `mu11 = 0`), so the thesis' alpha needs a slight stretch.
        #[serde(default = "one")]
        aspect: f64,
    },
    /// A date core: two circular arcs meeting at two sharp tips on the x axis.
    DateCore {
        /// Tip-to-tip length along x (m).
        length: f64,
        /// Largest width along y (m).
        width: f64,
    },
    /// A simple polygon, vertices in order (either direction).
    Polygon {
        /// Vertices `[x, y]` (m), at least 3.
        #[serde(deserialize_with = "super::exact::arrays")]
        vertices: Vec<[f64; 2]>,
    },
}

fn one() -> f64 {
    1.0
}

/// Segments per arc of the date core: the chord error at the tips' radius stays far below a
/// pixel at any distance a scenario uses.
const ARC_SEGMENTS: usize = 96;

/// The outline of a shape, counter-clockwise.
///
/// ```
/// use ibvs::sim::scenario::Shape;
/// let r = ibvs::sim::outline(&Shape::Rectangle { width: 0.2, height: 0.1 });
/// assert!((ibvs::sim::signed_area(&r) - 0.02).abs() < 1e-15);
/// ```
pub fn outline(shape: &Shape) -> Vec<Point2<f64>> {
    let mut pts = match shape {
        Shape::Rectangle { width, height } => {
            let (a, b) = (width / 2.0, height / 2.0);
            vec![
                Point2::new(-a, -b),
                Point2::new(a, -b),
                Point2::new(a, b),
                Point2::new(-a, b),
            ]
        }
        Shape::Star {
            points,
            outer_radius,
            inner_radius,
            aspect,
        } => {
            let n = *points as usize;
            (0..2 * n)
                .map(|k| {
                    let r = if k % 2 == 0 {
                        *outer_radius
                    } else {
                        *inner_radius
                    };
                    let t = PI * k as f64 / n as f64;
                    Point2::new(r * t.cos(), aspect * r * t.sin())
                })
                .collect()
        }
        Shape::DateCore { length, width } => {
            // The circle through the tips (+-L/2, 0) and the apex (0, W/2) has radius
            // R = ((L/2)^2 + (W/2)^2) / W and its centre at (0, W/2 - R).
            let (h, w) = (length / 2.0, width / 2.0);
            let r = (h * h + w * w) / (2.0 * w);
            let c = w - r;
            let half = (h / r).asin();
            let mut v = Vec::with_capacity(2 * ARC_SEGMENTS);
            // Lower arc from the left tip to the right tip (centre (0, -c)), then the upper arc
            // back (centre (0, c)).
            for k in 0..ARC_SEGMENTS {
                let t = -half + 2.0 * half * k as f64 / ARC_SEGMENTS as f64;
                v.push(Point2::new(r * t.sin(), -c - r * t.cos()));
            }
            for k in 0..ARC_SEGMENTS {
                let t = half - 2.0 * half * k as f64 / ARC_SEGMENTS as f64;
                v.push(Point2::new(r * t.sin(), c + r * t.cos()));
            }
            v
        }
        Shape::Polygon { vertices } => vertices.iter().map(|p| Point2::new(p[0], p[1])).collect(),
    };
    if signed_area(&pts) < 0.0 {
        pts.reverse();
    }
    pts
}

/// Order of the outline's rotational symmetry about the target frame's origin (its normal):
/// the largest `n <= 12` for which a turn of `360/n` degrees maps every vertex onto a vertex
/// (within 1e-9 of the outline's size); 1 when there is none. A rectangle, the date core and a
/// squeezed star give 2, a square 4: a camera turned by such a step about the target's normal
/// sees exactly the taught image.
///
/// ```
/// use ibvs::sim::scenario::Shape;
/// use ibvs::sim::{outline, rotational_symmetry};
/// assert_eq!(rotational_symmetry(&outline(&Shape::Rectangle { width: 0.2, height: 0.1 })), 2);
/// assert_eq!(rotational_symmetry(&outline(&Shape::Rectangle { width: 0.1, height: 0.1 })), 4);
/// ```
pub fn rotational_symmetry(pts: &[Point2<f64>]) -> u32 {
    let size = pts.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
    if pts.is_empty() || size == 0.0 {
        return 1;
    }
    let tol = 1e-9 * size;
    let maps_onto_itself = |angle: f64| {
        let (s, c) = angle.sin_cos();
        pts.iter().all(|p| {
            let q = Point2::new(c * p.x - s * p.y, s * p.x + c * p.y);
            pts.iter().any(|v| (v - q).norm() <= tol)
        })
    };
    (2..=12u32)
        .rev()
        .find(|&n| maps_onto_itself(2.0 * PI / f64::from(n)))
        .unwrap_or(1)
}

/// Signed area of a polygon (shoelace formula; positive when counter-clockwise).
pub fn signed_area(pts: &[Point2<f64>]) -> f64 {
    let n = pts.len();
    (0..n)
        .map(|i| {
            let (p, q) = (pts[i], pts[(i + 1) % n]);
            p.x * q.y - q.x * p.y
        })
        .sum::<f64>()
        / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn star_area_matches_its_triangles() {
        // 2n triangles (origin, tip, notch), each 0.5 R r sin(pi/n).
        let s = Shape::Star {
            points: 5,
            outer_radius: 0.05,
            inner_radius: 0.02,
            aspect: 1.0,
        };
        let a = signed_area(&outline(&s));
        let expect = 10.0 * 0.5 * 0.05 * 0.02 * (PI / 5.0).sin();
        assert!((a - expect).abs() < 1e-15, "{a} vs {expect}");
    }

    #[test]
    fn date_core_area_is_two_circular_segments() {
        let (l, w) = (0.12_f64, 0.06_f64);
        let pts = outline(&Shape::DateCore {
            length: l,
            width: w,
        });
        // Each half is a circular segment: R^2 (theta - sin theta) / 2, theta = 2 asin(L/2R).
        let r = ((l / 2.0).powi(2) + (w / 2.0).powi(2)) / w;
        let th = 2.0 * (l / 2.0 / r).asin();
        let exact = r * r * (th - th.sin());
        let a = signed_area(&pts);
        assert!(((a - exact) / exact).abs() < 1e-3, "{a} vs {exact}");
        // Tips on the x axis, apexes at +-W/2.
        let max_y = pts.iter().map(|p| p.y).fold(f64::MIN, f64::max);
        let max_x = pts.iter().map(|p| p.x).fold(f64::MIN, f64::max);
        assert!((max_y - w / 2.0).abs() < 1e-4);
        assert!((max_x - l / 2.0).abs() < 1e-4);
    }

    #[test]
    fn rotational_symmetry_of_the_shapes() {
        let star = |points, aspect| Shape::Star {
            points,
            outer_radius: 0.03,
            inner_radius: 0.015,
            aspect,
        };
        assert_eq!(rotational_symmetry(&outline(&star(5, 1.0))), 5);
        assert_eq!(rotational_symmetry(&outline(&star(4, 1.0))), 4);
        assert_eq!(rotational_symmetry(&outline(&star(4, 0.6))), 2);
        assert_eq!(rotational_symmetry(&outline(&star(5, 0.6))), 1);
        let date = Shape::DateCore {
            length: 0.08,
            width: 0.04,
        };
        assert_eq!(rotational_symmetry(&outline(&date)), 2);
        let triangle = Shape::Polygon {
            vertices: vec![[0.0, 0.0], [0.05, 0.0], [0.0, 0.03]],
        };
        assert_eq!(rotational_symmetry(&outline(&triangle)), 1);
    }

    #[test]
    fn clockwise_polygon_is_reversed() {
        let s = Shape::Polygon {
            vertices: vec![[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]],
        };
        assert!(signed_area(&outline(&s)) > 0.0);
    }
}
