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
mod tahri;

pub use config::{
    AdaptiveGain, ControlConfig, Gains, JacobianAt, Method, Stage3Depth, Stage4Tilt, Thresholds,
};
pub use error::ControlError;
pub use law::{CameraModel, Observation, ServoLaw, Step};
pub use points::PointsLaw;
pub use sequencer::Sequencer;
pub use tahri::TahriLaw;

/// The law the configuration selects, not yet taught. Validate the configuration first
/// ([`ControlConfig::validate`]; [`ControlConfig::from_toml_str`] does it).
pub fn make_law(cfg: &ControlConfig) -> Box<dyn ServoLaw> {
    match cfg.method {
        Method::Thesis => Box::new(Sequencer::new(*cfg)),
        Method::Points => Box::new(PointsLaw::new(*cfg)),
        Method::PointsIdeal => Box::new(PointsLaw::ideal(*cfg)),
        Method::Tahri => Box::new(TahriLaw::new(*cfg)),
    }
}
