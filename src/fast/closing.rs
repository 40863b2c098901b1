//! Grayscale dilation and erosion with the flat disk as a union of chords (docs/reference.md 2.2).
//!
//! The disk of radius `r` is the union of its horizontal chords `[-w(dy), w(dy)] x {dy}`. Each
//! frame row gets one sparse table of running maxima (minima) over windows of length `2^k`, from
//! which the row's maximum over every distinct chord width is two lookups per pixel; the output
//! row is then the maximum over the `2r + 1` chord rows above and below it. That is
//! `O(log r + r)` per pixel, all of it u8 max/min over whole rows that the compiler vectorizes.
//!
//! Border rule (as the reference): only in-image pixels count, which is the same as padding with
//! the operation's identity (0 for max, 255 for min), so rows are padded and rows outside the
//! image are skipped.
//!
//! [`DiskMorph`] runs the disk's exact decomposition ([`super::decomposed`]) by default where
//! the table has the radius, or this scheme ([`MorphScheme`]); both give the same result.

pub use super::decomposed::ClosedRows;
use super::decomposed::DecomposedMorph;
use super::lattice::{Lattice, Max, Min};
use crate::vision::closing::effective_radius;
use crate::vision::decompose::disk_decomposition;
use crate::vision::disk_half_widths;

/// `out[i] = op(a[i], b[i])` over whole rows (vectorized by the compiler).
#[inline(always)]
fn combine_into<L: Lattice>(out: &mut [u8], a: &[u8], b: &[u8]) {
    for ((o, &x), &y) in out.iter_mut().zip(a).zip(b) {
        *o = L::op(x, y);
    }
}

/// [`effective_radius`] for `usize` frame sides (sides beyond `u32` leave `r` unchanged).
pub(crate) fn clamped_radius(r: u32, width: usize, height: usize) -> u32 {
    match (u32::try_from(width), u32::try_from(height)) {
        (Ok(w), Ok(h)) => effective_radius(r, w, h),
        _ => r,
    }
}

/// The chords of disk(r) that matter on a `width x height` frame: row offsets up to `dmax`, the
/// distinct half-widths (clamped to the frame) and which one each offset uses. Shared by the
/// gray and the bit-packed morphology.
pub(crate) struct ChordLayout {
    /// Largest row offset that stays inside the frame.
    pub dmax: usize,
    /// Distinct chord half-widths, ascending.
    pub widths: Vec<usize>,
    /// Index into `widths` of the chord at each row offset `0..=dmax`.
    pub width_of_d: Vec<usize>,
    /// The widest chord: the padding each row needs on both sides.
    pub pad: usize,
}

impl ChordLayout {
    /// The layout of disk(`r`) on a `width x height` frame.
    pub(crate) fn new(width: usize, height: usize, r: u32) -> Self {
        let r = clamped_radius(r, width, height);
        let dmax = (r as usize).min(height.saturating_sub(1));
        let half = disk_half_widths(r);
        let r = r as usize;
        let clamped: Vec<usize> = (0..=dmax)
            .map(|d| (half[r + d] as usize).min(width.saturating_sub(1)))
            .collect();
        let mut widths = clamped.clone();
        widths.sort_unstable();
        widths.dedup();
        let width_of_d = clamped
            .iter()
            .map(|w| widths.binary_search(w).unwrap_or(0))
            .collect();
        let pad = widths.last().copied().unwrap_or(0);
        Self {
            dmax,
            widths,
            width_of_d,
            pad,
        }
    }
}

/// Disk morphology for one frame size and radius, with every buffer allocated once: as the
/// union of chords, or through the disk's exact decomposition (`DecomposedMorph`) where
/// [`disk_decomposition`] has one.
#[derive(Debug, Clone)]
pub struct DiskMorph {
    width: usize,
    height: usize,
    scheme: Scheme,
}

#[derive(Debug, Clone)]
enum Scheme {
    Chords(ChordMorph),
    Decomposed(DecomposedMorph),
}

