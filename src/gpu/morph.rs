//! Dispatches `shaders/morph.wgsl`: dilation and erosion with disk(r), for the closing
//! (thesis 2.2) and the speckle opening (docs/reference.md 2.6).

use super::{FrameDims, GpuContext, frame::Dispatch};

/// WGSL source (with `shaders/params.wgsl` prepended).
pub const SOURCE: &str = shader_source!("morph.wgsl");

/// Workgroup tile capacity in pixels (keep in sync with `TILE_CAP` in `morph.wgsl`).
pub const TILE_CAP: u32 = 3840;
/// Largest radius the shader's 32-bit arithmetic takes (`r^2` and tile indices stay far below
/// 2^31).
pub const MAX_RADIUS: u32 = 4096;

/// Whether the 64x16 tile with its r-wide apron fits the workgroup memory.
///
/// ```
/// assert!(ibvs::gpu::morph::fits_tile(13));
/// assert!(!ibvs::gpu::morph::fits_tile(14));
/// ```
pub fn fits_tile(r: u32) -> bool {
    r <= 64 && (64 + 2 * r) * (16 + 2 * r) <= TILE_CAP
}

/// The four morphology pipelines.
#[derive(Debug)]
pub struct Morph {
    dilate_tiled: wgpu::ComputePipeline,
    erode_tiled: wgpu::ComputePipeline,
    dilate_direct: wgpu::ComputePipeline,
    erode_direct: wgpu::ComputePipeline,
}

impl Morph {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        let m = ctx.module("morph.wgsl", SOURCE);
        Self {
            dilate_tiled: ctx.pipeline(&m, "dilate_tiled"),
            erode_tiled: ctx.pipeline(&m, "erode_tiled"),
            dilate_direct: ctx.pipeline(&m, "dilate_direct"),
            erode_direct: ctx.pipeline(&m, "erode_direct"),
        }
    }

    /// A dilation (or erosion) of `src` into `dst` with disk(`radius`); `params.radius` must be
    /// `radius`. Radii whose tile does not fit shared memory read the frame directly.
    #[allow(clippy::too_many_arguments)]
    pub fn pass(
        &self,
        ctx: &GpuContext,
        dims: &FrameDims,
        radius: u32,
        dilation: bool,
        params: &wgpu::Buffer,
        src: &wgpu::Buffer,
        dst: &wgpu::Buffer,
    ) -> Dispatch {
        let (pipeline, groups) = match (fits_tile(radius), dilation) {
            (true, true) => (&self.dilate_tiled, self.tile_groups(dims)),
            (true, false) => (&self.erode_tiled, self.tile_groups(dims)),
            (false, true) => (&self.dilate_direct, dims.word_groups()),
            (false, false) => (&self.erode_direct, dims.word_groups()),
        };
        Dispatch {
            label: "morph",
            pipeline: pipeline.clone(),
            bind_group: ctx.bind(pipeline, &[(0, params), (1, src), (2, dst)]),
            groups,
        }
    }

    fn tile_groups(&self, dims: &FrameDims) -> (u32, u32) {
        (dims.width.div_ceil(64), dims.height.div_ceil(16))
    }
}
