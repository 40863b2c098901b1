//! Per-frame-size geometry (strided layout, workgroup counts) and the buffers and recorded
//! dispatches of one batch of frames.
//!
//! Images on the device are rows padded to whole `u32` words (4 pixels each), so a thread writes
//! one word of one row; frame `z` of a batch is the `z`-th image of each buffer and workgroup
//! row `z` of each dispatch. Sizes and workgroup counts are computed here only, never 0.

use super::{
    GpuContext, GpuError, GpuParams,
    morph::{Buf, Plans},
    params::{RESULT_WORDS, TABLE_LEN, WORDS_PER_GROUP},
};
use crate::vision::Polarity;

/// Geometry of a frame size on the device.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameDims {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Words per padded row.
    pub stride: u32,
    /// Workgroups per frame of the sum and histogram passes.
    pub groups: u32,
    /// Moment tiles per row.
    pub tiles_x: u32,
    /// Moment tiles per column.
    pub tiles_y: u32,
}

impl FrameDims {
    /// The geometry of a `width` x `height` frame (both at least 1).
    pub fn new(width: u32, height: u32) -> Self {
        let stride = width.div_ceil(4);
        let words = u64::from(stride) * u64::from(height);
        let tile = super::params::MOMENT_TILE;
        Self {
            width,
            height,
            stride,
            groups: words
                .div_ceil(u64::from(WORDS_PER_GROUP))
                .min(u64::from(u32::MAX)) as u32,
            tiles_x: width.div_ceil(tile),
            tiles_y: height.div_ceil(tile),
        }
    }

    /// Words of one strided image.
    pub fn words(&self) -> u64 {
        u64::from(self.stride) * u64::from(self.height)
    }

    /// Bytes of one raw frame (rows back to back), in whole words.
    pub fn raw_bytes(&self) -> u64 {
        (u64::from(self.width) * u64::from(self.height)).div_ceil(4) * 4
    }

    /// Checks `batch` frames against the device's limits, so no dispatch or binding can fail
    /// later.
    pub fn check(&self, limits: &wgpu::Limits, plans: &Plans, batch: u32) -> Result<(), GpuError> {
        let fail = |reason: String| GpuError::FrameTooLarge {
            width: self.width,
            height: self.height,
            reason,
        };
        // The shaders index words with u32 and the gain needs N < 2^32 (gain.wgsl).
        let pixels = u64::from(self.width) * u64::from(self.height);
        let b = u64::from(batch);
        let largest = [
            self.words() * 4,
            self.raw_bytes(),
            plans.pad.map(|g| u64::from(g.frame()) * 4).unwrap_or(0),
            plans.level_words(self) * 4,
        ]
        .into_iter()
        .max()
        .unwrap_or(0)
            * b;
        if largest > u64::from(u32::MAX) || pixels > u64::from(u32::MAX) {
            return Err(fail(format!(
                "a batch of {batch} needs a buffer of {largest} bytes, more than 2^32"
            )));
        }
        let binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        if largest > binding {
            return Err(fail(format!(
                "a batch of {batch} needs a buffer of {largest} bytes, above the storage binding \
                 limit {binding}"
            )));
        }
        let dim = limits.max_compute_workgroups_per_dimension;
        let pad_side = plans
            .pad
            .map(|g| (g.width / 4).max(g.height).div_ceil(16))
            .unwrap_or(0);
        let most = self
            .groups
            .max(self.stride.div_ceil(16))
            .max(self.height.div_ceil(16))
            .max(self.tiles_x.div_ceil(16))
            .max(pad_side)
            .max(batch);
        if most > dim {
            return Err(fail(format!(
                "{most} workgroups in one dimension exceed the limit {dim}"
            )));
        }
        Ok(())
    }

    /// The shader parameters of this frame size.
    pub fn params(&self, polarity: Polarity) -> GpuParams {
        GpuParams {
            width: self.width,
            height: self.height,
            stride: self.stride,
            frame_words: self.stride * self.height,
            polarity: match polarity {
                Polarity::Dark => 0,
                Polarity::Light => 1,
            },
            groups: self.groups,
            tiles_x: self.tiles_x,
            tiles_y: self.tiles_y,
            first_frame: 0,
        }
    }

    /// Workgroups of a pass with one thread per word on 16x16 workgroups.
    pub fn word_groups(&self) -> (u32, u32) {
        (self.stride.div_ceil(16), self.height.div_ceil(16))
    }
}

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