/// How a [`DiskMorph`] forms the disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MorphScheme {
    /// The union of chords: a sparse table per row, then the `2r + 1` chord rows.
    Chords,
    /// The Minkowski-sum decomposition of [`crate::vision::decompose`] (20 operations per pixel
    /// and pass at r = 10, in 6 fused steps of 36 reads), run in bands of rows, the closing in
    /// one sweep; where it has one for the radius, the chords elsewhere. The default: at
    /// r = 10 on 640x480 frames it was the faster of the two (0.31 against 0.34 ms for the
    /// closing, AMD Zen 3 with AVX2, `benches/RESULTS.md`).
    #[default]
    Decomposed,
}

impl MorphScheme {
    /// Both schemes.
    pub const ALL: [MorphScheme; 2] = [MorphScheme::Chords, MorphScheme::Decomposed];

    /// The name used on the command line and in reports: `chords`, `decomposed`.
    pub fn name(self) -> &'static str {
        match self {
            MorphScheme::Chords => "chords",
            MorphScheme::Decomposed => "decomposed",
        }
    }

    /// The scheme of [`MorphScheme::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        MorphScheme::ALL.into_iter().find(|s| s.name() == name)
    }
}

impl DiskMorph {
    /// Prepares the morphology of `width x height` frames with the disk of radius `r`, with the
    /// default scheme.
    pub fn new(width: usize, height: usize, r: u32) -> Self {
        Self::with_scheme(width, height, r, MorphScheme::default())
    }

    /// The same with `scheme` ([`MorphScheme::Decomposed`] keeps the chords for radii the
    /// decomposition table lacks; [`DiskMorph::scheme`] says which one runs).
    pub fn with_scheme(width: usize, height: usize, r: u32, scheme: MorphScheme) -> Self {
        // The radius that matters on this frame (huge radii cover it all from every pixel).
        let re = clamped_radius(r, width, height);
        let decomposition = match scheme {
            MorphScheme::Decomposed if re > 0 => disk_decomposition(re),
            _ => None,
        };
        let scheme = match decomposition {
            Some(d) => Scheme::Decomposed(DecomposedMorph::new(width, height, re, &d)),
            None => Scheme::Chords(ChordMorph::new(width, height, r)),
        };
        Self {
            width,
            height,
            scheme,
        }
    }

    /// The scheme in use.
    pub fn scheme(&self) -> MorphScheme {
        match self.scheme {
            Scheme::Chords(_) => MorphScheme::Chords,
            Scheme::Decomposed(_) => MorphScheme::Decomposed,
        }
    }

    /// The frame size this was made for.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Dilation (`L = Max`) or erosion (`L = Min`) of `src` into `dst` (both `width x height`).
    #[inline(always)]
    pub fn apply<L: Lattice>(&mut self, src: &[u8], dst: &mut [u8]) {
        match &mut self.scheme {
            Scheme::Chords(m) => m.apply::<L>(src, dst),
            Scheme::Decomposed(m) => m.apply::<L>(src, dst),
        }
    }

    /// The closing (dilation, then erosion) of `src` into `dst` (all `width x height`).
    /// `rows.rows(img, closed)` is called on every part of the closed frame once, with the same part
    /// of `src`: through the decomposition, band by band as the sweep leaves it (the dilated
    /// frame is never written and `dilated` is left alone); with the chords, once on the whole
    /// frame after the two passes, through `dilated`.
    #[inline(always)]
    pub fn close(
        &mut self,
        src: &[u8],
        dilated: &mut [u8],
        dst: &mut [u8],
        rows: &mut impl ClosedRows,
    ) {
        match &mut self.scheme {
            Scheme::Chords(m) => {
                m.apply::<Max>(src, dilated);
                m.apply::<Min>(dilated, dst);
                rows.rows(src, dst);
            }
            Scheme::Decomposed(m) => m.close(src, dst, rows),
        }
    }
}

