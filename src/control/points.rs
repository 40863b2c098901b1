//! Classic point-based IBVS on the object's corners (the thesis' "traditional" method, sec. 4.2):
//! `e = s - s_d` over the corner coordinates (px, relative to the principal point), the 2x6 rows of
//! each corner (docs/reference.md section 1) at the current view, at the taught one, or their
//! mean (ViSP's `vpServo` CURRENT, DESIRED, MEAN), `u = -lambda L^+ e` with a constant or an
//! adaptive gain.
//!
//! `points` finds the corners in the mask ([`crate::features::corners`]): at teaching, the
//! fewest-corner polygon that explains the object's contour (an object without corners, such as
//! the date core, makes the method [`ControlError::NotApplicable`]); then in every frame the
//! N-gon with the taught `N`. A contour no N-gon explains stops the law with
//! [`ControlError::CornerCountMismatch`] (a corner hidden by an occluder, Table 5-4), or with
//! [`ControlError::CornerOutsideImage`] when the object touches the image border.
//! `points-ideal` is the same law on the true projected corners, which only a simulator knows:
//! the simulator builds it and hands it the corners ([`PointsLaw::teach_on`], [`PointsLaw::step_on`]).
//!
//! Correspondence: the found corners keep the contour's cyclic order; of the `N` cyclic shifts
//! the one whose similarity-aligned error (rotation, scale and translation removed) is smallest
//! is used, and among shifts that tie within 2 % (a symmetric target: a rectangle's half turn)
//! the one with the smallest rotation. It does not depend on the roll.

use super::law::{saturate, servo, twist_of};
use super::{ControlError, JacobianAt, Observation, PointsSettings, ServoLaw, Step};
use crate::features::corners::{CornerError, FitParams, Pt, fit_polygon, polygon_corners};
use crate::features::points::interaction as point_interaction;
use nalgebra::{DMatrix, DVector, Vector6};

/// Point-based servoing on the target's corners.
#[derive(Debug, Clone)]
pub struct PointsLaw {
    cfg: PointsSettings,
    rounding_px: f64,
    name: &'static str,
    taught: Option<(Vec<Pt>, f64)>,
}

impl PointsLaw {
    /// A law on the corners found in the mask, still to be taught. `closing_radius` is the
    /// front end's closing radius (px): it rounds the object's convex corners, so the corner
    /// fit allows that rounding unless [`PointsSettings::corner_rounding_px`] says otherwise.
    pub fn new(cfg: PointsSettings, closing_radius: u32) -> Self {
        Self {
            rounding_px: cfg
                .corner_rounding_px
                .unwrap_or_else(|| f64::from(closing_radius)),
            cfg,
            name: "points",
            taught: None,
        }
    }

    /// The same law under another name (`points-ideal`, which a simulator feeds with the true
    /// corners through [`PointsLaw::teach_on`] and [`PointsLaw::step_on`]).
    pub fn named(mut self, name: &'static str) -> Self {
        self.name = name;
        self
    }

    fn params(&self) -> FitParams {
        FitParams {
            tolerance_px: self.cfg.corner_tolerance_px,
            rounding_px: self.rounding_px,
            ..FitParams::default()
        }
    }

    /// The corners of the view (px from the principal point): the given image points, or those
    /// found in the mask (with `taught = None` the teaching rule, else the taught count's N-gon).
    fn corners(
        &self,
        obs: &Observation,
        given: Option<&[Pt]>,
        taught: Option<usize>,
    ) -> Result<Vec<Pt>, ControlError> {
        obs.check()?;
        let area = obs.moments.area();
        if area == 0 {
            return Err(ControlError::ObjectLost { area, min_area: 1 });
        }
        let c = obs.camera;
        let found = match given {
            Some(points) => points.to_vec(),
            None => {
                let mask = obs.mask.ok_or_else(|| ControlError::MaskRequired {
                    method: self.name().to_string(),
                })?;
                let fit = match taught {
                    None => polygon_corners(mask, &self.params()),
                    Some(n) => fit_polygon(mask, n, &self.params()),
                };
                fit.map_err(|e| match e {
                    CornerError::NoObject => ControlError::ObjectLost {
                        area: 0,
                        min_area: 1,
                    },
                    CornerError::NotPolygonal { reason } => ControlError::NotApplicable {
                        method: self.name().to_string(),
                        reason: format!("the taught object is not a polygon ({reason})"),
                    },
                    CornerError::Unexplained {
                        at_border: true, ..
                    } => ControlError::CornerOutsideImage {
                        taught: taught.unwrap_or(0),
                    },
                    CornerError::Unexplained {
                        explained_by,
                        corners,
                        ..
                    } => ControlError::CornerCountMismatch {
                        found: explained_by.unwrap_or(0),
                        taught: corners,
                    },
                })?
            }
        };
        if let Some(n) = taught
            && found.len() != n
        {
            return Err(ControlError::CornerCountMismatch {
                found: found.len(),
                taught: n,
            });
        }
        Ok(found
            .into_iter()
            .map(|(u, v)| (u - c.u0, v - c.v0))
            .collect())
    }

