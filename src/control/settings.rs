//! Each law's own settings, typed: a law is built from its settings and sees nothing else.
//!
//! A scenario's `[control]` table ([`ControlConfig`]) is the flat form people write; it names
//! the method and holds every law's keys so that a study can run one scenario with each law.
//! [`ControlConfig::law`] cuts out the settings of the chosen law. Each settings type validates
//! itself, and its errors name the key as it is written in the `[control]` table.

use super::config::{AdaptiveGain, JacobianAt, Stage3Depth, Stage4Tilt, check};
use super::{ControlConfig, ControlError, Method};

/// What every law does with its twist: damping of the pseudo-inverse and speed limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Damping `lambda` of `J^T (J J^T + lambda^2 I)^-1` on the row-normalized Jacobian (0 =
    /// plain pseudo-inverse). Key `damping`.
    pub damping: f64,
    /// Largest translational speed (m/s); a larger twist is scaled down as a whole. Key
    /// `max_linear_speed`.
    pub max_linear_speed: f64,
    /// Largest rotational speed (rad/s); a larger twist is scaled down as a whole. Key
    /// `max_angular_speed`.
    pub max_angular_speed: f64,
}

impl Motion {
    fn validate(&self) -> Result<(), ControlError> {
        check(
            "damping",
            self.damping,
            (0.0..=1.0).contains(&self.damping),
            "must be in [0, 1]",
        )?;
        check(
            "max_linear_speed",
            self.max_linear_speed,
            self.max_linear_speed > 0.0,
            "must be > 0 (m/s)",
        )?;
        check(
            "max_angular_speed",
            self.max_angular_speed,
            self.max_angular_speed > 0.0,
            "must be > 0 (rad/s)",
        )
    }
}

/// The thesis' four-stage sequencer (ch. 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThesisSettings {
    /// Gains of stages 2, 3, 4 (1/s). Keys `gains.stage2`, `gains.stage3`, `gains.stage4`.
    pub gains: [f64; 3],
    /// Stage 2 ends when `|e2|` (px) is at most this (eq. 4.8). Key `thresholds.stage2_px`.
    pub stage2_px: f64,
    /// Stage 3 centroid tolerance (px). Key `thresholds.stage3_centroid_px`.
    pub stage3_centroid_px: f64,
    /// Stage 3 `sx, sy` tolerance (eq. 4.10). Key `thresholds.stage3_s`.
    pub stage3_s: f64,
    /// Stage 4 centroid tolerance (px). Key `thresholds.stage4_centroid_px`.
    pub stage4_centroid_px: f64,
    /// Stage 4 relative area tolerance. Key `thresholds.stage4_area_rel`.
    pub stage4_area_rel: f64,
    /// Stage 4 alpha tolerance (degrees, eq. 4.12). Key `thresholds.stage4_alpha_deg`.
    pub stage4_alpha_deg: f64,
    /// Stage 4 `sx, sy` tolerance when the tilt is regulated. Key `thresholds.stage4_s`.
    pub stage4_s: f64,
    /// Stage-2 constants `con1`, `con2` (px). Keys `c1`, `c2`.
    pub c1: f64,
    /// See [`ThesisSettings::c1`].
    pub c2: f64,
    /// Stage 3's interaction matrix. Key `stage3_jacobian`.
    pub stage3_jacobian: JacobianAt,
    /// Whether stage 3 regulates the distance. Key `stage3_depth`.
    pub stage3_depth: Stage3Depth,
    /// What stage 4 does about the tilt. Key `stage4_tilt`.
    pub stage4_tilt: Stage4Tilt,
    /// Damping and speed limits.
    pub motion: Motion,
}

/// Tahri and Chaumette's single-stage moment law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TahriSettings {
    /// Constant gain (1/s). Key `gains.tahri`.
    pub gain: f64,
    /// Adaptive gain, replacing `gain` when set. Key `tahri_adaptive`.
    pub adaptive: Option<AdaptiveGain>,
    /// Convergence: errors of `xn, yn, an` at most this (m). Key `thresholds.tahri`.
    pub threshold_m: f64,
    /// ... and of `alpha` (rad) and the tilt pair at most this. Key `thresholds.tahri_angle`.
    pub threshold_angle: f64,
    /// Where the interaction matrix is evaluated. Key `tahri_jacobian`.
    pub jacobian: JacobianAt,
    /// Damping and speed limits.
    pub motion: Motion,
}

