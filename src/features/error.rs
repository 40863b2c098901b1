//! Errors of feature computation: an undefined feature is a value the caller must handle.

use thiserror::Error;

/// Why a feature or an interaction matrix could not be computed. No NaN ever leaves the
/// library: this is returned instead.
#[derive(Debug, Clone, PartialEq, Error)]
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
    /// An interaction matrix of a moment needs the moments one order higher than those kept.
    #[error("moment order {order} is too high: its interaction needs order {} (at most {max} kept)", order + 1)]
    OrderTooHigh {
        /// Order `i + j` of the requested moment.
        order: usize,
        /// Highest moment order available.
        max: usize,
    },
    /// The focal length is not a finite positive number of pixels.
    #[error("focal length {0} px is invalid: it must be finite and > 0")]
    InvalidFocal(f64),
    /// A depth is not a finite positive number.
    #[error("depth {0} is invalid: it must be finite and > 0")]
    InvalidDepth(f64),
    /// A plane coefficient is not finite.
    #[error(
        "plane 1/Z = A x + B y + C with A = {a}, B = {b}, C = {c} is invalid: coefficients must be finite"
    )]
    InvalidPlane {
        /// `A`.
        a: f64,
        /// `B`.
        b: f64,
        /// `C`.
        c: f64,
    },
    /// The object's centroid is not in front of the camera on the given plane (`1/Zg <= 0`).
    #[error("the plane puts the object's centroid behind the camera (1/Zg = {0})")]
    BehindCamera(f64),
    /// A reference value of the Tahri-Chaumette set is not a finite positive number.
    #[error("reference {name} = {value} is invalid: it must be finite and > 0")]
    InvalidReference {
        /// Which reference (`area` or `depth`).
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A C-invariant's denominator `I6` (or `I2`) vanishes, so `C4, C6` are undefined.
    #[error("the C-invariants C4, C6 are undefined: their denominator I6 is 0")]
    InvariantUndefined,
    /// A value came out non-finite (overflow on extreme input).
    #[error("{0} is not finite (overflow on extreme input)")]
    NotFinite(&'static str),
}
