//! What a run keeps for its pictures beyond the log: every few frames for the animation, the
//! taught object's outline in the image, and the corners the point law used (from the servo's
//! ticks: nothing is recomputed). Filled by the loop only when it keeps frames
//! ([`super::RunOptions::skip_frames`] unset); read by the `report` module (feature `plots`).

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
    /// Corners the point law recorded at teaching (point laws only; px).
    pub taught_corners: Vec<[f64; 2]>,
    /// Corners the point law used in each frame, `(iteration, corners)` (point laws only; px).
    pub corners: Vec<(u32, Vec<[f64; 2]>)>,
    /// The iteration of the last frame rendered (the `final` frame).
    pub last_iteration: Option<u32>,
}

fn points(c: &[(f64, f64)]) -> Vec<[f64; 2]> {
    c.iter().map(|&(x, y)| [x, y]).collect()
}

impl Pictures {
    /// Empty pictures keeping every second frame.
    pub fn new() -> Self {
        Self {
            every: 2,
            ..Self::default()
        }
    }

    /// Records the taught view: the projected outline and the corners the law recorded.
    pub fn teach(&mut self, outline: Vec<[f64; 2]>, corners: Option<&[(f64, f64)]>) {
        self.taught_outline = outline;
        if let Some(c) = corners {
            self.taught_corners = points(c);
        }
    }

    /// Offers the frame rendered at `iteration` with the corners the law used there: the frame
    /// kept when it falls on the spacing.
    pub fn frame(&mut self, iteration: u32, image: &GrayImage, corners: Option<&[(f64, f64)]>) {
        if let Some(c) = corners {
            self.corners.push((iteration, points(c)));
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
        let mut p = Pictures::new();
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
