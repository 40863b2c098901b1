//! Dispatches `shaders/gain.wgsl`: pixel sum, gain table and gain of eq. 2.7.

use super::{FrameDims, GpuContext, frame::Dispatch};

/// WGSL source.
pub const SOURCE: &str = include_str!("../../shaders/gain.wgsl");

/// The sum, table and apply pipelines.
#[derive(Debug)]
pub struct Gain {
    sum: wgpu::ComputePipeline,
    table: wgpu::ComputePipeline,
    apply: wgpu::ComputePipeline,
}

impl Gain {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        let m = ctx.module("gain.wgsl", SOURCE);
        Self {
            sum: ctx.pipeline(&m, "sum"),
            table: ctx.pipeline(&m, "build_table"),
            apply: ctx.pipeline(&m, "apply"),
        }
    }

    /// The three dispatches: `partials` from `input`, `table` from `partials`, `dst` from
    /// `input`, `closed` and `table`.
    #[allow(clippy::too_many_arguments)]
    pub fn passes(
        &self,
        ctx: &GpuContext,
        dims: &FrameDims,
        params: &wgpu::Buffer,
        input: &wgpu::Buffer,
        closed: &wgpu::Buffer,
        partials: &wgpu::Buffer,
        table: &wgpu::Buffer,
        dst: &wgpu::Buffer,
    ) -> [Dispatch; 3] {
        [
            Dispatch {
                label: "gain: sum",
                pipeline: self.sum.clone(),
                bind_group: ctx.bind(&self.sum, &[(0, params), (1, input), (3, partials)]),
                groups: (dims.groups, 1),
            },
            Dispatch {
                label: "gain: table",
                pipeline: self.table.clone(),
                bind_group: ctx.bind(&self.table, &[(0, params), (3, partials), (4, table)]),
                groups: (1, 1),
            },
            Dispatch {
                label: "gain: apply",
                pipeline: self.apply.clone(),
                bind_group: ctx.bind(
                    &self.apply,
                    &[(0, params), (1, input), (2, closed), (4, table), (5, dst)],
                ),
                groups: dims.word_groups(),
            },
        ]
    }
}
