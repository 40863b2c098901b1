//! The planar object model `1/Z = A x + B y + C` in normalized image coordinates
//! (Chaumette 2004; docs/reference.md section 3).

use super::FeatureError;

/// Plane of the object seen by the camera, `1/Z = a x + b y + c` with `x = X/Z, y = Y/Z`
/// normalized (metres per metre), `Z` in metres. Fronto-parallel at depth `Z`: `a = b = 0, c = 1/Z`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plane {
    /// `A` (1/m).
    pub a: f64,
    /// `B` (1/m).
    pub b: f64,
    /// `C` (1/m).
    pub c: f64,
}

impl Plane {
    /// A checked plane: every coefficient finite.
    pub fn new(a: f64, b: f64, c: f64) -> Result<Self, FeatureError> {
        if a.is_finite() && b.is_finite() && c.is_finite() {
            Ok(Self { a, b, c })
        } else {
            Err(FeatureError::InvalidPlane { a, b, c })
        }
    }

    /// The plane parallel to the image at depth `z` (metres, > 0): `1/Z = 1/z`.
    ///
    /// ```
    /// let p = ibvs::features::Plane::fronto_parallel(0.5).unwrap();
    /// assert_eq!((p.a, p.b, p.c), (0.0, 0.0, 2.0));
    /// ```
    pub fn fronto_parallel(z: f64) -> Result<Self, FeatureError> {
        if !(z.is_finite() && z > 0.0) {
            return Err(FeatureError::InvalidDepth(z));
        }
        Ok(Self {
            a: 0.0,
            b: 0.0,
            c: 1.0 / z,
        })
    }

    /// The plane `n . P = d` of camera-frame points `P` (`n` any non-zero normal, `d` the
    /// signed distance times `|n|`): `1/Z = (n_x x + n_y y + n_z) / d`.
    pub fn from_normal_offset(n: [f64; 3], d: f64) -> Result<Self, FeatureError> {
        if d == 0.0 {
            // The plane passes through the optical centre: it is seen edge-on.
            return Err(FeatureError::InvalidDepth(0.0));
        }
        Self::new(n[0] / d, n[1] / d, n[2] / d)
    }

    /// `1/Z` of the plane at the normalized image point `(x, y)`.
    pub fn inverse_depth(&self, x: f64, y: f64) -> f64 {
        self.a * x + self.b * y + self.c
    }
}
