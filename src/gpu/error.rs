//! Errors of the GPU backend.

use thiserror::Error;

/// Why the GPU backend could not be opened or could not process a frame.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum GpuError {
    /// No adapter that can run compute shaders was found.
    #[error("no GPU adapter with compute shaders found; adapters seen: {found}")]
    NoAdapter {
        /// The adapters that were enumerated, one description each (or "none").
        found: String,
    },
    /// `WGPU_ADAPTER_NAME` names no usable adapter.
    #[error("WGPU_ADAPTER_NAME={wanted:?} matches no usable adapter; adapters seen: {found}")]
    NoMatchingAdapter {
        /// The value of `WGPU_ADAPTER_NAME`.
        wanted: String,
        /// The adapters that were enumerated.
        found: String,
    },
    /// The adapter lacks a capability or a limit the shaders need.
    #[error("adapter {adapter} cannot run the shaders: {what}")]
    Capability {
        /// The adapter's description.
        adapter: String,
        /// What is missing.
        what: String,
    },
    /// The device could not be created.
    #[error("could not open a device on {adapter}: {reason}")]
    Device {
        /// The adapter's description.
        adapter: String,
        /// The driver's reason.
        reason: String,
    },
    /// A frame exceeds the device's buffer or dispatch limits.
    #[error("a {width}x{height} frame exceeds the device limits: {reason}")]
    FrameTooLarge {
        /// Frame width.
        width: u32,
        /// Frame height.
        height: u32,
        /// Which limit.
        reason: String,
    },
    /// A disk radius too large for 32-bit shader arithmetic.
    #[error("disk radius {radius} is above the GPU backend's maximum {max}")]
    RadiusTooLarge {
        /// The radius asked for.
        radius: u32,
        /// The largest supported radius.
        max: u32,
    },
    /// Reading results back from the device failed.
    #[error("GPU readback failed: {0}")]
    Readback(String),
}
