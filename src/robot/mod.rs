//! Robot model: serial chains from URDF, kinematics, resolved-rate control and the depth estimate.
//!
//! Units: metres, radians, seconds. Poses are of link frames in the chain's root (base) frame;
//! twists are `[v; w]` (linear velocity of the frame origin, then angular velocity).
//!
//! ```
//! use ibvs::robot::{Chain, RateOptions, resolved_rate};
//! let chain = Chain::from_urdf_file("robots/motoman_upj.urdf", "base_link", "camera_optical_frame")?;
//! let q = [0.0, 0.3, -0.2, 0.0, -1.0, 0.0];
//! // Move the camera 1 cm/s along its optical axis.
//! let twist = nalgebra::Vector6::new(0.0, 0.0, 0.01, 0.0, 0.0, 0.0);
//! let out = resolved_rate(&chain, &q, &twist, 0.01, &RateOptions::default())?;
//! assert!((out.achieved_twist - twist).norm() < 1e-9);
//! # Ok::<(), ibvs::robot::RobotError>(())
//! ```

mod chain;
mod depth;
mod error;
mod ik;
mod kinematics;
mod rate;
mod urdf;

pub use chain::{Chain, ChainJoint, ChainLink, JointKind, JointLimits};
pub use depth::optical_axis_depth;
pub use error::{DepthError, RobotError, UrdfProblem};
pub use ik::{IkOptions, IkSolution, ik};
pub use kinematics::TipKinematics;
pub use rate::{LimitHit, LimitKind, RateOptions, RateOutput, resolved_rate};
pub(crate) use urdf::read_urdf_text;
pub use urdf::{
    MAX_URDF_BYTES, MAX_URDF_DEPTH, MAX_URDF_JOINTS, PathJoint, PathJointKind, UrdfTree,
    rpy_rotation,
};
