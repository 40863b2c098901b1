//! Embedding the front end in a camera pipeline: frames in, threshold, moments and the thesis'
//! features out, on any backend, with one frame buffer reused for every frame.

use crate::features::{FeatureError, ThesisFeatures};
use crate::vision::{FeatureExtractor, RawMoments, VisionError};
use image::GrayImage;

/// What one frame gives: the front end's outputs and the thesis' features (eq. 3.5, 3.6).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    /// Sum of the input pixels (`S` of eq. 2.7).
    pub sum: u64,
    /// Otsu's threshold on the enhanced frame.
    pub threshold: u8,
    /// Exact raw moments of the object mask.
    pub moments: RawMoments,
    /// The thesis' features, or why they are undefined (no object: the object is lost).
    pub features: Result<ThesisFeatures, FeatureError>,
}

/// Turns `width x height` frames into [`FrameRecord`]s with any [`FeatureExtractor`].
///
/// The principal point defaults to the image centre `((W-1)/2, (H-1)/2)` (docs/reference.md 1).
/// Write a frame into [`FrameProcessor::frame_mut`] and call [`FrameProcessor::process`]: with
/// the fast CPU backend nothing is allocated per frame.
///
/// ```
/// use ibvs::backend::{BackendKind, open};
/// use ibvs::frames::FrameProcessor;
/// use ibvs::vision::Params;
///
/// let (w, h) = (80u32, 60u32);
/// // r = 0 and rs = 0 make the closing and the opening the identity, so the mask is exact.
/// let params = Params { radius: 0, speckle_radius: 0, ..Params::default() };
/// let extractor = open(BackendKind::Cpu, params).unwrap().extractor;
/// let mut proc = FrameProcessor::new(extractor, w, h).unwrap();
/// // A dark 20x10 rectangle on a bright, slightly uneven background.
/// for (i, px) in proc.frame_mut().iter_mut().enumerate() {
///     let (u, v) = (i as u32 % w, i as u32 / w);
///     let inside = (30..50).contains(&u) && (25..35).contains(&v);
///     *px = if inside { 30 } else { 200 + (u / 20) as u8 };
/// }
/// let obs = proc.process().unwrap();
/// assert_eq!(proc.backend(), "cpu");
/// assert_eq!(obs.moments.area(), 200);
/// let f = obs.features.unwrap();
/// assert!((f.xg - 0.0).abs() < 1e-9 && f.yg.abs() < 1e-9);
/// ```
pub struct FrameProcessor {
    extractor: Box<dyn FeatureExtractor>,
    frame: GrayImage,
    principal: (f64, f64),
}

impl FrameProcessor {
    /// A processor of `width x height` frames; both must be positive and at most
    /// [`crate::vision::MAX_SIDE`].
    pub fn new(
        extractor: Box<dyn FeatureExtractor>,
        width: u32,
        height: u32,
    ) -> Result<Self, VisionError> {
        if width == 0 || height == 0 {
            return Err(VisionError::EmptyImage { width, height });
        }
        let max = crate::vision::MAX_SIDE;
        if width > max || height > max {
            return Err(VisionError::TooLarge { width, height, max });
        }
        Ok(Self {
            extractor,
            frame: GrayImage::new(width, height),
            principal: (f64::from(width - 1) / 2.0, f64::from(height - 1) / 2.0),
        })
    }

    /// Uses the principal point `(u0, v0)` (pixels) for the features.
    pub fn with_principal_point(mut self, u0: f64, v0: f64) -> Self {
        self.principal = (u0, v0);
        self
    }

    /// The backend's name.
    pub fn backend(&self) -> &str {
        self.extractor.name()
    }

    /// Frame size `(width, height)`.
    pub fn size(&self) -> (u32, u32) {
        self.frame.dimensions()
    }

    /// The frame buffer (row-major gray8) that [`FrameProcessor::process`] reads.
    pub fn frame_mut(&mut self) -> &mut [u8] {
        &mut self.frame
    }

    /// Processes the frame buffer.
    pub fn process(&mut self) -> Result<FrameRecord, VisionError> {
        let r = self.extractor.extract(&self.frame)?;
        let features = ThesisFeatures::from_raw(&r.moments, self.principal.0, self.principal.1);
        Ok(FrameRecord {
            sum: r.sum,
            threshold: r.threshold,
            moments: r.moments,
            features,
        })
    }

    /// Copies `pixels` (row-major, `width * height` bytes) into the frame buffer and processes it.
    pub fn process_pixels(&mut self, pixels: &[u8]) -> Result<FrameRecord, VisionError> {
        let (width, height) = self.frame.dimensions();
        if pixels.len() != self.frame.len() {
            return Err(VisionError::SizeMismatch {
                width,
                height,
                expected: self.frame.len(),
                got: pixels.len(),
            });
        }
        self.frame.copy_from_slice(pixels);
        self.process()
    }
}
