//! Building a servo: the law, the loop's settings and the depth source, each with one default,
//! validated before the servo exists.

use super::{Servo, ServoError};
use crate::control::{CameraModel, ControlConfig, LawSettings, ServoLaw};
use crate::robot::{Chain, RateOptions};
use crate::vision::Params;

/// Below this smallest singular value of the robot Jacobian the servo stops: the arm cannot
/// follow a general camera twist any more. The resolved-rate control is damped wherever the
/// smallest singular value is below 0.05 ([`RateOptions::singular_region`]), so a path that
/// passes near the wrist singularity (joint 5 near 0) is carried through it; stopping already at
/// 1e-3 ended runs the damping would have finished (docs/study.md).
pub const DEFAULT_MIN_SINGULAR_VALUE: f64 = 1e-6;

/// Where each step's depth (m) comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DepthSource {
    /// The optical-axis depth to the object's plane from forward kinematics (thesis eq. 3.54):
    /// the object lies flat on a horizontal plane at this height (m) in the chain's root frame.
    Kinematic {
        /// Height of the object's plane over the root frame's `z = 0` (m).
        plane_height_m: f64,
    },
    /// The caller measures it (a depth camera, a range finder) and gives it to every step
    /// ([`Servo::step_with_depth`], [`Servo::teach_with_depth`]); a step without one stops.
    Measured,
}

impl Default for DepthSource {
    /// The object on the root frame's `z = 0` plane (the thesis' table).
    fn default() -> Self {
        DepthSource::Kinematic {
            plane_height_m: 0.0,
        }
    }
}

/// Settings of the loop around the law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoSettings {
    /// Control period (s): joint rates are limited so that one period stays within the limits.
    pub dt: f64,
    /// Fewer object pixels than this is a lost object (`[control] min_area_px`).
    pub min_object_pixels: u64,
    /// Below this smallest singular value of the robot Jacobian the servo stops.
    pub min_singular_value: f64,
    /// The resolved-rate controller's damping and limits.
    pub rate: RateOptions,
    /// Where the depth comes from.
    pub depth: DepthSource,
}

impl Default for ServoSettings {
    /// What the simulator runs: a 0.1 s period, `[control] min_area_px`'s default,
    /// [`DEFAULT_MIN_SINGULAR_VALUE`], the default rate control, the depth to the base plane.
    fn default() -> Self {
        Self {
            dt: 0.1,
            min_object_pixels: ControlConfig::default().min_area_px,
            min_singular_value: DEFAULT_MIN_SINGULAR_VALUE,
            rate: RateOptions::default(),
            depth: DepthSource::default(),
        }
    }
}

impl ServoSettings {
    /// Range-checks every value; the error names the setting.
    pub fn validate(&self) -> Result<(), ServoError> {
        let bad = |name: &'static str, value: String, reason: String| {
            Err(ServoError::Setting {
                name,
                value,
                reason,
            })
        };
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 10.0) {
            return bad("dt", self.dt.to_string(), "must be in (0, 10] s".into());
        }
        if self.min_object_pixels < crate::control::MIN_OBJECT_PIXELS_FLOOR {
            return bad(
                "min_object_pixels",
                self.min_object_pixels.to_string(),
                format!(
                    "must be at least {} pixels",
                    crate::control::MIN_OBJECT_PIXELS_FLOOR
                ),
            );
        }
        if !(self.min_singular_value.is_finite() && self.min_singular_value >= 0.0) {
            return bad(
                "min_singular_value",
                self.min_singular_value.to_string(),
                "must be finite and >= 0".into(),
            );
        }
        if let DepthSource::Kinematic { plane_height_m } = self.depth
            && !plane_height_m.is_finite()
        {
            return bad(
                "depth.plane_height_m",
                plane_height_m.to_string(),
                "must be finite".into(),
            );
        }
        Ok(self.rate.check()?)
    }
}

enum LawChoice {
    Settings(LawSettings),
    Custom(Box<dyn ServoLaw>),
}

/// Builds a [`Servo`]: [`Servo::builder`], then what differs from the defaults, then
/// [`ServoBuilder::build`], which validates everything.
pub struct ServoBuilder {
    chain: Chain,
    camera: CameraModel,
    law: LawChoice,
    settings: ServoSettings,
    front_end: Params,
}

impl std::fmt::Debug for ServoBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ServoBuilder")
            .field("camera", &self.camera)
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl ServoBuilder {
    pub(super) fn new(chain: Chain, camera: CameraModel) -> Self {
        Self {
            chain,
            camera,
            law: LawChoice::Settings(LawSettings::Thesis(ControlConfig::default().thesis())),
            settings: ServoSettings::default(),
            front_end: Params::default(),
        }
    }

    /// The law and its settings (default: the thesis law with `ControlConfig::default()`'s).
    pub fn law(mut self, settings: LawSettings) -> Self {
        self.law = LawChoice::Settings(settings);
        self
    }

    /// A law of the caller's own (a study of another servo law, or a law fed by a simulator's
    /// ground truth).
    pub fn custom_law(mut self, law: Box<dyn ServoLaw>) -> Self {
        self.law = LawChoice::Custom(law);
        self
    }

    /// The loop's settings.
    pub fn settings(mut self, settings: ServoSettings) -> Self {
        self.settings = settings;
        self
    }

    /// The depth source (default: the kinematic estimate to the root frame's `z = 0` plane).
    pub fn depth(mut self, depth: DepthSource) -> Self {
        self.settings.depth = depth;
        self
    }

    /// The front end's parameters the frames will be processed with: the point law's corner fit
    /// follows their closing radius.
    pub fn front_end(mut self, params: &Params) -> Self {
        self.front_end = *params;
        self
    }

    /// The servo, not yet taught; an error names the setting that is out of range.
    pub fn build(self) -> Result<Servo, ServoError> {
        self.camera.check().map_err(ServoError::Control)?;
        self.settings.validate()?;
        self.front_end.check().map_err(ServoError::Vision)?;
        let law = match self.law {
            LawChoice::Settings(s) => {
                crate::control::make_law(&s, self.front_end.radius).map_err(ServoError::Control)?
            }
            LawChoice::Custom(l) => l,
        };
        Ok(Servo::assemble(self.chain, law, self.camera, self.settings))
    }
}
