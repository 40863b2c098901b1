//! Per-frame-size geometry (strided layout, workgroup counts) and the buffers of one frame slot.
//!
//! Images on the device are rows padded to whole `u32` words (4 pixels each), so a thread writes
//! one word of one row; sizes and workgroup counts are computed here only, never 0.

use super::{GpuContext, GpuError, Params};
use crate::vision::Polarity;

/// Words handled by one workgroup of the sum and histogram passes (keep in sync with
/// `WORDS_PER_GROUP` in `gain.wgsl` and `histogram.wgsl`).
pub const WORDS_PER_GROUP: u32 = 1024;
/// Side of a moment tile in pixels (keep in sync with `TILE` in `moments.wgsl`).
pub const MOMENT_TILE: u32 = 16;
/// Moments per tile: every `m_pq` with `p + q <= 6`.
pub const MOMENT_COUNT: usize = 28;

/// Geometry of a frame size on the device.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameDims {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Words per padded row.
    pub stride: u32,
    /// Workgroups of the sum and histogram passes.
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
        Self {
            width,
            height,
            stride,
            groups: words
                .div_ceil(u64::from(WORDS_PER_GROUP))
                .min(u64::from(u32::MAX)) as u32,
            tiles_x: width.div_ceil(MOMENT_TILE),
            tiles_y: height.div_ceil(MOMENT_TILE),
        }
    }

    /// Words of one strided image.
    pub fn words(&self) -> u64 {
        u64::from(self.stride) * u64::from(self.height)
    }

    /// Bytes of the raw upload (whole words).
    pub fn raw_bytes(&self) -> u64 {
        (u64::from(self.width) * u64::from(self.height)).div_ceil(4) * 4
    }

    /// Bytes of the per-tile moment sums.
    pub fn tile_bytes(&self) -> u64 {
        u64::from(self.tiles_x) * u64::from(self.tiles_y) * MOMENT_COUNT as u64 * 4
    }

    /// Checks the frame against the device's limits, so no dispatch or binding can fail later.
    pub fn check(&self, limits: &wgpu::Limits) -> Result<(), GpuError> {
        let fail = |reason: String| GpuError::FrameTooLarge {
            width: self.width,
            height: self.height,
            reason,
        };
        // The shaders index pixels with u32 and the gain needs N < 2^32 (gain.wgsl).
        let pixels = u64::from(self.width) * u64::from(self.height);
        if self.words() * 4 > u64::from(u32::MAX) || pixels > u64::from(u32::MAX) {
            return Err(fail("more than 2^32 bytes".into()));
        }
        let binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let largest = (self.words() * 4)
            .max(self.tile_bytes())
            .max(self.raw_bytes());
        if largest > binding {
            return Err(fail(format!(
                "a buffer of {largest} bytes exceeds the storage binding limit {binding}"
            )));
        }
        let dim = limits.max_compute_workgroups_per_dimension;
        let most = self
            .groups
            .max(self.stride.div_ceil(16))
            .max(self.height.div_ceil(16))
            .max(self.tiles_x.div_ceil(16));
        if most > dim {
            return Err(fail(format!(
                "{most} workgroups in one dimension exceed the limit {dim}"
            )));
        }
        Ok(())
    }

    /// The shader parameters for a pass with disk `radius`, threshold and polarity.
    pub fn params(&self, radius: u32, threshold: u8, polarity: Polarity) -> Params {
        Params {
            width: self.width,
            height: self.height,
            stride: self.stride,
            radius,
            threshold: u32::from(threshold),
            polarity: match polarity {
                Polarity::Dark => 0,
                Polarity::Light => 1,
            },
            groups: self.groups,
            tiles_x: self.tiles_x,
        }
    }

    /// Workgroups of a pass with one thread per word on 16x16 workgroups.
    pub fn word_groups(&self) -> (u32, u32) {
        (self.stride.div_ceil(16), self.height.div_ceil(16))
    }
}

/// One recorded dispatch: pipeline, its bind group and workgroup counts.
#[derive(Debug, Clone)]
pub struct Dispatch {
    /// What it computes, for per-stage timings.
    pub label: &'static str,
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
    /// Its bind group 0.
    pub bind_group: wgpu::BindGroup,
    /// Workgroups in x and y.
    pub groups: (u32, u32),
}

/// A compute pipeline of one entry point whose buffers are bound at `0, 1, 2, ...` in order:
/// the shape of the layout, histogram, binarization and moment passes.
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

    /// The dispatch of `groups` workgroups with `buffers` bound at `0, 1, 2, ...`.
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

    /// Records the dispatch into a compute pass.
    pub fn record(&self, pass: &mut wgpu::ComputePass<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.dispatch_workgroups(self.groups.0, self.groups.1, 1);
    }
}

/// The device buffers of one frame in flight, created once per frame size and reused.
#[derive(Debug)]
pub struct FrameSlot {
    /// Linear upload when rows are not whole words (else frames go straight into `input`).
    pub raw: Option<wgpu::Buffer>,
    /// `I`, strided.
    pub input: wgpu::Buffer,
    /// Between the two halves of the closing and of the opening.
    pub tmp: wgpu::Buffer,
    /// `C = closing(I)`.
    pub closed: wgpu::Buffer,
    /// `E`, the enhanced frame.
    pub enhanced: wgpu::Buffer,
    /// The Otsu mask.
    pub binary: wgpu::Buffer,
    /// The mask after the speckle opening.
    pub mask: wgpu::Buffer,
    /// Partial pixel sums, one per workgroup.
    pub partials: wgpu::Buffer,
    /// The 511-entry gain table.
    pub table: wgpu::Buffer,
    /// The 256-bin histogram of `E`.
    pub hist: wgpu::Buffer,
    /// Per-tile moment sums.
    pub tiles: wgpu::Buffer,
    /// Parameters of the closing and the gain (radius `r`).
    pub params_close: wgpu::Buffer,
    /// Parameters of the binarization and the opening (radius `rs`, the frame's threshold).
    pub params_open: wgpu::Buffer,
    /// Readback of the histogram then the partial sums.
    pub stage1: wgpu::Buffer,
    /// Readback of the tile moments.
    pub stage2: wgpu::Buffer,
    /// Dispatches up to the histogram.
    pub phase1: Vec<Dispatch>,
    /// Dispatches from the binarization to the moments.
    pub phase2: Vec<Dispatch>,
    /// The buffer the moments read (the mask, or the Otsu mask when `rs = 0`).
    pub final_mask_is_binary: bool,
}

