//! `ibvs bench`: per-stage and whole-pipeline timings of a front end, single-frame latency and
//! batched throughput, on synthetic frames.

use anyhow::Context;
use ibvs::backend::{self, BackendKind};
use ibvs::fast::{FastExtractor, Isa, MorphScheme};
use ibvs::gpu::{GpuContext, GpuExtractor};
use ibvs::vision::{
    self, FeatureExtractor, GainTable, Params, binarize, close, enhance, histogram, open_mask,
    otsu_threshold,
};
use image::{GrayImage, Luma};
use rand::{Rng, SeedableRng};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Arguments of `ibvs bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Front end to measure.
    #[arg(long, value_enum, default_value_t = BackendKind::Auto)]
    backend: BackendKind,
    /// Frame size `WxH`; repeat for several (default 640x480, 1920x1080 and 4096x3072).
    #[arg(long = "size", value_parser = parse_size)]
    sizes: Vec<(u32, u32)>,
    /// Frames per measurement (latency samples and the batched run).
    #[arg(long, default_value_t = 20)]
    frames: usize,
    /// Frames per GPU submission in the batched run.
    #[arg(long, default_value_t = ibvs::gpu::DEFAULT_BATCH)]
    batch: usize,
    /// Instruction set of the fast CPU path (`baseline`, `avx2`, `avx512` on x86_64; `baseline`,
    /// `neon` on aarch64; default: the detected one). One the CPU lacks is an error.
    #[arg(long, value_parser = parse_isa)]
    isa: Option<Isa>,
    /// How the fast CPU path forms the closing's disk (`chords`, `decomposed`).
    #[arg(long, value_parser = parse_closing)]
    closing: Option<MorphScheme>,
    /// Prints JSON instead of a table.
    #[arg(long)]
    json: bool,
}

fn parse_closing(s: &str) -> Result<MorphScheme, String> {
    MorphScheme::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = MorphScheme::ALL.iter().map(|m| m.name()).collect();
        format!(
            "unknown closing scheme {s:?} (one of: {})",
            names.join(", ")
        )
    })
}

fn parse_isa(s: &str) -> Result<Isa, String> {
    Isa::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Isa::ALL.iter().map(|i| i.name()).collect();
        format!(
            "unknown instruction set {s:?} (one of: {})",
            names.join(", ")
        )
    })
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("size {s:?} is not WxH (e.g. 640x480)"))?;
    let w: u32 = w
        .parse()
        .map_err(|_| format!("width {w:?} in {s:?} is not a number"))?;
    let h: u32 = h
        .parse()
        .map_err(|_| format!("height {h:?} in {s:?} is not a number"))?;
    vision::check_size(w, h).map_err(|e| format!("size {s:?}: {e}"))?;
    Ok((w, h))
}

/// One frame size's measurements.
#[derive(Debug, serde::Serialize)]
struct Report {
    backend: String,
    adapter: Option<String>,
    /// The fast CPU path's instruction set (`None` for the other backends).
    isa: Option<&'static str>,
    /// The fast CPU path's closing scheme (`None` for the other backends).
    closing: Option<&'static str>,
    width: u32,
    height: u32,
    frames: usize,
    batch: usize,
    /// Per-stage milliseconds, wall time (the fast CPU path: the best of `frames` runs; the
    /// others: the median of a few).
    stages_ms: Vec<(String, f64)>,
    /// GPU: per-stage process CPU milliseconds (with a software adapter, the shaders' work).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    stages_cpu_ms: Vec<(String, f64)>,
    /// Median single-frame latency (upload to moments), milliseconds.
    latency_ms: f64,
    /// Frames per second of one frame at a time.
    latency_fps: f64,
    /// Frames per second of the batched run.
    batched_fps: f64,
    /// With `--backend gpu`: the fast CPU path on the same frames in the same run.
    #[serde(skip_serializing_if = "Option::is_none")]
    cpu_beside: Option<Beside>,
}

/// The fast CPU path measured beside the GPU, on the same frames.
#[derive(Debug, serde::Serialize)]
struct Beside {
    /// Median single-frame latency, milliseconds.
    latency_ms: f64,
    /// Frames per second of `extract_batch` over the frames.
    batched_fps: f64,
    /// GPU batched time per frame over the fast CPU path's.
    gpu_over_cpu: f64,
}

/// Single-frame latency (median) and batched frames/s of an extractor on `frames`.
fn latency_and_batched(
    ex: &mut dyn FeatureExtractor,
    frames: &[GrayImage],
) -> anyhow::Result<(Duration, f64)> {
    // Warm-up (buffers for this size, caches), then one frame at a time.
    ex.extract(&frames[0])?;
    let lat: Vec<Duration> = frames.iter().map(|f| time(|| ex.extract(f)).1).collect();
    let (results, total) = time(|| ex.extract_batch(frames));
    for r in results {
        r?;
    }
    Ok((median(lat), frames.len() as f64 / total.as_secs_f64()))
}

/// A dark ellipse on an unevenly lit, noisy background: the thesis' kind of frame.
fn frame(w: u32, h: u32, seed: u64) -> GrayImage {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (cx, cy) = (
        w as f64 * rng.gen_range(0.3..0.7),
        h as f64 * rng.gen_range(0.3..0.7),
    );
    let (ax, ay) = (w as f64 * 0.2, h as f64 * 0.15);
    GrayImage::from_fn(w, h, |x, y| {
        let (dx, dy) = ((x as f64 - cx) / ax, (y as f64 - cy) / ay);
        let base = if dx * dx + dy * dy <= 1.0 {
            40
        } else {
            150 + (60 * x / w) as i32
        };
        Luma([(base + rng.gen_range(-12..=12)).clamp(0, 255) as u8])
    })
}

fn median(mut t: Vec<Duration>) -> Duration {
    t.sort();
    t[t.len() / 2]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn time<T>(f: impl FnOnce() -> T) -> (T, Duration) {
    let start = Instant::now();
    let out = f();
    (out, start.elapsed())
}

/// Per-stage times of the CPU reference (the stages of `vision::preprocess`).
fn cpu_stages(img: &GrayImage, p: &Params, reps: usize) -> anyhow::Result<Vec<(String, f64)>> {
    let mut rows: Vec<(String, Vec<Duration>)> = [
        "gain table",
        "closing",
        "gain",
        "histogram + otsu",
        "binarize",
        "speckle opening",
        "moments",
    ]
    .iter()
    .map(|s| (s.to_string(), Vec::new()))
    .collect();
    for _ in 0..reps.max(1) {
        let (gain, t0) = time(|| GainTable::of_image(img));
        let gain = gain?;
        let (closed, t1) = time(|| close(img, p.radius));
        let (enh, t2) = time(|| enhance(img, &closed, &gain));
        let (t, t3) = time(|| otsu_threshold(&histogram(&enh)));
        let t = t?;
        let (bin, t4) = time(|| binarize(&enh, t, p.polarity));
        let (mask, t5) = time(|| open_mask(&bin, p.speckle_radius));
        let (_, t6) = time(|| vision::RawMoments::of_mask(&mask));
        for (row, d) in rows.iter_mut().zip([t0, t1, t2, t3, t4, t5, t6]) {
            row.1.push(d);
        }
    }
    Ok(rows.into_iter().map(|(n, t)| (n, ms(median(t)))).collect())
}

/// Runs `ibvs bench`.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.frames > 0, "--frames must be at least 1");
    anyhow::ensure!(args.batch > 0, "--batch must be at least 1");
    let sizes = if args.sizes.is_empty() {
        vec![(640, 480), (1920, 1080), (4096, 3072)]
    } else {
        args.sizes.clone()
    };
    // Every size is checked against the memory budget before any frame is made: the frames of
    // a measurement are held at once, besides the front end's own copies (two front ends with
    // the GPU, which is measured beside the CPU).
    let budget = vision::MemoryBudget::from_env()?;
    let held = u64::try_from(args.frames)
        .ok()
        .and_then(|f| f.checked_add(2 * vision::FRONT_END_COPIES))
        .unwrap_or(u64::MAX);
    for &(w, h) in &sizes {
        budget
            .check_frame(w, h, held)
            .with_context(|| format!("--size {w}x{h} with --frames {}", args.frames))?;
    }
    let params = Params::default();
    // The GPU is opened once; `auto` falls back like `backend::open`.
    let gpu = match args.backend {
        BackendKind::Gpu => Some(Arc::new(GpuContext::from_env().context("--backend gpu")?)),
        BackendKind::Auto => match backend::auto_gpu() {
            Ok(c) => Some(Arc::new(c)),
            Err(why) => {
                errln!("{why}: using the CPU");
                None
            }
        },
        _ => None,
    };
    anyhow::ensure!(
        (args.isa.is_none() && args.closing.is_none())
            || (gpu.is_none() && args.backend != BackendKind::Reference),
        "--isa and --closing choose the fast CPU path's kernels (--backend cpu), not this backend's"
    );
    let mut reports = Vec::new();
    for (w, h) in sizes {
        let (mut isa, mut closing) = (None, None);
        let frames: Vec<GrayImage> = (0..args.frames as u64).map(|s| frame(w, h, s)).collect();
        let mut stages_cpu_ms = Vec::new();
        let (mut ex, adapter, stages_ms): (Box<dyn FeatureExtractor>, _, _) = match &gpu {
            Some(ctx) => {
                let mut g = GpuExtractor::new(ctx.clone(), params, args.batch)?;
                let st = g.stage_times(&frames[0], 5.min(args.frames).max(1))?;
                stages_cpu_ms = st
                    .iter()
                    .filter_map(|s| Some((s.label.to_string(), ms(s.cpu?))))
                    .collect();
                let st = st
                    .into_iter()
                    .map(|s| (s.label.to_string(), ms(s.wall)))
                    .collect();
                (Box::new(g), Some(ctx.describe()), st)
            }
            None if args.backend == BackendKind::Reference => {
                let st = cpu_stages(&frames[0], &params, 3.min(args.frames))?;
                (backend::open(args.backend, params)?.extractor, None, st)
            }
            // The fast CPU path (`auto` has already fallen back without probing the GPU again).
            None => {
                let mut fast = FastExtractor::with_params(params);
                if let Some(isa) = args.isa {
                    fast = fast.with_isa(isa).context("--isa")?;
                }
                if let Some(scheme) = args.closing {
                    fast = fast.with_closing(scheme);
                }
                (isa, closing) = (Some(fast.isa().name()), Some(fast.closing().name()));
                let st = fast.stage_times(&frames[0], args.frames)?;
                let mut st: Vec<(String, f64)> = st
                    .into_iter()
                    .map(|(n, d)| (n.to_string(), ms(d)))
                    .collect();
                // Not a stage of its own (the first stage includes it), but the figure the
                // closing's kernels are judged by.
                let alone = fast.closing_time(&frames[0], args.frames)?;
                st.push(("(closing alone)".to_string(), ms(alone)));
                (Box::new(fast), None, st)
            }
        };
        let (latency, batched_fps) = latency_and_batched(ex.as_mut(), &frames)?;
        let cpu_beside = if gpu.is_some() {
            let mut cpu = backend::open(BackendKind::Cpu, params)?.extractor;
            let (l, fps) = latency_and_batched(cpu.as_mut(), &frames)?;
            Some(Beside {
                latency_ms: ms(l),
                batched_fps: fps,
                gpu_over_cpu: fps / batched_fps,
            })
        } else {
            None
        };
        reports.push(Report {
            backend: ex.name().to_string(),
            adapter,
            isa,
            closing,
            width: w,
            height: h,
            frames: args.frames,
            batch: args.batch,
            stages_ms,
            stages_cpu_ms,
            latency_ms: ms(latency),
            latency_fps: 1.0 / latency.as_secs_f64(),
            batched_fps,
            cpu_beside,
        });
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&reports)?)?;
        return Ok(());
    }
    for r in &reports {
        outln!(
            "{} {}x{}{}{}",
            r.backend,
            r.width,
            r.height,
            r.adapter
                .as_ref()
                .map(|a| format!(" on {a}"))
                .unwrap_or_default(),
            r.isa
                .zip(r.closing)
                .map(|(i, c)| format!(" ({i} kernels, closing by {c})"))
                .unwrap_or_default()
        )?;
        for (name, t) in &r.stages_ms {
            match r.stages_cpu_ms.iter().find(|(n, _)| n == name) {
                Some((_, c)) => outln!("  {name:<22} {t:>10.3} ms wall {c:>10.3} ms CPU")?,
                None => outln!("  {name:<22} {t:>10.3} ms")?,
            }
        }
        outln!(
            "  single frame (upload to moments) {:.3} ms = {:.1} fps; batched ({} frames, batch {}) {:.1} fps = {:.3} ms per frame",
            r.latency_ms,
            r.latency_fps,
            r.frames,
            r.batch,
            r.batched_fps,
            1e3 / r.batched_fps
        )?;
        if let Some(c) = &r.cpu_beside {
            outln!(
                "  fast CPU path, same frames, same run: single frame {:.3} ms; batched {:.1} fps = {:.3} ms per frame; GPU / CPU time per frame {:.1}x",
                c.latency_ms,
                c.batched_fps,
                1e3 / c.batched_fps,
                c.gpu_over_cpu
            )?;
        }
    }
    Ok(())
}
