//! The gain of eq. 2.7 and the histogram of the enhanced frame, fused (docs/reference.md 2.3-2.4);
//! the histogram's pass also takes the frame's pixel sum.
//!
//! `E = table[I + C]` depends only on `s = I + C` (0..=510), so the histogram of `E` is the
//! 511-bin histogram of `s` pushed through the table: the enhanced frame itself is never written.

use crate::vision::{GainTable, VisionError};

/// The gain table of a frame with pixel sum `sum` and `pixels` pixels, equal to
/// [`GainTable::from_sum`] entry for entry, with two divisions instead of 511.
///
/// `E(s) = min(255, floor((510 N s + S) / (2 S)))`: the numerator grows by `510 N` per step, so
/// quotient and remainder are carried from one entry to the next.
///
/// ```
/// let fast = ibvs::fast::gain_table(123_456, 1000).unwrap();
/// assert_eq!(fast, ibvs::vision::GainTable::from_sum(123_456, 1000).unwrap());
/// ```
pub fn gain_table(sum: u64, pixels: u64) -> Result<GainTable, VisionError> {
    if sum == 0 {
        return Err(VisionError::AllBlack);
    }
    let den = 2 * u128::from(sum);
    let step = 510 * u128::from(pixels);
    let (q_step, r_step) = (step / den, step % den);
    // s = 0: numerator S < 2S, so the quotient is 0 and the remainder S.
    let (mut q, mut rem) = (0u128, u128::from(sum));
    let mut table = [255u8; 511];
    for e in table.iter_mut() {
        if q >= 255 {
            break;
        }
        *e = q as u8;
        q += q_step;
        rem += r_step;
        if rem >= den {
            rem -= den;
            q += 1;
        }
    }
    Ok(GainTable { sum, pixels, table })
}

/// Per-thread-free histogram of `s = I + C`, in four interleaved sub-histograms so that runs of
/// equal values do not serialize on one counter. It counts a frame piece by piece
/// ([`SumHistogram::begin`], [`SumHistogram::add`] as the closing hands its rows over,
/// [`SumHistogram::finish`]) or at once ([`SumHistogram::count`]).
#[derive(Debug, Clone)]
pub struct SumHistogram {
    bins: Box<[[u32; 512]; 4]>,
    /// `I + C` of a piece of the frame, four u16 sums per word (one load per four pixels).
    sums: Box<[u64; SUM_WORDS]>,
    total: [u64; 511],
    /// The pixel sum so far.
    pixel_sum: u64,
    /// Pixels in `bins` since they were last emptied into `total`.
    pending: usize,
}

/// Words of sums per piece (4 pixels each).
const SUM_WORDS: usize = 512;

/// Pixels the u32 bins take before they are emptied into `total` (far below 2^32).
const FLUSH_PIXELS: usize = 1 << 30;

impl Default for SumHistogram {
    fn default() -> Self {
        Self {
            bins: Box::new([[0; 512]; 4]),
            sums: Box::new([0; SUM_WORDS]),
            total: [0; 511],
            pixel_sum: 0,
            pending: 0,
        }
    }
}

impl SumHistogram {
    /// Counts `s = I + C` over two equally long pixel slices, and returns the sum of `img`'s
    /// pixels (`S` of eq. 2.7), taken in the same pass while each piece is in the L1 cache.
    #[cfg(test)]
    pub fn count(&mut self, img: &[u8], closed: &[u8]) -> u64 {
        self.begin();
        self.add(img, closed);
        self.finish()
    }

    /// Starts a frame.
    #[inline(always)]
    pub fn begin(&mut self) {
        self.total = [0; 511];
        self.pixel_sum = 0;
        self.pending = 0;
        for b in self.bins.iter_mut() {
            b.fill(0);
        }
    }

