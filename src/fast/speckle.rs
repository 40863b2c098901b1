//! Speckle removal on the bit-packed mask: opening with disk(rs) (docs/reference.md 2.6).
//!
//! The same union-of-chords scheme as the grayscale closing, on 64 pixels per word: per row a
//! sparse table of AND (erosion) or OR (dilation) over windows of `2^k` pixels, two shifted
//! lookups per chord width, then the combination of the `2 rs + 1` chord rows. The border rule
//! is the reference's: erosion pads with object, dilation with background.

use super::mask::{BitMask, clear_tail};

/// AND (erosion, pads with 1) or OR (dilation, pads with 0) on 64 pixels at once.
pub trait BitLattice {
    /// The padding word (the identity).
    const FILL: u64;
    /// The operation.
    fn op(a: u64, b: u64) -> u64;
}

/// Erosion: AND, pads with object.
pub struct And;
/// Dilation: OR, pads with background.
pub struct Or;

impl BitLattice for And {
    const FILL: u64 = !0;
    #[inline(always)]
    fn op(a: u64, b: u64) -> u64 {
        a & b
    }
}

impl BitLattice for Or {
    const FILL: u64 = 0;
    #[inline(always)]
    fn op(a: u64, b: u64) -> u64 {
        a | b
    }
}

/// `dst` bit `i` = `src` bit `i + off` (0 past the end of `src`).
#[inline(always)]
fn shift_down(src: &[u64], off: usize, dst: &mut [u64]) {
    let (q, b) = (off / 64, off % 64);
    let avail = src.len().saturating_sub(q);
    let n = dst.len().min(avail);
    let s = &src[q.min(src.len())..];
    if b == 0 {
        dst[..n].copy_from_slice(&s[..n]);
    } else {
        // Whole words with a next word, then the last one.
        let full = n.min(s.len().saturating_sub(1));
        for ((d, &lo), &hi) in dst[..full].iter_mut().zip(&s[..full]).zip(&s[1..=full]) {
            *d = (lo >> b) | (hi << (64 - b));
        }
        if full < n {
            dst[full] = s[full] >> b;
        }
    }
    if n < dst.len() {
        // (Tested first: a call to `memset` for nothing costs more than the shift.)
        dst[n..].fill(0);
    }
}

/// `dst` bit `i` = `src` bit `i - off` (0 below `off`).
#[inline(always)]
fn shift_up(src: &[u64], off: usize, dst: &mut [u64]) {
    let (q, b) = (off / 64, off % 64);
    let get = |j: usize| if j < src.len() { src[j] } else { 0 };
    for (j, d) in dst.iter_mut().enumerate() {
        let hi = if j >= q { get(j - q) } else { 0 };
        *d = if b == 0 {
            hi
        } else {
            let lo = if j > q { get(j - q - 1) } else { 0 };
            (hi << b) | (lo >> (64 - b))
        };
    }
}

/// Sets bits `from..to` of a bit row.
fn set_range(row: &mut [u64], from: usize, to: usize) {
    for i in from..to {
        row[i / 64] |= 1 << (i % 64);
    }
}

/// Binary disk morphology for one frame size and radius, with every buffer allocated once.
#[derive(Debug, Clone)]
pub struct BitDiskMorph {
    width: usize,
    height: usize,
    words: usize,
    dmax: usize,
    widths: Vec<usize>,
    width_of_d: Vec<usize>,
    pad: usize,
    /// Border fill of the padded row for erosion (1 on both pads).
    fill_and: Vec<u64>,
    levels: Vec<Vec<u64>>,
    tmp: Vec<u64>,
    ring: Vec<u64>,
    sources: Vec<usize>,
    /// Ring offsets of interior output rows per ring slot (see the grayscale twin).
    interior: Vec<usize>,
    push_slot: usize,
    pop_slot: usize,
}

impl BitDiskMorph {
    /// Prepares the morphology of `width x height` masks with the disk of radius `r`.
    pub fn new(width: usize, height: usize, r: u32) -> Self {
        let super::closing::ChordLayout {
            dmax,
            widths,
            width_of_d,
            pad,
        } = super::closing::ChordLayout::new(width, height, r);
        let nwidths = widths.len();
        let words = width.div_ceil(64);
        let padded_words = (width + 2 * pad).div_ceil(64);
        let mut fill_and = vec![0u64; padded_words];
        set_range(&mut fill_and, 0, pad);
        set_range(&mut fill_and, pad + width, padded_words * 64);
        let top = usize::BITS - 1 - (2 * pad + 1).leading_zeros();
        Self {
            width,
            height,
            words,
            dmax,
            widths,
            pad,
            fill_and,
            levels: (0..=top).map(|_| vec![0u64; padded_words]).collect(),
            tmp: vec![0u64; padded_words],
            ring: vec![0u64; (2 * dmax + 1) * nwidths * words],
            sources: Vec::with_capacity(2 * dmax + 1),
            interior: super::closing::interior_sources(dmax, &width_of_d, nwidths, words),
            push_slot: 0,
            pop_slot: 0,
            width_of_d,
        }
    }