    /// Teaching on the given image points of the corners (px), instead of those in the mask.
    /// Returns the corners recorded (px).
    pub fn teach_on(
        &mut self,
        obs: &Observation,
        points: Option<&[Pt]>,
    ) -> Result<Option<Vec<Pt>>, ControlError> {
        let c = self.corners(obs, points, None)?;
        if c.len() < 3 {
            return Err(ControlError::NotApplicable {
                method: self.name().to_string(),
                reason: format!("{} corners at the taught view, at least 3 needed", c.len()),
            });
        }
        let cam = obs.camera;
        let shown = c.iter().map(|p| (p.0 + cam.u0, p.1 + cam.v0)).collect();
        self.taught = Some((c, obs.depth));
        Ok(Some(shown))
    }

    /// One step on the given image points of the corners (px), instead of those in the mask.
    pub fn step_on(
        &mut self,
        obs: &Observation,
        points: Option<&[Pt]>,
    ) -> Result<Step, ControlError> {
        let (taught, z_d) = self.taught.clone().ok_or(ControlError::NotTaught)?;
        let found = self.corners(obs, points, Some(taught.len()))?;
        let cur = correspond(&taught, &found);
        let cam = obs.camera;
        let corners = Some(cur.iter().map(|p| (p.0 + cam.u0, p.1 + cam.v0)).collect());
        let features: Vec<f64> = cur.iter().flat_map(|p| [p.0, p.1]).collect();
        let desired: Vec<f64> = taught.iter().flat_map(|p| [p.0, p.1]).collect();
        let errors: Vec<f64> = features.iter().zip(&desired).map(|(a, b)| a - b).collect();
        super::law::ensure_finite("corner features", &features)?;
        let e = DVector::from_column_slice(&errors);
        let norm = e.norm();
        let common = |twist: Vector6<f64>, converged: bool| Step {
            twist,
            stage: 1,
            features: features.clone(),
            desired: desired.clone(),
            errors: errors.clone(),
            error_norm: norm,
            converged,
            switched: false,
            corners: corners.clone(),
        };
        let largest = e.amax();
        if largest <= self.cfg.threshold_px {
            return Ok(common(Vector6::zeros(), true));
        }
        let focal = obs.camera.focal;
        let current = match self.cfg.jacobian {
            JacobianAt::Desired => DMatrix::zeros(0, 0),
            _ => stacked(&cur, focal, obs.depth)?,
        };
        let at_goal = match self.cfg.jacobian {
            JacobianAt::Current => DMatrix::zeros(0, 0),
            _ => stacked(&taught, focal, z_d)?,
        };
        let j = choose_matrix(self.cfg.jacobian, &current, &at_goal);
        let gain = self
            .cfg
            .adaptive
            .map_or(self.cfg.gain, |g| g.value(largest));
        let u = servo(self.name(), &j, &e, gain, self.cfg.motion.damping)?;
        let twist = saturate(
            twist_of(&u),
            self.cfg.motion.max_linear_speed,
            self.cfg.motion.max_angular_speed,
        );
        Ok(common(twist, false))
    }
}

/// The found corners (same count, same cyclic orientation as the taught ones) reordered to
/// correspond to the taught ones: the cyclic shift with the smallest similarity-aligned error,
/// ties (within 2 % of the spread) going to the smallest rotation.
pub fn correspond(taught: &[Pt], found: &[Pt]) -> Vec<Pt> {
    let n = taught.len();
    if n == 0 || found.len() != n {
        return found.to_vec();
    }
    let centred = |p: &[Pt]| -> Vec<Pt> {
        let k = p.len() as f64;
        let c = p
            .iter()
            .fold((0.0, 0.0), |a, q| (a.0 + q.0 / k, a.1 + q.1 / k));
        p.iter().map(|q| (q.0 - c.0, q.1 - c.1)).collect()
    };
    let (t, f) = (centred(taught), centred(found));
    let tt: f64 = t.iter().map(|p| p.0 * p.0 + p.1 * p.1).sum();
    let ff: f64 = f.iter().map(|p| p.0 * p.0 + p.1 * p.1).sum();
    // For shift k: z = sum conj(t_i) f_(i+k); the best similarity f ~ (z / tt) t leaves
    // ff - |z|^2 / tt, and turns by arg z.
    let scored: Vec<(usize, f64, f64)> = (0..n)
        .map(|k| {
            let (mut re, mut im) = (0.0, 0.0);
            for i in 0..n {
                let (a, b) = (t[i], f[(i + k) % n]);
                re += a.0 * b.0 + a.1 * b.1;
                im += a.0 * b.1 - a.1 * b.0;
            }
            let residual = if tt > 0.0 {
                (ff - (re * re + im * im) / tt) / ff.max(f64::MIN_POSITIVE)
            } else {
                0.0
            };
            (k, residual, im.atan2(re).abs())
        })
        .collect();
    let best = scored.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
    let shift = scored
        .iter()
        .filter(|s| s.1 <= best + 0.02)
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .map_or(0, |s| s.0);
    (0..n).map(|i| found[(i + shift) % n]).collect()
}

