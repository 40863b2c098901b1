//! The bundled sample frame `tests/data/sample_frame.png` and the generator it comes from.
//!
//! The frame is 640x480: a dark rectangle tilted by 30 degrees on a background lit unevenly
//! (dark on the left, bright on the right, a vignette), with pixel noise and small dark speckles
//! that survive Otsu's threshold in the dark part and are removed by the speckle opening.
//! Everything is integer arithmetic on a fixed hash, so the frame is the same on every machine.
//! Regenerate it with `IBVS_WRITE_SAMPLE=1 cargo test --test sample_frame`.

use image::GrayImage;

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sample_frame.png");

/// A fixed integer hash (splitmix64 finaliser) of a pixel position and a stream number.
fn hash(a: u64, b: u64, stream: u64) -> u64 {
    let mut z = a
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(b.wrapping_mul(0xBF58_476D_1CE4_E5B9))
        .wrapping_add(stream.wrapping_mul(0x94D0_49BB_1331_11EB));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Inside the rectangle of half sizes 120 x 70 centred at (330, 250), turned by 30 degrees
/// (cos = 0.866, sin = 0.5 in thousandths, exact integers).
fn in_object(u: i64, v: i64) -> bool {
    let (dx, dy) = (u - 330, v - 250);
    let along = dx * 866 + dy * 500;
    let across = -dx * 500 + dy * 866;
    along.abs() <= 120_000 && across.abs() <= 70_000
}

/// The sample frame.
pub fn sample_frame() -> GrayImage {
    let (w, h) = (640i64, 480i64);
    let mut img = GrayImage::new(w as u32, h as u32);
    for v in 0..h {
        for u in 0..w {
            let noise = (hash(u as u64, v as u64, 1) % 9) as i64 - 4;
            let value = if in_object(u, v) {
                40 + (hash(u as u64, v as u64, 2) % 9) as i64
            } else {
                let vignette = ((u - 320).pow(2) + (v - 240).pow(2)) / 8000;
                90 + 120 * u / (w - 1) + 20 * v / (h - 1) - vignette + noise
            };
            img.put_pixel(u as u32, v as u32, image::Luma([value.clamp(0, 255) as u8]));
        }
    }
    // Speckles: single pixels and 2x2 blocks, away from the object.
    for k in 0..160u64 {
        let u = (hash(k, 0, 3) % w as u64) as i64;
        let v = (hash(k, 0, 4) % h as u64) as i64;
        let size = 1 + (hash(k, 0, 5) % 2) as i64;
        for (du, dv) in (0..size).flat_map(|a| (0..size).map(move |b| (a, b))) {
            let (x, y) = (u + du, v + dv);
            if x < w && y < h && !in_object(x, y) {
                img.put_pixel(x as u32, y as u32, image::Luma([5]));
            }
        }
    }
    img
}

#[test]
fn bundled_sample_frame_is_what_the_generator_makes() {
    let frame = sample_frame();
    if std::env::var_os("IBVS_WRITE_SAMPLE").is_some() {
        frame.save(PATH).expect("write the sample frame");
    }
    let stored = image::open(PATH)
        .expect("tests/data/sample_frame.png is readable")
        .to_luma8();
    assert_eq!(stored.dimensions(), (640, 480));
    assert!(
        stored == frame,
        "the bundled sample frame differs from its generator"
    );
}