/// The union-of-chords morphology, with every buffer allocated once.
#[derive(Debug, Clone)]
struct ChordMorph {
    width: usize,
    height: usize,
    /// Rows above and below that take part: `min(r, height - 1)`.
    dmax: usize,
    /// Distinct chord half widths (clamped to `width - 1`), ascending.
    widths: Vec<usize>,
    /// For each `|dy|` in `0..=dmax`, the index of its width in `widths`.
    width_of_d: Vec<usize>,
    /// Row padding on each side: the largest width.
    pad: usize,
    /// Sparse-table levels of the padded row, each of length `width + 2 pad` (level 0 is the row
    /// itself, read in place: its buffer stays unused).
    levels: Vec<Vec<u8>>,
    /// The chord-maxima rows of the last `2 dmax + 1` frame rows, one per distinct width.
    ring: Vec<u8>,
    /// Ring offsets of the chord rows that one output row combines (reused per row).
    sources: Vec<usize>,
    /// The same for the output rows whose `2 dmax + 1` chord rows all lie in the frame, per
    /// ring slot of the output row (no per-row work, no division).
    interior: Vec<usize>,
    /// Ring slots of the next row in and the next row out (rows come in order).
    push_slot: usize,
    pop_slot: usize,
}

/// The ring offsets of the chord rows of an output row in ring slot `slot`, `2 dmax + 1` of
/// them, for every slot: rows `y - d` and `y + d` are `d` slots before and after, modulo the
/// ring of `2 dmax + 1` rows of `width_of_d.len()` chord rows of `stride` bytes.
pub(crate) fn interior_sources(
    dmax: usize,
    width_of_d: &[usize],
    nw: usize,
    stride: usize,
) -> Vec<usize> {
    let ring_rows = 2 * dmax + 1;
    let mut out = Vec::with_capacity(ring_rows * ring_rows);
    for slot in 0..ring_rows {
        for (d, &k) in width_of_d.iter().enumerate() {
            out.push((((slot + ring_rows - d) % ring_rows) * nw + k) * stride);
            if d > 0 {
                out.push((((slot + d) % ring_rows) * nw + k) * stride);
            }
        }
    }
    out
}

/// `slot + 1` modulo `ring_rows`, without a division.
#[inline(always)]
pub(crate) fn next_slot(slot: usize, ring_rows: usize) -> usize {
    if slot + 1 == ring_rows { 0 } else { slot + 1 }
}

/// Fills `sources` with the ring offsets of the chord rows that output row `y` combines when
/// some of the rows `y - dmax ..= y + dmax` lie outside the frame (those are skipped: the
/// in-image-only border rule). `width_of_d` is [`ChordLayout::width_of_d`] (`dmax + 1`
/// entries), `nw` the number of distinct widths, `slot` row `y`'s ring slot and `row_len` the
/// length of one chord row in the ring (pixels or words). Shared by the gray and the bit-packed
/// morphology.
#[inline(always)]
pub(crate) fn border_sources(
    sources: &mut Vec<usize>,
    width_of_d: &[usize],
    nw: usize,
    (y, slot, height): (usize, usize, usize),
    row_len: usize,
) {
    let ring_rows = 2 * width_of_d.len() - 1;
    sources.clear();
    for (d, &k) in width_of_d.iter().enumerate() {
        if d <= y {
            let at = if slot >= d {
                slot - d
            } else {
                slot + ring_rows - d
            };
            sources.push((at * nw + k) * row_len);
        }
        if d > 0 && y + d < height {
            let at = if slot + d < ring_rows {
                slot + d
            } else {
                slot + d - ring_rows
            };
            sources.push((at * nw + k) * row_len);
        }
    }
}

impl ChordMorph {
    /// Prepares the morphology of `width x height` frames with the disk of radius `r`.
    fn new(width: usize, height: usize, r: u32) -> Self {
        let ChordLayout {
            dmax,
            widths,
            width_of_d,
            pad,
        } = ChordLayout::new(width, height, r);
        let padded_len = width + 2 * pad;
        // Levels 0..=K with 2^K <= 2 pad + 1, the longest window.
        let top = usize::BITS - 1 - (2 * pad + 1).leading_zeros();
        let levels = (0..=top).map(|_| vec![0u8; padded_len]).collect();
        let ring = vec![0u8; (2 * dmax + 1) * widths.len() * width];
        let interior = interior_sources(dmax, &width_of_d, widths.len(), width);
        Self {
            width,
            height,
            dmax,
            widths,
            width_of_d,
            pad,
            levels,
            ring,
            sources: Vec::with_capacity(2 * dmax + 1),
            interior,
            push_slot: 0,
            pop_slot: 0,
        }
    }

