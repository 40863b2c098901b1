//! [`GpuExtractor`]: the GPU front end behind [`FeatureExtractor`].
//!
//! A frame runs in two submissions: up to the histogram, then (after Otsu's threshold is chosen
//! on the CPU from the read-back histogram) from the binarization to the tile moments. Frames
//! are processed in groups of `batch` per submission on two alternating sets of slots, so a
//! group's upload and first half are queued before the previous group's moments are read back.

use super::{
    FrameDims, GpuContext, GpuError,
    frame::{FrameSlot, MOMENT_COUNT},
    moments::combine,
    morph::MAX_RADIUS,
};
use crate::vision::{
    FeatureExtractor, FrameResult, GainTable, Params, Stages, VisionError, check_frame_size,
    otsu_threshold,
};
use image::GrayImage;
use std::sync::{Arc, Mutex};

/// Frames per submission unless told otherwise.
pub const DEFAULT_BATCH: usize = 4;

/// The GPU front end.
#[derive(Debug)]
pub struct GpuExtractor {
    ctx: Arc<GpuContext>,
    params: Params,
    batch: usize,
    dims: Option<FrameDims>,
    slots: Vec<FrameSlot>,
}

/// What the first half gave for one frame: pixel sum and threshold.
#[derive(Debug, Clone, Copy)]
struct Half {
    sum: u64,
    threshold: u8,
}

/// A group whose second half is submitted and whose readback is pending.
struct Pending {
    base: usize,
    start: usize,
    halves: Vec<Result<Half, VisionError>>,
    images: Vec<Option<wgpu::Buffer>>,
    mapped: Vec<MapFlag>,
    submission: Option<wgpu::SubmissionIndex>,
}

type MapFlag = Arc<Mutex<Option<Result<(), wgpu::BufferAsyncError>>>>;

/// One frame's outcome: the result and, when asked, the stage images.
type Output = Result<(FrameResult, Option<Stages>), VisionError>;

fn backend(e: impl std::fmt::Display) -> VisionError {
    VisionError::Backend(crate::vision::BackendFailure::message(e.to_string()))
}

fn map_read(buffer: &wgpu::Buffer) -> MapFlag {
    let flag: MapFlag = Arc::new(Mutex::new(None));
    let f = flag.clone();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        if let Ok(mut g) = f.lock() {
            *g = Some(r);
        }
    });
    flag
}

/// The outcome of a `map_async` after its submission was waited for.
///
/// The device is shared between threads, and `poll` on one thread can find the submission
/// finished while another thread's `poll` is still running the map callbacks it collected. So a
/// missing outcome is waited for (polling again, yielding in between) for up to a second before
/// it is an error.
fn check_mapped(device: &wgpu::Device, flag: &MapFlag) -> Result<(), VisionError> {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(1);
    loop {
        match flag.lock().map_err(backend)?.take() {
            Some(Ok(())) => return Ok(()),
            Some(Err(e)) => return Err(backend(GpuError::Readback(e.to_string()))),
            None if std::time::Instant::now() < deadline => {}
            None => {
                return Err(backend(GpuError::Readback(
                    "the buffer was not mapped".into(),
                )));
            }
        }
        device.poll(wgpu::PollType::Poll).map_err(backend)?;
        std::thread::yield_now();
    }
}

