//! Dispatches `shaders/binarize.wgsl`: the Otsu mask for the frame's threshold.

use super::{FrameDims, GpuContext, frame::Dispatch};

/// WGSL source.
pub const SOURCE: &str = include_str!("../../shaders/binarize.wgsl");

/// The binarization pipeline.
#[derive(Debug)]
pub struct Binarize {
    binarize: wgpu::ComputePipeline,
}

impl Binarize {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        let m = ctx.module("binarize.wgsl", SOURCE);
        Self {
            binarize: ctx.pipeline(&m, "binarize"),
        }
    }

    /// Binarizes `src` into `dst` with `params.threshold` and `params.polarity`.
    pub fn pass(
        &self,
        ctx: &GpuContext,
        dims: &FrameDims,
        params: &wgpu::Buffer,
        src: &wgpu::Buffer,
        dst: &wgpu::Buffer,
    ) -> Dispatch {
        Dispatch {
            label: "binarize",
            pipeline: self.binarize.clone(),
            bind_group: ctx.bind(&self.binarize, &[(0, params), (1, src), (2, dst)]),
            groups: dims.word_groups(),
        }
    }
}
