//! Errors of feature computation: an undefined feature is a value the caller must handle.

use thiserror::Error;

/// Why a feature could not be computed. No NaN ever leaves the library: this is returned instead.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum FeatureError {
    /// The object has no pixels (or zero area).
    #[error("no object: the moment features are undefined")]
    NoObject,
    /// The orientation is undefined: `mu11 = 0` and `mu20 = mu02` (e.g. a square or a disk).
    #[error("orientation alpha is undefined (mu11 = 0 and mu20 = mu02)")]
    AlphaUndefined,
    /// `M1 = mu20 + mu02` is zero (a single pixel), so `sx, sy` are undefined.
    #[error("sx, sy are undefined: M1 = mu20 + mu02 = 0")]
    ZeroSpread,
}