    /// Adds the sums `I + C` of two equally long pieces of the frame.
    #[inline(always)]
    pub fn add(&mut self, img: &[u8], closed: &[u8]) {
        debug_assert_eq!(img.len(), closed.len());
        // The sums of a piece first (vectorized widening adds), then one load per four bin
        // indices; `& 511` is a no-op (s <= 510) that drops the bounds checks.
        let piece = 4 * SUM_WORDS;
        for (ip, cp) in img.chunks(piece).zip(closed.chunks(piece)) {
            if self.pending >= FLUSH_PIXELS {
                self.flush();
            }
            let n = ip.len();
            self.pending += n;
            let [h0, h1, h2, h3] = &mut *self.bins;
            let sums: &mut [u16] = bytemuck::cast_slice_mut(&mut self.sums[..]);
            for ((s, &i), &c) in sums[..n].iter_mut().zip(ip).zip(cp) {
                *s = u16::from(i) + u16::from(c);
            }
            // Its own loop, over the piece now in L1: folded into the loop above, the sum
            // slows it (measured). 255 * 2048 < 2^32.
            self.pixel_sum += u64::from(ip.iter().map(|&p| u32::from(p)).sum::<u32>());
            // Each u16 lane of a word is one pixel's sum (which lane is which pixel depends on
            // the byte order, which a histogram does not care about).
            for &v in &self.sums[..n / 4] {
                h0[(v & 511) as usize] += 1;
                h1[((v >> 16) & 511) as usize] += 1;
                h2[((v >> 32) & 511) as usize] += 1;
                h3[((v >> 48) & 511) as usize] += 1;
            }
            let sums: &[u16] = bytemuck::cast_slice(&self.sums[..]);
            for &q in &sums[n / 4 * 4..n] {
                h0[usize::from(q) & 511] += 1;
            }
        }
    }

    /// Empties the u32 bins into `total`.
    fn flush(&mut self) {
        let [h0, h1, h2, h3] = &mut *self.bins;
        for (s, t) in self.total.iter_mut().enumerate() {
            *t += u64::from(h0[s]) + u64::from(h1[s]) + u64::from(h2[s]) + u64::from(h3[s]);
        }
        for b in self.bins.iter_mut() {
            b.fill(0);
        }
        self.pending = 0;
    }

    /// Ends the frame: the histogram is complete; returns the pixel sum of the pieces added.
    #[inline(always)]
    pub fn finish(&mut self) -> u64 {
        self.flush();
        self.pixel_sum
    }

    /// The histogram of `s` (entry `s` counts the pixels with `I + C = s`).
    #[cfg(test)]
    pub fn of_sum(&self) -> &[u64; 511] {
        &self.total
    }

    /// The 256-bin histogram of `E = table[s]`, the input of Otsu's method.
    pub fn enhanced(&self, gain: &GainTable) -> [u64; 256] {
        let mut h = [0u64; 256];
        for (s, &n) in self.total.iter().enumerate() {
            h[usize::from(gain.table[s])] += n;
        }
        h
    }
}

/// The histogram taken from the closing's rows as they leave it.
impl super::decomposed::ClosedRows for SumHistogram {
    #[inline(always)]
    fn rows(&mut self, img: &[u8], closed: &[u8]) {
        self.add(img, closed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incremental_table_equals_the_exact_division_eq_2_7() {
        for &(sum, n) in &[
            (1u64, 1u64),
            (255, 1),
            (1, 1000),
            (127 * 300, 300),
            (307_200 * 97 + 13, 307_200),
            (u64::from(u32::MAX) * 200, u64::from(u32::MAX)),
        ] {
            assert_eq!(
                gain_table(sum, n).unwrap(),
                GainTable::from_sum(sum, n).unwrap(),
                "S={sum} N={n}"
            );
        }
        assert_eq!(gain_table(0, 5), Err(VisionError::AllBlack));
    }

    #[test]
    fn sum_histogram_counts_every_pixel() {
        let img: Vec<u8> = (0..5001u32).map(|i| (i * 7 % 256) as u8).collect();
        let closed: Vec<u8> = (0..5001u32).map(|i| (i * 13 % 256) as u8).collect();
        let mut h = SumHistogram::default();
        let sum = h.count(&img, &closed);
        let mut naive = [0u64; 511];
        for (&i, &c) in img.iter().zip(&closed) {
            naive[usize::from(i) + usize::from(c)] += 1;
        }
        assert_eq!(h.of_sum(), &naive);
        let exact = img.iter().map(|&p| u64::from(p)).sum::<u64>();
        assert_eq!(sum, exact, "the pixel sum of eq. 2.7");
        // The same frame in uneven pieces.
        h.begin();
        for (i, c) in img.chunks(333).zip(closed.chunks(333)) {
            h.add(i, c);
        }
        assert_eq!(h.finish(), exact);
        assert_eq!(h.of_sum(), &naive);
    }
}
