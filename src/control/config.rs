//! The control configuration: method, gains, switch thresholds, stage-2 constants, damping.
//!
//! It deserializes with `deny_unknown_fields` (a misspelt key is an error) and
//! [`ControlConfig::validate`] range-checks every value with an error that names the key.

use super::ControlError;
use serde::{Deserialize, Serialize};

/// Which servo law runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The thesis' four-stage sequencer with moment features (ch. 4).
    #[default]
    Thesis,
    /// Tahri and Chaumette's single-stage law with ViSP's moment features.
    Tahri,
    /// Classic point-based IBVS on the target's corners, found in the mask.
    Points,
    /// The same point law on the true projected corners (a simulator knows them): what point
    /// IBVS can do from a start when the corner extraction is perfect.
    #[serde(rename = "points-ideal")]
    PointsIdeal,
}

impl Method {
    /// The name used in configuration files and logs.
    pub fn name(self) -> &'static str {
        match self {
            Method::Thesis => "thesis",
            Method::Tahri => "tahri",
            Method::Points => "points",
            Method::PointsIdeal => "points-ideal",
        }
    }

    /// Every method, in the order reports list them.
    pub const ALL: [Method; 4] = [
        Method::Thesis,
        Method::Tahri,
        Method::Points,
        Method::PointsIdeal,
    ];

    /// The method of a name ([`Method::name`]).
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Where a law evaluates its interaction matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum JacobianAt {
    /// At the current view with the current depth estimate.
    #[default]
    Current,
    /// Once, at the taught view with the taught depth.
    Desired,
    /// The mean of the two, `(L(s) + L(s*)) / 2` (ViSP's `vpServo::MEAN`; Tahri and Chaumette
    /// use it for large motions).
    Mean,
}

/// A gain that grows as the error shrinks, as ViSP's `vpAdaptiveGain`:
/// `lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf`, with `x` the largest absolute
/// error (infinity norm) in the law's own units. `lambda(0) = l0`, `lambda(inf) = linf`,
/// `lambda'(0) = -l0'`. With `l0 = linf` it is the constant gain `l0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveGain {
    /// `lambda(0)`: the gain near the goal (1/s).
    pub at_zero: f64,
    /// `lambda(inf)`: the gain far from it (1/s).
    pub at_infinity: f64,
    /// `l0'`: the slope of `-lambda` at 0 (1/s per error unit).
    pub slope_at_zero: f64,
}

impl AdaptiveGain {
    /// `lambda(x)` for the infinity norm `x` of the error.
    pub fn value(&self, x: f64) -> f64 {
        let span = self.at_zero - self.at_infinity;
        if span.abs() < 1e-12 {
            return self.at_zero;
        }
        span * (-self.slope_at_zero * x / span).exp() + self.at_infinity
    }

    pub(super) fn validate(&self, key: &str) -> Result<(), ControlError> {
        for (k, v) in [("at_zero", self.at_zero), ("at_infinity", self.at_infinity)] {
            check(
                &format!("{key}.{k}"),
                v,
                v > 0.0 && v <= 100.0,
                "a gain must be in (0, 100] (1/s)",
            )?;
        }
        check(
            &format!("{key}.slope_at_zero"),
            self.slope_at_zero,
            self.slope_at_zero >= 0.0,
            "must be >= 0",
        )
    }
}

/// How stage 4 treats the camera's tilt (`wx, wy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Stage4Tilt {
    /// The thesis: `J4^+` over all six columns; the tilt may drift and is not checked.
    Free,
    /// Move with `vx, vy, vz, wz` only, so the tilt left by stage 3 is kept.
    Hold,
    /// Keep regulating `sx, sy` too (on-line 6x6 Jacobian) and end only when they are within
    /// `thresholds.stage4_s`. Far from the goal `sx, sy` can be nearly blind to one tilt
    /// direction, so stage 3 may end still tilted; near the goal the tilt shows again.
    #[default]
    Regulate,
}

/// What stage 3 does about the distance to the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Stage3Depth {
    /// The thesis: `(xg, yg, sx, sy)` only, so the camera turns at whatever distance stage 2
    /// left it.
    Hold,
    /// Also regulate the area `a` in stage 3 (rows `xg, yg, a, sx, sy`), so the camera turns
    /// about the object at the taught distance. From a far start this keeps the arm nearer its
    /// goal configuration (the shoulder swings less) and makes the object larger, which makes
    /// `sx, sy` less noisy. The switch rule (eq. 4.10) is unchanged: it does not look at `a`.
    #[default]
    Approach,
}

