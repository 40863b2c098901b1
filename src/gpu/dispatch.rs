//! One recorded compute dispatch and the kernel that makes it: what every stage of the GPU
//! front end hands to the frame's command list (`frame.rs`).

use super::GpuContext;

/// One recorded dispatch: pipeline, its bind group and workgroup counts per frame.
#[derive(Debug, Clone)]
pub struct Dispatch {
    /// What it computes, for per-stage timings.
    pub label: &'static str,
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
    /// Its bind group 0.
    pub bind_group: wgpu::BindGroup,
    /// Workgroups in x and y (z: one per frame).
    pub groups: (u32, u32),
}

/// A compute pipeline of one entry point whose buffers are bound at `0, 1, 2, ...` in order:
/// the shape of the layout, histogram, Otsu, binarization and moment passes.
#[derive(Debug)]
pub struct Kernel {
    label: &'static str,
    pipeline: wgpu::ComputePipeline,
}

impl Kernel {
    /// Compiles entry point `entry` of `source` (the shader file `file`, for error messages).
    pub fn new(ctx: &GpuContext, file: &str, source: &str, entry: &'static str) -> Self {
        let module = ctx.module(file, source);
        Self {
            label: entry,
            pipeline: ctx.pipeline(&module, entry),
        }
    }

    /// The dispatch of `groups` workgroups per frame with `buffers` bound at `0, 1, 2, ...`.
    pub fn dispatch(
        &self,
        ctx: &GpuContext,
        buffers: &[&wgpu::Buffer],
        groups: (u32, u32),
    ) -> Dispatch {
        let entries: Vec<(u32, &wgpu::Buffer)> = (0u32..).zip(buffers.iter().copied()).collect();
        Dispatch {
            label: self.label,
            pipeline: self.pipeline.clone(),
            bind_group: ctx.bind(&self.pipeline, &entries),
            groups,
        }
    }
}

impl Dispatch {
    /// The same dispatch under another label.
    pub fn named(self, label: &'static str) -> Self {
        Self { label, ..self }
    }

    /// Records the dispatch for `frames` frames into a compute pass.
    pub fn record(&self, pass: &mut wgpu::ComputePass<'_>, frames: u32) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.dispatch_workgroups(self.groups.0, self.groups.1, frames);
    }
}
