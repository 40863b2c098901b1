//! `ibvs stream`: extracts features from a stream of raw frames on stdin, one JSON line per frame.

use anyhow::{Context, bail};
use ibvs::backend::{self, BackendKind};
use ibvs::features::FeatureError;
use ibvs::frames::{
    FrameFile, FramePool, FrameProcessor, FrameReader, FrameRecord, MAX_THREADS, StreamFormat,
};
use ibvs::vision::{FRONT_END_COPIES, MemoryBudget, Params, Polarity, RawMoments, VisionError};
use std::io::{self, BufReader, Write};
use std::num::NonZeroUsize;
use std::time::Instant;

/// Arguments of `ibvs stream`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Frame width in pixels.
    #[arg(long)]
    pub width: u32,
    /// Frame height in pixels.
    #[arg(long)]
    pub height: u32,
    /// Frame format on stdin.
    #[arg(long, value_enum, default_value = "gray8")]
    pub format: StreamFormat,
    /// Front-end implementation.
    #[arg(long, value_enum, default_value = "auto")]
    pub backend: BackendKind,
    /// Radius of the closing disk (thesis step 2).
    #[arg(long, default_value_t = 10)]
    pub radius: u32,
    /// Radius of the speckle-removal disk (thesis step 4); 0 disables it.
    #[arg(long, default_value_t = 2)]
    pub speckle_radius: u32,
    /// The object is lighter than the background (default: darker).
    #[arg(long)]
    pub light: bool,
    /// Frames processed at once, each on its own thread, output still in frame order
    /// (default: the machine's cores; 1 with a GPU backend). 1 processes every frame on the
    /// main thread.
    #[arg(long)]
    pub threads: Option<NonZeroUsize>,
}

/// A value serialized through its `Display` (written straight into the output, no `String`).
struct Shown<'a, T: std::fmt::Display>(&'a T);

impl<T: std::fmt::Display> serde::Serialize for Shown<'_, T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self.0)
    }
}

/// The moments of a line: exact integers, a JSON number up to 2^64 and a decimal string beyond
/// (huge frames only).
struct MomentsJson<'a>(&'a RawMoments);

impl serde::Serialize for MomentsJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        // The keys in sorted order, as a JSON object with sorted keys has always been written.
        const KEYS: [(&str, usize, usize); 10] = [
            ("m00", 0, 0),
            ("m01", 0, 1),
            ("m02", 0, 2),
            ("m03", 0, 3),
            ("m10", 1, 0),
            ("m11", 1, 1),
            ("m12", 1, 2),
            ("m20", 2, 0),
            ("m21", 2, 1),
            ("m30", 3, 0),
        ];
        let mut map = s.serialize_map(Some(KEYS.len()))?;
        for (key, p, q) in KEYS {
            let v = self.0.get(p, q);
            match u64::try_from(v) {
                Ok(v) => map.serialize_entry(key, &v)?,
                Err(_) => map.serialize_entry(key, &Shown(&v))?,
            }
        }
        map.end()
    }
}

/// The thesis' features of a line.
#[derive(serde::Serialize)]
struct FeaturesJson {
    a: f64,
    alpha: f64,
    sx: f64,
    sy: f64,
    xg: f64,
    yg: f64,
}

/// One frame's JSON line, fields in sorted order; absent fields are left out.
#[derive(serde::Serialize)]
struct Line<'a> {
    /// `Some(None)`: `"features": null`.
    #[serde(skip_serializing_if = "Option::is_none")]
    features: Option<Option<FeaturesJson>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    features_error: Option<Shown<'a, FeatureError>>,
    index: u64,
    lost: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    moments: Option<MomentsJson<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    reason: Option<Shown<'a, VisionError>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    threshold: Option<u8>,
}

/// One frame's JSON line.
fn json_line(index: u64, r: &Result<FrameRecord, VisionError>) -> Line<'_> {
    let mut line = Line {
        features: None,
        features_error: None,
        index,
        lost: true,
        moments: None,
        reason: None,
        threshold: None,
    };
    let obs = match r {
        Err(e) => {
            line.reason = Some(Shown(e));
            return line;
        }
        Ok(o) => o,
    };
    line.moments = Some(MomentsJson(&obs.moments));
    line.threshold = Some(obs.threshold);
    if obs.moments.area() == 0 {
        line.reason = Some(Shown(&VisionError::NoObject));
        return line;
    }
    line.lost = false;
    match &obs.features {
        Ok(f) => {
            line.features = Some(Some(FeaturesJson {
                a: f.area,
                alpha: f.alpha,
                sx: f.sx,
                sy: f.sy,
                xg: f.xg,
                yg: f.yg,
            }));
        }
        Err(e) => {
            line.features = Some(None);
            line.features_error = Some(Shown(e));
        }
    }
    line
}

/// Writes a line. A failed write (a reader that closed the pipe, a full disk) is an error: the
/// output is incomplete.
fn write_line(out: &mut impl Write, line: &Line) -> anyhow::Result<()> {
    serde_json::to_writer(&mut *out, line)
        .map_err(io::Error::from)
        .and_then(|()| out.write_all(b"\n"))
        .and_then(|()| out.flush())
        .map_err(super::stdout_error)
}

