//! Why a servo stops: a cause to match on and a sentence for people.

use crate::control::ControlError;
use serde::Serialize;

/// Why the servo stopped (or, for [`StopCause::Converged`], that it finished).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopCause {
    /// The law's convergence rule holds (every error within its tolerance).
    Converged,
    /// No object, or too few object pixels, in the frame.
    ObjectLost,
    /// The point law found another number of corners than it was taught.
    CornerCount,
    /// The object touches the image border: the point law's corners are not all visible.
    CornerOutside,
    /// A joint reached its position limit (or no joint motion can follow the twist).
    JointLimit,
    /// The robot's Jacobian is singular (or nearly).
    Singularity,
    /// The law's interaction matrix is singular.
    SingularInteraction,
    /// A feature is undefined in the frame (e.g. a degenerate shape).
    FeatureUndefined,
    /// A non-finite value appeared inside the step (twist, joint rates).
    NonFinite,
    /// The frame is not the size of the taught one.
    FrameSize,
    /// The joint values given are not one finite value per joint of the chain.
    InvalidJoints,
    /// No usable depth: the estimate failed (the optical axis misses the object's plane) or a
    /// measured depth is missing, not finite or not positive.
    NoDepth,
    /// The control law refused the observation for another reason.
    ControlError,
    /// The iteration cap was reached.
    IterationCap,
}

impl StopCause {
    /// Every cause.
    pub const ALL: [StopCause; 14] = [
        StopCause::Converged,
        StopCause::ObjectLost,
        StopCause::CornerCount,
        StopCause::CornerOutside,
        StopCause::JointLimit,
        StopCause::Singularity,
        StopCause::SingularInteraction,
        StopCause::FeatureUndefined,
        StopCause::NonFinite,
        StopCause::FrameSize,
        StopCause::InvalidJoints,
        StopCause::NoDepth,
        StopCause::ControlError,
        StopCause::IterationCap,
    ];

    /// The cause a control-law error stands for.
    pub fn of_control_error(e: &ControlError) -> StopCause {
        match e {
            ControlError::ObjectLost { .. } => StopCause::ObjectLost,
            ControlError::CornerCountMismatch { .. } => StopCause::CornerCount,
            ControlError::CornerOutsideImage { .. } => StopCause::CornerOutside,
            ControlError::SingularJacobian { .. } => StopCause::SingularInteraction,
            ControlError::Feature(_) => StopCause::FeatureUndefined,
            ControlError::NonFinite { .. } => StopCause::NonFinite,
            ControlError::InvalidDepth { .. } => StopCause::NoDepth,
            _ => StopCause::ControlError,
        }
    }

    /// A short label for reports ("corner count mismatch", "joint limit", ...).
    pub fn label(&self) -> &'static str {
        match self {
            StopCause::Converged => "converged",
            StopCause::ObjectLost => "object lost",
            StopCause::CornerCount => "corner count mismatch",
            StopCause::CornerOutside => "corner outside the image",
            StopCause::JointLimit => "joint limit",
            StopCause::Singularity => "singularity",
            StopCause::SingularInteraction => "singular interaction matrix",
            StopCause::FeatureUndefined => "feature undefined",
            StopCause::NonFinite => "non-finite value",
            StopCause::FrameSize => "frame size differs from the taught one",
            StopCause::InvalidJoints => "invalid joint values",
            StopCause::NoDepth => "no depth",
            StopCause::ControlError => "control law error",
            StopCause::IterationCap => "iteration cap",
        }
    }
}

/// The cause and a sentence saying what happened, for people.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stop {
    /// The cause, to match on.
    pub cause: StopCause,
    /// What happened, with the values involved.
    pub detail: String,
}
