//! Speckle removal on the bit-packed mask: opening with disk(rs) (docs/reference.md 2.6).
//!
//! Two schemes on 64 pixels per word. [`BitChain`], used wherever the decomposition table of
//! [`crate::vision::decompose`] has the radius: the chain of its factors on whole padded frames
//! (disk(2): a 5-point cross and two two-point sets). [`BitDiskMorph`] for the other radii: the
//! union-of-chords scheme of the grayscale closing, per row a sparse table of AND (erosion) or
//! OR (dilation) over windows of `2^k` pixels, two shifted lookups per chord width, then the
//! combination of the `2 rs + 1` chord rows. The border rule is the reference's: erosion pads
//! with object, dilation with background.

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

/// The opening's disk through its exact decomposition ([`crate::vision::decompose`]) on whole
/// bit-packed frames: each factor is a pass of a few word operations per 64 pixels (disk(2) is a
/// 5-point cross and two two-point sets: 6 operations per pixel instead of the chords' table
/// and five rows).
///
/// The mask lies in a padded frame: `margin` rows above and below and one word left and right,
/// all the operation's identity (the in-image-only border rule). Every factor is applied on the
/// whole padded frame, reading the identity beyond it; the values it gets wrong there reach at
/// most the factors' total reach (`<= 2 r`) inwards, and the result is read `|shift| <= r` away
/// from the image, so a margin of `3 r + 1` keeps every value that is read exact.
#[derive(Debug, Clone)]
pub struct BitChain {
    width: usize,
    height: usize,
    /// Words per padded row: the image's words and one on each side.
    stride: usize,
    margin: usize,
    factors: Vec<crate::vision::decompose::Factor>,
    shift: (i32, i32),
    bufs: [Vec<u64>; 3],
}

/// Radii the bit chain serves (its horizontal margin is one word: `3 r + 1 <= 64`).
const BIT_CHAIN_MAX_RADIUS: u32 = 21;

/// Word `j` of `row` moved so that bit `x` holds pixel `x + d` (`|d| < 64`), with `fill` beyond
/// the row's ends.
#[inline(always)]
fn moved(row: &[u64], j: usize, d: i32, fill: u64) -> u64 {
    let at = |k: isize| {
        if k < 0 || k as usize >= row.len() {
            fill
        } else {
            row[k as usize]
        }
    };
    let j = j as isize;
    match d {
        0 => row[j as usize],
        d if d > 0 => (row[j as usize] >> d) | (at(j + 1) << (64 - d)),
        d => (row[j as usize] << -d) | (at(j - 1) >> (64 + d)),
    }
}

/// `out[j] = op(out[j], b moved by d)` over a row (the first and last words apart, so that the
/// rest is one loop the compiler vectorizes).
#[inline(always)]
fn op_moved<L: BitLattice>(out: &mut [u64], b: &[u64], d: i32) {
    let n = out.len();
    debug_assert_eq!(b.len(), n);
    if d == 0 || n < 2 {
        for (j, o) in out.iter_mut().enumerate() {
            *o = L::op(*o, moved(b, j, d, L::FILL));
        }
        return;
    }
    if d > 0 {
        let (sr, sl) = (d as u32, 64 - d as u32);
        for ((o, &lo), &hi) in out[..n - 1].iter_mut().zip(&b[..n - 1]).zip(&b[1..]) {
            *o = L::op(*o, (lo >> sr) | (hi << sl));
        }
        out[n - 1] = L::op(out[n - 1], moved(b, n - 1, d, L::FILL));
    } else {
        let (sl, sr) = ((-d) as u32, (64 + d) as u32);
        for ((o, &hi), &lo) in out[1..].iter_mut().zip(&b[1..]).zip(&b[..n - 1]) {
            *o = L::op(*o, (hi << sl) | (lo >> sr));
        }
        out[0] = L::op(out[0], moved(b, 0, d, L::FILL));
    }
}

impl BitChain {
    /// The chain of disk(`r`) for `width x height` masks, if the decomposition table has `r`
    /// (and `r <= 21`).
    pub fn new(width: usize, height: usize, r: u32) -> Option<Self> {
        if r == 0 || r > BIT_CHAIN_MAX_RADIUS {
            return None;
        }
        let d = crate::vision::decompose::disk_decomposition(r)?;
        let margin = 3 * r as usize + 1;
        let stride = width.div_ceil(64) + 2;
        let n = stride * (height + 2 * margin);
        Some(Self {
            width,
            height,
            stride,
            margin,
            factors: d.factors,
            shift: d.shift,
            bufs: [vec![0; n], vec![0; n], vec![0; n]],
        })
    }

    /// Row `y` of the padded frame (`y` may run past it: then `None`).
    #[inline(always)]
    fn row(buf: &[u64], stride: usize, y: isize) -> Option<&[u64]> {
        if y < 0 {
            return None;
        }
        buf.get(y as usize * stride..(y as usize + 1) * stride)
    }

    /// `out = op(in, in moved by (dx, dy))` over the padded frame.
    #[inline(always)]
    fn pair<L: BitLattice>(&self, src: &[u64], out: &mut [u64], dx: i32, dy: i32) {
        let s = self.stride;
        for (y, o) in out.chunks_exact_mut(s).enumerate() {
            o.copy_from_slice(&src[y * s..][..s]);
            match Self::row(src, s, y as isize + dy as isize) {
                Some(b) => op_moved::<L>(o, b, dx),
                None => o.iter_mut().for_each(|o| *o = L::op(*o, L::FILL)),
            }
        }
    }