/// The device buffers of a batch of up to `batch` frames of one size, created once and reused,
/// and the dispatches of the whole front end on them.
#[derive(Debug)]
pub struct BatchSlots {
    /// Linear upload when rows are not whole words (else frames go straight into `input`).
    pub raw: Option<wgpu::Buffer>,
    /// `I`, strided.
    pub input: wgpu::Buffer,
    /// `C = closing(I)`.
    pub closed: wgpu::Buffer,
    /// `E`, the enhanced frame.
    pub enhanced: wgpu::Buffer,
    /// The Otsu mask.
    pub binary: wgpu::Buffer,
    /// The mask after the speckle opening.
    pub mask: wgpu::Buffer,
    /// The 256-bin histograms of `E`.
    pub hist: wgpu::Buffer,
    /// Each frame's result record: status, threshold, pixel sum, moments.
    pub results: wgpu::Buffer,
    /// Readback of the result records.
    pub readback: wgpu::Buffer,
    /// Every dispatch of the front end, in order: one list for all frames (layered), or one
    /// per frame.
    lists: Vec<Vec<Dispatch>>,
    /// The buffers alive only for the dispatches' bindings (pads, tables, uniforms).
    _keep: Vec<wgpu::Buffer>,
}

impl BatchSlots {
    /// Creates the buffers and records the dispatches for `batch` frames of `dims`: `layered`,
    /// each dispatch takes every frame of the batch (one workgroup layer per frame), else each
    /// frame has its own dispatches, run frame after frame (which keeps one frame's images in a
    /// CPU's caches, for a software adapter).
    pub fn new(
        ctx: &GpuContext,
        dims: &FrameDims,
        plans: &Plans,
        vp: &crate::vision::Params,
        batch: u32,
        layered: bool,
    ) -> Self {
        use wgpu::BufferUsages as U;
        let device = &ctx.device;
        let b = u64::from(batch);
        let buf = |label: &str, size: u64, usage: wgpu::BufferUsages| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(4),
                usage,
                mapped_at_creation: false,
            })
        };
        let image = dims.words() * 4 * b;
        let img = U::STORAGE | U::COPY_SRC | U::COPY_DST;
        let raw = (!dims.width.is_multiple_of(4))
            .then(|| buf("raw", dims.raw_bytes() * b, U::STORAGE | U::COPY_DST));
        let input = buf("input", image, img);
        let closed = buf("closed", image, img);
        let enhanced = buf("enhanced", image, img);
        let binary = buf("binary", image, img);
        let mask = buf("mask", image, img);
        let tmp = buf("tmp", image, U::STORAGE);
        let pad_bytes = plans.pad.map(|g| u64::from(g.frame()) * 4).unwrap_or(0) * b;
        let pads = [0, 1, 2].map(|_| buf("pad", pad_bytes, U::STORAGE));
        let levels = buf("levels", plans.level_words(dims) * 4 * b, U::STORAGE);
        let partials = buf("partials", u64::from(dims.groups) * 4 * b, U::STORAGE);
        let table = buf("table", u64::from(TABLE_LEN) * 4 * b, U::STORAGE);
        let hist = buf("hist", 256 * 4 * b, U::STORAGE | U::COPY_DST);
        let record = u64::from(RESULT_WORDS) * 4;
        let results = buf(
            "results",
            record * b,
            U::STORAGE | U::COPY_SRC | U::COPY_DST,
        );
        let readback = buf("readback", record * b, U::MAP_READ | U::COPY_DST);
        let half = |p: &super::morph::Program| {
            let b = buf(
                "half widths",
                4 * p.half_widths.len() as u64,
                U::STORAGE | U::COPY_DST,
            );
            ctx.queue
                .write_buffer(&b, 0, bytemuck::cast_slice(&p.half_widths));
            b
        };
        let half_close = half(&plans.closing);
        let half_open = half(&plans.opening);

        let k = ctx.kernels();
        let mut uniforms = Vec::new();
        // One list of dispatches for all frames (workgroup layer z = frame z), or one per frame.
        let firsts: Vec<u32> = if layered {
            vec![0]
        } else {
            (0..batch).collect()
        };
        let lists = firsts
            .into_iter()
            .map(|first| {
                let params = buf(
                    "params",
                    std::mem::size_of::<GpuParams>() as u64,
                    U::UNIFORM | U::COPY_DST,
                );
                let p = GpuParams {
                    first_frame: first,
                    ..dims.params(vp.polarity)
                };
                ctx.queue.write_buffer(&params, 0, bytemuck::bytes_of(&p));
                let mut d = Vec::new();
                if let Some(raw) = &raw {
                    d.push(
                        k.layout
                            .unpack(ctx, dims, &params, raw, &input)
                            .named("unpack"),
                    );
                }
                {
                    let r = |buf: Buf| match buf {
                        Buf::Input => &input,
                        Buf::Output => &closed,
                        Buf::Tmp => &tmp,
                        Buf::Pad(i) => &pads[usize::from(i)],
                        Buf::Levels => &levels,
                        Buf::Half => &half_close,
                    };
                    d.extend(
                        k.morph
                            .dispatches(ctx, &plans.closing, "closing", first, &r),
                    );
                }
                d.extend(k.gain.passes(
                    ctx, dims, &params, &input, &closed, &partials, &table, &enhanced, &results,
                ));
                d.push(k.histogram.pass(ctx, dims, &params, &enhanced, &hist));
                d.push(k.otsu.pass(ctx, &params, &hist, &results));
                d.push(
                    k.binarize
                        .pass(ctx, dims, &params, &enhanced, &binary, &results),
                );
                {
                    let r = |buf: Buf| match buf {
                        Buf::Input => &binary,
                        Buf::Output => &mask,
                        Buf::Tmp => &tmp,
                        Buf::Pad(i) => &pads[usize::from(i)],
                        Buf::Levels => &levels,
                        Buf::Half => &half_open,
                    };
                    d.extend(
                        k.morph
                            .dispatches(ctx, &plans.opening, "speckle opening", first, &r),
                    );
                }
                d.push(k.moments.pass(ctx, dims, &params, &mask, &results));
                uniforms.push(params);
                d
            })
            .collect();
        let [p0, p1, p2] = pads;
        Self {
            raw,
            input,
            closed,
            enhanced,
            binary,
            mask,
            hist,
            results,
            readback,
            lists,
            _keep: [
                tmp, p0, p1, p2, levels, partials, table, half_close, half_open,
            ]
            .into_iter()
            .chain(uniforms)
            .collect(),
        }
    }

    /// The dispatches that compute frame 0 (with one frame per dispatch).
    pub fn first_frame_dispatches(&self) -> &[Dispatch] {
        &self.lists[0]
    }

    /// Queues the upload of frame `z` of the batch (a frame of this size, rows back to back).
    pub fn upload(&self, queue: &wgpu::Queue, z: u32, dims: &FrameDims, data: &[u8]) {
        let (target, start) = match &self.raw {
            None => (&self.input, dims.words() * 4 * u64::from(z)),
            Some(raw) => (raw, dims.raw_bytes() * u64::from(z)),
        };
        // Uploads are whole words: the last partial word goes separately, zero-padded.
        let whole = data.len() / 4 * 4;
        if whole > 0 {
            queue.write_buffer(target, start, &data[..whole]);
        }
        if whole < data.len() {
            let mut tail = [0u8; 4];
            tail[..data.len() - whole].copy_from_slice(&data[whole..]);
            queue.write_buffer(target, start + whole as u64, &tail);
        }
    }

    /// The buffer frames are uploaded to and the bytes of one frame in it.
    pub fn upload_target(&self, dims: &FrameDims) -> (&wgpu::Buffer, u64) {
        match &self.raw {
            None => (&self.input, dims.words() * 4),
            Some(raw) => (raw, dims.raw_bytes()),
        }
    }

    /// Records the whole front end for the first `frames` frames: clears, every dispatch in one
    /// compute pass, and the copy of the result records to the readback buffer.
    pub fn encode(&self, enc: &mut wgpu::CommandEncoder, frames: u32) {
        let record = u64::from(RESULT_WORDS) * 4;
        enc.clear_buffer(&self.hist, 0, Some(256 * 4 * u64::from(frames)));
        enc.clear_buffer(&self.results, 0, Some(record * u64::from(frames)));
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            if self.lists.len() == 1 {
                for d in &self.lists[0] {
                    d.record(&mut pass, frames);
                }
            } else {
                for list in &self.lists[..frames as usize] {
                    for d in list {
                        d.record(&mut pass, 1);
                    }
                }
            }
        }
        enc.copy_buffer_to_buffer(
            &self.results,
            0,
            &self.readback,
            0,
            record * u64::from(frames),
        );
    }
}