/// Classic point-based IBVS on the target's corners found in the mask.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointsSettings {
    /// Constant gain (1/s). Key `gains.points`.
    pub gain: f64,
    /// Adaptive gain (its `x` in px), replacing `gain` when set. Key `points_adaptive`.
    pub adaptive: Option<AdaptiveGain>,
    /// Convergence: every corner error at most this (px). Key `thresholds.points_px`.
    pub threshold_px: f64,
    /// Where the interaction matrix is evaluated. Key `points_jacobian`.
    pub jacobian: JacobianAt,
    /// How far (px) a contour point may lie from the fitted polygon. Key
    /// `corner_tolerance_px`.
    pub corner_tolerance_px: f64,
    /// The radius (px) up to which the front end rounds convex corners. `None` (the key
    /// `corner_rounding_px` left out): the front end's closing radius, which the servo fills in.
    pub corner_rounding_px: Option<f64>,
    /// Damping and speed limits.
    pub motion: Motion,
}

/// The settings of one law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LawSettings {
    /// The thesis' sequencer.
    Thesis(ThesisSettings),
    /// The Tahri-Chaumette law.
    Tahri(TahriSettings),
    /// Point-based IBVS on the corners found in the mask.
    Points(PointsSettings),
}

fn gain(key: &str, v: f64) -> Result<(), ControlError> {
    check(
        key,
        v,
        v > 0.0 && v <= 100.0,
        "a gain must be in (0, 100] (1/s)",
    )
}

fn threshold(key: &str, v: f64) -> Result<(), ControlError> {
    check(key, v, v > 0.0, "a threshold must be > 0")
}

impl ThesisSettings {
    /// Range-checks every value; the error names its `[control]` key.
    pub fn validate(&self) -> Result<(), ControlError> {
        for (key, v) in ["gains.stage2", "gains.stage3", "gains.stage4"]
            .into_iter()
            .zip(self.gains)
        {
            gain(key, v)?;
        }
        for (key, v) in [
            ("thresholds.stage2_px", self.stage2_px),
            ("thresholds.stage3_centroid_px", self.stage3_centroid_px),
            ("thresholds.stage3_s", self.stage3_s),
            ("thresholds.stage4_centroid_px", self.stage4_centroid_px),
            ("thresholds.stage4_area_rel", self.stage4_area_rel),
            ("thresholds.stage4_alpha_deg", self.stage4_alpha_deg),
            ("thresholds.stage4_s", self.stage4_s),
        ] {
            threshold(key, v)?;
        }
        for (key, v) in [("c1", self.c1), ("c2", self.c2)] {
            check(key, v, v > 0.0 && v <= 100.0, "must be in (0, 100] px")?;
        }
        self.motion.validate()
    }
}

impl TahriSettings {
    /// Range-checks every value; the error names its `[control]` key.
    pub fn validate(&self) -> Result<(), ControlError> {
        gain("gains.tahri", self.gain)?;
        if let Some(g) = self.adaptive {
            g.validate("tahri_adaptive")?;
        }
        threshold("thresholds.tahri", self.threshold_m)?;
        threshold("thresholds.tahri_angle", self.threshold_angle)?;
        self.motion.validate()
    }
}

impl PointsSettings {
    /// Range-checks every value; the error names its `[control]` key.
    pub fn validate(&self) -> Result<(), ControlError> {
        gain("gains.points", self.gain)?;
        if let Some(g) = self.adaptive {
            g.validate("points_adaptive")?;
        }
        threshold("thresholds.points_px", self.threshold_px)?;
        check(
            "corner_tolerance_px",
            self.corner_tolerance_px,
            self.corner_tolerance_px > 0.0 && self.corner_tolerance_px <= 50.0,
            "must be in (0, 50] px",
        )?;
        if let Some(r) = self.corner_rounding_px {
            check(
                "corner_rounding_px",
                r,
                (0.0..=100.0).contains(&r),
                "must be in [0, 100] px",
            )?;
        }
        self.motion.validate()
    }
}

