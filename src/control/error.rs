//! Why a control law refused to produce a twist. The simulator stops on any of these and reports
//! the message, so each one says what was wrong and with which value.

use crate::features::FeatureError;
use thiserror::Error;

/// A control failure. No twist is produced when one of these is returned (never a NaN twist).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    /// `step` was called before `teach` recorded the desired features.
    #[error("the law has not been taught: call teach at the desired pose first")]
    NotTaught,
    /// Too few object pixels to compute features (the object left the field of view or vanished).
    #[error("object lost: {area} object pixels, at least {min_area} needed")]
    ObjectLost {
        /// Object pixels seen.
        area: u64,
        /// Minimum the configuration asks for.
        min_area: u64,
    },
    /// A moment feature is undefined at this view (e.g. alpha of a square).
    #[error("feature undefined")]
    Feature(#[from] FeatureError),
    /// A value that must be finite was not (a feature, a Jacobian entry, the twist).
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which quantity.
        what: String,
    },
    /// The depth estimate handed in is not a positive finite number.
    #[error("invalid depth estimate {depth} m: it must be finite and > 0")]
    InvalidDepth {
        /// The depth given (m).
        depth: f64,
    },
    /// The camera model handed in is unusable.
    #[error("invalid camera model: {reason}")]
    InvalidCamera {
        /// What is wrong with it.
        reason: String,
    },
    /// The interaction matrix lost rank: the law cannot tell which motion reduces the error.
    #[error("singular interaction matrix in {stage}: smallest/largest singular value {ratio:.3e}")]
    SingularJacobian {
        /// Which law or stage.
        stage: String,
        /// Ratio of the smallest to the largest singular value (of the row-normalized matrix).
        ratio: f64,
    },
    /// Point-based servoing found a different number of corners than it was taught.
    #[error("corner count mismatch: {found} corners found where {taught} were taught")]
    CornerCountMismatch {
        /// Corners detected in the current mask.
        found: usize,
        /// Corners recorded at teaching.
        taught: usize,
    },
    /// The object touches the image border: a corner may be outside the image, and the outline
    /// there is the border's, not the object's.
    #[error(
        "corner outside the image: the object touches the image border, so its {taught} corners are not all visible"
    )]
    CornerOutsideImage {
        /// Corners recorded at teaching.
        taught: usize,
    },
    /// The method does not apply to this target (point servoing on an object without corners).
    #[error("the {method} method does not apply: {reason}")]
    NotApplicable {
        /// The law's name.
        method: String,
        /// Why.
        reason: String,
    },
    /// The method needs what only a simulator knows (`points-ideal`: the true corners), so a
    /// servo for a real camera cannot be built with it.
    #[error(
        "the {method} method needs a simulator's ground truth; a real camera's servo cannot run it"
    )]
    NeedsSimulator {
        /// The method's name.
        method: String,
    },
    /// The law needs the object mask but the observation has none.
    #[error("the {method} law needs the object mask, but the observation has none")]
    MaskRequired {
        /// The law's name.
        method: String,
    },
    /// A configuration value is out of range or inconsistent.
    #[error("control configuration key `{key}` = {value}: {reason}")]
    Config {
        /// The key, as written in the configuration (e.g. `gains.stage2`).
        key: String,
        /// The offending value, printed.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The feature's error is the cause in the chain, said once (not also in the message).
    #[test]
    fn a_feature_error_is_said_once_in_its_chain() {
        let e = ControlError::from(FeatureError::NoObject);
        let inner = FeatureError::NoObject.to_string();
        let chain = crate::error_chain(&e);
        assert_eq!(chain, format!("feature undefined: {inner}"));
        assert_eq!(chain.matches(&inner).count(), 1);
    }
}
