//! Tahri and Chaumette's single-stage moment law (ViSP `vpFeatureMomentCommon` features):
//! `s = (xn, yn, an, alpha, r1, r2)` with `r1, r2 = Sx, Sy` for a symmetric object or `C4, C6`
//! otherwise, `u = -lambda L^+ e` with `e = s - s_d`. `L` is that of a fronto-parallel plane at
//! the current view and depth estimate, at the taught view, or the mean of the two
//! (`tahri_jacobian`, ViSP's `vpServo` CURRENT, DESIRED, MEAN); `lambda` is constant or adaptive
//! (`tahri_adaptive`, ViSP's `vpAdaptiveGain`). The law converges when the errors of
//! `xn, yn, an` are within `thresholds.tahri` (m) and those of `alpha` and the tilt pair within
//! `thresholds.tahri_angle`.

use super::law::{ensure_finite, saturate, servo, twist_of, wrap_angle};
use super::points::choose_matrix;
use super::sequencer::central_of;
use super::{ControlError, JacobianAt, Observation, ServoLaw, Step, TahriSettings};
use crate::features::{NormalizedMoments, Plane, TahriFeatures, TahriPair, TahriReference};
use nalgebra::{DMatrix, DVector, Vector6};
use std::f64::consts::PI;

/// The Tahri-Chaumette law. [`Step::stage`] is always 1.
#[derive(Debug, Clone)]
pub struct TahriLaw {
    cfg: TahriSettings,
    taught: Option<(TahriReference, [f64; 6], DMatrix<f64>)>,
}

impl TahriLaw {
    /// A law that still has to be taught.
    pub fn new(cfg: TahriSettings) -> Self {
        Self { cfg, taught: None }
    }

    fn moments(&self, obs: &Observation) -> Result<NormalizedMoments, ControlError> {
        obs.check()?;
        let mu = central_of(obs)?;
        let c = obs.camera;
        Ok(NormalizedMoments::from_pixels(&mu, c.u0, c.v0, c.focal)?)
    }
}

impl ServoLaw for TahriLaw {
    fn name(&self) -> &str {
        "tahri"
    }

    fn teach(&mut self, obs: &Observation) -> Result<Option<Vec<(f64, f64)>>, ControlError> {
        let nm = self.moments(obs)?;
        let reference = TahriReference::of_desired(&nm, obs.depth)?;
        let s = TahriFeatures::from_moments(&nm, &reference)?.to_array();
        ensure_finite("desired Tahri features", &s)?;
        // Rank at the goal: a law that cannot move from the goal's neighbourhood is useless.
        let l = TahriFeatures::interaction(&nm, &reference, &Plane::fronto_parallel(obs.depth)?)?;
        let l = DMatrix::from_fn(6, 6, |r, c| l[(r, c)]);
        servo("tahri (desired pose)", &l, &DVector::zeros(6), 1.0, 0.0)?;
        self.taught = Some((reference, s, l));
        Ok(None)
    }

    fn step(&mut self, obs: &Observation) -> Result<Step, ControlError> {
        let (reference, desired, at_goal) = self.taught.clone().ok_or(ControlError::NotTaught)?;
        let nm = self.moments(obs)?;
        let f = TahriFeatures::from_moments(&nm, &reference)?;
        let current = f.to_array();
        ensure_finite("Tahri features", &current)?;
        let mut errors: Vec<f64> = current.iter().zip(&desired).map(|(c, d)| c - d).collect();
        // Alpha is defined modulo pi, or modulo 2 pi once third-order moments disambiguate it.
        let period = if f.pair == TahriPair::SxSy {
            PI
        } else {
            2.0 * PI
        };
        errors[3] = wrap_angle(errors[3], period);
        let e = DVector::from_column_slice(&errors);
        let mut step = Step {
            twist: Vector6::zeros(),
            stage: 1,
            features: current.to_vec(),
            desired: desired.to_vec(),
            errors: errors.clone(),
            error_norm: e.norm(),
            converged: errors[..3].iter().all(|x| x.abs() <= self.cfg.threshold_m)
                && errors[3..]
                    .iter()
                    .all(|x| x.abs() <= self.cfg.threshold_angle),
            switched: false,
            corners: None,
        };
        if step.converged {
            return Ok(step);
        }
        let current = if self.cfg.jacobian == JacobianAt::Desired {
            at_goal.clone()
        } else {
            let l =
                TahriFeatures::interaction(&nm, &reference, &Plane::fronto_parallel(obs.depth)?)?;
            DMatrix::from_fn(6, 6, |r, c| l[(r, c)])
        };
        let j = choose_matrix(self.cfg.jacobian, &current, &at_goal);
        let gain = self
            .cfg
            .adaptive
            .map_or(self.cfg.gain, |g| g.value(e.amax()));
        let u = servo("tahri", &j, &e, gain, self.cfg.motion.damping)?;
        step.twist = saturate(
            twist_of(&u),
            self.cfg.motion.max_linear_speed,
            self.cfg.motion.max_angular_speed,
        );
        Ok(step)
    }
}
