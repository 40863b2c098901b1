//! Errors of the vision front end.

use thiserror::Error;

/// Why a frame could not be turned into a mask and moments.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum VisionError {
    /// The frame has no pixels.
    #[error("the image is empty ({width}x{height})")]
    EmptyImage {
        /// Frame width in pixels.
        width: u32,
        /// Frame height in pixels.
        height: u32,
    },
    /// Every pixel is 0, so the mean brightness of eq. 2.7 is 0 and the gain is undefined.
    #[error("the image is all black (mean 0): the brightness gain of eq. 2.7 is undefined")]
    AllBlack,
    /// The enhanced image has a single gray level, so Otsu's method has no threshold.
    #[error("the enhanced image has a single gray level ({level}): Otsu's method has no threshold")]
    SingleLevel {
        /// The one occupied histogram bin.
        level: u8,
    },
    /// The mask has no object pixel, so the moment features are undefined.
    #[error("no object in the mask: the moment features are undefined")]
    NoObject,
    /// A frame buffer does not match the size it was declared with.
    #[error("frame buffer of {got} bytes does not match {width}x{height} ({expected} bytes)")]
    SizeMismatch {
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
        /// Bytes expected.
        expected: usize,
        /// Bytes given.
        got: usize,
    },
    /// The backend (e.g. the GPU device) failed while processing the frame.
    #[error("the backend failed: {0}")]
    Backend(String),
}
