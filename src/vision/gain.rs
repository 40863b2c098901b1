//! The brightness gain of eq. 2.7, `E = clamp(round(255 / mean(I) * (I + C)), 0, 255)`, in exact
//! integers (docs/reference.md 2.3): `E = min(255, floor((2*255*N*(I+C) + S) / (2*S)))`.

use super::VisionError;
use image::GrayImage;

/// The 511-entry table of eq. 2.7 for one frame: `E` as a function of `I + C` (0..=510).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GainTable {
    /// Sum of the input pixels `S`.
    pub sum: u64,
    /// Number of pixels `N`.
    pub pixels: u64,
    /// `E` for each value of `I + C`.
    pub table: [u8; 511],
}

impl GainTable {
    /// Builds the table from the frame's pixel sum `S` and count `N`.
    ///
    /// ```
    /// let t = ibvs::vision::GainTable::from_sum(100 * 4, 4).unwrap(); // mean 100
    /// assert_eq!(t.table[50], 128); // 2.55 * 50 = 127.5 rounds half up
    /// ```
    pub fn from_sum(sum: u64, pixels: u64) -> Result<Self, VisionError> {
        if sum == 0 {
            return Err(VisionError::AllBlack);
        }
        let mut table = [0u8; 511];
        let (s, n) = (u128::from(sum), u128::from(pixels));
        for (v, e) in table.iter_mut().enumerate() {
            let num = 2 * 255 * n * v as u128 + s;
            *e = (num / (2 * s)).min(255) as u8;
        }
        Ok(Self { sum, pixels, table })
    }

    /// Builds the table of a frame.
    pub fn of_image(img: &GrayImage) -> Result<Self, VisionError> {
        let sum = img.as_raw().iter().map(|&p| u64::from(p)).sum();
        Self::from_sum(sum, img.as_raw().len() as u64)
    }

    /// The mean brightness `S / N` (for reports only; the table itself is exact).
    pub fn mean(&self) -> f64 {
        self.sum as f64 / self.pixels as f64
    }

    /// The gain `k = 255 / mean` (for reports only).
    pub fn gain(&self) -> f64 {
        255.0 / self.mean()
    }
}

/// Applies the gain: `E(x) = table[I(x) + C(x)]`.
///
/// # Panics
/// If `img` and `closed` differ in size (the closing never changes the size).
pub fn enhance(img: &GrayImage, closed: &GrayImage, table: &GainTable) -> GrayImage {
    assert_eq!(
        img.dimensions(),
        closed.dimensions(),
        "the closed frame must have the size of the frame"
    );
    let data = img
        .as_raw()
        .iter()
        .zip(closed.as_raw())
        .map(|(&i, &c)| table.table[usize::from(i) + usize::from(c)])
        .collect();
    GrayImage::from_raw(img.width(), img.height(), data).expect("same size as the input")
}