fn words(view: &[u8]) -> Vec<u32> {
    view.chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

impl GpuExtractor {
    /// A GPU front end on `ctx` with `batch` frames per submission (at least 1).
    pub fn new(ctx: Arc<GpuContext>, params: Params, batch: usize) -> Result<Self, GpuError> {
        for radius in [params.radius, params.speckle_radius] {
            if radius > MAX_RADIUS {
                return Err(GpuError::RadiusTooLarge {
                    radius,
                    max: MAX_RADIUS,
                });
            }
        }
        // Compile now, so the first frame does not pay for it.
        ctx.kernels();
        Ok(Self {
            ctx,
            params,
            batch: batch.max(1),
            dims: None,
            slots: Vec::new(),
        })
    }

    /// The device this front end runs on.
    pub fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }

    /// Frames per submission.
    pub fn batch(&self) -> usize {
        self.batch
    }

    fn allocate(&mut self, dims: FrameDims) -> Result<(), VisionError> {
        if self.dims == Some(dims) {
            return Ok(());
        }
        self.slots.clear();
        self.dims = None;
        dims.check(self.ctx.limits()).map_err(backend)?;
        self.slots = (0..2 * self.batch)
            .map(|_| FrameSlot::new(&self.ctx, &dims, &self.params))
            .collect();
        self.dims = Some(dims);
        Ok(())
    }

    /// Uploads and submits the first half of a group into slots `base..`.
    fn first_half(&self, frames: &[GrayImage], base: usize) -> wgpu::SubmissionIndex {
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        for (i, frame) in frames.iter().enumerate() {
            let slot = &self.slots[base + i];
            slot.upload(&self.ctx.queue, frame.as_raw());
            enc.clear_buffer(&slot.hist, 0, None);
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                for d in &slot.phase1 {
                    d.record(&mut pass);
                }
            }
            enc.copy_buffer_to_buffer(&slot.hist, 0, &slot.stage1, 0, 256 * 4);
            enc.copy_buffer_to_buffer(
                &slot.partials,
                0,
                &slot.stage1,
                256 * 4,
                slot.partials.size(),
            );
        }
        self.ctx.queue.submit([enc.finish()])
    }

    /// Waits for the first half and chooses each frame's threshold (eq. 2.8/2.9) on the CPU.
    fn read_first_half(
        &self,
        base: usize,
        count: usize,
        sub: wgpu::SubmissionIndex,
    ) -> Vec<Result<Half, VisionError>> {
        let flags: Vec<MapFlag> = (0..count)
            .map(|i| map_read(&self.slots[base + i].stage1))
            .collect();
        if let Err(e) = self.wait(sub) {
            return (0..count).map(|_| Err(e.clone())).collect();
        }
        (0..count)
            .map(|i| {
                let slot = &self.slots[base + i];
                check_mapped(&self.ctx.device, &flags[i])?;
                let data = {
                    let view = slot.stage1.get_mapped_range(..).map_err(backend)?;
                    words(&view)
                };
                slot.stage1.unmap();
                let sum: u64 = data[256..].iter().map(|&s| u64::from(s)).sum();
                if sum == 0 {
                    return Err(VisionError::AllBlack);
                }
                let mut hist = [0u64; 256];
                for (h, &c) in hist.iter_mut().zip(&data[..256]) {
                    *h = u64::from(c);
                }
                let threshold = otsu_threshold(&hist)?;
                Ok(Half { sum, threshold })
            })
            .collect()
    }

    /// Submits the second half of a group whose first half gave `halves`.
    fn second_half(
        &self,
        base: usize,
        start: usize,
        halves: Vec<Result<Half, VisionError>>,
        want_images: bool,
    ) -> Pending {
        let dims = self.dims.expect("slots are allocated");
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        let mut images = Vec::with_capacity(halves.len());
        let mut any = false;
        for (i, half) in halves.iter().enumerate() {
            let slot = &self.slots[base + i];
            let Ok(half) = half else {
                images.push(None);
                continue;
            };
            any = true;
            let p = dims.params(
                self.params.speckle_radius,
                half.threshold,
                self.params.polarity,
            );
            self.ctx
                .queue
                .write_buffer(&slot.params_open, 0, bytemuck::bytes_of(&p));
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                for d in &slot.phase2 {
                    d.record(&mut pass);
                }
            }
            enc.copy_buffer_to_buffer(&slot.tiles, 0, &slot.stage2, 0, slot.stage2.size());
            images.push(want_images.then(|| {
                let bytes = dims.words() * 4;
                let staging = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("stage images"),
                    size: 4 * bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let mask = if slot.final_mask_is_binary {
                    &slot.binary
                } else {
                    &slot.mask
                };
                for (k, src) in [&slot.closed, &slot.enhanced, &slot.binary, mask]
                    .iter()
                    .enumerate()
                {
                    enc.copy_buffer_to_buffer(src, 0, &staging, k as u64 * bytes, bytes);
                }
                staging
            }));
        }
        let submission = any.then(|| self.ctx.queue.submit([enc.finish()]));
        let mut mapped = Vec::new();
        if submission.is_some() {
            for (i, half) in halves.iter().enumerate() {
                if half.is_ok() {
                    mapped.push(map_read(&self.slots[base + i].stage2));
                    if let Some(b) = &images[i] {
                        mapped.push(map_read(b));
                    }
                }
            }
        }
        Pending {
            base,
            start,
            halves,
            images,
            mapped,
            submission,
        }
    }

    fn wait(&self, sub: wgpu::SubmissionIndex) -> Result<(), VisionError> {
        self.ctx
            .device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(sub),
                timeout: None,
            })
            .map(|_| ())
            .map_err(backend)
    }

    /// Waits for a group's moments (and images) and stores its outcomes.
    fn finish(&self, p: Pending, out: &mut [Option<Output>]) {
        let dims = self.dims.expect("slots are allocated");
        let waited = match p.submission {
            Some(sub) => self.wait(sub),
            None => Ok(()),
        };
        let mut flags = p.mapped.iter();
        for (i, half) in p.halves.into_iter().enumerate() {
            let slot = &self.slots[p.base + i];
            let result = half.and_then(|half| {
                waited.clone()?;
                let tile_flag = flags.next().ok_or_else(|| backend("missing readback"))?;
                let image_flag = if p.images[i].is_some() {
                    flags.next()
                } else {
                    None
                };
                check_mapped(&self.ctx.device, tile_flag)?;
                let tiles = {
                    let view = slot.stage2.get_mapped_range(..).map_err(backend)?;
                    words(&view)
                };
                slot.stage2.unmap();
                debug_assert_eq!(tiles.len() % MOMENT_COUNT, 0);
                let result = FrameResult {
                    sum: half.sum,
                    threshold: half.threshold,
                    moments: combine(&tiles, &dims),
                };
                let stages = match (&p.images[i], image_flag) {
                    (Some(buffer), Some(flag)) => {
                        check_mapped(&self.ctx.device, flag)?;
                        let data = buffer.get_mapped_range(..).map_err(backend)?.to_vec();
                        buffer.unmap();
                        Some(self.stage_images(&data, &dims, half)?)
                    }
                    _ => None,
                };
                Ok((result, stages))
            });
            out[p.start + i] = Some(result);
        }
    }

    fn stage_images(
        &self,
        data: &[u8],
        dims: &FrameDims,
        half: Half,
    ) -> Result<Stages, VisionError> {
        let bytes = (dims.words() * 4) as usize;
        let row = 4 * dims.stride as usize;
        let (w, h) = (dims.width as usize, dims.height as usize);
        let image = |k: usize| {
            let src = &data[k * bytes..][..bytes];
            let mut px = Vec::with_capacity(w * h);
            for y in 0..h {
                px.extend_from_slice(&src[y * row..][..w]);
            }
            GrayImage::from_raw(dims.width, dims.height, px).ok_or_else(|| backend("image size"))
        };
        Ok(Stages {
            closed: image(0)?,
            enhanced: image(1)?,
            binary: image(2)?,
            mask: image(3)?,
            gain: GainTable::from_sum(half.sum, (w * h) as u64)?,
            threshold: half.threshold,
        })
    }

    /// Runs frames through both halves, a group of `batch` same-size frames per submission.
    fn run(&mut self, frames: &[GrayImage], want_images: bool) -> Vec<Output> {
        let n = frames.len();
        let mut out: Vec<Option<Output>> = (0..n).map(|_| None).collect();
        let mut pending: Option<Pending> = None;
        let mut set = 0;
        let mut i = 0;
        while i < n {
            let (w, h) = frames[i].dimensions();
            // The reference's size check first, so empty and oversized frames give its errors.
            if let Err(e) = check_frame_size(&frames[i]) {
                out[i] = Some(Err(e));
                i += 1;
                continue;
            }
            let mut j = i + 1;
            while j < n && j - i < self.batch && frames[j].dimensions() == (w, h) {
                j += 1;
            }
            let dims = FrameDims::new(w, h);
            if self.dims != Some(dims) {
                if let Some(p) = pending.take() {
                    self.finish(p, &mut out);
                }
                if let Err(e) = self.allocate(dims) {
                    for o in &mut out[i..j] {
                        *o = Some(Err(e.clone()));
                    }
                    i = j;
                    continue;
                }
            }
            let base = set * self.batch;
            let sub = self.first_half(&frames[i..j], base);
            // The previous group's readback waits only now, behind this group's upload.
            if let Some(p) = pending.take() {
                self.finish(p, &mut out);
            }
            let halves = self.read_first_half(base, j - i, sub);
            pending = Some(self.second_half(base, i, halves, want_images));
            set ^= 1;
            i = j;
        }
        if let Some(p) = pending.take() {
            self.finish(p, &mut out);
        }
        out.into_iter()
            .map(|o| o.unwrap_or_else(|| Err(backend("frame not processed"))))
            .collect()
    }
}