    /// `out = op(square of half h, the four tips at t)` of `src` over the padded frame, through
    /// `tmp` (the square's row line).
    #[inline(always)]
    fn square_tips<L: BitLattice>(
        &self,
        src: &[u64],
        tmp: &mut [u64],
        out: &mut [u64],
        h: i32,
        t: i32,
    ) {
        let s = self.stride;
        for (y, o) in tmp.chunks_exact_mut(s).enumerate() {
            let a = &src[y * s..][..s];
            o.copy_from_slice(a);
            for d in 1..=h {
                op_moved::<L>(o, a, d);
                op_moved::<L>(o, a, -d);
            }
        }
        let rows = out.len() / s;
        for y in 0..rows {
            let o = &mut out[y * s..][..s];
            o.copy_from_slice(&tmp[y * s..][..s]);
            for d in 1..=h as isize {
                for yy in [y as isize - d, y as isize + d] {
                    match Self::row(tmp, s, yy) {
                        Some(b) => o.iter_mut().zip(b).for_each(|(o, &b)| *o = L::op(*o, b)),
                        None => o.iter_mut().for_each(|o| *o = L::op(*o, L::FILL)),
                    }
                }
            }
            if t > h {
                let a = &src[y * s..][..s];
                op_moved::<L>(o, a, t);
                op_moved::<L>(o, a, -t);
                for yy in [y as isize - t as isize, y as isize + t as isize] {
                    match Self::row(src, s, yy) {
                        Some(b) => o.iter_mut().zip(b).for_each(|(o, &b)| *o = L::op(*o, b)),
                        None => o.iter_mut().for_each(|o| *o = L::op(*o, L::FILL)),
                    }
                }
            }
        }
    }

    /// Erosion (`L = And`) or dilation (`L = Or`) of `src` into `dst` by the chain.
    #[inline(always)]
    pub fn apply<L: BitLattice>(&mut self, src: &BitMask, dst: &mut BitMask) {
        use crate::vision::decompose::Factor;
        let (s, m, nw) = (self.stride, self.margin, self.width.div_ceil(64));
        let [mut a, mut b, mut c] = std::mem::take(&mut self.bufs);
        // The padded input: identity around the mask and in its row tails.
        let tail = if self.width.is_multiple_of(64) {
            0
        } else {
            L::FILL & !super::mask::low_bits(self.width % 64)
        };
        for (y, row) in a.chunks_exact_mut(s).enumerate() {
            if y < m || y >= m + self.height {
                row.fill(L::FILL);
                continue;
            }
            row[0] = L::FILL;
            row[1..=nw].copy_from_slice(src.row(y - m));
            row[nw] |= tail;
            row[nw + 1] = L::FILL;
        }
        for f in &self.factors {
            match *f {
                Factor::Pair { dx, dy } => self.pair::<L>(&a, &mut b, dx, dy),
                Factor::SquareTips { half, tip } => {
                    self.square_tips::<L>(&a, &mut c, &mut b, half as i32, tip as i32)
                }
            }
            std::mem::swap(&mut a, &mut b);
        }
        let (sx, sy) = self.shift;
        for y in 0..self.height {
            let row = &a[(y as isize + m as isize + sy as isize) as usize * s..][..s];
            let out = dst.row_mut(y);
            if sx == 0 {
                out.copy_from_slice(&row[1..=nw]);
            } else {
                for (k, o) in out.iter_mut().enumerate() {
                    *o = moved(row, k + 1, sx, L::FILL);
                }
            }
            clear_tail(out, self.width);
        }
        self.bufs = [a, b, c];
    }

    /// Opening (erosion, then dilation) of `src` into `dst`, through `tmp`.
    #[inline(always)]
    pub fn open(&mut self, src: &BitMask, tmp: &mut BitMask, dst: &mut BitMask) {
        self.apply::<And>(src, tmp);
        self.apply::<Or>(tmp, dst);
    }
}

#[cfg(test)]
mod chain_tests {
    use super::*;
    use crate::vision;
    use image::GrayImage;

    #[test]
    fn bit_chain_opening_matches_the_reference() {
        let mut seed = 777u32;
        for &(w, h) in &[
            (1, 1),
            (130, 7),
            (5, 40),
            (64, 64),
            (70, 9),
            (3, 2),
            (200, 33),
        ] {
            for r in 1..=8 {
                let Some(mut m) = BitChain::new(w as usize, h as usize, r) else {
                    continue;
                };
                let img = GrayImage::from_fn(w, h, |_, _| {
                    seed ^= seed << 13;
                    seed ^= seed >> 17;
                    seed ^= seed << 5;
                    image::Luma([if !seed.is_multiple_of(3) { 255 } else { 0 }])
                });
                let src = BitMask::from_gray(&img);
                let (mut tmp, mut dst) = (src.clone(), src.clone());
                m.apply::<And>(&src, &mut dst);
                assert_eq!(dst.to_gray(), vision::erode(&img, r), "erode {w}x{h} r={r}");
                m.apply::<Or>(&src, &mut dst);
                assert_eq!(
                    dst.to_gray(),
                    vision::dilate(&img, r),
                    "dilate {w}x{h} r={r}"
                );
                m.open(&src, &mut tmp, &mut dst);
                assert_eq!(
                    dst.to_gray(),
                    vision::open_mask(&img, r),
                    "open {w}x{h} r={r}"
                );
            }
        }
    }
}
