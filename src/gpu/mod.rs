//! The GPU front end: WGSL compute shaders through wgpu, bit-exact with the CPU reference.
//!
//! One shader per stage in `shaders/` and, next to each, the file here that dispatches it:
//! `layout.rs` (frame upload), `morph.rs` (disk dilation/erosion, for the closing and the
//! speckle opening), `gain.rs` (eq. 2.7), `histogram.rs`, `otsu.rs` (eq. 2.8/2.9),
//! `binarize.rs` and `moments.rs` (eq. 3.1); `docs/architecture.md` maps them. A batch of
//! frames is one submission; a frame's readback is its result record ([`RESULT_WORDS`] words:
//! status, threshold, pixel sum, 28 moments), which [`decode_record`] reads.
//! Each new kernel has a CPU twin, built with the crate's tests, that runs the same steps on
//! the same 32-bit words (the morphology programs, the Otsu scan, the moment reduction and the
//! multi-word arithmetic); the tests hold the shaders, the twins and the CPU reference equal.
//! The shaders use 32-bit integers only, so they also run where 64-bit shader integers do not.
//!
//! The public surface is [`GpuContext`] (an adapter, or the caller's own device),
//! [`GpuExtractor`] (batches of frames in, results out, or frames already on the device through
//! [`DeviceBatch`]), [`GpuParams`] (the uniform block the shaders read) and [`GpuError`].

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

pub(crate) mod binarize;
pub(crate) mod context;
mod dispatch;
pub(crate) mod error;
pub(crate) mod extractor;
pub(crate) mod frame;
pub(crate) mod gain;
pub(crate) mod histogram;
pub(crate) mod layout;
pub(crate) mod moments;
pub(crate) mod morph;
pub(crate) mod otsu;
pub(crate) mod params;
pub(crate) mod sweep;
pub(crate) mod wide;

#[cfg(test)]
mod naga_check;
#[cfg(test)]
mod testing;

pub use context::{GpuContext, describe_adapter};
pub use error::GpuError;
pub use extractor::{
    DEFAULT_BATCH, DeviceBatch, GpuExtractor, StageTime, decode_record, process_cpu_time,
};
pub use frame::FrameDims;
pub use params::{GpuParams, RESULT_WORDS};
