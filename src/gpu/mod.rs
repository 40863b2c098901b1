//! The GPU front end: WGSL compute shaders through wgpu, bit-exact with the CPU reference.
//!
//! One shader per stage in `shaders/` and, next to each, the file here that dispatches it:
//! [`layout`] (frame upload), [`morph`] (disk dilation/erosion, for the closing and the speckle
//! opening), [`gain`] (eq. 2.7), [`histogram`], [`otsu`] (eq. 2.8/2.9), [`binarize`] and
//! [`moments`] (eq. 3.1). A batch of frames is one submission; a frame's readback is its result
//! record ([`params::RESULT_WORDS`] words: status, threshold, pixel sum, 28 moments).
//! Each new kernel has a CPU twin that runs the same steps on the same words
//! ([`morph::twin`], [`otsu::otsu_scan`], [`moments::frame_moments`], [`wide`]).
//! The shaders use 32-bit integers only, so they also run where 64-bit shader integers do not.

/// The WGSL source of `shaders/$file` with `shaders/params.wgsl` (the one `struct Params`)
/// prepended.
macro_rules! shader_source {
    ($file:literal) => {
        concat!(
            include_str!("../../shaders/params.wgsl"),
            include_str!(concat!("../../shaders/", $file))
        )
    };
}

pub mod binarize;
pub mod context;
pub mod error;
pub mod extractor;
pub mod frame;
pub mod gain;
pub mod histogram;
pub mod layout;
pub mod moments;
pub mod morph;
pub mod otsu;
pub mod params;
pub mod wide;

pub use context::{GpuContext, describe_adapter};
pub use error::GpuError;
pub use extractor::{DEFAULT_BATCH, DeviceBatch, GpuExtractor, StageTime, process_cpu_time};
pub use frame::FrameDims;
pub use params::Params;
