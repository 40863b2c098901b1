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
    /// The frame and the copies the front end makes of it would take more memory than the
    /// budget allows ([`crate::vision::MemoryBudget`]).
    #[error(
        "a {width}x{height} frame needs {needed} bytes here ({copies} buffers of its size), above the memory budget of {budget} bytes (set IBVS_MEMORY_BUDGET to change it)"
    )]
    OverBudget {
        /// Frame width in pixels.
        width: u32,
        /// Frame height in pixels.
        height: u32,
        /// Frame-sized buffers alive at once.
        copies: u64,
        /// Bytes they need (saturated at `u64::MAX`).
        needed: u64,
        /// The budget in bytes.
        budget: u64,
    },
    /// A parameter is outside its stated range ([`crate::vision::MAX_RADIUS`],
    /// [`crate::frames::MAX_THREADS`]).
    #[error("the {name} {value} is above the limit of {max}{unit}")]
    BadParameter {
        /// Which parameter (`closing radius r`, `speckle radius rs`, `number of threads`).
        name: &'static str,
        /// Its value.
        value: u32,
        /// The largest value accepted.
        max: u32,
        /// The unit, with its leading space (` pixels`), or empty.
        unit: &'static str,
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
    #[error("the backend failed")]
    Backend(#[source] BackendFailure),
}

/// A backend's own error (the GPU's, for one), kept whole as the [`VisionError::Backend`]
/// source. Two failures are equal when they say the same.
#[derive(Debug, Clone)]
pub struct BackendFailure(pub std::sync::Arc<dyn std::error::Error + Send + Sync>);

impl BackendFailure {
    /// Wraps a backend's error.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self(std::sync::Arc::new(e))
    }

    /// A failure the backend only describes in words (a poisoned lock, a lost callback).
    pub fn message(text: impl Into<String>) -> Self {
        #[derive(Debug)]
        struct Message(String);
        impl std::fmt::Display for Message {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(&self.0)
            }
        }
        impl std::error::Error for Message {}
        Self::new(Message(text.into()))
    }
}

impl std::fmt::Display for BackendFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for BackendFailure {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

impl PartialEq for BackendFailure {
    fn eq(&self, other: &Self) -> bool {
        std::sync::Arc::ptr_eq(&self.0, &other.0) || self.0.to_string() == other.0.to_string()
    }
}

impl Eq for BackendFailure {}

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
    /// The file is larger than the memory budget allows; it is not read.
    #[error(
        "{path}: the file has {size} bytes, above the limit of {max} bytes (the memory budget; set IBVS_MEMORY_BUDGET to change it)"
    )]
    FileTooLarge {
        /// The file.
        path: String,
        /// Its size in bytes (at least; a stream is read only up to the limit).
        size: u64,
        /// The largest file read.
        max: u64,
    },
    /// The memory budget itself is malformed.
    #[error(transparent)]
    Budget(#[from] super::BudgetError),
    /// The image decodes but cannot be processed (no pixels, too large).
    #[error("{path}: {problem}")]
    Frame {
        /// The file.
        path: String,
        /// Why the frame is unusable.
        problem: VisionError,
    },
}
