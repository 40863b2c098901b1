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
    /// The frame is larger than [`crate::vision::MAX_SIDE`] on a side, where the exact moments
    /// of order 6 could overflow 128 bits.
    #[error("the image is too large ({width}x{height}): at most {max} pixels per side")]
    TooLarge {
        /// Frame width in pixels.
        width: u32,
        /// Frame height in pixels.
        height: u32,
        /// The largest side accepted.
        max: u32,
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

/// Why an image file could not be read as a gray frame. Every message names the file.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum LoadError {
    /// The file does not exist.
    #[error("{path}: no such file")]
    Missing {
        /// The file.
        path: String,
    },
    /// The file exists but cannot be read (permissions, a directory, an I/O error).
    #[error("{path}: cannot read the file: {reason}")]
    Unreadable {
        /// The file.
        path: String,
        /// What the operating system said.
        reason: String,
    },
    /// The content is not in a format this build decodes (PNG, PNM, BMP, JPEG, TIFF).
    #[error("{path}: unsupported image format: {reason}")]
    Unsupported {
        /// The file.
        path: String,
        /// What the decoder said.
        reason: String,
    },
    /// The content is in a known format but truncated or corrupt.
    #[error("{path}: truncated or corrupt image: {reason}")]
    Corrupt {
        /// The file.
        path: String,
        /// What the decoder said.
        reason: String,
    },
    /// Decoding the image would need more memory than the decoder's limits allow.
    #[error("{path}: the image is too large to decode: {reason}")]
    TooLarge {
        /// The file.
        path: String,
        /// What the decoder said.
        reason: String,
    },
    /// The image decodes but cannot be processed (no pixels, too large).
    #[error("{path}: {problem}")]
    Frame {
        /// The file.
        path: String,
        /// Why the frame is unusable.
        problem: VisionError,
    },
}
