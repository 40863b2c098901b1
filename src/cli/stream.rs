//! `ibvs stream`: extracts features from a stream of raw frames on stdin, one JSON line per frame.

use anyhow::{Context, bail};
use ibvs::backend::{self, BackendKind};
use ibvs::fast::{FrameProcessor, Observation};
use ibvs::vision::{Params, Polarity, VisionError};
use std::io::{self, BufRead, BufReader, ErrorKind, Read, Write};
use std::time::Instant;

/// How frames are laid out on stdin.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Raw 8-bit gray frames of exactly `width * height` bytes, back to back
    /// (`ffmpeg ... -f rawvideo -pix_fmt gray -`).
    Gray8,
    /// Concatenated binary PGM (P5, maxval 255) frames of the declared size.
    Pgm,
}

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
    pub format: Format,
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
}

/// What reading one frame gave.
enum Read1 {
    Frame,
    End,
}

/// Fills `buf` completely; `Ok(n)` with `n < buf.len()` only at the end of the input.
fn read_full(input: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match input.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

fn read_gray8(input: &mut impl Read, buf: &mut [u8], index: u64) -> anyhow::Result<Read1> {
    let got = read_full(input, buf).context("reading stdin")?;
    if got == 0 {
        return Ok(Read1::End);
    }
    if got < buf.len() {
        bail!(
            "truncated frame {index} on stdin: {got} of {} bytes arrived before the end of the input",
            buf.len()
        );
    }
    Ok(Read1::Frame)
}

/// Reads one whitespace-separated PGM header token (skipping `#` comments); `None` at the end.
fn pgm_token(input: &mut impl BufRead) -> anyhow::Result<Option<String>> {
    let mut tok = Vec::new();
    loop {
        let byte = {
            let b = input.fill_buf().context("reading stdin")?;
            match b.first() {
                None => break,
                Some(&c) => c,
            }
        };
        input.consume(1);
        if byte == b'#' && tok.is_empty() {
            let mut skip = Vec::new();
            input
                .read_until(b'\n', &mut skip)
                .context("reading stdin")?;
        } else if byte.is_ascii_whitespace() {
            if !tok.is_empty() {
                break;
            }
        } else {
            tok.push(byte);
            if tok.len() > 20 {
                bail!("malformed PGM header: token longer than 20 bytes");
            }
        }
    }
    Ok(if tok.is_empty() {
        None
    } else {
        Some(String::from_utf8_lossy(&tok).into_owned())
    })
}

fn read_pgm(
    input: &mut impl BufRead,
    buf: &mut [u8],
    index: u64,
    width: u32,
    height: u32,
) -> anyhow::Result<Read1> {
    let Some(magic) = pgm_token(input)? else {
        return Ok(Read1::End);
    };
    if magic != "P5" {
        bail!("frame {index} on stdin is not a binary PGM: magic {magic:?}, expected \"P5\"");
    }
    let mut field = |name: &str| -> anyhow::Result<u32> {
        let tok = pgm_token(input)?
            .with_context(|| format!("truncated PGM header of frame {index}: no {name}"))?;
        tok.parse()
            .with_context(|| format!("PGM header of frame {index}: {name} {tok:?} is not a number"))
    };
    let (w, h, maxval) = (field("width")?, field("height")?, field("maxval")?);
    if (w, h) != (width, height) {
        bail!("frame {index} on stdin is {w}x{h}, but --width/--height say {width}x{height}");
    }
    if maxval != 255 {
        bail!("frame {index} on stdin has PGM maxval {maxval}; only 255 (8-bit gray) is supported");
    }
    let got = read_full(input, buf).context("reading stdin")?;
    if got < buf.len() {
        bail!(
            "truncated frame {index} on stdin: {got} of {} pixel bytes arrived before the end of the input",
            buf.len()
        );
    }
    Ok(Read1::Frame)
}

/// One frame's JSON line.
fn json_line(index: u64, r: &Result<Observation, VisionError>) -> serde_json::Value {
    use serde_json::json;
    let obs = match r {
        Err(e) => return json!({ "index": index, "lost": true, "reason": e.to_string() }),
        Ok(o) => o,
    };
    let m = &obs.moments;
    let mut moments = serde_json::Map::new();
    for (p, q) in [
        (0, 0),
        (1, 0),
        (0, 1),
        (2, 0),
        (1, 1),
        (0, 2),
        (3, 0),
        (2, 1),
        (1, 2),
        (0, 3),
    ] {
        // Exact integers: a JSON number up to 2^64, a decimal string beyond (huge frames only).
        let v = m.get(p, q);
        let v =
            u64::try_from(v).map_or_else(|_| serde_json::Value::String(v.to_string()), Into::into);
        moments.insert(format!("m{p}{q}"), v);
    }
    if m.area() == 0 {
        return json!({
            "index": index, "lost": true, "reason": VisionError::NoObject.to_string(),
            "threshold": obs.threshold, "moments": moments,
        });
    }
    match &obs.features {
        Ok(f) => json!({
            "index": index, "lost": false, "threshold": obs.threshold, "moments": moments,
            "features": { "xg": f.xg, "yg": f.yg, "a": f.area, "alpha": f.alpha, "sx": f.sx, "sy": f.sy },
        }),
        Err(e) => json!({
            "index": index, "lost": false, "threshold": obs.threshold, "moments": moments,
            "features": null, "features_error": e.to_string(),
        }),
    }
}

/// Writes a line; `Ok(false)` when stdout was closed by the reader (the stream ends quietly).
fn write_line(out: &mut impl Write, line: &serde_json::Value) -> anyhow::Result<bool> {
    let res = serde_json::to_writer(&mut *out, line)
        .map_err(io::Error::from)
        .and_then(|()| out.write_all(b"\n"))
        .and_then(|()| out.flush());
    match res {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == ErrorKind::BrokenPipe => Ok(false),
        Err(e) => Err(e).context("writing stdout"),
    }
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
    let opened = backend::open(args.backend, params)?;
    if let Some(n) = &opened.notice {
        eprintln!("{n}");
    }
    let mut proc = FrameProcessor::new(opened.extractor, args.width, args.height)?;
    let stdin = io::stdin();
    // A small buffer: reads of a whole frame bypass it and land in the frame directly.
    let mut input = BufReader::with_capacity(1 << 14, stdin.lock());
    let mut out = io::BufWriter::new(io::stdout().lock());
    let start = Instant::now();
    let mut index = 0u64;
    loop {
        let status = match args.format {
            Format::Gray8 => read_gray8(&mut input, proc.frame_mut(), index)?,
            Format::Pgm => read_pgm(&mut input, proc.frame_mut(), index, args.width, args.height)?,
        };
        if let Read1::End = status {
            break;
        }
        let r = proc.process();
        if let Err(e @ (VisionError::SizeMismatch { .. } | VisionError::EmptyImage { .. })) = &r {
            bail!("frame {index}: {e}");
        }
        if !write_line(&mut out, &json_line(index, &r))? {
            return Ok(());
        }
        index += 1;
    }
    let secs = start.elapsed().as_secs_f64();
    let fps = if secs > 0.0 { index as f64 / secs } else { 0.0 };
    eprintln!(
        "stream: {index} frames of {}x{} in {secs:.3} s ({fps:.1} frames/s, backend {})",
        args.width,
        args.height,
        proc.backend()
    );
    Ok(())
}
