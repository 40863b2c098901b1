//! The closed-loop simulator: scenarios, renderer and the servo loop.
//!
//! A [`Scenario`] (TOML, `scenarios/*.toml`) describes the camera, the robot, the target, the
//! scene's disturbances and the controller. [`render()`] draws what the camera sees at a robot
//! pose; [`run::simulate`] closes the loop through the vision front end and the control law and
//! returns everything in memory; `ibvs::report::output` (feature `plots`) writes it to disk (summary, log, frames, plots).

mod error;
mod exact;
pub mod pictures;
mod pose;
pub mod render;
pub mod run;
pub mod scenario;
mod setup;
pub(crate) mod target;

pub use error::SimError;
pub use pose::{PoseError, pose_error, pose_error_nearest};
pub use render::{Frame, Scene, render};
pub use run::{RunOptions, RunResult, simulate};
pub use scenario::{BUILTIN, MAX_SCENARIO_BYTES, Scenario};
pub use setup::Placement;
pub use target::{outline, rotational_symmetry, signed_area};
