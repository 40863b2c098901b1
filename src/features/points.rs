//! Image points as features: the classic 2x6 interaction rows (docs/reference.md section 1,
//! thesis eq. 3.15 / 3.27).

use super::FeatureError;
use nalgebra::Matrix2x6;

/// Interaction matrix of an image point at `(x_px, y_px)` pixels relative to the principal
/// point, focal length `focal_px` (pixels), depth `z` (metres):
/// `L_x = [-f/Z, 0, x/Z, x y/f, -(f^2 + x^2)/f, y]`, `L_y = [0, -f/Z, y/Z, (f^2 + y^2)/f, -x y/f, -x]`.
///
/// ```
/// let l = ibvs::features::points::interaction(0.0, 0.0, 800.0, 2.0).unwrap();
/// assert_eq!(l[(0, 0)], -400.0);
/// assert_eq!(l[(1, 3)], 800.0);
/// ```
pub fn interaction(
    x_px: f64,
    y_px: f64,
    focal_px: f64,
    z: f64,
) -> Result<Matrix2x6<f64>, FeatureError> {
    if !(focal_px.is_finite() && focal_px > 0.0) {
        return Err(FeatureError::InvalidFocal(focal_px));
    }
    if !(z.is_finite() && z > 0.0) {
        return Err(FeatureError::InvalidDepth(z));
    }
    if !(x_px.is_finite() && y_px.is_finite()) {
        return Err(FeatureError::NotFinite("image point"));
    }
    let (x, y, f) = (x_px, y_px, focal_px);
    Ok(Matrix2x6::new(
        -f / z,
        0.0,
        x / z,
        x * y / f,
        -(f * f + x * x) / f,
        y,
        0.0,
        -f / z,
        y / z,
        (f * f + y * y) / f,
        -x * y / f,
        -x,
    ))
}

/// The stacked `2n x 6` interaction matrix of several points `(x_px, y_px, z)`.
pub fn stacked(
    points: &[(f64, f64, f64)],
    focal_px: f64,
) -> Result<nalgebra::DMatrix<f64>, FeatureError> {
    let mut out = nalgebra::DMatrix::zeros(2 * points.len(), 6);
    for (k, &(x, y, z)) in points.iter().enumerate() {
        let l = interaction(x, y, focal_px, z)?;
        out.view_mut((2 * k, 0), (2, 6)).copy_from(&l);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_rows_match_finite_differences_of_projection() {
        // docs/reference.md section 1: dP/dt = -v - w x P, x = f X/Z.
        let (f, p) = (700.0, [0.12, -0.07, 0.9]);
        let proj = |q: [f64; 3]| [f * q[0] / q[2], f * q[1] / q[2]];
        let s = proj(p);
        let l = interaction(s[0], s[1], f, p[2]).unwrap();
        let h = 1e-6;
        for k in 0..6 {
            let mut e = [0.0; 6];
            e[k] = 1.0;
            let (v, w) = ([e[0], e[1], e[2]], [e[3], e[4], e[5]]);
            let dp = [
                -v[0] - (w[1] * p[2] - w[2] * p[1]),
                -v[1] - (w[2] * p[0] - w[0] * p[2]),
                -v[2] - (w[0] * p[1] - w[1] * p[0]),
            ];
            let at = |t: f64| proj([p[0] + t * dp[0], p[1] + t * dp[1], p[2] + t * dp[2]]);
            let (a, b) = (at(h), at(-h));
            for r in 0..2 {
                let fd = (a[r] - b[r]) / (2.0 * h);
                assert!(
                    (fd - l[(r, k)]).abs() <= 1e-6 * l.row(r).amax(),
                    "row {r} col {k}"
                );
            }
        }
    }

    #[test]
    fn invalid_depth_and_focal_are_errors() {
        assert_eq!(
            interaction(1.0, 1.0, 800.0, 0.0),
            Err(FeatureError::InvalidDepth(0.0))
        );
        assert!(matches!(
            interaction(1.0, 1.0, f64::NAN, 1.0),
            Err(FeatureError::InvalidFocal(_))
        ));
    }
}