impl LawSettings {
    /// Range-checks the law's values; the error names its `[control]` key.
    pub fn validate(&self) -> Result<(), ControlError> {
        match self {
            LawSettings::Thesis(s) => s.validate(),
            LawSettings::Tahri(s) => s.validate(),
            LawSettings::Points(s) => s.validate(),
        }
    }

    /// The law's name (`thesis`, `tahri`, `points`).
    pub fn name(&self) -> &'static str {
        match self {
            LawSettings::Thesis(_) => "thesis",
            LawSettings::Tahri(_) => "tahri",
            LawSettings::Points(_) => "points",
        }
    }
}

impl ControlConfig {
    /// Damping and speed limits, shared by every law.
    pub fn motion(&self) -> Motion {
        Motion {
            damping: self.damping,
            max_linear_speed: self.max_linear_speed,
            max_angular_speed: self.max_angular_speed,
        }
    }

    /// The thesis sequencer's settings from this table.
    pub fn thesis(&self) -> ThesisSettings {
        let (g, t) = (&self.gains, &self.thresholds);
        ThesisSettings {
            gains: [g.stage2, g.stage3, g.stage4],
            stage2_px: t.stage2_px,
            stage3_centroid_px: t.stage3_centroid_px,
            stage3_s: t.stage3_s,
            stage4_centroid_px: t.stage4_centroid_px,
            stage4_area_rel: t.stage4_area_rel,
            stage4_alpha_deg: t.stage4_alpha_deg,
            stage4_s: t.stage4_s,
            c1: self.c1,
            c2: self.c2,
            stage3_jacobian: self.stage3_jacobian,
            stage3_depth: self.stage3_depth,
            stage4_tilt: self.stage4_tilt,
            motion: self.motion(),
        }
    }

    /// The Tahri-Chaumette law's settings from this table.
    pub fn tahri(&self) -> TahriSettings {
        TahriSettings {
            gain: self.gains.tahri,
            adaptive: self.tahri_adaptive,
            threshold_m: self.thresholds.tahri,
            threshold_angle: self.thresholds.tahri_angle,
            jacobian: self.tahri_jacobian,
            motion: self.motion(),
        }
    }

    /// The point law's settings from this table.
    pub fn points(&self) -> PointsSettings {
        PointsSettings {
            gain: self.gains.points,
            adaptive: self.points_adaptive,
            threshold_px: self.thresholds.points_px,
            jacobian: self.points_jacobian,
            corner_tolerance_px: self.corner_tolerance_px,
            corner_rounding_px: self.corner_rounding_px,
            motion: self.motion(),
        }
    }

    /// The settings of the law [`ControlConfig::method`] names. `points-ideal` needs the true
    /// corners that only a simulator knows, so it has no settings here: the simulator builds
    /// it from [`ControlConfig::points`].
    pub fn law(&self) -> Result<LawSettings, ControlError> {
        match self.method {
            Method::Thesis => Ok(LawSettings::Thesis(self.thesis())),
            Method::Tahri => Ok(LawSettings::Tahri(self.tahri())),
            Method::Points => Ok(LawSettings::Points(self.points())),
            Method::PointsIdeal => Err(ControlError::NeedsSimulator {
                method: Method::PointsIdeal.name().to_string(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_law_gets_its_own_keys_and_names_them() {
        let mut cfg = ControlConfig::default();
        cfg.gains.tahri = -1.0;
        // The thesis law does not see the Tahri gain ...
        assert!(cfg.thesis().validate().is_ok());
        // ... the Tahri law refuses it by its key, and so does the whole table.
        let e = cfg.tahri().validate().unwrap_err().to_string();
        assert!(e.contains("gains.tahri"), "{e}");
        assert!(
            cfg.validate()
                .unwrap_err()
                .to_string()
                .contains("gains.tahri")
        );
        cfg.method = Method::PointsIdeal;
        assert!(matches!(
            cfg.law(),
            Err(ControlError::NeedsSimulator { .. })
        ));
    }
}
