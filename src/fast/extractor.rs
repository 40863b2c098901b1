//! [`FastExtractor`]: the fast CPU front end, made once per frame size, bit-exact with
//! [`crate::vision::ReferenceExtractor`].

use super::closing::{DiskMorph, MorphScheme};
use super::gain::{SumHistogram, gain_table};
use super::mask::BitMask;
use super::moments::PowerSumTable;
use super::otsu::{binarize_bits, object_limit};
use super::speckle::{BitChain, BitDiskMorph};
use crate::vision::{
    FeatureExtractor, FrameResult, GainTable, Params, RawMoments, Stages, VisionError, check_size,
    otsu_threshold,
};
use image::GrayImage;
use std::time::{Duration, Instant};

/// The instruction set the kernels were compiled for, chosen once at run time.
///
/// The kernels are the same portable code (plus a few intrinsics of the target's own vector
/// unit) compiled once per set; each set gives outputs bit-identical to the reference's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The target's baseline: SSE2 on x86_64. On aarch64 the baseline already includes NEON,
    /// so this is the same NEON code as [`Isa::Neon`] there (the same build of the same
    /// kernels, under another name).
    Baseline,
    /// AVX2 with BMI1/2, POPCNT and LZCNT (x86_64, detected at run time).
    Avx2,
    /// AVX-512 F/BW/VL/DQ/VBMI on top of [`Isa::Avx2`] (x86_64, detected at run time): the
    /// same kernels on 64-byte vectors.
    Avx512,
    /// NEON (Advanced SIMD) on aarch64, detected at run time: 16-byte vectors, and NEON in
    /// place of SSE2 for the few explicit intrinsics. NEON is part of the aarch64 baseline, so
    /// this compiles to the same code as [`Isa::Baseline`] there; it is the default on aarch64
    /// and names the vector unit that runs. Never supported on x86_64.
    Neon,
}

impl Isa {
    /// Every instruction set: the baseline, then x86_64's from the smallest up, then aarch64's.
    pub const ALL: [Isa; 4] = [Isa::Baseline, Isa::Avx2, Isa::Avx512, Isa::Neon];

    /// The name used on the command line and in reports: `baseline`, `avx2`, `avx512`, `neon`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
            Isa::Neon => "neon",
        }
    }

    /// The instruction set of [`Isa::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Isa::ALL.into_iter().find(|i| i.name() == name)
    }

    /// Whether this CPU runs the kernels of `self`: the baseline always, the x86_64 sets only
    /// on x86_64 and [`Isa::Neon`] only on aarch64, each where the CPU reports its features.
    pub fn is_supported(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            let avx2 =
                has!("avx2") && has!("bmi1") && has!("bmi2") && has!("popcnt") && has!("lzcnt");
            match self {
                Isa::Baseline => true,
                Isa::Avx2 => avx2,
                Isa::Avx512 => {
                    avx2 && has!("avx512f")
                        && has!("avx512bw")
                        && has!("avx512vl")
                        && has!("avx512dq")
                        && has!("avx512vbmi")
                }
                Isa::Neon => false,
            }
        }
        #[cfg(target_arch = "aarch64")]
        {
            match self {
                Isa::Baseline => true,
                Isa::Neon => std::arch::is_aarch64_feature_detected!("neon"),
                Isa::Avx2 | Isa::Avx512 => false,
            }
        }
        #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
        {
            self == Isa::Baseline
        }
    }

    /// The instruction sets this CPU supports, from the baseline up.
    pub fn supported() -> impl Iterator<Item = Isa> {
        Isa::ALL.into_iter().filter(|isa| isa.is_supported())
    }

    /// The instruction set used by default: on x86_64 AVX2 where the CPU has it, on aarch64
    /// NEON, else the baseline. [`Isa::Avx512`] is not the default: on the AMD Zen 4 this was
    /// measured on, which splits 512-bit operations in two, it was no faster (see
    /// `benches/RESULTS.md`); choose it with [`FastExtractor::with_isa`].
    pub fn detect() -> Self {
        if Isa::Avx2.is_supported() {
            Isa::Avx2
        } else if Isa::Neon.is_supported() {
            Isa::Neon
        } else {
            Isa::Baseline
        }
    }
}

/// An instruction set was asked for that this CPU does not have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "this CPU does not support the {} kernels (it supports: {})",
    .0.name(),
    Isa::supported().map(Isa::name).collect::<Vec<_>>().join(", ")
)]
pub struct UnsupportedIsa(pub Isa);

/// The speckle opening: the disk's decomposition on bits where the table has the radius, else
/// the chords on bits.
#[derive(Debug, Clone)]
enum Speckle {
    Chain(BitChain),
    Chords(BitDiskMorph),
}

