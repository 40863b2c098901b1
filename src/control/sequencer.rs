//! The thesis' four-stage sequence controller (ch. 4, docs/reference.md section 4).
//!
//! 1. Teaching: the features `s_d = (xg, yg, a, alpha, sx, sy)` of the taught view are recorded,
//!    with the taught depth and the stage-3 Jacobian at the desired pose.
//! 2. Centring with translation only: the points `G, G+(c1,c1), G+(c2,-c2)` are driven onto
//!    `C = (0,0), (c1,c1), (c2,-c2)` by `u2 = -k2 [J_t 0]^+ e2` (eq. 4.7).
//! 3. `(xg, yg, sx, sy)` with the constant Jacobian of the desired pose (eq. 4.9), or, by
//!    default, the current view's (see [`ThesisSettings::stage3_jacobian`]: from a far, tilted,
//!    turned start the desired-pose matrix rotates the object out of view). By default the area
//!    is regulated too, so the camera turns at the taught distance
//!    ([`ThesisSettings::stage3_depth`]).
//! 4. `(xg, yg, a, alpha)` with the on-line Jacobian (eq. 4.11); by default `sx, sy` stay
//!    regulated too ([`ThesisSettings::stage4_tilt`]).
//!
//! A stage hands over when its rule holds (eq. 4.8, 4.10, 4.12, see [`ThesisSettings`]); the
//! switch and the new stage's first twist happen in the same step.

use super::law::{ensure_finite, saturate, servo, twist_of, wrap_angle};
use super::{
    CameraModel, ControlError, JacobianAt, Observation, ServoLaw, Stage3Depth, Stage4Tilt, Step,
    ThesisSettings,
};
use crate::features::{Plane, ThesisFeatures, points};
use crate::vision::CentralMoments;
use nalgebra::{DMatrix, DVector, Matrix6, Vector6};
use std::f64::consts::PI;

/// What teaching recorded.
#[derive(Debug, Clone, PartialEq)]
struct Taught {
    desired: [f64; 6],
    depth: f64,
    /// Thesis Jacobian at the desired pose, fronto-parallel at the taught depth (eq. 4.9).
    jacobian: Matrix6<f64>,
}

/// The four-stage sequencer. [`ServoLaw::step`] reports stages 2, 3, 4.
#[derive(Debug, Clone)]
pub struct Sequencer {
    cfg: ThesisSettings,
    taught: Option<Taught>,
    stage: u8,
}

/// Rows of the thesis feature vector each stage regulates.
const STAGE3_ROWS: [usize; 4] = [0, 1, 4, 5];
/// Stage 3 with [`Stage3Depth::Approach`]: the area too.
const STAGE3_APPROACH_ROWS: [usize; 5] = [0, 1, 2, 4, 5];
const STAGE4_ROWS: [usize; 4] = [0, 1, 2, 3];
const ALL_ROWS: [usize; 6] = [0, 1, 2, 3, 4, 5];

impl Sequencer {
    /// A sequencer that still has to be taught.
    pub fn new(cfg: ThesisSettings) -> Self {
        Self {
            cfg,
            taught: None,
            stage: 2,
        }
    }

