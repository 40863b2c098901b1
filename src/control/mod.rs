//! Control laws: the four-stage sequencer and the baseline servo laws.
//!
//! Every law implements [`ServoLaw`]: taught once at the desired pose, then stepped once per
//! frame with the moments (and, for the point law, the mask), the controller's camera model and
//! a depth estimate; it returns the camera twist or a [`ControlError`] that says why it cannot.
//! Sign convention: `e = s - s_d`, `u = -k J^+ e` (see [`ServoLaw`]).

mod config;
mod error;
mod law;
mod points;
mod sequencer;
mod settings;
mod tahri;

pub use config::{
    AdaptiveGain, ControlConfig, Gains, JacobianAt, MIN_OBJECT_PIXELS_FLOOR, Method, Stage3Depth,
    Stage4Tilt, Thresholds,
};
pub use error::ControlError;
pub use law::{CameraModel, Observation, ServoLaw, Step};
pub use points::PointsLaw;
pub use sequencer::Sequencer;
pub use settings::{LawSettings, Motion, PointsSettings, TahriSettings, ThesisSettings};
pub use tahri::TahriLaw;

/// The law `settings` describe, not yet taught. `closing_radius` is the front end's (px): the
/// point law's corner fit follows it. Validates the settings first.
pub fn make_law(
    settings: &LawSettings,
    closing_radius: u32,
) -> Result<Box<dyn ServoLaw>, ControlError> {
    settings.validate()?;
    Ok(match settings {
        LawSettings::Thesis(s) => Box::new(Sequencer::new(*s)),
        LawSettings::Tahri(s) => Box::new(TahriLaw::new(*s)),
        LawSettings::Points(s) => Box::new(PointsLaw::new(*s, closing_radius)),
    })
}
