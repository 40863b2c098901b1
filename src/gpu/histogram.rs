//! Dispatches `shaders/histogram.wgsl`: the 256-bin histogram of the enhanced frame.

use super::{FrameDims, GpuContext, frame::Dispatch};

/// WGSL source.
pub const SOURCE: &str = include_str!("../../shaders/histogram.wgsl");

/// The histogram pipeline.
#[derive(Debug)]
pub struct Histogram {
    histogram: wgpu::ComputePipeline,
}

impl Histogram {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        let m = ctx.module("histogram.wgsl", SOURCE);
        Self {
            histogram: ctx.pipeline(&m, "histogram"),
        }
    }

    /// Adds the histogram of `src` into `hist` (cleared beforehand by the caller).
    pub fn pass(
        &self,
        ctx: &GpuContext,
        dims: &FrameDims,
        params: &wgpu::Buffer,
        src: &wgpu::Buffer,
        hist: &wgpu::Buffer,
    ) -> Dispatch {
        Dispatch {
            label: "histogram",
            pipeline: self.histogram.clone(),
            bind_group: ctx.bind(&self.histogram, &[(0, params), (1, src), (2, hist)]),
            groups: (dims.groups, 1),
        }
    }
}