/// Standard input as a [`FrameFile`] when it is a regular file of raw frames.
#[cfg(unix)]
fn stdin_frames(
    format: StreamFormat,
    width: u32,
    height: u32,
) -> anyhow::Result<Option<FrameFile>> {
    use std::os::fd::AsFd;
    if format != StreamFormat::Gray8 {
        return Ok(None);
    }
    let file = io::stdin().as_fd().try_clone_to_owned().context("stdin")?;
    FrameFile::new(file.into(), width, height, "stdin").context("stdin")
}

/// Standard input is read in order on this platform.
#[cfg(not(unix))]
fn stdin_frames(
    _format: StreamFormat,
    _width: u32,
    _height: u32,
) -> anyhow::Result<Option<FrameFile>> {
    Ok(None)
}

/// Runs `ibvs stream`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.width == 0 || args.height == 0 {
        bail!(
            "--width and --height must be positive (got {}x{})",
            args.width,
            args.height
        );
    }
    let params = Params {
        radius: args.radius,
        speckle_radius: args.speckle_radius,
        polarity: if args.light {
            Polarity::Light
        } else {
            Polarity::Dark
        },
    };
    // Each thread holds two frame buffers in flight and its front end's copies; the budget
    // bounds the threads (and the frame size) before any buffer is allocated.
    let budget = MemoryBudget::from_env()?;
    let per_thread = 2 + FRONT_END_COPIES;
    budget
        .check_frame(args.width, args.height, per_thread)
        .context("--width/--height")?;
    let opened = backend::open(args.backend, params)?;
    if let Some(n) = &opened.notice {
        errln!("{n}");
    }
    let kind = opened.kind;
    let threads = match args.threads {
        Some(n) => {
            if n.get() > MAX_THREADS {
                bail!("--threads {n}: at most {MAX_THREADS} threads");
            }
            budget
                .check_frame(args.width, args.height, per_thread * n.get() as u64)
                .with_context(|| format!("--threads {n}"))?;
            n
        }
        // One GPU serves every frame; CPU backends take every core the budget allows.
        None if kind == BackendKind::Gpu => NonZeroUsize::MIN,
        None => {
            let cores = std::thread::available_parallelism().unwrap_or(NonZeroUsize::MIN);
            let per = u64::from(args.width) * u64::from(args.height) * per_thread;
            let fit = usize::try_from(budget.bytes() / per).unwrap_or(usize::MAX);
            cores
                .min(NonZeroUsize::new(fit).unwrap_or(NonZeroUsize::MIN))
                .min(NonZeroUsize::new(MAX_THREADS).unwrap_or(NonZeroUsize::MIN))
        }
    };
    let (width, height) = (args.width, args.height);
    // A small buffer: reads of a whole frame bypass it and land in the frame directly.
    let mut reader = FrameReader::new(
        BufReader::with_capacity(1 << 14, io::stdin()),
        args.format,
        width,
        height,
        "stdin",
    );
    let mut read = move |frame: &mut [u8]| -> anyhow::Result<bool> { Ok(reader.read_into(frame)?) };
    let mut out = io::BufWriter::new(io::stdout().lock());
    let mut emit = |index: u64, r: Result<FrameRecord, VisionError>| -> anyhow::Result<bool> {
        if let Err(e @ (VisionError::SizeMismatch { .. } | VisionError::EmptyImage { .. })) = &r {
            bail!("frame {index}: {e}");
        }
        write_line(&mut out, &json_line(index, &r))
            .with_context(|| format!("writing the line of frame {index}"))?;
        Ok(true)
    };
    let start = Instant::now();
    let (frames, backend_name, reading) = if threads.get() == 1 {
        // One thread: every frame on this one, as a plain loop.
        let mut proc = FrameProcessor::new(opened.extractor, width, height)?;
        let mut index = 0u64;
        while read(proc.frame_mut())? {
            let r = proc.process();
            let go_on = emit(index, r)?;
            index += 1;
            if !go_on {
                break;
            }
        }
        (index, proc.backend().to_string(), "")
    } else {
        drop(opened);
        let mut pool = FramePool::new(threads, width, height, move || {
            backend::open(kind, params)
                .map(|o| o.extractor)
                .map_err(anyhow::Error::from)
        })?;
        // The workers read the frames themselves, so that each frame is processed on the core
        // that read it; this thread only writes the lines in frame order. Raw frames from a
        // file are read by position, all workers at once; a pipe is read in turn.
        let (frames, how) = match stdin_frames(args.format, width, height)? {
            Some(file) => {
                let read_at = move |index, frame: &mut [u8]| Ok(file.read_at(index, frame)?);
                (pool.run_indexed(read_at, emit)?, ", stdin read by position")
            }
            None => (pool.run_in_workers(read, emit)?, ", stdin read in turn"),
        };
        (frames, pool.backend().to_string(), how)
    };
    let secs = start.elapsed().as_secs_f64();
    let fps = if secs > 0.0 {
        frames as f64 / secs
    } else {
        0.0
    };
    errln!(
        "stream: {frames} frames of {width}x{height} in {secs:.3} s ({fps:.1} frames/s, backend {backend_name}, {threads} thread{}{reading})",
        if threads.get() == 1 { "" } else { "s" }
    );
    Ok(())
}
