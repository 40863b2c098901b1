//! Exact moments of a polygon by Green's theorem (Steger 1996), orientation normalized.
//!
//! A polygon projects to a polygon under perspective, so the moments of a projected 3-D
//! polygon are exact: they are what the tests differentiate numerically and what the renderer
//! can check its masks against.

use super::FeatureError;
use crate::vision::{CentralMoments, MAX_ORDER};

const N: usize = MAX_ORDER + 1;

fn binom(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Twice the signed area of the polygon (positive when counter-clockwise in `x` right, `y` up;
/// with `y` down, as in images, positive means clockwise on screen).
pub fn signed_double_area(vertices: &[(f64, f64)]) -> f64 {
    let n = vertices.len();
    (0..n)
        .map(|k| {
            let (x0, y0) = vertices[k];
            let (x1, y1) = vertices[(k + 1) % n];
            x0 * y1 - x1 * y0
        })
        .sum()
}

/// Raw moments `m_pq = integral over the polygon of x^p y^q` for `p + q <= 6`.
///
/// The vertex order is normalized (both orders give the same, positive-area moments), so a
/// mirrored vertex list cannot flip the sign of every moment (docs/reference.md section 3).
///
/// ```
/// // Unit square [0,1]^2: m00 = 1, m10 = 1/2, m21 = 1/6.
/// let m = ibvs::features::polygon::raw_moments(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
/// assert!((m[0][0] - 1.0).abs() < 1e-15 && (m[1][0] - 0.5).abs() < 1e-15);
/// assert!((m[2][1] - 1.0 / 6.0).abs() < 1e-15);
/// ```
pub fn raw_moments(vertices: &[(f64, f64)]) -> [[f64; N]; N] {
    let sign = if signed_double_area(vertices) < 0.0 {
        -1.0
    } else {
        1.0
    };
    let n = vertices.len();
    let mut m = [[0f64; N]; N];
    for p in 0..N {
        for q in 0..N - p {
            let mut acc = 0.0;
            for k in 0..n {
                let (x0, y0) = vertices[k];
                let (x1, y1) = vertices[(k + 1) % n];
                let cross = x0 * y1 - x1 * y0;
                let mut inner = 0.0;
                for i in 0..=p {
                    for j in 0..=q {
                        inner += binom(i + j, i)
                            * binom(p + q - i - j, p - i)
                            * x1.powi(i as i32)
                            * x0.powi((p - i) as i32)
                            * y1.powi(j as i32)
                            * y0.powi((q - j) as i32);
                    }
                }
                acc += cross * inner;
            }
            let s = p + q;
            m[p][q] = sign * acc / ((s + 2) as f64 * (s + 1) as f64 * binom(s, p));
        }
    }
    m
}

/// Central moments of the polygon (in the units of its vertices), computed from the vertices
/// shifted to the centroid so that no cancellation occurs. A polygon of zero area has none.
pub fn central_moments(vertices: &[(f64, f64)]) -> Result<CentralMoments, FeatureError> {
    let m = raw_moments(vertices);
    if !(m[0][0] > 0.0 && m[0][0].is_finite()) {
        return Err(FeatureError::NoObject);
    }
    let (xg, yg) = (m[1][0] / m[0][0], m[0][1] / m[0][0]);
    let shifted: Vec<(f64, f64)> = vertices.iter().map(|&(x, y)| (x - xg, y - yg)).collect();
    let mut mu = raw_moments(&shifted);
    mu[1][0] = 0.0;
    mu[0][1] = 0.0;
    mu[0][0] = m[0][0];
    Ok(CentralMoments {
        mu,
        centroid: (xg, yg),
        m00: m[0][0],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangle_moments_match_closed_form() {
        // Rectangle [1, 4] x [-2, 3]: m_pq = (4^(p+1) - 1)/(p+1) * (3^(q+1) - (-2)^(q+1))/(q+1).
        let r = [(1.0, -2.0), (4.0, -2.0), (4.0, 3.0), (1.0, 3.0)];
        let m = raw_moments(&r);
        let mut rev = r;
        rev.reverse();
        let mr = raw_moments(&rev);
        for p in 0..N {
            for q in 0..N - p {
                let fx = (4f64.powi(p as i32 + 1) - 1.0) / (p + 1) as f64;
                let fy = (3f64.powi(q as i32 + 1) - (-2f64).powi(q as i32 + 1)) / (q + 1) as f64;
                let want = fx * fy;
                assert!(
                    (m[p][q] - want).abs() <= 1e-12 * want.abs().max(1.0),
                    "m{p}{q}"
                );
                assert!(
                    (mr[p][q] - want).abs() <= 1e-12 * want.abs().max(1.0),
                    "reversed m{p}{q}"
                );
            }
        }
    }

    #[test]
    fn triangle_central_moments_match_closed_form() {
        // Right triangle (0,0), (a,0), (0,b): mu20 = a^3 b / 36, mu11 = -a^2 b^2 / 72.
        let (a, b) = (3.0, 2.0);
        let c = central_moments(&[(0.0, 0.0), (a, 0.0), (0.0, b)]).unwrap();
        assert!((c.m00 - a * b / 2.0).abs() < 1e-14);
        assert!((c.get(2, 0) - a * a * a * b / 36.0).abs() < 1e-13);
        assert!((c.get(1, 1) + a * a * b * b / 72.0).abs() < 1e-13);
        assert!((c.centroid.0 - 1.0).abs() < 1e-15 && (c.centroid.1 - b / 3.0).abs() < 1e-15);
    }

    #[test]
    fn degenerate_polygon_has_no_moments() {
        assert_eq!(
            central_moments(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]),
            Err(FeatureError::NoObject)
        );
        assert_eq!(central_moments(&[]), Err(FeatureError::NoObject));
    }
}
