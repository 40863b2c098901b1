//! What every servo law shares: the observation it is given, the step it returns, the
//! `ServoLaw` trait, and the law `u = -k J^+ e` itself (eq. 4.1) with its safety checks.
//!
//! Sign convention, used by every law: `e = s - s_d` and `ds/dt = J u`, so `u = -k J^+ e` gives
//! `de/dt = -k J J^+ e`. `J J^+` is an orthogonal projector, hence
//! `d|e|^2/dt = -2k |J J^+ e|^2 <= 0`: the error norm never grows (to first order), and it decays
//! as `exp(-k t)` when `J` has full row rank.

use super::ControlError;
use crate::vision::RawMoments;
use image::GrayImage;
use nalgebra::{DMatrix, DVector, Vector6};

/// The controller's belief about the camera (pixels). It may differ from the true camera.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraModel {
    /// Focal length (px).
    pub focal: f64,
    /// Principal point column (px).
    pub u0: f64,
    /// Principal point row (px).
    pub v0: f64,
}

impl CameraModel {
    /// Rejects a non-finite or non-positive focal length and a non-finite principal point.
    pub fn check(&self) -> Result<(), ControlError> {
        if !(self.focal.is_finite() && self.focal > 0.0) {
            return Err(ControlError::InvalidCamera {
                reason: format!("focal length {} px must be finite and > 0", self.focal),
            });
        }
        if !(self.u0.is_finite() && self.v0.is_finite()) {
            return Err(ControlError::InvalidCamera {
                reason: format!("principal point ({}, {}) must be finite", self.u0, self.v0),
            });
        }
        Ok(())
    }
}

/// One frame as the control law sees it.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Exact raw moments of the object mask.
    pub moments: &'a RawMoments,
    /// The object mask (needed by the point law's corner detector only).
    pub mask: Option<&'a GrayImage>,
    /// The controller's camera model.
    pub camera: CameraModel,
    /// Depth estimate (m), e.g. thesis eq. 3.54.
    pub depth: f64,
}

impl Observation<'_> {
    /// Checks the camera model and the depth estimate.
    pub fn check(&self) -> Result<(), ControlError> {
        self.camera.check()?;
        if !(self.depth.is_finite() && self.depth > 0.0) {
            return Err(ControlError::InvalidDepth { depth: self.depth });
        }
        Ok(())
    }
}

/// What one control step produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Camera twist `(vx, vy, vz, wx, wy, wz)` in the camera frame (m/s, rad/s). Zero once converged.
    pub twist: Vector6<f64>,
    /// Active stage (the thesis law: 2, 3 or 4; single-stage laws: 1... see each law).
    pub stage: u8,
    /// The law's full feature vector at this frame (thesis: `xg, yg, a, alpha, sx, sy`).
    pub features: Vec<f64>,
    /// The desired values of the same features.
    pub desired: Vec<f64>,
    /// `features - desired` (angles wrapped).
    pub errors: Vec<f64>,
    /// Norm of the error the active stage regulates (what its switch rule tests).
    pub error_norm: f64,
    /// The final stage's rule holds: the task is done and the twist is zero.
    pub converged: bool,
    /// This step switched stage (the twist is already the new stage's).
    pub switched: bool,
    /// The image points (px) a point law used, in its taught order; `None` for moment laws.
    pub corners: Option<Vec<(f64, f64)>>,
}

/// A visual servo law: taught once at the desired pose, then stepped once per frame.
pub trait ServoLaw: Send {
    /// The method's name (`thesis`, `tahri`, `points`, `points-ideal`).
    fn name(&self) -> &str;
    /// Records the desired features from the view at the taught pose (stage 1). Returns the
    /// image points (px) a point law recorded; `None` for moment laws.
    fn teach(&mut self, obs: &Observation) -> Result<Option<Vec<(f64, f64)>>, ControlError>;
    /// One control step on the current view.
    fn step(&mut self, obs: &Observation) -> Result<Step, ControlError>;
    /// Whether the law needs the object mask in its observations (not only the moments).
    fn needs_mask(&self) -> bool {
        false
    }
}

/// Wraps an angle defined modulo `period` into `(-period/2, period/2]`
/// (alpha is defined modulo pi, so its error must be wrapped before it drives the law).
pub fn wrap_angle(a: f64, period: f64) -> f64 {
    let half = 0.5 * period;
    let r = (a + half).rem_euclid(period) - half;
    if r <= -half { r + period } else { r }
}

/// Fails with `NonFinite` naming `what` if any value is not finite.
pub fn ensure_finite(what: &str, values: &[f64]) -> Result<(), ControlError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFinite {
            what: what.to_string(),
        })
    }
}

/// Smallest singular value over the largest, below which a Jacobian is called singular.
pub const SINGULAR_RATIO: f64 = 1e-9;