/// Every buffer of one frame size.
#[derive(Debug, Clone)]
struct Buffers {
    width: usize,
    height: usize,
    close: DiskMorph,
    speckle: Speckle,
    dilated: Vec<u8>,
    closed: Vec<u8>,
    hist: SumHistogram,
    binary: BitMask,
    eroded: BitMask,
    mask: BitMask,
    power_sums: PowerSumTable,
}

impl Buffers {
    fn new(width: usize, height: usize, params: &Params, closing: MorphScheme) -> Self {
        let n = width * height;
        Self {
            width,
            height,
            close: DiskMorph::with_scheme(width, height, params.radius, closing),
            speckle: match BitChain::new(width, height, params.speckle_radius) {
                Some(c) => Speckle::Chain(c),
                None => Speckle::Chords(BitDiskMorph::new(width, height, params.speckle_radius)),
            },
            dilated: vec![0; n],
            closed: vec![0; n],
            hist: SumHistogram::default(),
            binary: BitMask::new(width, height),
            eroded: BitMask::new(width, height),
            mask: BitMask::new(width, height),
            power_sums: PowerSumTable::new(width),
        }
    }
}

/// What one frame left in the buffers: enough for the result and for every stage image.
struct Outcome {
    gain: GainTable,
    threshold: u8,
    moments: RawMoments,
}

/// Marks the end of each stage of [`run_frame`]: a no-op, or the clock of
/// [`FastExtractor::stage_times`].
trait Clock {
    /// Stop after the closing, run without the histogram ([`FastExtractor::closing_time`]).
    const CLOSING_ONLY: bool = false;
    fn mark(&mut self, stage: &'static str);
}

/// No timing (every frame but those of [`FastExtractor::stage_times`]).
struct NoClock;

impl Clock for NoClock {
    #[inline(always)]
    fn mark(&mut self, _: &'static str) {}
}

/// The time since the previous mark, per stage.
struct StageClock {
    last: Instant,
    times: Vec<(&'static str, Duration)>,
}

impl Clock for StageClock {
    fn mark(&mut self, stage: &'static str) {
        let now = Instant::now();
        self.times.push((stage, now - self.last));
        self.last = now;
    }
}

/// [`StageClock`] for the closing alone.
struct ClosingClock(StageClock);

impl Clock for ClosingClock {
    const CLOSING_ONLY: bool = true;
    fn mark(&mut self, stage: &'static str) {
        self.0.mark(stage);
    }
}

/// The stages [`FastExtractor::stage_times`] reports, in order. The first is one sweep: the
/// closing hands its rows to the histogram as they leave it (see
/// [`FastExtractor::closing_time`] for the closing alone).
pub const STAGES: [&str; 5] = [
    "closing, histogram of I + C, pixel sum",
    "gain table, otsu",
    "binarize",
    "speckle opening",
    "moments",
];

/// The whole pipeline on one frame; `#[inline(always)]` so that each instruction-set wrapper
/// compiles every kernel for its own target features.
#[inline(always)]
fn run_frame<C: Clock>(
    b: &mut Buffers,
    params: &Params,
    px: &[u8],
    clock: &mut C,
) -> Result<Option<Outcome>, VisionError> {
    if C::CLOSING_ONLY {
        b.close.close(px, &mut b.dilated, &mut b.closed, &mut ());
        clock.mark("closing alone");
        return Ok(None);
    }
    // The histogram of I + C and the pixel sum are taken from the closed rows as the closing
    // hands them over, while they are in cache.
    b.hist.begin();
    b.close
        .close(px, &mut b.dilated, &mut b.closed, &mut b.hist);
    let sum = b.hist.finish();
    clock.mark(STAGES[0]);
    let gain = gain_table(sum, px.len() as u64)?;
    let threshold = otsu_threshold(&b.hist.enhanced(&gain))?;
    let limit = object_limit(&gain, threshold);
    clock.mark(STAGES[1]);
    binarize_bits(px, &b.closed, limit, params.polarity, &mut b.binary);
    clock.mark(STAGES[2]);
    if params.speckle_radius == 0 {
        b.mask.words_mut().copy_from_slice(b.binary.words());
    } else {
        match &mut b.speckle {
            Speckle::Chain(c) => c.open(&b.binary, &mut b.eroded, &mut b.mask),
            Speckle::Chords(c) => c.open(&b.binary, &mut b.eroded, &mut b.mask),
        }
    }
    clock.mark(STAGES[3]);
    let moments = b.power_sums.moments(&b.mask);
    clock.mark(STAGES[4]);
    Ok(Some(Outcome {
        gain,
        threshold,
        moments,
    }))
}

/// [`run_frame`] compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2, BMI1/2, POPCNT and LZCNT.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi1,bmi2,popcnt,lzcnt")]
unsafe fn run_frame_avx2<C: Clock>(
    b: &mut Buffers,
    params: &Params,
    px: &[u8],
    clock: &mut C,
) -> Result<Option<Outcome>, VisionError> {
    run_frame(b, params, px, clock)
}

/// [`run_frame`] compiled for AVX-512 (the compiler's vectors become 64 bytes wide).
///
/// # Safety
/// The CPU must support every feature of [`Isa::Avx512`].
#[cfg(target_arch = "x86_64")]
#[target_feature(
    enable = "avx2,bmi1,bmi2,popcnt,lzcnt,avx512f,avx512bw,avx512vl,avx512dq,avx512vbmi"
)]
unsafe fn run_frame_avx512<C: Clock>(
    b: &mut Buffers,
    params: &Params,
    px: &[u8],
    clock: &mut C,
) -> Result<Option<Outcome>, VisionError> {
    run_frame(b, params, px, clock)
}

/// [`run_frame`] compiled for NEON. NEON is part of the aarch64 baseline, so this is the same
/// code as the baseline's; the wrapper keeps the dispatch of [`Isa::Neon`] explicit.
///
/// # Safety
/// The CPU must support NEON.
#[cfg(target_arch = "aarch64")]
#[target_feature(enable = "neon")]
unsafe fn run_frame_neon<C: Clock>(
    b: &mut Buffers,
    params: &Params,
    px: &[u8],
    clock: &mut C,
) -> Result<Option<Outcome>, VisionError> {
    run_frame(b, params, px, clock)
}

/// The fast CPU front end (docs/reference.md 2): the closing through the disk's decomposition in
/// one sweep (or the union of chords) with the histogram taken from its rows, fused gain, Otsu's
/// exact threshold, bit-packed mask and opening, moments from runs.
///
/// Made once per frame size (a frame of another size re-sizes the buffers once); in steady state
/// a frame allocates nothing. Its outputs equal [`crate::vision::ReferenceExtractor`]'s exactly.
///
/// ```
/// use ibvs::vision::{FeatureExtractor, Params, ReferenceExtractor};
/// let frame = image::GrayImage::from_fn(64, 48, |u, v| {
///     let inside = (u as i32 - 30).pow(2) + (v as i32 - 20).pow(2) < 150;
///     image::Luma([if inside { 40 } else { 180 + (u % 7) as u8 }])
/// });
/// let params = Params { radius: 3, ..Params::default() };
/// let mut fast = ibvs::fast::FastExtractor::new(64, 48, params);
/// let mut reference = ReferenceExtractor { params };
/// assert_eq!(fast.extract(&frame).unwrap(), reference.extract(&frame).unwrap());
/// ```
#[derive(Debug, Clone)]
pub struct FastExtractor {
    params: Params,
    isa: Isa,
    closing: MorphScheme,
    buffers: Option<Buffers>,
}

impl FastExtractor {
    /// An extractor for `width x height` frames (buffers allocated now).
    pub fn new(width: u32, height: u32, params: Params) -> Self {
        let mut e = Self::with_params(params);
        e.buffers = Some(Buffers::new(
            width as usize,
            height as usize,
            &params,
            MorphScheme::default(),
        ));
        e
    }

