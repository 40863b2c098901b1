//! Dispatches `shaders/layout.wgsl`: raw frame bytes to the strided layout.

use super::{FrameDims, GpuContext, frame::Dispatch};

/// WGSL source.
pub const SOURCE: &str = include_str!("../../shaders/layout.wgsl");

/// The unpack pipeline.
#[derive(Debug)]
pub struct Layout {
    unpack: wgpu::ComputePipeline,
}

impl Layout {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        let m = ctx.module("layout.wgsl", SOURCE);
        Self {
            unpack: ctx.pipeline(&m, "unpack"),
        }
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
        Dispatch {
            label: "unpack",
            pipeline: self.unpack.clone(),
            bind_group: ctx.bind(&self.unpack, &[(0, params), (1, raw), (2, dst)]),
            groups: dims.word_groups(),
        }
    }
}