    /// Fills the ring slot of frame row `z` with the row's maximum over every chord width.
    #[inline(always)]
    fn chord_rows<L: Lattice>(&mut self, row: &[u8], z: usize) {
        let (w, pad) = (self.width, self.pad);
        let len = w + 2 * pad;
        // Level 1 straight from the row (the padded row itself is never written): entry `t`
        // is the op over padded entries `t, t + 1`, so entry `pad - 1 + x` covers columns
        // `x - 1, x`. Its identity entries beyond were set by `apply`.
        if self.levels.len() > 1 {
            let l1 = &mut self.levels[1];
            l1[pad - 1] = row[0];
            combine_into::<L>(&mut l1[pad..pad + w - 1], &row[..w - 1], &row[1..]);
            l1[pad + w - 1] = row[w - 1];
        }
        for k in 2..self.levels.len() {
            let step = 1usize << (k - 1);
            let (lower, upper) = self.levels.split_at_mut(k);
            let prev = &lower[k - 1];
            let n = len + 1 - 2 * step;
            combine_into::<L>(&mut upper[0][..n], &prev[..n], &prev[step..step + n]);
        }
        let nw = self.widths.len();
        let slot = self.push_slot;
        self.push_slot = next_slot(slot, 2 * self.dmax + 1);
        debug_assert_eq!(slot, z % (2 * self.dmax + 1));
        for (i, &cw) in self.widths.iter().enumerate() {
            let span = 2 * cw + 1;
            let k = (usize::BITS - 1 - span.leading_zeros()) as usize;
            let out = &mut self.ring[(slot * nw + i) * w..][..w];
            if k == 0 {
                // Width 0: the row itself.
                combine_into::<L>(out, row, row);
                continue;
            }
            let lvl = &self.levels[k];
            let a = &lvl[pad - cw..pad - cw + w];
            let b = &lvl[pad + cw + 1 - (1 << k)..][..w];
            combine_into::<L>(out, a, b);
        }
    }

    /// Writes output row `y`: the combination of the chord rows `y - dmax ..= y + dmax`.
    #[inline(always)]
    fn output_row<L: Lattice>(&mut self, y: usize, out: &mut [u8]) {
        let (w, nw, ring_rows) = (self.width, self.widths.len(), 2 * self.dmax + 1);
        let slot = self.pop_slot;
        self.pop_slot = next_slot(slot, ring_rows);
        debug_assert_eq!(slot, y % ring_rows);
        if y >= self.dmax && y + self.dmax < self.height {
            let sources = &self.interior[slot * ring_rows..][..ring_rows];
            combine_rows::<L>(&self.ring, sources, w, out);
            return;
        }
        border_sources(
            &mut self.sources,
            &self.width_of_d,
            nw,
            (y, slot, self.height),
            w,
        );
        combine_rows::<L>(&self.ring, &self.sources, w, out);
    }

    /// Dilation (`L = Max`) or erosion (`L = Min`) of `src` into `dst` (both `width x height`).
    #[inline(always)]
    fn apply<L: Lattice>(&mut self, src: &[u8], dst: &mut [u8]) {
        let (w, h) = (self.width, self.height);
        debug_assert_eq!(src.len(), w * h);
        debug_assert_eq!(dst.len(), w * h);
        (self.push_slot, self.pop_slot) = (0, 0);
        // The identity around every row (the in-image-only border rule): level 1's entries
        // that see only padding.
        if let Some(l1) = self.levels.get_mut(1) {
            l1[..self.pad - 1].fill(L::ID);
            l1[self.pad + w..].fill(L::ID);
        }
        for z in 0..h {
            self.chord_rows::<L>(&src[z * w..][..w], z);
            if z >= self.dmax {
                let y = z - self.dmax;
                self.output_row::<L>(y, &mut dst[y * w..][..w]);
            }
        }
        // The last `dmax` rows have no rows below the image to wait for.
        for y in h.saturating_sub(self.dmax)..h {
            self.output_row::<L>(y, &mut dst[y * w..][..w]);
        }
    }
}

