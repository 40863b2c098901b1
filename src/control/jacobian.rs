//! Interaction rows of the thesis features `xg, yg, a, alpha, sx, sy` (pixels), for a planar
//! object `1/Z = A x + B y + C` in normalized coordinates (REFERENCE.md section 3).
//!
//! Built from Chaumette 2004's centred-moment matrix (not the thesis' wrong eq. 3.39), the
//! centroid and area rows (thesis 3.32, 3.35), alpha's row (3.43) and the chain rule for
//! `sx, sy` (3.51 derived again). Columns are `vx vy vz wx wy wz` of the camera in its own frame.

use super::{CameraModel, ControlError};
use crate::features::ThesisFeatures;
use crate::vision::CentralMoments;
use nalgebra::{Matrix6, RowVector6};

/// A plane `1/Z = a x + b y + c` in normalized image coordinates (`c = 1/Z` on the optical axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Coefficient of `x`.
    pub a: f64,
    /// Coefficient of `y`.
    pub b: f64,
    /// Inverse depth on the optical axis (1/m).
    pub c: f64,
}

impl Plane {
    /// A plane parallel to the image at depth `z` (m).
    pub fn fronto_parallel(z: f64) -> Self {
        Self {
            a: 0.0,
            b: 0.0,
            c: 1.0 / z,
        }
    }
}

/// Normalized central moments `mu_ij / f^(i+j+2)` with the normalized centroid.
struct Normalized {
    mu: [[f64; 7]; 7],
    xg: f64,
    yg: f64,
    a: f64,
}

impl Normalized {
    fn new(mu: &CentralMoments, cam: &CameraModel) -> Self {
        let mut out = [[0.0; 7]; 7];
        for i in 0..7 {
            for j in 0..7 - i {
                out[i][j] = mu.get(i, j) / cam.focal.powi((i + j + 2) as i32);
            }
        }
        Self {
            mu: out,
            xg: (mu.centroid.0 - cam.u0) / cam.focal,
            yg: (mu.centroid.1 - cam.v0) / cam.focal,
            a: mu.m00 / (cam.focal * cam.focal),
        }
    }

    /// `mu_ij`, with 0 for negative indices or orders above 6.
    fn m(&self, i: i64, j: i64) -> f64 {
        if i < 0 || j < 0 || i + j > 6 {
            0.0
        } else {
            self.mu[i as usize][j as usize]
        }
    }

    fn n(&self, i: i64, j: i64) -> f64 {
        self.m(i, j) / self.a
    }

    /// Chaumette 2004's interaction row of `mu_ij` (REFERENCE.md section 3).
    fn mu_row(&self, i: i64, j: i64, p: &Plane) -> RowVector6<f64> {
        let (fi, fj) = (i as f64, j as f64);
        let (xg, yg) = (self.xg, self.yg);
        let (n11, n20, n02) = (self.n(1, 1), self.n(2, 0), self.n(0, 2));
        let wx = (fi + fj + 3.0) * self.m(i, j + 1)
            + fi * xg * self.m(i - 1, j + 1)
            + (fi + 2.0 * fj + 3.0) * yg * self.m(i, j)
            - 4.0 * fi * n11 * self.m(i - 1, j)
            - 4.0 * fj * n02 * self.m(i, j - 1);
        let wy = -(fi + fj + 3.0) * self.m(i + 1, j)
            - (2.0 * fi + fj + 3.0) * xg * self.m(i, j)
            - fj * yg * self.m(i + 1, j - 1)
            + 4.0 * fi * n20 * self.m(i - 1, j)
            + 4.0 * fj * n11 * self.m(i, j - 1);
        let wz = fi * self.m(i - 1, j + 1) - fj * self.m(i + 1, j - 1);
        let vx = -(fi + 1.0) * p.a * self.m(i, j) - fi * p.b * self.m(i - 1, j + 1);
        let vy = -fj * p.a * self.m(i + 1, j - 1) - (fj + 1.0) * p.b * self.m(i, j);
        let vz = -p.a * wy + p.b * wx + (fi + fj + 2.0) * p.c * self.m(i, j);
        RowVector6::new(vx, vy, vz, wx, wy, wz)
    }
}

