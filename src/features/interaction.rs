//! Interaction matrices of raw moments `m_ij` and central moments `mu_ij` of any order, for a
//! dense planar object `1/Z = A x + B y + C` (Chaumette 2004, as in ViSP's
//! `vpFeatureMomentBasic` and `vpFeatureMomentCentered`; docs/reference.md section 3).
//!
//! Everything here is in normalized image coordinates `x = (u - u0)/f, y = (v - v0)/f`, where
//! the moments are integrals over the image region: a pixel moment `m^pix_ij` is
//! `f^(i+j+2) m_ij`. Rows are `ds/dt = L (v, w)` with the camera screw `(vx vy vz wx wy wz)`
//! in the camera frame.

use super::{FeatureError, Plane};
use crate::vision::{CentralMoments, MAX_ORDER};
use nalgebra::RowVector6;

const N: usize = MAX_ORDER + 1;

/// One interaction row: columns `vx vy vz wx wy wz`.
pub type Row = RowVector6<f64>;

fn binom(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The moments of an object in normalized image coordinates: central moments, centroid and area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalizedMoments {
    /// `mu[i][j]` for `i + j <= 6` (normalized units, `mu_10 = mu_01 = 0`).
    pub mu: [[f64; N]; N],
    /// Centroid abscissa `xg` (normalized).
    pub xg: f64,
    /// Centroid ordinate `yg` (normalized).
    pub yg: f64,
    /// Area `m00` (normalized).
    pub m00: f64,
}

impl NormalizedMoments {
    /// Converts pixel moments (pixel centres at integer `(u, v)`) seen by a camera of focal
    /// length `focal_px` (pixels, square pixels) with principal point `(u0, v0)`.
    /// This is ViSP's `vpMomentObject::fromImage` normalization: `x = (u - u0)/f` and every
    /// pixel weighs `1/f^2`.
    pub fn from_pixels(
        mu: &CentralMoments,
        u0: f64,
        v0: f64,
        focal_px: f64,
    ) -> Result<Self, FeatureError> {
        if !(focal_px.is_finite() && focal_px > 0.0) {
            return Err(FeatureError::InvalidFocal(focal_px));
        }
        if !(mu.m00 > 0.0 && mu.m00.is_finite()) {
            return Err(FeatureError::NoObject);
        }
        let mut out = [[0f64; N]; N];
        for i in 0..N {
            for j in 0..N - i {
                out[i][j] = mu.mu[i][j] / focal_px.powi((i + j + 2) as i32);
            }
        }
        out[0][0] = mu.m00 / (focal_px * focal_px);
        out[1][0] = 0.0;
        out[0][1] = 0.0;
        Ok(Self {
            mu: out,
            xg: (mu.centroid.0 - u0) / focal_px,
            yg: (mu.centroid.1 - v0) / focal_px,
            m00: out[0][0],
        })
    }

    /// Takes central moments already in normalized coordinates (e.g. of a projected polygon),
    /// whose centroid is relative to the principal point.
    pub fn from_normalized(mu: &CentralMoments) -> Result<Self, FeatureError> {
        Self::from_pixels(mu, 0.0, 0.0, 1.0)
    }

    /// `mu_ij`, 0 for a negative index or an order above 6.
    pub fn mu(&self, i: isize, j: isize) -> f64 {
        if i < 0 || j < 0 || (i + j) as usize > MAX_ORDER {
            0.0
        } else {
            self.mu[i as usize][j as usize]
        }
    }

    /// Raw moment `m_ij` about the principal point, from the central moments by the binomial
    /// shift; 0 for a negative index.
    pub fn raw(&self, i: isize, j: isize) -> f64 {
        if i < 0 || j < 0 || (i + j) as usize > MAX_ORDER {
            return 0.0;
        }
        let (i, j) = (i as usize, j as usize);
        let mut acc = 0.0;
        for k in 0..=i {
            for l in 0..=j {
                acc += binom(i, k)
                    * binom(j, l)
                    * self.xg.powi((i - k) as i32)
                    * self.yg.powi((j - l) as i32)
                    * self.mu[k][l];
            }
        }
        acc
    }

    /// `1/Zg`, the inverse depth of the plane at the centroid; it must be positive.
    pub fn inverse_depth_at_centroid(&self, plane: &Plane) -> Result<f64, FeatureError> {
        let w = plane.inverse_depth(self.xg, self.yg);
        if w > 0.0 && w.is_finite() {
            Ok(w)
        } else {
            Err(FeatureError::BehindCamera(w))
        }
    }
}

fn check_order(i: usize, j: usize) -> Result<(), FeatureError> {
    if i + j + 1 > MAX_ORDER {
        Err(FeatureError::OrderTooHigh {
            order: i + j,
            max: MAX_ORDER,
        })
    } else {
        Ok(())
    }
}

fn finite(row: Row, what: &'static str) -> Result<Row, FeatureError> {
    if row.iter().all(|v| v.is_finite()) {
        Ok(row)
    } else {
        Err(FeatureError::NotFinite(what))
    }
}

/// Interaction row of the raw moment `m_ij` (Chaumette 2004 eq. 15 with a plane `A, B, C`):
/// needs the moments of order `i + j + 1`, so `i + j <= 5`.
pub fn raw_moment(
    m: &NormalizedMoments,
    i: usize,
    j: usize,
    plane: &Plane,
) -> Result<Row, FeatureError> {
    check_order(i, j)?;
    let (a, b, c) = (plane.a, plane.b, plane.c);
    let (ii, jj) = (i as isize, j as isize);
    let (fi, fj) = (i as f64, j as f64);
    let r = |p: isize, q: isize| m.raw(p, q);
    let mij = r(ii, jj);
    let n3 = (i + j + 3) as f64;
    let row = Row::new(
        -fi * (a * mij + b * r(ii - 1, jj + 1) + c * r(ii - 1, jj)) - a * mij,
        -fj * (a * r(ii + 1, jj - 1) + b * mij + c * r(ii, jj - 1)) - b * mij,
        n3 * (a * r(ii + 1, jj) + b * r(ii, jj + 1) + c * mij) - c * mij,
        n3 * r(ii, jj + 1) + fj * r(ii, jj - 1),
        -n3 * r(ii + 1, jj) - fi * r(ii - 1, jj),
        fi * r(ii - 1, jj + 1) - fj * r(ii + 1, jj - 1),
    );
    finite(row, "raw moment interaction")
}

/// Interaction row of the central moment `mu_ij` (Chaumette 2004, dense object, plane
/// `A, B, C`; ViSP `vpFeatureMomentCentered`): needs order `i + j + 1`, so `i + j <= 5`.
///
/// This is the corrected form; the thesis' eq. 3.39 is wrong (docs/reference.md section 3).
pub fn central_moment(
    m: &NormalizedMoments,
    i: usize,
    j: usize,
    plane: &Plane,
) -> Result<Row, FeatureError> {
    check_order(i, j)?;
    let (a, b, c) = (plane.a, plane.b, plane.c);
    let (ii, jj) = (i as isize, j as isize);
    let (fi, fj) = (i as f64, j as f64);
    let u = |p: isize, q: isize| m.mu(p, q);
    let (n20, n02, n11) = (u(2, 0) / m.m00, u(0, 2) / m.m00, u(1, 1) / m.m00);
    let (xg, yg) = (m.xg, m.yg);
    let muij = u(ii, jj);
    let wx = (i + j + 3) as f64 * u(ii, jj + 1)
        + fi * xg * u(ii - 1, jj + 1)
        + (i + 2 * j + 3) as f64 * yg * muij
        - 4.0 * fi * n11 * u(ii - 1, jj)
        - 4.0 * fj * n02 * u(ii, jj - 1);
    let wy = -((i + j + 3) as f64) * u(ii + 1, jj)
        - (2 * i + j + 3) as f64 * xg * muij
        - fj * yg * u(ii + 1, jj - 1)
        + 4.0 * fi * n20 * u(ii - 1, jj)
        + 4.0 * fj * n11 * u(ii, jj - 1);
    let row = Row::new(
        -(fi + 1.0) * a * muij - fi * b * u(ii - 1, jj + 1),
        -fj * a * u(ii + 1, jj - 1) - (fj + 1.0) * b * muij,
        -a * wy + b * wx + (i + j + 2) as f64 * c * muij,
        wx,
        wy,
        fi * u(ii - 1, jj + 1) - fj * u(ii + 1, jj - 1),
    );
    finite(row, "central moment interaction")
}

/// Interaction rows of the centroid `(xg, yg) = (m10/m00, m01/m00)` (thesis eq. 3.35,
/// Chaumette 2004 eq. 17), by the quotient rule on the raw-moment rows.
pub fn centroid(m: &NormalizedMoments, plane: &Plane) -> Result<(Row, Row), FeatureError> {
    let l00 = raw_moment(m, 0, 0, plane)?;
    let l10 = raw_moment(m, 1, 0, plane)?;
    let l01 = raw_moment(m, 0, 1, plane)?;
    Ok(((l10 - l00 * m.xg) / m.m00, (l01 - l00 * m.yg) / m.m00))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ellipse_like() -> NormalizedMoments {
        let mut mu = [[0f64; N]; N];
        mu[0][0] = 0.02;
        mu[2][0] = 8e-5;
        mu[0][2] = 2e-5;
        mu[1][1] = 1e-5;
        mu[3][0] = 1e-7;
        mu[2][1] = -2e-7;
        NormalizedMoments {
            mu,
            xg: 0.1,
            yg: -0.05,
            m00: 0.02,
        }
    }

    #[test]
    fn raw_and_central_rows_agree_at_order_zero() {
        // m00 = mu00: Chaumette 2004 eq. 15 and 22 give the same area row.
        let m = ellipse_like();
        let p = Plane::new(0.1, -0.2, 1.5).unwrap();
        let lr = raw_moment(&m, 0, 0, &p).unwrap();
        let lc = central_moment(&m, 0, 0, &p).unwrap();
        assert!((lr - lc).amax() < 1e-15);
    }

    #[test]
    fn centroid_row_matches_chaumette_closed_form() {
        // Chaumette 2004 eq. 17: L_xg = [-1/Zg, 0, xg/Zg + 4(A n20 + B n11), xg yg + 4 n11,
        // -(1 + xg^2 + 4 n20), yg] with 1/Zg = A xg + B yg + C.
        let m = ellipse_like();
        let p = Plane::new(0.3, -0.2, 1.2).unwrap();
        let (lx, _) = centroid(&m, &p).unwrap();
        let (n20, n11) = (m.mu[2][0] / m.m00, m.mu[1][1] / m.m00);
        let izg = p.a * m.xg + p.b * m.yg + p.c;
        let want = Row::new(
            -izg,
            0.0,
            m.xg * izg + 4.0 * (p.a * n20 + p.b * n11),
            m.xg * m.yg + 4.0 * n11,
            -(1.0 + m.xg * m.xg + 4.0 * n20),
            m.yg,
        );
        assert!((lx - want).amax() < 1e-14, "{lx} vs {want}");
    }

    #[test]
    fn order_six_has_no_interaction() {
        let m = ellipse_like();
        let p = Plane::fronto_parallel(1.0).unwrap();
        assert_eq!(
            central_moment(&m, 3, 3, &p),
            Err(FeatureError::OrderTooHigh { order: 6, max: 6 })
        );
        assert!(central_moment(&m, 4, 1, &p).is_ok());
    }
}
