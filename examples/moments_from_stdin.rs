//! Exact moments of every frame on stdin with the fast CPU path.
//!
//! Frames are raw 8-bit gray, `WIDTH x HEIGHT` bytes each, back to back (for example
//! `ffmpeg -i video.mp4 -f rawvideo -pix_fmt gray -s 640x480 -`):
//!
//! ```sh
//! cargo run --release --example moments_from_stdin -- 640 480 < frames.raw
//! ```
//!
//! One line per frame: the threshold, the object's area and centroid, or why there is none.

use ibvs::fast::FastExtractor;
use ibvs::frames::FrameProcessor;
use ibvs::vision::Params;
use std::io::{BufWriter, Read, Write};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [w, h] = args.as_slice() else {
        return Err("usage: moments_from_stdin WIDTH HEIGHT < frames".into());
    };
    let (w, h): (u32, u32) = (w.parse()?, h.parse()?);
    let mut proc = FrameProcessor::new(
        Box::new(FastExtractor::with_params(Params::default())),
        w,
        h,
    )?;
    let mut stdin = std::io::stdin().lock();
    let mut out = BufWriter::new(std::io::stdout().lock());
    for index in 0u64.. {
        // Fill the processor's own frame buffer: no copy, no allocation per frame.
        match stdin.read_exact(proc.frame_mut()) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => break,
            Err(e) => return Err(e.into()),
        }
        match proc.process() {
            Ok(obs) => match &obs.features {
                // Centroid relative to the image centre (pixels), area, orientation.
                Ok(f) => writeln!(
                    out,
                    "frame {index}: threshold {}, area {} px, centroid ({:.2}, {:.2}), alpha {:.2} deg",
                    obs.threshold,
                    obs.moments.area(),
                    f.xg,
                    f.yg,
                    f.alpha.to_degrees()
                )?,
                Err(e) => writeln!(out, "frame {index}: threshold {}, {e}", obs.threshold)?,
            },
            Err(e) => writeln!(out, "frame {index}: no object ({e})")?,
        }
    }
    out.flush()?;
    Ok(())
}