impl GpuExtractor {
    /// Processes one frame and returns both its result and every intermediate image.
    pub fn result_and_stages(
        &mut self,
        frame: &GrayImage,
    ) -> Result<(FrameResult, Stages), VisionError> {
        let (result, stages) = self
            .run(std::slice::from_ref(frame), true)
            .pop()
            .unwrap_or_else(|| Err(backend("no result")))?;
        Ok((result, stages.ok_or_else(|| backend("no stage images"))?))
    }
}

impl GpuExtractor {
    /// Median wall time of each dispatch of one frame, each submitted alone and waited for,
    /// plus the upload and the two readbacks: per-stage costs, each with one submission's
    /// overhead (the whole pipeline runs as two submissions, so its time is not their sum).
    pub fn stage_times(
        &mut self,
        frame: &GrayImage,
        reps: usize,
    ) -> Result<Vec<(&'static str, std::time::Duration)>, VisionError> {
        // One full run leaves slot 0 with this frame's threshold and valid intermediate images.
        self.extract(frame)?;
        let ctx = self.ctx.clone();
        let slot = &self.slots[0];
        let wait_all = || {
            ctx.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map(|_| ())
                .map_err(backend)
        };
        let median = |f: &mut dyn FnMut() -> Result<(), VisionError>| {
            let mut t = Vec::with_capacity(reps.max(1));
            for _ in 0..reps.max(1) {
                let start = std::time::Instant::now();
                f()?;
                t.push(start.elapsed());
            }
            t.sort();
            Ok::<_, VisionError>(t[t.len() / 2])
        };
        let mut out = Vec::new();
        out.push((
            "upload",
            median(&mut || {
                slot.upload(&ctx.queue, frame.as_raw());
                ctx.queue.submit([]);
                wait_all()
            })?,
        ));
        for d in slot.phase1.iter().chain(&slot.phase2) {
            out.push((
                d.label,
                median(&mut || {
                    let mut enc = ctx.device.create_command_encoder(&Default::default());
                    d.record(&mut enc.begin_compute_pass(&Default::default()));
                    ctx.queue.submit([enc.finish()]);
                    wait_all()
                })?,
            ));
        }
        for (label, src, dst) in [
            ("readback: histogram", &slot.hist, &slot.stage1),
            ("readback: moments", &slot.tiles, &slot.stage2),
        ] {
            out.push((
                label,
                median(&mut || {
                    let mut enc = ctx.device.create_command_encoder(&Default::default());
                    enc.copy_buffer_to_buffer(src, 0, dst, 0, src.size().min(dst.size()));
                    ctx.queue.submit([enc.finish()]);
                    let flag = map_read(dst);
                    wait_all()?;
                    check_mapped(&self.ctx.device, &flag)?;
                    dst.unmap();
                    Ok(())
                })?,
            ));
        }
        Ok(out)
    }
}

impl FeatureExtractor for GpuExtractor {
    fn name(&self) -> &str {
        "gpu"
    }

    fn extract(&mut self, frame: &GrayImage) -> Result<FrameResult, VisionError> {
        self.extract_batch(std::slice::from_ref(frame))
            .pop()
            .unwrap_or_else(|| Err(backend("no result")))
    }

    fn stages(&mut self, frame: &GrayImage) -> Result<Stages, VisionError> {
        self.result_and_stages(frame).map(|(_, stages)| stages)
    }

    fn extract_batch(&mut self, frames: &[GrayImage]) -> Vec<Result<FrameResult, VisionError>> {
        self.run(frames, false)
            .into_iter()
            .map(|r| r.map(|(result, _)| result))
            .collect()
    }
}
