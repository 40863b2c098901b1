//! The bit-packed object mask: one bit per pixel, 64 pixels per word, rows padded to whole words.
//!
//! Bit `x % 64` of word `x / 64` of a row is pixel `x`; bits past the row's width are always 0, so
//! whole-word operations never see stray pixels.

use image::GrayImage;

/// A bit-packed binary image (1 = object).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BitMask {
    width: usize,
    height: usize,
    words_per_row: usize,
    words: Vec<u64>,
}

impl BitMask {
    /// An empty (all 0) mask of `width x height` pixels.
    pub fn new(width: usize, height: usize) -> Self {
        let words_per_row = width.div_ceil(64);
        Self {
            width,
            height,
            words_per_row,
            words: vec![0; words_per_row * height],
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Words per row (`ceil(width / 64)`).
    pub fn words_per_row(&self) -> usize {
        self.words_per_row
    }

    /// Row `y` as words.
    pub fn row(&self, y: usize) -> &[u64] {
        &self.words[y * self.words_per_row..][..self.words_per_row]
    }

    /// Row `y` as mutable words (the caller keeps the bits past the width 0).
    pub fn row_mut(&mut self, y: usize) -> &mut [u64] {
        &mut self.words[y * self.words_per_row..][..self.words_per_row]
    }

    /// All rows, one after the other.
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    /// All rows, mutable (the caller keeps the bits past the width 0).
    pub fn words_mut(&mut self) -> &mut [u64] {
        &mut self.words
    }

    /// Number of object pixels.
    pub fn count(&self) -> u64 {
        self.words.iter().map(|w| u64::from(w.count_ones())).sum()
    }

    /// The mask as a 0/255 image (255 object), as the reference's masks.
    pub fn to_gray(&self) -> GrayImage {
        let mut img = GrayImage::new(self.width as u32, self.height as u32);
        if self.width == 0 {
            return img;
        }
        for (y, row) in img.as_mut().chunks_exact_mut(self.width).enumerate() {
            let bits = self.row(y);
            for (x, px) in row.iter_mut().enumerate() {
                *px = if bits[x / 64] >> (x % 64) & 1 == 1 {
                    255
                } else {
                    0
                };
            }
        }
        img
    }

    /// Packs a 0/nonzero image (nonzero = object).
    pub fn from_gray(img: &GrayImage) -> Self {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let mut m = Self::new(w, h);
        for y in 0..h {
            for x in 0..w {
                if img.as_raw()[y * w + x] != 0 {
                    m.row_mut(y)[x / 64] |= 1 << (x % 64);
                }
            }
        }
        m
    }
}

/// The mask of the low `n` bits of a word (`n <= 64`).
#[inline(always)]
pub(crate) fn low_bits(n: usize) -> u64 {
    if n >= 64 { !0 } else { (1u64 << n) - 1 }
}

/// Zeroes the bits of a row past `width`.
#[inline(always)]
pub(crate) fn clear_tail(row: &mut [u64], width: usize) {
    if !width.is_multiple_of(64)
        && let Some(last) = row.last_mut()
    {
        *last &= low_bits(width % 64);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_round_trips() {
        let img = GrayImage::from_fn(70, 3, |x, y| {
            image::Luma([if (x + y) % 3 == 0 { 255 } else { 0 }])
        });
        let m = BitMask::from_gray(&img);
        assert_eq!(m.words_per_row(), 2);
        assert_eq!(m.to_gray(), img);
        assert_eq!(
            m.count(),
            img.as_raw().iter().filter(|&&p| p != 0).count() as u64
        );
    }
}
