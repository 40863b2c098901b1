//! Dispatches `shaders/layout.wgsl`: raw frame bytes to the strided layout.

use super::{
    FrameDims, GpuContext,
    dispatch::{Dispatch, Kernel},
};

/// WGSL source (with `shaders/params.wgsl` prepended).
pub const SOURCE: &str = shader_source!("layout.wgsl");

/// The unpack pipeline.
#[derive(Debug)]
pub struct Layout(Kernel);

impl Layout {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        Self(Kernel::new(ctx, "layout.wgsl", SOURCE, "unpack"))
    }

    /// The unpack dispatch from `raw` to `dst`.
    pub fn unpack(
        &self,
        ctx: &GpuContext,
        dims: &FrameDims,
        params: &wgpu::Buffer,
        raw: &wgpu::Buffer,
        dst: &wgpu::Buffer,
    ) -> Dispatch {
        self.0
            .dispatch(ctx, &[params, raw, dst], dims.word_groups())
    }
}
