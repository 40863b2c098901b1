//! Dispatches `shaders/gain.wgsl`: pixel sum, gain table and gain of eq. 2.7.

use super::{FrameDims, GpuContext, GpuError, frame::Dispatch, params::RESULT_WORDS};
use crate::vision::Polarity;

/// WGSL source (with `shaders/params.wgsl` and `shaders/wide.wgsl` prepended).
pub const SOURCE: &str = concat!(
    include_str!("../../shaders/params.wgsl"),
    include_str!("../../shaders/wide.wgsl"),
    include_str!("../../shaders/gain.wgsl")
);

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

    /// The three dispatches: `partials` from `input`, `table` (and each frame's pixel sum in
    /// `results`) from `partials`, `dst` from `input`, `closed` and `table`.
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
        results: &wgpu::Buffer,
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
                bind_group: ctx.bind(
                    &self.table,
                    &[(0, params), (3, partials), (4, table), (6, results)],
                ),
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

    /// Runs the table pass alone on the given partial sums for a `width` x `height` frame and
    /// reads the 511 entries back: checks eq. 2.7's table for any `S` and `N`, including sums
    /// above 2^32 that only very large frames reach.
    pub fn table_for_partials(
        &self,
        ctx: &GpuContext,
        partials: &[u32],
        width: u32,
        height: u32,
    ) -> Result<Vec<u32>, GpuError> {
        use wgpu::BufferUsages as U;
        let mut params = FrameDims::new(width, height).params(Polarity::Dark);
        params.groups = partials.len() as u32;
        let make = |size: u64, usage: wgpu::BufferUsages| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("table check"),
                size: size.max(4),
                usage,
                mapped_at_creation: false,
            })
        };
        let uniform = make(
            std::mem::size_of_val(&params) as u64,
            U::UNIFORM | U::COPY_DST,
        );
        let sums = make(4 * partials.len() as u64, U::STORAGE | U::COPY_DST);
        let table = make(511 * 4, U::STORAGE | U::COPY_SRC);
        let results = make(u64::from(RESULT_WORDS) * 4, U::STORAGE);
        let staging = make(511 * 4, U::MAP_READ | U::COPY_DST);
        ctx.queue
            .write_buffer(&uniform, 0, bytemuck::bytes_of(&params));
        ctx.queue
            .write_buffer(&sums, 0, bytemuck::cast_slice(partials));
        let bind = ctx.bind(
            &self.table,
            &[(0, &uniform), (3, &sums), (4, &table), (6, &results)],
        );
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.table);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(1, 1, 1);
        }
        enc.copy_buffer_to_buffer(&table, 0, &staging, 0, 511 * 4);
        ctx.queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        ctx.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let out = {
            let view = staging
                .get_mapped_range(..)
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            bytemuck::cast_slice::<u8, u32>(&view).to_vec()
        };
        staging.unmap();
        Ok(out)
    }
}
