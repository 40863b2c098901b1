//! Classic point-based IBVS on the object's corners (the thesis' "traditional" method, sec. 4.2):
//! `e = s - s_d` over the corner coordinates (px, relative to the principal point), the 2x6 rows of
//! each corner (docs/reference.md section 1) at the current or the desired pose, `u = -k L^+ e`.
//!
//! The corners come from the mask ([`super::corners`]); they are matched to the taught ones in
//! contour order by the cyclic shift that best aligns the two sets about their centroids. A
//! different corner count (5 found where 4 were taught, Table 5-4) stops the law with
//! [`ControlError::CornerCountMismatch`].

use super::law::{saturate, servo, twist_of};
use super::{ControlConfig, ControlError, JacobianAt, Observation, ServoLaw, Step};
use crate::features::corners::{Pt, detect_corners};
use crate::features::points::interaction as point_interaction;
use nalgebra::{DMatrix, DVector, Vector6};

/// Point-based servoing on the mask's corners.
#[derive(Debug, Clone)]
pub struct PointsLaw {
    cfg: ControlConfig,
    taught: Option<(Vec<Pt>, f64)>,
}

impl PointsLaw {
    /// A law that still has to be taught.
    pub fn new(cfg: ControlConfig) -> Self {
        Self { cfg, taught: None }
    }

    fn corners(&self, obs: &Observation) -> Result<Vec<Pt>, ControlError> {
        obs.check()?;
        let area = obs.moments.area();
        if area < self.cfg.min_area_px {
            return Err(ControlError::ObjectLost {
                area,
                min_area: self.cfg.min_area_px,
            });
        }
        let mask = obs.mask.ok_or_else(|| ControlError::MaskRequired {
            method: "points".to_string(),
        })?;
        let c = obs.camera;
        Ok(detect_corners(mask, self.cfg.corner_tolerance_px)
            .into_iter()
            .map(|(u, v)| (u - c.u0, v - c.v0))
            .collect())
    }
}

/// The current corners reordered to correspond to the taught ones (same count).
fn match_corners(taught: &[Pt], found: &[Pt]) -> Vec<Pt> {
    let n = taught.len();
    let centre = |p: &[Pt]| {
        let k = p.len() as f64;
        p.iter()
            .fold((0.0, 0.0), |a, q| (a.0 + q.0 / k, a.1 + q.1 / k))
    };
    let (tc, fc) = (centre(taught), centre(found));
    let cost = |shift: usize| -> f64 {
        (0..n)
            .map(|i| {
                let f = found[(i + shift) % n];
                let t = taught[i];
                ((f.0 - fc.0) - (t.0 - tc.0)).powi(2) + ((f.1 - fc.1) - (t.1 - tc.1)).powi(2)
            })
            .sum()
    };
    let best = (0..n)
        .min_by(|&a, &b| cost(a).total_cmp(&cost(b)))
        .unwrap_or(0);
    (0..n).map(|i| found[(i + best) % n]).collect()
}

impl ServoLaw for PointsLaw {
    fn name(&self) -> &str {
        "points"
    }

    fn needs_mask(&self) -> bool {
        true
    }

    fn teach(&mut self, obs: &Observation) -> Result<(), ControlError> {
        let c = self.corners(obs)?;
        if c.len() < 3 {
            return Err(ControlError::CornerCountMismatch {
                found: c.len(),
                taught: 0,
            });
        }
        self.taught = Some((c, obs.depth));
        Ok(())
    }

    fn step(&mut self, obs: &Observation) -> Result<Step, ControlError> {
        let (taught, z_d) = self.taught.clone().ok_or(ControlError::NotTaught)?;
        let found = self.corners(obs)?;
        if found.len() != taught.len() {
            return Err(ControlError::CornerCountMismatch {
                found: found.len(),
                taught: taught.len(),
            });
        }
        let cur = match_corners(&taught, &found);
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
        };
        if errors
            .iter()
            .all(|x| x.abs() <= self.cfg.thresholds.points_px)
        {
            return Ok(common(Vector6::zeros(), true));
        }
        let (pts, z) = match self.cfg.points_jacobian {
            JacobianAt::Current => (&cur, obs.depth),
            JacobianAt::Desired => (&taught, z_d),
        };
        let n = pts.len();
        let mut j = DMatrix::zeros(2 * n, 6);
        for (k, p) in pts.iter().enumerate() {
            let r = point_interaction(p.0, p.1, obs.camera.focal, z)?;
            for c in 0..6 {
                j[(2 * k, c)] = r[(0, c)];
                j[(2 * k + 1, c)] = r[(1, c)];
            }
        }
        let u = servo("points", &j, &e, self.cfg.gains.points, self.cfg.damping)?;
        let twist = saturate(
            twist_of(&u),
            self.cfg.max_linear_speed,
            self.cfg.max_angular_speed,
        );
        Ok(common(twist, false))
    }
}
