//! [`GpuExtractor`]: the GPU front end behind [`FeatureExtractor`].
//!
//! A batch of up to `batch` same-size frames is one submission: upload, the closing, the gain,
//! the histogram, Otsu's threshold, the binarization, the speckle opening and the moment
//! reduction, all on the device, then the copy of each frame's result record (status,
//! threshold, pixel sum, 28 moments: [`RESULT_WORDS`] words) to a mapped buffer. Batches
//! alternate between two sets of buffers, so the next batch is uploaded and submitted before
//! the previous one's records are read. Nothing is allocated per frame after the buffers of a
//! frame size are made.

use super::{
    FrameDims, GpuContext, GpuError,
    frame::BatchSlots,
    moments::{MOMENTS_OFFSET, read_moments},
    morph::{MAX_RADIUS, Plans},
    params::{
        RESULT_STATUS, RESULT_SUM, RESULT_THRESHOLD, RESULT_WORDS, STATUS_ALL_BLACK, STATUS_OK,
        STATUS_SINGLE_LEVEL,
    },
};
use crate::vision::{
    FeatureExtractor, FrameResult, GainTable, Params, Stages, VisionError, check_frame_size,
    check_size,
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
    sets: Vec<BatchSlots>,
    next: usize,
    layered: bool,
}

/// A submitted batch whose records are not read yet.
struct Pending {
    set: usize,
    start: usize,
    count: usize,
    submission: wgpu::SubmissionIndex,
    mapped: MapFlag,
    images: Option<(wgpu::Buffer, MapFlag)>,
}

/// A batch of frames from the caller's device buffer, submitted and not read back: its result
/// records stay in [`DeviceBatch::results`] for a GPU-side consumer, or come to the CPU with
/// [`GpuExtractor::read_device_batch`].
#[derive(Debug)]
pub struct DeviceBatch {
    set: usize,
    count: usize,
    submission: wgpu::SubmissionIndex,
    results: wgpu::Buffer,
}

impl DeviceBatch {
    /// The device buffer holding the batch's result records, [`RESULT_WORDS`] `u32` words per
    /// frame (layout in `gpu::params`: status, threshold, pixel sum as two words, then the 28
    /// moments of `p + q <= 6` in the order p = 0..6, q = 0..6-p, four words each, least
    /// significant first). It is overwritten by the second batch submitted after this one.
    pub fn results(&self) -> &wgpu::Buffer {
        &self.results
    }

    /// Frames in the batch.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether the batch has no frames (never: a batch has at least one).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The submission that computes it (wait for it before reading [`Self::results`] on the
    /// CPU side of another API).
    pub fn submission(&self) -> &wgpu::SubmissionIndex {
        &self.submission
    }
}

type MapFlag = Arc<Mutex<Option<Result<(), wgpu::BufferAsyncError>>>>;

/// One frame's outcome: the result and, when asked, the stage images.
type Output = Result<(FrameResult, Option<Stages>), VisionError>;

fn backend(e: impl std::fmt::Display) -> VisionError {
    VisionError::Backend(crate::vision::BackendFailure::message(e.to_string()))
}

/// A GPU error kept whole as the frame error's source.
fn gpu_failure(e: GpuError) -> VisionError {
    VisionError::Backend(crate::vision::BackendFailure::new(e))
}

