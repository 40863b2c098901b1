//! Dispatches `shaders/histogram.wgsl`: the 256-bin histogram of the enhanced frame.

use super::{
    FrameDims, GpuContext,
    dispatch::{Dispatch, Kernel},
};

/// WGSL source (with `shaders/params.wgsl` prepended).
pub const SOURCE: &str = shader_source!("histogram.wgsl");

/// The histogram pipeline.
#[derive(Debug)]
pub struct Histogram(Kernel);

impl Histogram {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        Self(Kernel::new(ctx, "histogram.wgsl", SOURCE, "histogram"))
    }

    /// Adds the histogram of each frame of `src` into its 256 bins of `hist` (cleared beforehand
    /// by the caller).
    pub fn pass(
        &self,
        ctx: &GpuContext,
        dims: &FrameDims,
        params: &wgpu::Buffer,
        src: &wgpu::Buffer,
        hist: &wgpu::Buffer,
    ) -> Dispatch {
        self.0.dispatch(ctx, &[params, src, hist], (dims.groups, 1))
    }
}