/// `out = op` over the rows of `ring` starting at `sources`, folded several rows per pass over
/// whole rows (eight at a time where it can): no loop-carried dependency through memory, and
/// one store per vector for up to eight rows loaded.
#[inline(always)]
fn combine_rows<L: Lattice>(ring: &[u8], sources: &[usize], w: usize, out: &mut [u8]) {
    let row = |k: usize| &ring[sources[k]..sources[k] + w];
    let mut k = match sources.len() {
        0 => {
            out.fill(L::ID);
            return;
        }
        1 => {
            out.copy_from_slice(row(0));
            return;
        }
        _ => {
            combine_into::<L>(out, row(0), row(1));
            2
        }
    };
    while k + 8 <= sources.len() {
        // Spelled out: `array::from_fn` here was not inlined (a call per output row).
        let r: [&[u8]; 8] = [
            row(k),
            row(k + 1),
            row(k + 2),
            row(k + 3),
            row(k + 4),
            row(k + 5),
            row(k + 6),
            row(k + 7),
        ];
        let pairs = r[0].iter().zip(r[1]).zip(r[2].iter().zip(r[3]));
        let pairs2 = r[4].iter().zip(r[5]).zip(r[6].iter().zip(r[7]));
        for ((o, ((&a, &b), (&c, &d))), ((&e, &f), (&g, &h))) in
            out.iter_mut().zip(pairs).zip(pairs2)
        {
            let x = L::op(L::op(a, b), L::op(c, d));
            let y = L::op(L::op(e, f), L::op(g, h));
            *o = L::op(*o, L::op(x, y));
        }
        k += 8;
    }
    while k + 4 <= sources.len() {
        let (a, b, c, d) = (row(k), row(k + 1), row(k + 2), row(k + 3));
        for ((((o, &a), &b), &c), &d) in out.iter_mut().zip(a).zip(b).zip(c).zip(d) {
            *o = L::op(L::op(*o, L::op(a, b)), L::op(c, d));
        }
        k += 4;
    }
    while k + 2 <= sources.len() {
        for ((o, &a), &b) in out.iter_mut().zip(row(k)).zip(row(k + 1)) {
            *o = L::op(*o, L::op(a, b));
        }
        k += 2;
    }
    if k < sources.len() {
        for (o, &a) in out.iter_mut().zip(row(k)) {
            *o = L::op(*o, a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision;
    use image::GrayImage;

    fn pseudo_random(w: u32, h: u32, seed: u32) -> GrayImage {
        let mut x = seed.wrapping_mul(2654435761).wrapping_add(1);
        GrayImage::from_fn(w, h, |_, _| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            image::Luma([(x >> 24) as u8])
        })
    }

    #[test]
    fn chords_match_the_reference_dilation_and_erosion() {
        for &(w, h, r) in &[
            (1, 1, 3),
            (7, 1, 2),
            (1, 9, 4),
            (13, 11, 0),
            (65, 17, 5),
            (20, 30, 40),
        ] {
            let img = pseudo_random(w, h, w * 31 + h + r);
            let mut m = DiskMorph::new(w as usize, h as usize, r);
            let mut out = vec![0u8; (w * h) as usize];
            m.apply::<Max>(img.as_raw(), &mut out);
            assert_eq!(
                out,
                vision::dilate(&img, r).into_raw(),
                "dilate {w}x{h} r={r}"
            );
            m.apply::<Min>(img.as_raw(), &mut out);
            assert_eq!(
                out,
                vision::erode(&img, r).into_raw(),
                "erode {w}x{h} r={r}"
            );
        }
    }
}