    /// An extractor whose buffers are sized by the first frame.
    pub fn with_params(params: Params) -> Self {
        Self {
            params,
            isa: Isa::detect(),
            closing: MorphScheme::default(),
            buffers: None,
        }
    }

    /// Uses the kernels of `isa`; an error if this CPU lacks it (never a silent downgrade).
    pub fn with_isa(mut self, isa: Isa) -> Result<Self, UnsupportedIsa> {
        if !isa.is_supported() {
            return Err(UnsupportedIsa(isa));
        }
        self.isa = isa;
        Ok(self)
    }

    /// The instruction set in use.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Forms the closing's disk with `scheme` (the outputs are the same; the speed differs).
    pub fn with_closing(mut self, scheme: MorphScheme) -> Self {
        if scheme != self.closing {
            self.closing = scheme;
            self.buffers = None;
        }
        self
    }

    /// The closing scheme asked for (see [`DiskMorph::with_scheme`] for radii without a
    /// decomposition).
    pub fn closing(&self) -> MorphScheme {
        self.closing
    }

    /// The front-end parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    fn buffers(&mut self, width: usize, height: usize) -> &mut Buffers {
        let b = match self.buffers.take() {
            Some(b) if b.width == width && b.height == height => b,
            _ => Buffers::new(width, height, &self.params, self.closing),
        };
        self.buffers.insert(b)
    }

