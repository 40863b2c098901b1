//! The thesis' six features `[xg, yg, a, alpha, sx, sy]` in pixels (eq. 3.5, 3.6; docs/reference.md 3).

use super::interaction::{self, NormalizedMoments, Row};
use super::{FeatureError, Plane};
use crate::vision::{CentralMoments, RawMoments};
use nalgebra::Matrix6;

/// Below this anisotropy `sqrt((mu20 - mu02)^2 + 4 mu11^2) / (mu20 + mu02)`, floating-point
/// central moments give an orientation made of round-off only: alpha is reported undefined.
pub const ALPHA_TOLERANCE: f64 = 1e-12;

/// The thesis' feature vector, in pixels relative to the principal point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ThesisFeatures {
    /// Centroid abscissa `u_g - u0` (pixels).
    pub xg: f64,
    /// Centroid ordinate `v_g - v0` (pixels).
    pub yg: f64,
    /// Area `m00` (pixels).
    pub area: f64,
    /// Orientation `0.5 atan2(2 mu11, mu20 - mu02)` (radians).
    pub alpha: f64,
    /// `sx = 0.1 - (c1 c2 + s1 s2) / M1^(9/4)` (eq. 3.6).
    pub sx: f64,
    /// `sy = (s1 c2 - c1 s2) / M1^(9/4)` (eq. 3.6).
    pub sy: f64,
}

impl ThesisFeatures {
    /// The features of central moments `mu` seen with principal point `(u0, v0)`.
    /// Alpha is undefined when the anisotropy is below [`ALPHA_TOLERANCE`] (round-off level).
    pub fn from_central(mu: &CentralMoments, u0: f64, v0: f64) -> Result<Self, FeatureError> {
        Self::values(mu, u0, v0, ALPHA_TOLERANCE)
    }