fn map_read(buffer: &wgpu::Buffer, size: u64) -> MapFlag {
    let flag: MapFlag = Arc::new(Mutex::new(None));
    let f = flag.clone();
    buffer.map_async(wgpu::MapMode::Read, ..size, move |r| {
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
            Some(Err(e)) => return Err(gpu_failure(GpuError::Readback(e.to_string()))),
            None if std::time::Instant::now() < deadline => {}
            None => {
                return Err(gpu_failure(GpuError::Readback(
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

/// A frame's result from its result record: the [`RESULT_WORDS`] `u32` words the front end
/// leaves per frame in [`DeviceBatch::results`] (status, threshold, pixel sum, 28 moments).
///
/// A record shorter than [`RESULT_WORDS`] words, or with an unknown status word, is a
/// [`VisionError::Backend`] error.
pub fn decode_record(rec: &[u32]) -> Result<FrameResult, VisionError> {
    if rec.len() < RESULT_WORDS as usize {
        return Err(backend(format!(
            "a result record has {RESULT_WORDS} words, got {}",
            rec.len()
        )));
    }
    let status = rec[RESULT_STATUS as usize];
    let threshold = rec[RESULT_THRESHOLD as usize];
    match status {
        STATUS_OK => {}
        STATUS_ALL_BLACK => return Err(VisionError::AllBlack),
        STATUS_SINGLE_LEVEL => {
            return Err(VisionError::SingleLevel {
                level: threshold as u8,
            });
        }
        s => return Err(backend(format!("unknown frame status {s}"))),
    }
    let sum = u64::from(rec[RESULT_SUM as usize]) | (u64::from(rec[RESULT_SUM as usize + 1]) << 32);
    Ok(FrameResult {
        sum,
        threshold: threshold as u8,
        moments: read_moments(&rec[MOMENTS_OFFSET..]),
    })
}

const RECORD_BYTES: u64 = RESULT_WORDS as u64 * 4;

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
        let layered = ctx.info().device_type != wgpu::DeviceType::Cpu;
        Ok(Self {
            ctx,
            params,
            batch: batch.max(1),
            dims: None,
            sets: Vec::new(),
            next: 0,
            layered,
        })
    }

    /// Whether each dispatch takes every frame of a batch (one workgroup layer per frame: the
    /// default on hardware GPUs) or each frame has its own dispatches, frame after frame (the
    /// default on a software adapter, whose CPU caches then hold one frame's images).
    pub fn with_layered(mut self, layered: bool) -> Self {
        self.layered = layered;
        self.dims = None;
        self.sets.clear();
        self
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
        self.sets.clear();
        self.dims = None;
        let plans = Plans::new(
            self.params.radius,
            self.params.speckle_radius,
            &dims,
            super::morph::MERGE,
            Some(self.ctx.info().device_type == wgpu::DeviceType::Cpu),
        );
        let batch = u32::try_from(self.batch).map_err(backend)?;
        dims.check(self.ctx.limits(), &plans, batch)
            .map_err(gpu_failure)?;
        self.sets = (0..2)
            .map(|_| BatchSlots::new(&self.ctx, &dims, &plans, &self.params, batch, self.layered))
            .collect();
        self.dims = Some(dims);
        self.next = 0;
        Ok(())
    }

    /// Uploads and submits one batch on the next set of buffers.
    fn submit(&mut self, frames: &[GrayImage], start: usize, want_images: bool) -> Pending {
        let dims = self.dims.expect("buffers are allocated");
        let set = self.next;
        self.next ^= 1;
        let slots = &self.sets[set];
        for (z, frame) in frames.iter().enumerate() {
            slots.upload(&self.ctx.queue, z as u32, &dims, frame.as_raw());
        }
        let count = frames.len();
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        slots.encode(&mut enc, count as u32);
        let images = want_images.then(|| {
            let bytes = dims.words() * 4;
            let staging = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("stage images"),
                size: 4 * bytes * count as u64,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            for (k, src) in [&slots.closed, &slots.enhanced, &slots.binary, &slots.mask]
                .iter()
                .enumerate()
            {
                enc.copy_buffer_to_buffer(
                    src,
                    0,
                    &staging,
                    k as u64 * bytes * count as u64,
                    bytes * count as u64,
                );
            }
            staging
        });
        let submission = self.ctx.queue.submit([enc.finish()]);
        let mapped = map_read(&slots.readback, RECORD_BYTES * count as u64);
        let images = images.map(|b| {
            let f = map_read(&b, b.size());
            (b, f)
        });
        Pending {
            set,
            start,
            count,
            submission,
            mapped,
            images,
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

    /// The records of a batch's first `count` frames, once its submission is done.
    fn read_records(
        &self,
        set: usize,
        count: usize,
        sub: wgpu::SubmissionIndex,
        flag: &MapFlag,
    ) -> Result<Vec<u32>, VisionError> {
        self.wait(sub)?;
        check_mapped(&self.ctx.device, flag)?;
        let readback = &self.sets[set].readback;
        let data = {
            let view = readback
                .get_mapped_range(..RECORD_BYTES * count as u64)
                .map_err(backend)?;
            words(&view)
        };
        readback.unmap();
        Ok(data)
    }

    /// Waits for a batch and stores its outcomes.
    fn finish(&self, p: Pending, out: &mut [Option<Output>]) {
        let dims = self.dims.expect("buffers are allocated");
        let records = self.read_records(p.set, p.count, p.submission, &p.mapped);
        let images = p.images.map(|(buffer, flag)| {
            check_mapped(&self.ctx.device, &flag)?;
            let data = buffer.get_mapped_range(..).map_err(backend)?.to_vec();
            buffer.unmap();
            Ok::<_, VisionError>(data)
        });
        for z in 0..p.count {
            let result = records.clone().and_then(|rec| {
                let r = decode_record(&rec[z * RESULT_WORDS as usize..][..RESULT_WORDS as usize])?;
                let stages = match &images {
                    Some(Ok(data)) => Some(self.stage_images(data, &dims, z, p.count, &r)?),
                    Some(Err(e)) => return Err(e.clone()),
                    None => None,
                };
                Ok((r, stages))
            });
            out[p.start + z] = Some(result);
        }
    }

    fn stage_images(
        &self,
        data: &[u8],
        dims: &FrameDims,
        z: usize,
        count: usize,
        r: &FrameResult,
    ) -> Result<Stages, VisionError> {
        let bytes = (dims.words() * 4) as usize;
        let row = 4 * dims.stride as usize;
        let (w, h) = (dims.width as usize, dims.height as usize);
        let image = |k: usize| {
            let src = &data[(k * count + z) * bytes..][..bytes];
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
            gain: GainTable::from_sum(r.sum, (w * h) as u64)?,
            threshold: r.threshold,
        })
    }

    /// Runs frames in batches of `batch` same-size frames, one submission each.
    fn run(&mut self, frames: &[GrayImage], want_images: bool) -> Vec<Output> {
        let n = frames.len();
        let mut out: Vec<Option<Output>> = (0..n).map(|_| None).collect();
        let mut pending: Option<Pending> = None;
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
            let next = self.submit(&frames[i..j], i, want_images);
            // The previous batch is read only now, behind this batch's upload and submission.
            if let Some(p) = pending.take() {
                self.finish(p, &mut out);
            }
            pending = Some(next);
            i = j;
        }
        if let Some(p) = pending.take() {
            self.finish(p, &mut out);
        }
        out.into_iter()
            .map(|o| o.unwrap_or_else(|| Err(backend("frame not processed"))))
            .collect()
    }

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

    /// Submits `count` frames of `width` x `height` that are already on this extractor's
    /// device, in `frames` (usage `COPY_SRC`): frame `z` starts at byte
    /// `z * ceil(width * height / 4) * 4`, its pixels one byte each, rows back to back. The
    /// pixels are copied on the device only; `count` is 1 to [`Self::batch`].
    pub fn submit_device_frames(
        &mut self,
        frames: &wgpu::Buffer,
        width: u32,
        height: u32,
        count: usize,
    ) -> Result<DeviceBatch, VisionError> {
        check_size(width, height)?;
        if count == 0 || count > self.batch {
            return Err(backend(format!(
                "a device batch has 1 to {} frames, not {count}",
                self.batch
            )));
        }
        let dims = FrameDims::new(width, height);
        let need = dims.raw_bytes() * count as u64;
        if frames.size() < need {
            return Err(backend(format!(
                "the frame buffer has {} bytes, {count} frames of {width}x{height} need {need}",
                frames.size()
            )));
        }
        if !frames.usage().contains(wgpu::BufferUsages::COPY_SRC) {
            return Err(backend("the frame buffer lacks BufferUsages::COPY_SRC"));
        }
        self.allocate(dims)?;
        let set = self.next;
        self.next ^= 1;
        let slots = &self.sets[set];
        let (target, _) = slots.upload_target(&dims);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(frames, 0, target, 0, need);
        slots.encode(&mut enc, count as u32);
        let submission = self.ctx.queue.submit([enc.finish()]);
        Ok(DeviceBatch {
            set,
            count,
            submission,
            results: slots.results.clone(),
        })
    }

    /// Reads a device batch's results back to the CPU (the result records only).
    pub fn read_device_batch(
        &mut self,
        batch: DeviceBatch,
    ) -> Vec<Result<FrameResult, VisionError>> {
        let readback = &self.sets[batch.set].readback;
        let flag = map_read(readback, RECORD_BYTES * batch.count as u64);
        match self.read_records(batch.set, batch.count, batch.submission, &flag) {
            Ok(rec) => rec
                .chunks_exact(RESULT_WORDS as usize)
                .map(decode_record)
                .collect(),
            Err(e) => vec![Err(e); batch.count],
        }
    }
}

/// CPU time of the whole process so far (every thread: a software adapter's too), where the
/// platform reports it.
pub fn process_cpu_time() -> Option<std::time::Duration> {
    #[cfg(unix)]
    {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `t` is a valid timespec for the call to write.
        let ok = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) } == 0;
        ok.then(|| std::time::Duration::new(t.tv_sec as u64, t.tv_nsec as u32))
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// The time one stage of the GPU front end takes.
#[derive(Debug, Clone, Copy)]
pub struct StageTime {
    /// The stage.
    pub label: &'static str,
    /// Median wall time of one run (its submission and wait included).
    pub wall: std::time::Duration,
    /// Mean CPU time of the process per run (with a software adapter: the shaders' work).
    pub cpu: Option<std::time::Duration>,
}

impl GpuExtractor {
    /// The time of each stage of one frame (the dispatches of one stage submitted together
    /// and waited for), plus the upload and the readback of the result record: each includes
    /// one submission's overhead, so the whole frame (one submission) costs less than their
    /// sum.
    pub fn stage_times(
        &mut self,
        frame: &GrayImage,
        reps: usize,
    ) -> Result<Vec<StageTime>, VisionError> {
        // One full run allocates the buffers and leaves valid intermediate images in set 0.
        self.extract(frame)?;
        let dims = self.dims.expect("buffers are allocated");
        let ctx = self.ctx.clone();
        let slots = &self.sets[0];
        let wait_all = || {
            ctx.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map(|_| ())
                .map_err(backend)
        };
        let reps = reps.max(1);
        let median = |label: &'static str, f: &mut dyn FnMut() -> Result<(), VisionError>| {
            let mut t = Vec::with_capacity(reps);
            let cpu0 = process_cpu_time();
            for _ in 0..reps {
                let start = std::time::Instant::now();
                f()?;
                t.push(start.elapsed());
            }
            let cpu = match (cpu0, process_cpu_time()) {
                (Some(a), Some(b)) => Some(b.saturating_sub(a) / reps as u32),
                _ => None,
            };
            t.sort();
            Ok::<_, VisionError>(StageTime {
                label,
                wall: t[t.len() / 2],
                cpu,
            })
        };
        let mut out = Vec::new();
        out.push(median("upload", &mut || {
            slots.upload(&ctx.queue, 0, &dims, frame.as_raw());
            ctx.queue.submit([]);
            wait_all()
        })?);
        let list = slots.first_frame_dispatches();
        let mut k = 0;
        while k < list.len() {
            let label = list[k].label;
            let mut e = k;
            while e < list.len() && list[e].label == label {
                e += 1;
            }
            let group = &list[k..e];
            out.push(median(label, &mut || {
                let mut enc = ctx.device.create_command_encoder(&Default::default());
                {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    for d in group {
                        d.record(&mut pass, 1);
                    }
                }
                ctx.queue.submit([enc.finish()]);
                wait_all()
            })?);
            k = e;
        }
        out.push(median("readback", &mut || {
            let mut enc = ctx.device.create_command_encoder(&Default::default());
            enc.copy_buffer_to_buffer(&slots.results, 0, &slots.readback, 0, RECORD_BYTES);
            ctx.queue.submit([enc.finish()]);
            let flag = map_read(&slots.readback, RECORD_BYTES);
            wait_all()?;
            check_mapped(&ctx.device, &flag)?;
            slots.readback.unmap();
            Ok(())
        })?);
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
