//! Dispatches `shaders/gain.wgsl`: pixel sum, gain table and gain of eq. 2.7.

use super::{FrameDims, GpuContext, dispatch::Dispatch};
#[cfg(test)]
use super::{GpuError, params::RESULT_WORDS};
#[cfg(test)]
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
    #[cfg(test)]
    pub(crate) fn table_for_partials(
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

#[cfg(test)]
mod tests {
    /// The GPU's gain table of eq. 2.7 (docs/reference.md 2.3), built in 32-bit words, equals
    /// `GainTable::from_sum` for every entry, including pixel sums above 2^32 (carries between
    /// the words) and pixel counts near 2^32.
    #[test]
    fn gain_table_matches_for_large_sums() {
        let Some(ctx) = crate::gpu::testing::context() else {
            return;
        };
        let gain = &ctx.kernels().gain;
        let cases: [(u32, u32, u32, u32); 6] = [
            // (width, height, number of partials, value of each partial)
            (3, 1, 1, 7),
            (640, 480, 300, 160_000),
            (4096, 4096, 4096, 1_044_480),       // S just below 2^32
            (4096, 4200, 4200, 1_044_480),       // S above 2^32
            (65_535, 65_535, 70_000, 1_044_480), // N near 2^32, S ~ 2^36
            (65_535, 65_535, 1, 1),              // tiny mean: every entry clamps to 255 but E(0)
        ];
        for (w, h, count, value) in cases {
            let partials = vec![value; count as usize];
            let s: u64 = u64::from(count) * u64::from(value);
            let n = u64::from(w) * u64::from(h);
            let cpu = crate::vision::GainTable::from_sum(s, n).expect("S > 0");
            let got = gain
                .table_for_partials(&ctx, &partials, w, h)
                .expect("table readback");
            let want: Vec<u32> = cpu.table.iter().map(|&e| u32::from(e)).collect();
            assert_eq!(got, want, "gain table for S = {s}, N = {n}");
        }
    }
}
