//! What a run keeps for its pictures beyond the log: every few frames for the animation, the
//! taught object's outline in the image, and the corners the point law sees. Filled by the loop
//! only when it keeps frames ([`super::RunOptions::skip_frames`] unset); read by the `report`
//! module (feature `plots`).

use crate::features::corners::detect_corners;
use crate::vision::FeatureExtractor;
use image::GrayImage;

/// At most this many frames are kept for the animation: past it, every other kept frame is
/// dropped and the spacing doubles, so a long run stays bounded in memory.
pub const MAX_KEPT: usize = 120;

/// The pictures' side of a run.
#[derive(Debug, Clone, Default)]
pub struct Pictures {
    /// Every `every`-th frame of the loop, `(iteration, image)`.
    pub frames: Vec<(u32, GrayImage)>,
    /// The spacing of [`Pictures::frames`] (iterations).
    pub every: u32,
    /// The target's outline projected into the taught view (px, true camera).
    pub taught_outline: Vec<[f64; 2]>,
    /// Corners found in the taught mask (point law only; px).
    pub taught_corners: Vec<[f64; 2]>,
    /// Corners found in each frame's mask, `(iteration, corners)` (point law only; px).
    pub corners: Vec<(u32, Vec<[f64; 2]>)>,
    /// The iteration of the last frame rendered (the `final` frame).
    pub last_iteration: Option<u32>,
    /// The point law's corner tolerance (px), `None` for the moment laws.
    pub corner_tolerance: Option<f64>,
}

fn corners_of(mask: &GrayImage, tol: f64) -> Vec<[f64; 2]> {
    detect_corners(mask, tol)
        .into_iter()
        .map(|(x, y)| [x, y])
        .collect()
}

impl Pictures {
    /// Empty pictures keeping every second frame; `corner_tolerance` for the point law.
    pub fn new(corner_tolerance: Option<f64>) -> Self {
        Self {
            every: 2,
            corner_tolerance,
            ..Self::default()
        }
    }

    /// The corners the point law finds in `image`: the front end's mask (the same one the
    /// law gets: the front end is deterministic), then the law's corner detector.
    fn corners(
        &self,
        extractor: &mut dyn FeatureExtractor,
        image: &GrayImage,
    ) -> Option<Vec<[f64; 2]>> {
        let tol = self.corner_tolerance?;
        let stages = extractor.stages(image).ok()?;
        Some(corners_of(&stages.mask, tol))
    }

    /// Records the taught view: the projected outline and, for the point law, the corners of
    /// the taught frame.
    pub fn teach(
        &mut self,
        outline: Vec<[f64; 2]>,
        extractor: &mut dyn FeatureExtractor,
        image: &GrayImage,
    ) {
        self.taught_outline = outline;
        if let Some(c) = self.corners(extractor, image) {
            self.taught_corners = c;
        }
    }

    /// Offers the frame rendered at `iteration`: kept when it falls on the spacing, and for
    /// the point law its corners recorded.
    pub fn frame(
        &mut self,
        iteration: u32,
        image: &GrayImage,
        extractor: &mut dyn FeatureExtractor,
    ) {
        if let Some(c) = self.corners(extractor, image) {
            self.corners.push((iteration, c));
        }
        self.keep(iteration, image);
    }

    fn keep(&mut self, iteration: u32, image: &GrayImage) {
        self.last_iteration = Some(iteration);
        if !iteration.is_multiple_of(self.every.max(1)) {
            return;
        }
        self.frames.push((iteration, image.clone()));
        if self.frames.len() > MAX_KEPT {
            self.every *= 2;
            let every = self.every;
            self.frames.retain(|(i, _)| i.is_multiple_of(every));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kept_frames_stay_bounded_and_evenly_spaced() {
        let mut p = Pictures::new(None);
        let img = GrayImage::new(2, 2);
        for it in 0..1000 {
            p.keep(it, &img);
        }
        assert!(p.frames.len() <= MAX_KEPT);
        assert!(p.frames.len() > MAX_KEPT / 2);
        assert!(p.frames.iter().all(|(i, _)| i % p.every == 0));
        assert_eq!(p.frames[0].0, 0);
        assert_eq!(p.last_iteration, Some(999));
    }
}