    #[inline(always)]
    fn chord_rows<L: BitLattice>(&mut self, row: &[u64], z: usize) {
        let (pad, words) = (self.pad, self.words);
        {
            let base = &mut self.levels[0];
            shift_up(row, pad, base);
            if L::FILL != 0 {
                for (b, &f) in base.iter_mut().zip(&self.fill_and) {
                    *b |= f;
                }
            }
        }
        for k in 1..self.levels.len() {
            let step = 1usize << (k - 1);
            let (lower, upper) = self.levels.split_at_mut(k);
            shift_down(&lower[k - 1], step, &mut self.tmp);
            for ((o, &a), &b) in upper[0].iter_mut().zip(&lower[k - 1]).zip(&self.tmp) {
                *o = L::op(a, b);
            }
        }
        let nw = self.widths.len();
        let slot = self.push_slot;
        self.push_slot = super::closing::next_slot(slot, 2 * self.dmax + 1);
        debug_assert_eq!(slot, z % (2 * self.dmax + 1));
        for (i, &cw) in self.widths.iter().enumerate() {
            let span = 2 * cw + 1;
            let k = (usize::BITS - 1 - span.leading_zeros()) as usize;
            let out = &mut self.ring[(slot * nw + i) * words..][..words];
            shift_down(&self.levels[k], pad - cw, out);
            shift_down(
                &self.levels[k],
                pad + cw + 1 - (1 << k),
                &mut self.tmp[..words],
            );
            for (o, &b) in out.iter_mut().zip(&self.tmp[..words]) {
                *o = L::op(*o, b);
            }
            clear_tail(out, self.width);
        }
    }

    #[inline(always)]
    fn output_row<L: BitLattice>(&mut self, y: usize, out: &mut [u64]) {
        let (words, nw, ring_rows) = (self.words, self.widths.len(), 2 * self.dmax + 1);
        let slot = self.pop_slot;
        self.pop_slot = super::closing::next_slot(slot, ring_rows);
        debug_assert_eq!(slot, y % ring_rows);
        let sources = if y >= self.dmax && y + self.dmax < self.height {
            &self.interior[slot * ring_rows..][..ring_rows]
        } else {
            super::closing::border_sources(
                &mut self.sources,
                &self.width_of_d,
                nw,
                (y, slot, self.height),
                words,
            );
            &self.sources[..]
        };
        out.fill(L::FILL);
        for &o in sources {
            for (a, &s) in out.iter_mut().zip(&self.ring[o..o + words]) {
                *a = L::op(*a, s);
            }
        }
        clear_tail(out, self.width);
    }

    /// Erosion (`L = And`) or dilation (`L = Or`) of `src` into `dst`.
    #[inline(always)]
    pub fn apply<L: BitLattice>(&mut self, src: &BitMask, dst: &mut BitMask) {
        let h = self.height;
        (self.push_slot, self.pop_slot) = (0, 0);
        for z in 0..h {
            self.chord_rows::<L>(src.row(z), z);
            if z >= self.dmax {
                let y = z - self.dmax;
                self.output_row::<L>(y, dst.row_mut(y));
            }
        }
        for y in h.saturating_sub(self.dmax)..h {
            self.output_row::<L>(y, dst.row_mut(y));
        }
    }

    /// Opening (erosion, then dilation) of `src` into `dst`, through `tmp`.
    #[inline(always)]
    pub fn open(&mut self, src: &BitMask, tmp: &mut BitMask, dst: &mut BitMask) {
        self.apply::<And>(src, tmp);
        self.apply::<Or>(tmp, dst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision;
    use image::GrayImage;

    #[test]
    fn bit_opening_matches_the_reference() {
        let mut seed = 12345u32;
        for &(w, h, r) in &[
            (1, 1, 2),
            (130, 7, 2),
            (5, 40, 3),
            (64, 64, 1),
            (70, 9, 30),
            (3, 2, 0),
        ] {
            let img = GrayImage::from_fn(w, h, |_, _| {
                seed ^= seed << 13;
                seed ^= seed >> 17;
                seed ^= seed << 5;
                image::Luma([if !seed.is_multiple_of(3) { 255 } else { 0 }])
            });
            let src = BitMask::from_gray(&img);
            let (mut tmp, mut dst) = (src.clone(), src.clone());
            let mut m = BitDiskMorph::new(w as usize, h as usize, r);
            m.apply::<And>(&src, &mut dst);
            assert_eq!(dst.to_gray(), vision::erode(&img, r), "erode {w}x{h} r={r}");
            m.open(&src, &mut tmp, &mut dst);
            assert_eq!(
                dst.to_gray(),
                vision::open_mask(&img, r),
                "open {w}x{h} r={r}"
            );
        }
    }
}