/// Proportional gains `k` of `u = -k J^+ e` (1/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gains {
    /// Stage 2 (centring, eq. 4.7).
    pub stage2: f64,
    /// Stage 3 (`xg, yg, sx, sy`, eq. 4.9).
    pub stage3: f64,
    /// Stage 4 (`xg, yg, a, alpha`, eq. 4.11).
    pub stage4: f64,
    /// The Tahri-Chaumette law.
    pub tahri: f64,
    /// The point-based law.
    pub points: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            stage2: 0.8,
            stage3: 0.8,
            stage4: 0.8,
            tahri: 0.8,
            points: 0.8,
        }
    }
}

/// Switch and convergence thresholds. The thesis compares the norm of a mixed-unit error with
/// one number (eq. 4.8, 4.10, 4.12); here stages 3 and 4 use one tolerance per feature unit, and a
/// stage ends when every error is within its tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Thresholds {
    /// Stage 2 ends when `|e2|` (norm of the six point errors, px) is at most this (eq. 4.8).
    pub stage2_px: f64,
    /// Stage 3 ends when `|e_xg|, |e_yg|` are at most this (px) ...
    pub stage3_centroid_px: f64,
    /// ... and `|e_sx|, |e_sy|` are at most this (eq. 4.10).
    pub stage3_s: f64,
    /// Stage 4 ends when `|e_xg|, |e_yg|` are at most this (px) ...
    pub stage4_centroid_px: f64,
    /// ... `|e_a| / a_d` is at most this ...
    pub stage4_area_rel: f64,
    /// ... and `|e_alpha|` is at most this (degrees, eq. 4.12).
    pub stage4_alpha_deg: f64,
    /// With `stage4_tilt = "regulate"`, stage 4 also needs `|e_sx|, |e_sy|` at most this.
    /// It may be tighter than `stage3_s`: near the goal the object is large and `sx, sy` are
    /// measured better than during stage 3.
    pub stage4_s: f64,
    /// The Tahri law converges when the errors of `xn, yn, an` (m) are at most this ...
    pub tahri: f64,
    /// ... and those of `alpha` (rad) and of the two tilt features (dimensionless) at most this.
    pub tahri_angle: f64,
    /// The point law converges when every corner error is at most this (px).
    pub points_px: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            stage2_px: 3.0,
            stage3_centroid_px: 1.0,
            stage3_s: 1e-4,
            stage4_centroid_px: 0.5,
            stage4_area_rel: 2e-3,
            stage4_alpha_deg: 0.1,
            stage4_s: 1e-4,
            tahri: 5e-4,
            tahri_angle: 2e-3,
            points_px: 0.5,
        }
    }
}

/// Everything a control law needs besides the observations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Which law.
    pub method: Method,
    /// Proportional gains.
    pub gains: Gains,
    /// Switch and convergence thresholds.
    pub thresholds: Thresholds,
    /// Stage-2 constant `con1` (px): the reference point `G + (c1, c1)`.
    pub c1: f64,
    /// Stage-2 constant `con2` (px): the reference point `G + (c2, -c2)`.
    pub c2: f64,
    /// Damping `lambda` of the pseudo-inverse `J^T (J J^T + lambda^2 I)^-1` on the row-normalized
    /// Jacobian (0 = plain pseudo-inverse).
    pub damping: f64,
    /// Largest translational speed (m/s); a larger twist is scaled down as a whole.
    pub max_linear_speed: f64,
    /// Largest rotational speed (rad/s); a larger twist is scaled down as a whole.
    pub max_angular_speed: f64,
    /// Fewer object pixels than this is "object lost".
    pub min_area_px: u64,
    /// Interaction matrix of the point law.
    pub points_jacobian: JacobianAt,
    /// Interaction matrix of the Tahri-Chaumette law.
    pub tahri_jacobian: JacobianAt,
    /// Adaptive gain of the Tahri-Chaumette law (replaces `gains.tahri` when set).
    pub tahri_adaptive: Option<AdaptiveGain>,
    /// Adaptive gain of the point law (replaces `gains.points` when set); its `x` is in px.
    pub points_adaptive: Option<AdaptiveGain>,
    /// Interaction matrix of stage 3: the thesis' constant one of the desired pose (eq. 4.9), or
    /// the current view's (fronto-parallel at the depth estimate).
    pub stage3_jacobian: JacobianAt,
    /// Whether stage 3 also regulates the distance (the area).
    pub stage3_depth: Stage3Depth,
    /// What stage 4 does about the tilt that stage 3 has set.
    pub stage4_tilt: Stage4Tilt,
    /// The point law's corner fit: how far (px) a contour point may lie from the fitted
    /// polygon (see `features::corners::explains`).
    pub corner_tolerance_px: f64,
    /// The radius (px) up to which the front end rounds convex corners. Left out, it is the
    /// front end's closing radius (`[vision] radius`), which is what rounds them.
    pub corner_rounding_px: Option<f64>,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            method: Method::Thesis,
            gains: Gains::default(),
            thresholds: Thresholds::default(),
            c1: 5.0,
            c2: 10.0,
            damping: 0.0,
            max_linear_speed: 0.25,
            max_angular_speed: 1.0,
            min_area_px: 50,
            points_jacobian: JacobianAt::Desired,
            tahri_jacobian: JacobianAt::Desired,
            tahri_adaptive: None,
            points_adaptive: Some(AdaptiveGain {
                at_zero: 2.0,
                at_infinity: 0.8,
                slope_at_zero: 0.05,
            }),
            stage3_jacobian: JacobianAt::Current,
            stage3_depth: Stage3Depth::Approach,
            stage4_tilt: Stage4Tilt::Regulate,
            corner_tolerance_px: 2.5,
            corner_rounding_px: None,
        }
    }
}