/// The thesis features at this view and their 6x6 interaction matrix in pixels
/// (rows `xg, yg, a, alpha, sx, sy`).
pub fn thesis_interaction(
    mu: &CentralMoments,
    cam: &CameraModel,
    plane: &Plane,
) -> Result<(ThesisFeatures, Matrix6<f64>), ControlError> {
    let s = ThesisFeatures::from_central(mu, cam.u0, cam.v0)?;
    let q = Normalized::new(mu, cam);
    let (xg, yg, a) = (q.xg, q.yg, q.a);
    let (n20, n02, n11) = (q.n(2, 0), q.n(0, 2), q.n(1, 1));
    let inv_zg = plane.a * xg + plane.b * yg + plane.c;
    // Chaumette 2004 eq. (15)-(17): area and centroid rows, normalized units.
    let l_a = RowVector6::new(
        -a * plane.a,
        -a * plane.b,
        a * (3.0 * inv_zg - plane.c),
        3.0 * a * yg,
        -3.0 * a * xg,
        0.0,
    );
    let l_xg = RowVector6::new(
        -inv_zg,
        0.0,
        xg * inv_zg + 4.0 * (plane.a * n20 + plane.b * n11),
        xg * yg + 4.0 * n11,
        -(1.0 + xg * xg + 4.0 * n20),
        yg,
    );
    let l_yg = RowVector6::new(
        0.0,
        -inv_zg,
        yg * inv_zg + 4.0 * (plane.a * n11 + plane.b * n02),
        1.0 + yg * yg + 4.0 * n02,
        -xg * yg - 4.0 * n11,
        -xg,
    );
    let (m20, m02, m11) = (q.m(2, 0), q.m(0, 2), q.m(1, 1));
    let (m30, m03, m21, m12) = (q.m(3, 0), q.m(0, 3), q.m(2, 1), q.m(1, 2));
    let (l20, l02, l11) = (
        q.mu_row(2, 0, plane),
        q.mu_row(0, 2, plane),
        q.mu_row(1, 1, plane),
    );
    let (l30, l03) = (q.mu_row(3, 0, plane), q.mu_row(0, 3, plane));
    let (l21, l12) = (q.mu_row(2, 1, plane), q.mu_row(1, 2, plane));
    let (c1, s1) = (m20 - m02, 2.0 * m11);
    let (c2, s2) = (m03 - 3.0 * m21, m30 - 3.0 * m12);
    let (lc1, ls1) = (l20 - l02, l11 * 2.0);
    let (lc2, ls2) = (l03 - l21 * 3.0, l30 - l12 * 3.0);
    let m1 = m20 + m02;
    let lm1 = l20 + l02;
    // alpha = 0.5 atan2(s1, c1): eq. 3.43.
    let i1 = c1 * c1 + s1 * s1;
    if i1 <= 0.0 {
        return Err(crate::features::FeatureError::AlphaUndefined.into());
    }
    let l_alpha = (lc1 * (-s1) + ls1 * c1) * (0.5 / i1);
    // sx = 0.1 - N / M1^(9/4), sy = D / M1^(9/4): the chain rule of eq. 3.51, derived again.
    let k = m1.powf(2.25);
    let n = c1 * c2 + s1 * s2;
    let d = s1 * c2 - c1 * s2;
    let ln = lc1 * c2 + lc2 * c1 + ls1 * s2 + ls2 * s1;
    let ld = ls1 * c2 + lc2 * s1 - lc1 * s2 - ls2 * c1;
    let lk_over_k = lm1 * (2.25 / m1);
    let l_sx = -(ln - lk_over_k * n) / k;
    let l_sy = (ld - lk_over_k * d) / k;
    let f = cam.focal;
    let mut j = Matrix6::zeros();
    j.set_row(0, &(l_xg * f));
    j.set_row(1, &(l_yg * f));
    j.set_row(2, &(l_a * (f * f)));
    j.set_row(3, &l_alpha);
    j.set_row(4, &l_sx);
    j.set_row(5, &l_sy);
    super::law::ensure_finite("thesis interaction matrix", j.as_slice())?;
    Ok((s, j))
}

/// Translational part `J_t` of a pixel point's interaction rows at depth `z` (eq. 4.4).
pub fn point_translation(x: f64, y: f64, focal: f64, z: f64) -> [[f64; 3]; 2] {
    [[-focal / z, 0.0, x / z], [0.0, -focal / z, y / z]]
}

/// A pixel point's 2x6 interaction rows at depth `z` (REFERENCE.md section 1, thesis 3.15).
pub fn point_interaction(x: f64, y: f64, focal: f64, z: f64) -> [[f64; 6]; 2] {
    [
        [
            -focal / z,
            0.0,
            x / z,
            x * y / focal,
            -(focal * focal + x * x) / focal,
            y,
        ],
        [
            0.0,
            -focal / z,
            y / z,
            (focal * focal + y * y) / focal,
            -x * y / focal,
            -x,
        ],
    ]
}
