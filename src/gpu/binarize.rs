//! Dispatches `shaders/binarize.wgsl`: the Otsu mask for the frame's threshold.

use super::{
    FrameDims, GpuContext,
    dispatch::{Dispatch, Kernel},
};

/// WGSL source (with `shaders/params.wgsl` prepended).
pub const SOURCE: &str = shader_source!("binarize.wgsl");

/// The binarization pipeline.
#[derive(Debug)]
pub struct Binarize(Kernel);

impl Binarize {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        Self(Kernel::new(ctx, "binarize.wgsl", SOURCE, "binarize"))
    }

    /// Binarizes `src` into `dst` with each frame's threshold from `results` and
    /// `params.polarity`.
    pub fn pass(
        &self,
        ctx: &GpuContext,
        dims: &FrameDims,
        params: &wgpu::Buffer,
        src: &wgpu::Buffer,
        dst: &wgpu::Buffer,
        results: &wgpu::Buffer,
    ) -> Dispatch {
        self.0
            .dispatch(ctx, &[params, src, dst, results], dims.word_groups())
    }
}