pub(super) fn check(key: &str, value: f64, ok: bool, reason: &str) -> Result<(), ControlError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ControlError::Config {
            key: key.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        })
    }
}

impl ControlConfig {
    /// Parses a TOML table (unknown keys are errors) and validates it.
    pub fn from_toml_str(text: &str) -> Result<Self, ControlError> {
        let cfg: Self = toml::from_str(text).map_err(|e| ControlError::Config {
            key: "control".to_string(),
            value: "(table)".to_string(),
            reason: e.message().to_string(),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every value's range, of every law's keys (a study runs one table with each
    /// law); the error names the key (`gains.stage2`, `c1`, ...).
    pub fn validate(&self) -> Result<(), ControlError> {
        self.thesis().validate()?;
        self.tahri().validate()?;
        self.points().validate()?;
        if self.min_area_px < MIN_OBJECT_PIXELS_FLOOR {
            return Err(ControlError::Config {
                key: "min_area_px".to_string(),
                value: self.min_area_px.to_string(),
                reason: format!("must be >= {MIN_OBJECT_PIXELS_FLOOR} pixels"),
            });
        }
        Ok(())
    }
}

/// The smallest `min_area_px` accepted: fewer pixels give no orientation.
pub const MIN_OBJECT_PIXELS_FLOOR: u64 = 3;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_gain_is_visps_formula() {
        // vpAdaptiveGain(4, 0.4, 30): lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf.
        let g = AdaptiveGain {
            at_zero: 4.0,
            at_infinity: 0.4,
            slope_at_zero: 30.0,
        };
        assert!((g.value(0.0) - 4.0).abs() < 1e-12);
        assert!((g.value(1e6) - 0.4).abs() < 1e-12);
        let want = 3.6 * (-30.0 * 0.01 / 3.6f64).exp() + 0.4;
        assert!((g.value(0.01) - want).abs() < 1e-12);
        // lambda'(0) = -l0' (central difference about a tiny x > 0).
        let h = 1e-7;
        let slope = (g.value(2.0 * h) - g.value(0.0)) / (2.0 * h);
        assert!((slope + 30.0).abs() < 1e-4, "{slope}");
        // l0 = linf is the constant gain.
        let c = AdaptiveGain {
            at_zero: 0.8,
            at_infinity: 0.8,
            slope_at_zero: 5.0,
        };
        assert_eq!(c.value(3.0), 0.8);
    }

    #[test]
    fn bad_adaptive_gains_name_the_key() {
        let cfg = ControlConfig {
            tahri_adaptive: Some(AdaptiveGain {
                at_zero: 1.0,
                at_infinity: -1.0,
                slope_at_zero: 1.0,
            }),
            ..ControlConfig::default()
        };
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains("tahri_adaptive.at_infinity"), "{e}");
        let t = ControlConfig::from_toml_str(
            "tahri_jacobian = \"mean\"\npoints_adaptive = { at_zero = 3.0, at_infinity = 1.0, slope_at_zero = 0.1 }",
        )
        .unwrap();
        assert_eq!(t.tahri_jacobian, JacobianAt::Mean);
        assert_eq!(t.points_adaptive.unwrap().at_zero, 3.0);
    }
}
