//! The whole front end, stage by stage, and the interface every backend implements.

use super::{
    GainTable, Polarity, RawMoments, VisionError, binarize, close, histogram, open_mask,
    otsu_threshold,
};
use image::GrayImage;

/// Parameters of the front end (thesis ch. 2; defaults r = 10, rs = 2, dark object).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Radius of the closing disk (step 2).
    pub radius: u32,
    /// Radius of the speckle-removal disk (step 4); 0 disables it.
    pub speckle_radius: u32,
    /// Which side of the threshold is the object.
    pub polarity: Polarity,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            radius: 10,
            speckle_radius: 2,
            polarity: Polarity::Dark,
        }
    }
}

/// The largest closing and speckle radius accepted, in pixels: a disk wider than any frame the
/// front end takes ([`MAX_SIDE`] is 32768) only flattens the image to one gray level.
pub const MAX_RADIUS: u32 = 1024;

impl Params {
    /// Checks the radii against [`MAX_RADIUS`].
    ///
    /// ```
    /// let p = ibvs::vision::Params { radius: 1_000_000_000, ..Default::default() };
    /// assert!(p.check().unwrap_err().to_string().contains("closing radius r 1000000000"));
    /// ```
    pub fn check(&self) -> Result<(), VisionError> {
        for (name, value) in [
            ("closing radius r", self.radius),
            ("speckle radius rs", self.speckle_radius),
        ] {
            if value > MAX_RADIUS {
                return Err(VisionError::BadParameter {
                    name,
                    value,
                    max: MAX_RADIUS,
                    unit: " pixels",
                });
            }
        }
        Ok(())
    }
}

/// Every intermediate image of the front end, for inspection and bit-exact comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Stages {
    /// `C = closing(I, disk(r))`.
    pub closed: GrayImage,
    /// `E`, the frame after the gain of eq. 2.7.
    pub enhanced: GrayImage,
    /// The Otsu mask before speckle removal (255 object).
    pub binary: GrayImage,
    /// The object mask after speckle removal (255 object).
    pub mask: GrayImage,
    /// The gain table (with the pixel sum and count).
    pub gain: GainTable,
    /// Otsu's threshold on `E`.
    pub threshold: u8,
}

/// What a backend returns for one frame: enough to compute every feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameResult {
    /// Sum of the input pixels (`S` of eq. 2.7).
    pub sum: u64,
    /// Otsu's threshold on the enhanced frame.
    pub threshold: u8,
    /// Exact raw moments of the final object mask (`m00` is the object's pixel count).
    pub moments: RawMoments,
}

/// The largest frame side accepted. With sides up to 2^15 every term of the exact moment sums
/// (`m_pq` and their integer shifts, `p + q <= 6`) stays below 2^127, so `u128`/`i128` are exact.
pub const MAX_SIDE: u32 = 1 << 15;

/// Checks that a frame can be processed: at least one pixel, at most [`MAX_SIDE`] per side.
///
/// ```
/// use ibvs::vision::{VisionError, check_frame_size};
/// assert!(check_frame_size(&image::GrayImage::new(1, 1)).is_ok());
/// assert_eq!(
///     check_frame_size(&image::GrayImage::new(0, 5)),
///     Err(VisionError::EmptyImage { width: 0, height: 5 })
/// );
/// ```
pub fn check_frame_size(img: &GrayImage) -> Result<(), VisionError> {
    let (width, height) = img.dimensions();
    check_size(width, height)
}

/// [`check_frame_size`] for a frame given by its size.
pub fn check_size(width: u32, height: u32) -> Result<(), VisionError> {
    if width == 0 || height == 0 {
        return Err(VisionError::EmptyImage { width, height });
    }
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(VisionError::TooLarge {
            width,
            height,
            max: MAX_SIDE,
        });
    }
    Ok(())
}

/// Runs every stage of the CPU reference on a frame.
///
/// ```
/// use image::{GrayImage, Luma};
/// let mut img = GrayImage::from_pixel(40, 30, Luma([200]));
/// for v in 10..20 { for u in 10..25 { img.put_pixel(u, v, Luma([40])); } }
/// // With r = 0 and rs = 0 the closing and the opening are the identity: the mask is the rectangle.
/// let params = ibvs::vision::Params { radius: 0, speckle_radius: 0, ..Default::default() };
/// let s = ibvs::vision::preprocess(&img, &params).unwrap();
/// let m = ibvs::vision::RawMoments::of_mask(&s.mask);
/// assert_eq!(m.area(), 150);
/// ```
pub fn preprocess(img: &GrayImage, params: &Params) -> Result<Stages, VisionError> {
    check_frame_size(img)?;
    let gain = GainTable::of_image(img)?;
    let closed = close(img, params.radius);
    let enhanced = super::enhance(img, &closed, &gain);
    let threshold = otsu_threshold(&histogram(&enhanced))?;
    let binary = binarize(&enhanced, threshold, params.polarity);
    let mask = open_mask(&binary, params.speckle_radius);
    Ok(Stages {
        closed,
        enhanced,
        binary,
        mask,
        gain,
        threshold,
    })
}

/// A front end that turns frames into threshold and moments. Implemented by the CPU reference,
/// the fast CPU path and the GPU backend; all give identical results.
pub trait FeatureExtractor {
    /// A short name for logs (`"cpu-reference"`, `"cpu"`, `"gpu"`).
    fn name(&self) -> &str;
    /// Processes one frame.
    fn extract(&mut self, frame: &GrayImage) -> Result<FrameResult, VisionError>;
    /// Processes one frame and returns every intermediate image.
    fn stages(&mut self, frame: &GrayImage) -> Result<Stages, VisionError>;
    /// Processes several frames, in order; backends that batch work override it.
    fn extract_batch(&mut self, frames: &[GrayImage]) -> Vec<Result<FrameResult, VisionError>> {
        frames.iter().map(|f| self.extract(f)).collect()
    }
}

/// The plain CPU reference (slow, obviously correct).
#[derive(Debug, Clone, Default)]
pub struct ReferenceExtractor {
    /// Front-end parameters.
    pub params: Params,
}

impl FeatureExtractor for ReferenceExtractor {
    fn name(&self) -> &str {
        "cpu-reference"
    }

    fn extract(&mut self, frame: &GrayImage) -> Result<FrameResult, VisionError> {
        let s = preprocess(frame, &self.params)?;
        Ok(FrameResult {
            sum: s.gain.sum,
            threshold: s.threshold,
            moments: RawMoments::of_mask(&s.mask),
        })
    }

    fn stages(&mut self, frame: &GrayImage) -> Result<Stages, VisionError> {
        preprocess(frame, &self.params)
    }
}
