//! An animated GIF of the camera view through the `image` crate's GIF encoder. The frames are
//! posterized first ([`super::frames::posterize`]): with at most a few dozen colours the
//! encoder keeps the palette exact (no colour quantization) and the sensor noise no longer
//! defeats the compression.

use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbImage, RgbaImage};
use std::path::Path;

/// Gray levels kept in the animation.
pub const GRAY_LEVELS: u8 = 24;

/// Writes `frames` (each with its display time in milliseconds) as a looping GIF.
pub fn write_gif(path: &Path, frames: Vec<(RgbImage, u32)>) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut enc = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 30);
    enc.set_repeat(Repeat::Infinite)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    use rayon::prelude::*;
    let rgba: Vec<(RgbaImage, u32)> = frames
        .into_par_iter()
        .map(|(mut img, ms)| {
            super::frames::posterize(&mut img, GRAY_LEVELS);
            (image::DynamicImage::ImageRgb8(img).to_rgba8(), ms)
        })
        .collect();
    for (rgba, ms) in rgba {
        enc.encode_frame(Frame::from_parts(
            rgba,
            0,
            0,
            Delay::from_numer_denom_ms(ms, 1),
        ))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gif_holds_every_frame_with_its_delay() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.gif");
        let frames: Vec<(RgbImage, u32)> = (0..3u8)
            .map(|k| {
                (
                    RgbImage::from_pixel(40, 30, image::Rgb([k * 80, k * 80, k * 80])),
                    100,
                )
            })
            .collect();
        write_gif(&p, frames).unwrap();
        use image::AnimationDecoder;
        let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
            std::fs::File::open(&p).unwrap(),
        ))
        .unwrap();
        let got: Vec<Frame> = dec.into_frames().collect_frames().unwrap();
        assert_eq!(got.len(), 3);
        assert_eq!(got[0].delay().numer_denom_ms(), (100, 1));
        assert_eq!(got[2].buffer().dimensions(), (40, 30));
    }
}