impl FrameSlot {
    /// Creates the buffers and records the dispatches for one frame size.
    pub fn new(ctx: &GpuContext, dims: &FrameDims, vp: &crate::vision::Params) -> Self {
        use wgpu::BufferUsages as U;
        let device = &ctx.device;
        let buf = |label: &str, size: u64, usage: wgpu::BufferUsages| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(4),
                usage,
                mapped_at_creation: false,
            })
        };
        let image = dims.words() * 4;
        let img = U::STORAGE | U::COPY_SRC | U::COPY_DST;
        let raw = (!dims.width.is_multiple_of(4))
            .then(|| buf("raw", dims.raw_bytes(), U::STORAGE | U::COPY_DST));
        let input = buf("input", image, img);
        let tmp = buf("tmp", image, img);
        let closed = buf("closed", image, img);
        let enhanced = buf("enhanced", image, img);
        let binary = buf("binary", image, img);
        let mask = buf("mask", image, img);
        let partials = buf(
            "partials",
            u64::from(dims.groups) * 4,
            U::STORAGE | U::COPY_SRC,
        );
        let table = buf("table", 511 * 4, U::STORAGE | U::COPY_SRC);
        let hist = buf("hist", 256 * 4, U::STORAGE | U::COPY_SRC | U::COPY_DST);
        let tiles = buf("tiles", dims.tile_bytes(), U::STORAGE | U::COPY_SRC);
        let uniform = U::UNIFORM | U::COPY_DST;
        let params_close = buf(
            "params_close",
            std::mem::size_of::<Params>() as u64,
            uniform,
        );
        let params_open = buf("params_open", std::mem::size_of::<Params>() as u64, uniform);
        let stage1 = buf(
            "stage1",
            (256 + u64::from(dims.groups)) * 4,
            U::MAP_READ | U::COPY_DST,
        );
        let stage2 = buf("stage2", dims.tile_bytes(), U::MAP_READ | U::COPY_DST);
        let pc = dims.params(vp.radius, 0, vp.polarity);
        ctx.queue
            .write_buffer(&params_close, 0, bytemuck::bytes_of(&pc));
        let po = dims.params(vp.speckle_radius, 0, vp.polarity);
        ctx.queue
            .write_buffer(&params_open, 0, bytemuck::bytes_of(&po));

        let k = ctx.kernels();
        let mut phase1 = Vec::new();
        if let Some(raw) = &raw {
            phase1.push(
                k.layout
                    .unpack(ctx, dims, &params_close, raw, &input)
                    .named("unpack"),
            );
        }
        phase1.push(
            k.morph
                .pass(ctx, dims, vp.radius, true, &params_close, &input, &tmp)
                .named("closing: dilate"),
        );
        phase1.push(
            k.morph
                .pass(ctx, dims, vp.radius, false, &params_close, &tmp, &closed)
                .named("closing: erode"),
        );
        phase1.extend(k.gain.passes(
            ctx,
            dims,
            &params_close,
            &input,
            &closed,
            &partials,
            &table,
            &enhanced,
        ));
        phase1.push(k.histogram.pass(ctx, dims, &params_close, &enhanced, &hist));

        let mut phase2 = vec![k.binarize.pass(ctx, dims, &params_open, &enhanced, &binary)];
        let final_mask_is_binary = vp.speckle_radius == 0;
        let moments_src = if final_mask_is_binary {
            &binary
        } else {
            // Speckle opening (docs/reference.md 2.6): erosion then dilation with disk(rs).
            let rs = vp.speckle_radius;
            phase2.push(
                k.morph
                    .pass(ctx, dims, rs, false, &params_open, &binary, &tmp)
                    .named("speckle: erode"),
            );
            phase2.push(
                k.morph
                    .pass(ctx, dims, rs, true, &params_open, &tmp, &mask)
                    .named("speckle: dilate"),
            );
            &mask
        };
        phase2.push(k.moments.pass(ctx, dims, &params_open, moments_src, &tiles));
        Self {
            raw,
            input,
            tmp,
            closed,
            enhanced,
            binary,
            mask,
            partials,
            table,
            hist,
            tiles,
            params_close,
            params_open,
            stage1,
            stage2,
            phase1,
            phase2,
            final_mask_is_binary,
        }
    }

    /// Queues the upload of a frame of this slot's size.
    pub fn upload(&self, queue: &wgpu::Queue, data: &[u8]) {
        match &self.raw {
            None => queue.write_buffer(&self.input, 0, data),
            Some(raw) => {
                // Uploads are whole words: the last partial word goes separately, zero-padded.
                let whole = data.len() / 4 * 4;
                if whole > 0 {
                    queue.write_buffer(raw, 0, &data[..whole]);
                }
                if whole < data.len() {
                    let mut tail = [0u8; 4];
                    tail[..data.len() - whole].copy_from_slice(&data[whole..]);
                    queue.write_buffer(raw, whole as u64, &tail);
                }
            }
        }
    }
}