    fn run<C: Clock>(
        &mut self,
        width: u32,
        height: u32,
        px: &[u8],
        clock: &mut C,
    ) -> Result<(Option<Outcome>, &Buffers), VisionError> {
        check_size(width, height)?;
        let expected = width as usize * height as usize;
        if px.len() != expected {
            return Err(VisionError::SizeMismatch {
                width,
                height,
                expected,
                got: px.len(),
            });
        }
        let (params, isa) = (self.params, self.isa);
        let b = self.buffers(width as usize, height as usize);
        let out = match isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::Avx2` is only chosen when the CPU reports every feature it enables.
            Isa::Avx2 => unsafe { run_frame_avx2(b, &params, px, clock) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::Avx512` is only chosen when the CPU reports every feature it enables.
            Isa::Avx512 => unsafe { run_frame_avx512(b, &params, px, clock) },
            #[cfg(target_arch = "aarch64")]
            // SAFETY: `Isa::Neon` is only chosen when the CPU reports NEON.
            Isa::Neon => unsafe { run_frame_neon(b, &params, px, clock) },
            // The baseline; the sets of other targets never get here (`with_isa` refuses them).
            _ => run_frame(b, &params, px, clock),
        }?;
        Ok((out, b))
    }

    /// Processes a `width x height` frame given as row-major pixels, without allocating.
    pub fn extract_pixels(
        &mut self,
        width: u32,
        height: u32,
        pixels: &[u8],
    ) -> Result<FrameResult, VisionError> {
        let (out, _) = self.run(width, height, pixels, &mut NoClock)?;
        let out = complete(out);
        Ok(FrameResult {
            sum: out.gain.sum,
            threshold: out.threshold,
            moments: out.moments,
        })
    }

    /// The best (lowest) time of each stage of [`STAGES`] over `reps` runs of `frame` (at least
    /// one), with this extractor's kernels (a frame that fails gives its error). The lowest is
    /// the time least disturbed by other work on the machine.
    pub fn stage_times(
        &mut self,
        frame: &GrayImage,
        reps: usize,
    ) -> Result<Vec<(&'static str, Duration)>, VisionError> {
        let mut runs: Vec<Vec<(&'static str, Duration)>> = Vec::new();
        for _ in 0..reps.max(1) {
            let mut clock = StageClock {
                last: Instant::now(),
                times: Vec::with_capacity(STAGES.len()),
            };
            self.run(frame.width(), frame.height(), frame.as_raw(), &mut clock)?;
            runs.push(clock.times);
        }
        Ok((0..STAGES.len())
            .map(|k| {
                let best = runs.iter().map(|r| r[k].1).min().unwrap_or_default();
                (runs[0][k].0, best)
            })
            .collect())
    }

    /// The best time of the closing alone (dilation and erosion, in one sweep for the
    /// decomposition, without the histogram the pipeline takes from it) over `reps` runs.
    pub fn closing_time(
        &mut self,
        frame: &GrayImage,
        reps: usize,
    ) -> Result<Duration, VisionError> {
        let mut best = Duration::MAX;
        for _ in 0..reps.max(1) {
            let mut clock = ClosingClock(StageClock {
                last: Instant::now(),
                times: Vec::with_capacity(1),
            });
            self.run(frame.width(), frame.height(), frame.as_raw(), &mut clock)?;
            best = best.min(clock.0.times[0].1);
        }
        Ok(best)
    }
}

/// The outcome of a whole frame (only [`ClosingClock`] stops before the end).
fn complete(out: Option<Outcome>) -> Outcome {
    out.unwrap_or_else(|| unreachable!("only the closing clock stops after the closing"))
}

impl FeatureExtractor for FastExtractor {
    fn name(&self) -> &str {
        "cpu"
    }

    fn extract(&mut self, frame: &GrayImage) -> Result<FrameResult, VisionError> {
        self.extract_pixels(frame.width(), frame.height(), frame.as_raw())
    }

    fn stages(&mut self, frame: &GrayImage) -> Result<Stages, VisionError> {
        let (out, b) = self.run(frame.width(), frame.height(), frame.as_raw(), &mut NoClock)?;
        let out = complete(out);
        let (w, h) = (frame.width(), frame.height());
        let closed =
            GrayImage::from_raw(w, h, b.closed.clone()).ok_or(VisionError::EmptyImage {
                width: w,
                height: h,
            })?;
        let enhanced = GrayImage::from_fn(w, h, |u, v| {
            let i = (v * w + u) as usize;
            image::Luma([out.gain.table[usize::from(frame.as_raw()[i]) + usize::from(b.closed[i])]])
        });
        Ok(Stages {
            closed,
            enhanced,
            binary: b.binary.to_gray(),
            mask: b.mask.to_gray(),
            gain: out.gain,
            threshold: out.threshold,
        })
    }
}