    /// The feature rows stage 3 regulates ([`ThesisSettings::stage3_depth`]).
    fn stage3_rows(&self) -> &'static [usize] {
        match self.cfg.stage3_depth {
            Stage3Depth::Hold => &STAGE3_ROWS,
            Stage3Depth::Approach => &STAGE3_APPROACH_ROWS,
        }
    }

    /// The active stage (2, 3 or 4).
    pub fn stage(&self) -> u8 {
        self.stage
    }

    /// Teaching from central moments (stage 1). [`ServoLaw::teach`] calls this.
    pub fn teach_central(
        &mut self,
        mu: &CentralMoments,
        camera: CameraModel,
        depth: f64,
    ) -> Result<(), ControlError> {
        check_depth(depth)?;
        camera.check()?;
        let s = ThesisFeatures::from_central(mu, camera.u0, camera.v0)?;
        let jacobian = thesis_jacobian(mu, &camera, depth)?;
        let desired = s.to_array();
        ensure_finite("desired features", &desired)?;
        // The stage-3 matrix is fixed for the whole run: a rank loss here (a square has
        // sx, sy rows of zero) would stop every run later, so say it now.
        let rows = self.stage3_rows();
        let j3 = select_rows(&jacobian, rows);
        servo(
            "stage 3 (desired pose)",
            &j3,
            &DVector::zeros(rows.len()),
            1.0,
            0.0,
        )?;
        self.taught = Some(Taught {
            desired,
            depth,
            jacobian,
        });
        self.stage = 2;
        Ok(())
    }

    /// One step from central moments. `alpha_undefined` is the exact test of
    /// [`ThesisFeatures::from_raw`] (stage 4 needs alpha).
    pub fn step_central(
        &mut self,
        mu: &CentralMoments,
        camera: CameraModel,
        depth: f64,
        alpha_undefined: bool,
    ) -> Result<Step, ControlError> {
        let taught = self.taught.clone().ok_or(ControlError::NotTaught)?;
        check_depth(depth)?;
        camera.check()?;
        let s = ThesisFeatures::from_central(mu, camera.u0, camera.v0)?;
        let current = s.to_array();
        ensure_finite("features", &current)?;
        let desired = taught.desired;
        let mut errors: Vec<f64> = current.iter().zip(&desired).map(|(c, d)| c - d).collect();
        errors[3] = wrap_angle(errors[3], PI);
        let t = self.cfg;
        let [k2, k3, k4] = self.cfg.gains;
        let damping = self.cfg.motion.damping;
        let mut switched = false;
        loop {
            let (u, norm) = match self.stage {
                2 => {
                    let (xg, yg) = (s.xg, s.yg);
                    let e2 = DVector::from_row_slice(&[xg, yg, xg, yg, xg, yg]);
                    let norm = e2.norm();
                    if norm <= t.stage2_px {
                        self.stage = 3;
                        switched = true;
                        continue;
                    }
                    let (c1, c2) = (self.cfg.c1, self.cfg.c2);
                    let mut j = DMatrix::zeros(6, 3);
                    for (p, (x, y)) in [(xg, yg), (xg + c1, yg + c1), (xg + c2, yg - c2)]
                        .into_iter()
                        .enumerate()
                    {
                        // [J_t 0]: the translational columns of the point rows (eq. 4.4).
                        let r = points::interaction(x, y, camera.focal, depth)?;
                        for c in 0..3 {
                            j[(2 * p, c)] = r[(0, c)];
                            j[(2 * p + 1, c)] = r[(1, c)];
                        }
                    }
                    (servo("stage 2", &j, &e2, k2, damping)?, norm)
                }
                3 => {
                    let e3 = DVector::from_iterator(4, STAGE3_ROWS.iter().map(|&r| errors[r]));
                    if stage3_done(&e3, &t) {
                        self.stage = 4;
                        switched = true;
                        continue;
                    }
                    let rows = self.stage3_rows();
                    let e = DVector::from_iterator(rows.len(), rows.iter().map(|&r| errors[r]));
                    let j = match self.cfg.stage3_jacobian {
                        JacobianAt::Desired => select_rows(&taught.jacobian, rows),
                        JacobianAt::Current => {
                            select_rows(&thesis_jacobian(mu, &camera, depth)?, rows)
                        }
                        JacobianAt::Mean => {
                            let cur = select_rows(&thesis_jacobian(mu, &camera, depth)?, rows);
                            (cur + select_rows(&taught.jacobian, rows)) * 0.5
                        }
                    };
                    (servo("stage 3", &j, &e, k3, damping)?, e3.norm())
                }
                _ => {
                    let regulate = self.cfg.stage4_tilt == Stage4Tilt::Regulate;
                    let rows: &[usize] = if regulate { &ALL_ROWS } else { &STAGE4_ROWS };
                    let e4 = DVector::from_iterator(rows.len(), rows.iter().map(|&r| errors[r]));
                    let e_main = DVector::from_iterator(4, STAGE4_ROWS.iter().map(|&r| errors[r]));
                    let tilt_ok = !regulate
                        || (errors[4].abs() <= t.stage4_s && errors[5].abs() <= t.stage4_s);
                    if stage4_done(&e_main, desired[2], &t) && tilt_ok {
                        return Ok(Step {
                            twist: Vector6::zeros(),
                            stage: 4,
                            features: current.to_vec(),
                            desired: desired.to_vec(),
                            errors,
                            error_norm: e4.norm(),
                            converged: true,
                            switched,
                            corners: None,
                        });
                    }
                    if alpha_undefined {
                        return Err(crate::features::FeatureError::AlphaUndefined.into());
                    }
                    let jac = thesis_jacobian(mu, &camera, depth)?;
                    let mut j = select_rows(&jac, rows);
                    if self.cfg.stage4_tilt == Stage4Tilt::Hold {
                        j.column_mut(3).fill(0.0);
                        j.column_mut(4).fill(0.0);
                    }
                    (servo("stage 4", &j, &e4, k4, damping)?, e4.norm())
                }
            };
            let twist = saturate(
                twist_of(&u),
                self.cfg.motion.max_linear_speed,
                self.cfg.motion.max_angular_speed,
            );
            ensure_finite("twist", twist.as_slice())?;
            return Ok(Step {
                twist,
                stage: self.stage,
                features: current.to_vec(),
                desired: desired.to_vec(),
                errors,
                error_norm: norm,
                converged: false,
                switched,
                corners: None,
            });
        }
    }
}

