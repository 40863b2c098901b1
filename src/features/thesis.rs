//! The thesis' six features `[xg, yg, a, alpha, sx, sy]` in pixels (eq. 3.5, 3.6; REFERENCE.md 3).

use super::FeatureError;
use crate::vision::{CentralMoments, RawMoments};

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
    pub fn from_central(mu: &CentralMoments, u0: f64, v0: f64) -> Result<Self, FeatureError> {
        if mu.m00 <= 0.0 {
            return Err(FeatureError::NoObject);
        }
        let (mu20, mu02, mu11) = (mu.get(2, 0), mu.get(0, 2), mu.get(1, 1));
        let (mu30, mu03, mu21, mu12) = (mu.get(3, 0), mu.get(0, 3), mu.get(2, 1), mu.get(1, 2));
        let m1 = mu20 + mu02;
        if m1 <= 0.0 {
            return Err(FeatureError::ZeroSpread);
        }
        let (c1, s1) = (mu20 - mu02, 2.0 * mu11);
        let (c2, s2) = (mu03 - 3.0 * mu21, mu30 - 3.0 * mu12);
        let k = m1.powf(2.25);
        Ok(Self {
            xg: mu.centroid.0 - u0,
            yg: mu.centroid.1 - v0,
            area: mu.m00,
            alpha: 0.5 * s1.atan2(c1),
            sx: 0.1 - (c1 * c2 + s1 * s2) / k,
            sy: (s1 * c2 - c1 * s2) / k,
        })
    }

    /// The features of exact raw moments. Alpha is reported undefined exactly when
    /// `mu11 = 0` and `mu20 = mu02` hold in exact integer arithmetic.
    pub fn from_raw(m: &RawMoments, u0: f64, v0: f64) -> Result<Self, FeatureError> {
        let mu = m.central().map_err(|_| FeatureError::NoObject)?;
        // m00^2 mu11 = m00 m11 - m10 m01 and m00^2 (mu20 - mu02) = m00 (m20 - m02) - (m10^2 - m01^2).
        let (m00, m10, m01) = (
            m.get(0, 0) as i128,
            m.get(1, 0) as i128,
            m.get(0, 1) as i128,
        );
        let s11 = m00 * m.get(1, 1) as i128 - m10 * m01;
        let d = m00 * (m.get(2, 0) as i128 - m.get(0, 2) as i128) - (m10 * m10 - m01 * m01);
        if s11 == 0 && d == 0 {
            return Err(FeatureError::AlphaUndefined);
        }
        Self::from_central(&mu, u0, v0)
    }

    /// The features as an array in the thesis' order.
    pub fn to_array(&self) -> [f64; 6] {
        [self.xg, self.yg, self.area, self.alpha, self.sx, self.sy]
    }
}