    fn values(
        mu: &CentralMoments,
        u0: f64,
        v0: f64,
        alpha_tolerance: f64,
    ) -> Result<Self, FeatureError> {
        if !(mu.m00 > 0.0 && mu.m00.is_finite()) {
            return Err(FeatureError::NoObject);
        }
        let (mu20, mu02, mu11) = (mu.get(2, 0), mu.get(0, 2), mu.get(1, 1));
        let (mu30, mu03, mu21, mu12) = (mu.get(3, 0), mu.get(0, 3), mu.get(2, 1), mu.get(1, 2));
        let m1 = mu20 + mu02;
        if m1 <= 0.0 {
            return Err(FeatureError::ZeroSpread);
        }
        let (c1, s1) = (mu20 - mu02, 2.0 * mu11);
        if c1.hypot(s1) <= alpha_tolerance * m1 && alpha_tolerance > 0.0 {
            return Err(FeatureError::AlphaUndefined);
        }
        let (c2, s2) = (mu03 - 3.0 * mu21, mu30 - 3.0 * mu12);
        let k = m1.powf(2.25);
        let out = Self {
            xg: mu.centroid.0 - u0,
            yg: mu.centroid.1 - v0,
            area: mu.m00,
            alpha: 0.5 * s1.atan2(c1),
            sx: 0.1 - (c1 * c2 + s1 * s2) / k,
            sy: (s1 * c2 - c1 * s2) / k,
        };
        if out.to_array().iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(FeatureError::NotFinite("thesis feature"))
        }
    }

    /// The features of exact raw moments. Alpha is reported undefined exactly when
    /// `mu11 = 0` and `mu20 = mu02` hold in exact integer arithmetic.
    pub fn from_raw(m: &RawMoments, u0: f64, v0: f64) -> Result<Self, FeatureError> {
        let mu = m.central().map_err(|_| FeatureError::NoObject)?;
        Self::exact_degeneracy(m)?;
        // The exact test above decides; floating point must not veto it.
        Self::values(&mu, u0, v0, 0.0)
    }

    /// The exact integer tests of [`ThesisFeatures::from_raw`]: `ZeroSpread` when `M1 = 0` (a
    /// single pixel), `AlphaUndefined` when `mu11 = 0` and `mu20 = mu02`, with no floating point.
    pub fn exact_degeneracy(m: &RawMoments) -> Result<(), FeatureError> {
        // m00^2 mu11 = m00 m11 - m10 m01 and m00^2 (mu20 - mu02) = m00 (m20 - m02) - (m10^2 - m01^2).
        let (m00, m10, m01) = (
            m.get(0, 0) as i128,
            m.get(1, 0) as i128,
            m.get(0, 1) as i128,
        );
        let s11 = m00 * m.get(1, 1) as i128 - m10 * m01;
        let d = m00 * (m.get(2, 0) as i128 - m.get(0, 2) as i128) - (m10 * m10 - m01 * m01);
        // m00^2 M1 = m00 (m20 + m02) - (m10^2 + m01^2): a single pixel has no spread.
        let spread = m00 * (m.get(2, 0) as i128 + m.get(0, 2) as i128) - (m10 * m10 + m01 * m01);
        if spread == 0 {
            return Err(FeatureError::ZeroSpread);
        }
        if s11 == 0 && d == 0 {
            return Err(FeatureError::AlphaUndefined);
        }
        Ok(())
    }

    /// The 6x6 interaction matrix of `[xg, yg, a, alpha, sx, sy]` in pixels (rows in that order,
    /// columns `vx vy vz wx wy wz` of the camera in its own frame, m/s and rad/s), for pixel
    /// central moments `mu`, principal point `(u0, v0)`, focal length `focal_px` (pixels) and
    /// the object plane `1/Z = A x + B y + C` in normalized coordinates.
    ///
    /// Derived from the corrected central-moment rows (Chaumette 2004), not the thesis'
    /// eq. 3.39; alpha by eq. 3.43, `sx, sy` (eq. 3.6) by the chain rule (in place of eq. 3.51).
    /// Errors: every error of [`ThesisFeatures::from_central`], an invalid focal length, a plane
    /// with the centroid behind the camera.
    pub fn interaction(
        mu: &CentralMoments,
        u0: f64,
        v0: f64,
        focal_px: f64,
        plane: &Plane,
    ) -> Result<Matrix6<f64>, FeatureError> {
        Self::from_central(mu, u0, v0)?;
        Self::interaction_in_pixels(mu, u0, v0, focal_px, plane)
    }

    /// [`ThesisFeatures::interaction`] for exact raw moments (alpha decided exactly, as in
    /// [`ThesisFeatures::from_raw`]).
    pub fn interaction_from_raw(
        m: &RawMoments,
        u0: f64,
        v0: f64,
        focal_px: f64,
        plane: &Plane,
    ) -> Result<Matrix6<f64>, FeatureError> {
        Self::from_raw(m, u0, v0)?;
        let mu = m.central().map_err(|_| FeatureError::NoObject)?;
        Self::interaction_in_pixels(&mu, u0, v0, focal_px, plane)
    }

    fn interaction_in_pixels(
        mu: &CentralMoments,
        u0: f64,
        v0: f64,
        focal_px: f64,
        plane: &Plane,
    ) -> Result<Matrix6<f64>, FeatureError> {
        let m = NormalizedMoments::from_pixels(mu, u0, v0, focal_px)?;
        let mut l = Self::interaction_normalized(&m, plane)?;
        // x_pix = f x and a_pix = f^2 a; alpha, sx, sy do not depend on the unit.
        for k in 0..6 {
            l[(0, k)] *= focal_px;
            l[(1, k)] *= focal_px;
            l[(2, k)] *= focal_px * focal_px;
        }
        if l.iter().all(|v| v.is_finite()) {
            Ok(l)
        } else {
            Err(FeatureError::NotFinite("thesis interaction"))
        }
    }

    /// The interaction matrix of the thesis set in normalized units (`xg, yg` normalized,
    /// `a` the normalized area), from normalized moments.
    pub fn interaction_normalized(
        m: &NormalizedMoments,
        plane: &Plane,
    ) -> Result<Matrix6<f64>, FeatureError> {
        let plane = Plane::new(plane.a, plane.b, plane.c)?;
        m.inverse_depth_at_centroid(&plane)?;
        let u = |i: usize, j: usize| m.mu[i][j];
        let l = |i: usize, j: usize| interaction::central_moment(m, i, j, &plane);
        let (mu20, mu02, mu11) = (u(2, 0), u(0, 2), u(1, 1));
        let m1 = mu20 + mu02;
        if m1.is_nan() || m1 <= 0.0 {
            return Err(FeatureError::ZeroSpread);
        }
        let (c1, s1) = (mu20 - mu02, 2.0 * mu11);
        let d = c1 * c1 + s1 * s1;
        if d == 0.0 {
            return Err(FeatureError::AlphaUndefined);
        }
        let (c2, s2) = (u(0, 3) - 3.0 * u(2, 1), u(3, 0) - 3.0 * u(1, 2));
        let (l20, l02, l11) = (l(2, 0)?, l(0, 2)?, l(1, 1)?);
        let (lc1, ls1) = (l20 - l02, l11 * 2.0);
        let lc2 = l(0, 3)? - l(2, 1)? * 3.0;
        let ls2 = l(3, 0)? - l(1, 2)? * 3.0;
        let lm1 = l20 + l02;
        let (lx, ly) = interaction::centroid(m, &plane)?;
        let la = interaction::central_moment(m, 0, 0, &plane)?;
        // eq. 3.43: alpha = 0.5 atan2(s1, c1).
        let lalpha: Row = (lc1 * (-s1) + ls1 * c1) * (0.5 / d);
        // eq. 3.6: sx = 0.1 - Nx / M1^(9/4), sy = Ny / M1^(9/4).
        let k = m1.powf(2.25);
        let (nx, ny) = (c1 * c2 + s1 * s2, s1 * c2 - c1 * s2);
        let lnx = lc1 * c2 + lc2 * c1 + ls1 * s2 + ls2 * s1;
        let lny = ls1 * c2 + lc2 * s1 - lc1 * s2 - ls2 * c1;
        let lsx = -(lnx - lm1 * (2.25 * nx / m1)) / k;
        let lsy = (lny - lm1 * (2.25 * ny / m1)) / k;
        let out = Matrix6::from_rows(&[lx, ly, la, lalpha, lsx, lsy]);
        if out.iter().all(|v| v.is_finite()) {
            Ok(out)
        } else {
            Err(FeatureError::NotFinite("thesis interaction"))
        }
    }

    /// The features as an array in the thesis' order.
    pub fn to_array(&self) -> [f64; 6] {
        [self.xg, self.yg, self.area, self.alpha, self.sx, self.sy]
    }
}
