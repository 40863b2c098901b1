//! `ibvs`: image-based visual servoing of a 6-DOF eye-in-hand robot with image moments.
//!
//! Data flows one way: frame -> [`vision`] (pre-processing, mask, moments; [`fast`] and `gpu`
//! are its fast twins) -> [`features`] and interaction matrices -> [`control`] law -> [`robot`]
//! -> camera ([`sim`]) -> next frame. [`servo`] is one step of that loop for a real camera and
//! arm; the simulator calls the same step.
//!
//! The types most programs need are re-exported here. Cargo features: `gpu` (the WGSL front
//! end), `plots` (writing runs with plots), `study` (studies), `cli` (the `ibvs` binary; the
//! default, with all of the above). `default-features = false` keeps the front end, features,
//! control, robot, servo and simulator. Definitions: `docs/reference.md`; the map of the code:
//! `docs/architecture.md`.
#![deny(missing_docs)]
// Index loops mirror the summation formulas (and the shaders) more plainly than iterator chains.
#![allow(clippy::needless_range_loop)]

pub mod backend;
pub mod control;
pub mod fast;
pub mod features;
pub mod frames;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod outdir;
#[cfg(feature = "plots")]
pub mod report;
pub mod robot;
pub mod servo;
pub mod sim;
#[cfg(feature = "study")]
pub mod study;
pub mod vision;

pub use backend::{BackendError, BackendKind};
pub use control::{CameraModel, ControlConfig, ControlError, Method};
pub use fast::FastExtractor;
pub use features::{FeatureError, TahriFeatures, ThesisFeatures};
pub use frames::{FramePool, FrameProcessor};
#[cfg(feature = "gpu")]
pub use gpu::{GpuContext, GpuError, GpuExtractor};
pub use robot::{Chain, RobotError};
pub use servo::{
    Action, DepthSource, Seen, Servo, ServoBuilder, ServoError, ServoSettings, Stop, StopCause,
    Taught, Tick,
};
pub use sim::{Placement, RunOptions, RunResult, Scenario, SimError, simulate};

/// The image crate the API speaks in (`GrayImage`), at the version `ibvs` is built with.
pub use image;
/// The linear algebra crate the API speaks in (`DVector`, `Isometry3`, ...), at the version
/// `ibvs` is built with.
pub use nalgebra;
pub use vision::{
    CentralMoments, FeatureExtractor, FrameResult, Params, RawMoments, ReferenceExtractor,
    VisionError,
};

/// An error and its chain of sources, joined by ": " (how the command line prints errors).
///
/// ```
/// let e = ibvs::vision::VisionError::NoObject;
/// assert_eq!(ibvs::error_chain(&e), e.to_string());
/// ```
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}