/// The stacked 2x6 point rows of `pts` at depth `z` (docs/reference.md section 1).
fn stacked(pts: &[Pt], focal: f64, z: f64) -> Result<DMatrix<f64>, ControlError> {
    let mut j = DMatrix::zeros(2 * pts.len(), 6);
    for (k, p) in pts.iter().enumerate() {
        let r = point_interaction(p.0, p.1, focal, z)?;
        for c in 0..6 {
            j[(2 * k, c)] = r[(0, c)];
            j[(2 * k + 1, c)] = r[(1, c)];
        }
    }
    Ok(j)
}

/// The interaction matrix a law uses: at the current view, at the desired one, or their mean
/// (ViSP `vpServo::CURRENT`, `DESIRED`, `MEAN`: `L = (L(s) + L(s*)) / 2`).
pub fn choose_matrix(
    at: JacobianAt,
    current: &DMatrix<f64>,
    desired: &DMatrix<f64>,
) -> DMatrix<f64> {
    match at {
        JacobianAt::Current => current.clone(),
        JacobianAt::Desired => desired.clone(),
        JacobianAt::Mean => (current + desired) * 0.5,
    }
}

impl ServoLaw for PointsLaw {
    fn name(&self) -> &str {
        self.name
    }

    fn needs_mask(&self) -> bool {
        true
    }

    fn teach(&mut self, obs: &Observation) -> Result<Option<Vec<Pt>>, ControlError> {
        self.teach_on(obs, None)
    }

    fn step(&mut self, obs: &Observation) -> Result<Step, ControlError> {
        self.step_on(obs, None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn turned(p: &[Pt], deg: f64, scale: f64, shift: Pt) -> Vec<Pt> {
        let (s, c) = deg.to_radians().sin_cos();
        p.iter()
            .map(|q| {
                (
                    scale * (c * q.0 - s * q.1) + shift.0,
                    scale * (s * q.0 + c * q.1) + shift.1,
                )
            })
            .collect()
    }

    #[test]
    fn correspondence_survives_any_roll() {
        // An irregular quadrilateral (no symmetry): the true correspondence at every roll.
        let t = [(-50.0, -30.0), (60.0, -25.0), (45.0, 35.0), (-40.0, 20.0)];
        for deg in (-180..=180).step_by(10) {
            let f = turned(&t, f64::from(deg), 0.7, (12.0, -40.0));
            for k in 0..4 {
                // The contour may start at any corner.
                let found: Vec<Pt> = (0..4).map(|i| f[(i + k) % 4]).collect();
                let m = correspond(&t, &found);
                for i in 0..4 {
                    assert!(
                        (m[i].0 - f[i].0).abs() < 1e-9 && (m[i].1 - f[i].1).abs() < 1e-9,
                        "roll {deg}, start {k}: {m:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_symmetric_target_takes_the_smaller_rotation() {
        // A rectangle rolled by 150 deg looks the same as rolled by -30 deg: the law turns by
        // 30 deg, not by 150.
        let t = [(-60.0, -40.0), (60.0, -40.0), (60.0, 40.0), (-60.0, 40.0)];
        let f = turned(&t, 150.0, 1.0, (0.0, 0.0));
        let m = correspond(&t, &f);
        // The corner matched to the taught first one is the one rolled by -30 deg from it.
        let want = turned(&t[2..3], 150.0, 1.0, (0.0, 0.0))[0];
        assert!(
            (m[0].0 - want.0).abs() < 1e-9 && (m[0].1 - want.1).abs() < 1e-9,
            "{m:?}"
        );
    }

    #[test]
    fn matrix_choices_are_current_desired_and_their_mean() {
        let cur = DMatrix::from_element(2, 6, 1.0);
        let des = DMatrix::from_element(2, 6, 3.0);
        assert_eq!(choose_matrix(JacobianAt::Current, &cur, &des), cur);
        assert_eq!(choose_matrix(JacobianAt::Desired, &cur, &des), des);
        assert_eq!(
            choose_matrix(JacobianAt::Mean, &cur, &des),
            DMatrix::from_element(2, 6, 2.0)
        );
    }
}