/// `u = -k J^+ e` (eq. 4.1) for a `rows x n` Jacobian.
///
/// When `J` has no more rows than columns, each row is first scaled to unit norm (rows mix
/// pixels, pixel^2 and dimensionless features): with full row rank the result is unchanged, and
/// the rank test and the damping become independent of units. A tall `J` (points) is used as is,
/// so that `|e|` itself is what descends. `damping` > 0 gives the damped pseudo-inverse `J^T (J J^T + l^2 I)^-1`.
pub fn servo(
    stage: &str,
    jacobian: &DMatrix<f64>,
    error: &DVector<f64>,
    gain: f64,
    damping: f64,
) -> Result<DVector<f64>, ControlError> {
    ensure_finite(&format!("{stage} interaction matrix"), jacobian.as_slice())?;
    ensure_finite(&format!("{stage} feature error"), error.as_slice())?;
    let mut j = jacobian.clone();
    let mut e = error.clone();
    let rows = if j.nrows() <= j.ncols() { j.nrows() } else { 0 };
    for r in 0..rows {
        let n = j.row(r).norm();
        if n == 0.0 {
            return Err(ControlError::SingularJacobian {
                stage: stage.to_string(),
                ratio: 0.0,
            });
        }
        j.row_mut(r).scale_mut(1.0 / n);
        e[r] /= n;
    }
    let svd = j.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let smin = svd.singular_values.min();
    let ratio = if smax > 0.0 { smin / smax } else { 0.0 };
    if ratio < SINGULAR_RATIO && damping == 0.0 {
        return Err(ControlError::SingularJacobian {
            stage: stage.to_string(),
            ratio,
        });
    }
    let (Some(uu), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(ControlError::NonFinite {
            what: format!("{stage} singular value decomposition"),
        });
    };
    // J^+ = V diag(s / (s^2 + l^2)) U^T.
    let l2 = damping * damping;
    let coeff = uu.transpose() * &e;
    let mut scaled = coeff.clone();
    for (i, s) in svd.singular_values.iter().enumerate() {
        scaled[i] = if l2 > 0.0 {
            coeff[i] * s / (s * s + l2)
        } else {
            coeff[i] / s
        };
    }
    let u = vt.transpose() * scaled * (-gain);
    ensure_finite(&format!("{stage} twist"), u.as_slice())?;
    Ok(u)
}

/// Scales a twist down as a whole (keeping its direction, hence the descent) so that
/// `|v| <= max_linear` and `|w| <= max_angular`.
pub fn saturate(twist: Vector6<f64>, max_linear: f64, max_angular: f64) -> Vector6<f64> {
    let v = twist.fixed_rows::<3>(0).norm();
    let w = twist.fixed_rows::<3>(3).norm();
    let mut s: f64 = 1.0;
    if v > max_linear {
        s = s.min(max_linear / v);
    }
    if w > max_angular {
        s = s.min(max_angular / w);
    }
    twist * s
}

/// Puts the `vx, vy, vz` (and, for a 6-vector, the rotation) of a solution into a 6-twist.
pub fn twist_of(u: &DVector<f64>) -> Vector6<f64> {
    let mut t = Vector6::zeros();
    for i in 0..u.len().min(6) {
        t[i] = u[i];
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        let pi = std::f64::consts::PI;
        assert!((wrap_angle(0.75 * pi, pi) + 0.25 * pi).abs() < 1e-12);
        assert!((wrap_angle(-0.75 * pi, pi) - 0.25 * pi).abs() < 1e-12);
        assert!((wrap_angle(0.5 * pi, pi) - 0.5 * pi).abs() < 1e-12);
        assert!((wrap_angle(-0.5 * pi, pi) - 0.5 * pi).abs() < 1e-12);
        assert!((wrap_angle(0.1, pi) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn servo_gives_exponential_decrease_eq_4_1() {
        // Full row rank 3x6: J u = -k e exactly.
        let j = DMatrix::from_row_slice(
            3,
            6,
            &[
                1.0, 2.0, 0.0, 0.0, 3.0, 1.0, 0.0, 1e5, 2e5, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.3,
                0.0, 0.2,
            ],
        );
        let e = DVector::from_row_slice(&[1.0, -2.0, 0.5]);
        let u = servo("test", &j, &e, 0.5, 0.0).unwrap();
        let de = &j * &u;
        for i in 0..3 {
            assert!((de[i] + 0.5 * e[i]).abs() < 1e-9 * (1.0 + e[i].abs()));
        }
    }

    #[test]
    fn servo_rejects_rank_loss_and_nan() {
        let j = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 2.0, 4.0, 6.0]);
        let e = DVector::from_row_slice(&[1.0, 1.0]);
        assert!(matches!(
            servo("t", &j, &e, 1.0, 0.0),
            Err(ControlError::SingularJacobian { .. })
        ));
        let jn = DMatrix::from_row_slice(1, 3, &[1.0, f64::NAN, 0.0]);
        assert!(matches!(
            servo("t", &jn, &DVector::from_row_slice(&[1.0]), 1.0, 0.0),
            Err(ControlError::NonFinite { .. })
        ));
        let u = servo("t", &j, &e, 1.0, 0.1).unwrap();
        assert!(u.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn saturate_keeps_direction() {
        let t = Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 4.0);
        let s = saturate(t, 0.5, 1.0);
        assert!((s[5] - 1.0).abs() < 1e-12 && (s[0] - 0.25).abs() < 1e-12);
    }
}