/// The thesis Jacobian for an object plane parallel to the image at `depth`: the thesis'
/// hypothesis once stage 3 has levelled the camera (and at the taught pose).
fn thesis_jacobian(
    mu: &CentralMoments,
    camera: &CameraModel,
    depth: f64,
) -> Result<Matrix6<f64>, ControlError> {
    let plane = Plane::fronto_parallel(depth)?;
    Ok(ThesisFeatures::interaction(
        mu,
        camera.u0,
        camera.v0,
        camera.focal,
        &plane,
    )?)
}

fn check_depth(depth: f64) -> Result<(), ControlError> {
    if depth.is_finite() && depth > 0.0 {
        Ok(())
    } else {
        Err(ControlError::InvalidDepth { depth })
    }
}

fn select_rows(j: &Matrix6<f64>, rows: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), 6, |r, c| j[(rows[r], c)])
}

/// Eq. 4.10 per feature unit: centroid within `stage3_centroid_px`, `sx, sy` within `stage3_s`.
fn stage3_done(e: &DVector<f64>, t: &ThesisSettings) -> bool {
    e[0].abs() <= t.stage3_centroid_px
        && e[1].abs() <= t.stage3_centroid_px
        && e[2].abs() <= t.stage3_s
        && e[3].abs() <= t.stage3_s
}

/// Eq. 4.12 per feature unit: centroid, relative area and alpha each within tolerance.
fn stage4_done(e: &DVector<f64>, area_d: f64, t: &ThesisSettings) -> bool {
    e[0].abs() <= t.stage4_centroid_px
        && e[1].abs() <= t.stage4_centroid_px
        && e[2].abs() <= t.stage4_area_rel * area_d
        && e[3].abs() <= t.stage4_alpha_deg.to_radians()
}

impl ServoLaw for Sequencer {
    fn name(&self) -> &str {
        "thesis"
    }

    fn teach(&mut self, obs: &Observation) -> Result<Option<Vec<(f64, f64)>>, ControlError> {
        obs.check()?;
        let mu = central_of(obs)?;
        // The exact integer test: a taught view whose alpha is undefined cannot be a goal.
        ThesisFeatures::exact_degeneracy(obs.moments)?;
        self.teach_central(&mu, obs.camera, obs.depth)?;
        Ok(None)
    }

    fn step(&mut self, obs: &Observation) -> Result<Step, ControlError> {
        obs.check()?;
        let mu = central_of(obs)?;
        let alpha_undefined = matches!(
            ThesisFeatures::exact_degeneracy(obs.moments),
            Err(crate::features::FeatureError::AlphaUndefined)
        );
        self.step_central(&mu, obs.camera, obs.depth, alpha_undefined)
    }
}

/// Central moments of an observation, or `ObjectLost` for an empty one. (The servo refuses a
/// view under its minimum object size before a law sees it.)
pub(crate) fn central_of(obs: &Observation) -> Result<CentralMoments, ControlError> {
    let area = obs.moments.area();
    let min_area = 1;
    if area < min_area {
        return Err(ControlError::ObjectLost { area, min_area });
    }
    obs.moments
        .central()
        .map_err(|_| ControlError::ObjectLost { area, min_area })
}
