//! Grayscale dilation and erosion by the disk through its exact Minkowski-sum decomposition
//! ([`crate::vision::decompose`], docs/reference.md 2.2), run band by band so that every
//! intermediate stays in the L1/L2 caches, and the closing as one sweep.
//!
//! `disk(r) = shift + F1 (+) F2 (+) ...`, so the dilation by the disk is the chain of dilations
//! by the factors (erosion alike). The chain is cut into a few *fused steps*, each one u8
//! max/min over several *taps* (shifted reads of earlier results) per pixel, written once:
//!
//! - a `SquareTips { half: h, tip: t }` factor is two steps: the row line `op(x[c .. c + 2h])`
//!   (`2h + 1` taps of the input), then the column line of that (`2h + 1` taps) together with
//!   the four tips (4 taps of the input);
//! - the two-point factors go two at a time: `{0, p} (+) {0, q} = {0, p, q, p + q}` (3 or 4
//!   taps).
//!
//! For r = 10 that is 6 steps (9, 13, 4, 4, 3 and 3 taps) instead of 20 operations that each
//! store their result. Every step's points are moved by their minimum corner so that all offsets
//! are `>= 0`; the moves add up to the disk's own minimum corner `(-r, -r)`, which the padding
//! absorbs: the input is padded with `r` rows and columns of the operation's identity (0 for
//! max, 255 for min), the in-image-only border rule (docs/reference.md 2.2).
//!
//! Every buffer of the chain has the same row stride, so a step over a band of rows is one flat
//! loop `out[i] = op(src[i + dy * stride + dx], ...)` over the whole band (the columns that wrap
//! into the next row are never read by a valid output). Output rows are produced in bands of
//! [`BAND`] rows: each buffer keeps only the rows its readers still need (a few rows of halo,
//! moved to the top of the buffer between bands), so the working set is a few bands of rows.
//! Wide frames are cut into column tiles of at most [`MAX_TILE`] output columns (each tile
//! re-reads `2r` columns of halo), so that a band of a buffer stays a few tens of kilobytes.
//!
//! The closing ([`DecomposedMorph::close`]) runs the erosion's chain right behind the
//! dilation's: the dilation's output rows are written straight into the erosion's padded input
//! rows, so the dilated frame never exists in full; each band of closed rows is handed to the
//! caller while it is still in cache.

use super::lattice::{Lattice, Max, Min};
use crate::vision::decompose::{Decomposition, Factor};

/// Output rows per band. Measured on a 640x480 frame (AMD Zen 3, AVX2, `benches/RESULTS.md`):
/// the closing took 0.39 ms with bands of 16 rows, 0.35 with 32, 0.33 with 64, 0.32 with 128
/// and 0.30 with whole-frame passes: the per-band work (halo rows moved, each step's pass set
/// up) costs more than the L1 residence of small bands saves.
const BAND: usize = 64;

/// Most output columns of one tile.
const MAX_TILE: usize = 1024;

/// Most taps of one step: the column line and tips of the largest square in the table
/// (`2 * 7 + 1 + 4`), with room to spare.
const MAX_TAPS: usize = 32;

/// Two-point factors fused into one step.
const PAIRS_PER_STEP: usize = 2;

/// One shifted read: buffer `src` (0 is the padded input) at row `+dy`, column `+dx`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Tap {
    src: usize,
    dx: usize,
    dy: usize,
}

/// One fused step: the lattice operation over its taps. Step `k` writes buffer `k + 1`; the
/// last step writes the output rows.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Step {
    taps: Vec<Tap>,
}

/// The fused steps of `d`.
fn steps_of(d: &Decomposition) -> Vec<Step> {
    let mut steps: Vec<Step> = Vec::new();
    // The buffer the next factor reads.
    let mut cur = 0usize;
    let mut pairs: Vec<(i32, i32)> = Vec::new();
    let push = |steps: &mut Vec<Step>, taps: Vec<Tap>| {
        steps.push(Step { taps });
        steps.len()
    };
    // Two-point factors: the union of their sums, moved to its minimum corner.
    let flush = |steps: &mut Vec<Step>, cur: &mut usize, pairs: &mut Vec<(i32, i32)>| {
        if pairs.is_empty() {
            return;
        }
        let mut pts = vec![(0i32, 0i32)];
        for &(dx, dy) in pairs.iter() {
            let more: Vec<(i32, i32)> = pts.iter().map(|&(x, y)| (x + dx, y + dy)).collect();
            pts.extend(more);
        }
        pts.sort_unstable();
        pts.dedup();
        let mx = pts.iter().map(|p| p.0).min().unwrap_or(0);
        let my = pts.iter().map(|p| p.1).min().unwrap_or(0);
        let taps = pts
            .iter()
            .map(|&(x, y)| Tap {
                src: *cur,
                dx: (x - mx) as usize,
                dy: (y - my) as usize,
            })
            .collect();
        *cur = push(steps, taps);
        pairs.clear();
    };
    for f in &d.factors {
        match *f {
            Factor::Pair { dx, dy } => {
                pairs.push((dx, dy));
                if pairs.len() == PAIRS_PER_STEP {
                    flush(&mut steps, &mut cur, &mut pairs);
                }
            }
            Factor::SquareTips { half, tip } => {
                flush(&mut steps, &mut cur, &mut pairs);
                let (h, t) = (half as usize, tip.max(half) as usize);
                if t == 0 {
                    continue;
                }
                let src = cur;
                // The square's row line, then its column line at (t - h, t - h) with the tips.
                let line = if h > 0 {
                    let taps = (0..=2 * h).map(|d| Tap { src, dx: d, dy: 0 }).collect();
                    push(&mut steps, taps)
                } else {
                    src
                };
                let mut taps: Vec<Tap> = (0..=2 * h)
                    .map(|d| Tap {
                        src: line,
                        dx: t - h,
                        dy: t - h + d,
                    })
                    .collect();
                if t > h {
                    taps.extend([
                        Tap { src, dx: 0, dy: t },
                        Tap {
                            src,
                            dx: 2 * t,
                            dy: t,
                        },
                        Tap { src, dx: t, dy: 0 },
                        Tap {
                            src,
                            dx: t,
                            dy: 2 * t,
                        },
                    ]);
                }
                cur = push(&mut steps, taps);
            }
        }
    }
    flush(&mut steps, &mut cur, &mut pairs);
    if steps.is_empty() {
        // The single point: a copy.
        steps.push(Step {
            taps: vec![Tap {
                src: 0,
                dx: 0,
                dy: 0,
            }],
        });
    }
    steps
}

/// `out[i] = op(out[i] (if `acc`), src[0][i], src[1][i], ...)`: one pass over the output with
/// the taps folded in registers (the compiler unrolls the taps and vectorizes over `i`).
#[inline(always)]
fn fold<L: Lattice, const N: usize>(out: &mut [u8], src: [&[u8]; N], acc: bool) {
    let n = out.len();
    let s: [&[u8]; N] = src.map(|x| &x[..n]);
    if acc {
        for (i, o) in out.iter_mut().enumerate() {
            let mut a = *o;
            for x in &s {
                a = L::op(a, x[i]);
            }
            *o = a;
        }
    } else {
        for (i, o) in out.iter_mut().enumerate() {
            let mut a = s[0][i];
            for x in &s[1..] {
                a = L::op(a, x[i]);
            }
            *o = a;
        }
    }
}

/// `out = op` over `src` (at least one slice, each at least `out.len()` long), up to 16 taps per
/// pass over `out`.
#[inline(always)]
fn fold_all<L: Lattice>(out: &mut [u8], src: &[&[u8]]) {
    macro_rules! arm {
        ($rest:expr, $acc:expr, $($n:literal),*) => {
            match $rest.len() {
                $($n => match <&[&[u8]; $n]>::try_from($rest) {
                    Ok(a) => fold::<L, $n>(out, *a, $acc),
                    Err(_) => unreachable!("the length was matched"),
                },)*
                _ => unreachable!("at most 16 taps per pass"),
            }
        };
    }
    let mut acc = false;
    for chunk in src.chunks(16) {
        arm!(
            chunk, acc, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16
        );
        acc = true;
    }
}

/// The rows a step's output buffer holds: rows `base .. end` of that step, `stride` bytes each.
#[derive(Debug, Clone)]
struct Buf {
    data: Vec<u8>,
    /// The row held in the buffer's first row.
    base: usize,
    /// Rows produced so far.
    end: usize,
}

/// The chain of one decomposition for tiles of at most `width` output columns and `height`
/// rows, with its buffers.
#[derive(Debug, Clone)]
struct Chain {
    height: usize,
    stride: usize,
    steps: Vec<Step>,
    /// Output row `y` needs buffer `k` up to row `y + lead[k]`.
    lead: Vec<usize>,
    /// Per buffer: (reading step, lowest row offset it reads of the buffer).
    readers: Vec<Vec<(usize, usize)>>,
    bufs: Vec<Buf>,
    /// Rows below this output row are never asked for again.
    out_lo: usize,
}

impl Chain {
    /// The chain of `d` (an exact decomposition of disk(`r`)) for tiles of `width` output columns
    /// (at most) and `height` rows.
    fn new(width: usize, height: usize, r: usize, d: &Decomposition) -> Self {
        let steps = steps_of(d);
        let nbuf = steps.len();
        let mut lead = vec![0usize; nbuf + 1];
        for (k, s) in steps.iter().enumerate().rev() {
            for t in &s.taps {
                lead[t.src] = lead[t.src].max(lead[k + 1] + t.dy);
            }
        }
        debug_assert_eq!(lead[0], 2 * r, "the chain's reach is the disk's");
        let mut readers = vec![Vec::new(); nbuf];
        for (k, s) in steps.iter().enumerate() {
            for t in &s.taps {
                let lo = s
                    .taps
                    .iter()
                    .filter(|u| u.src == t.src)
                    .map(|u| u.dy)
                    .min()
                    .unwrap_or(0);
                if !readers[t.src].contains(&(k, lo)) {
                    readers[t.src].push((k, lo));
                }
            }
        }
        // A row holds the input's `width + 2r` columns; the flat loops read up to `2r` bytes
        // past the last row.
        let stride = (width + 2 * r).next_multiple_of(64);
        let bufs = (0..nbuf)
            .map(|k| Buf {
                data: vec![0; (BAND + lead[k]) * stride + 2 * r + 64],
                base: 0,
                end: 0,
            })
            .collect();
        Self {
            height,
            stride,
            steps,
            lead,
            readers,
            bufs,
            out_lo: 0,
        }
    }

    /// Rows of buffer `k` in all (the padded input has `height + 2r`).
    fn rows_of(&self, k: usize) -> usize {
        self.height + self.lead[k]
    }

    /// Starts a new frame.
    fn reset(&mut self) {
        for b in &mut self.bufs {
            (b.base, b.end) = (0, 0);
        }
        self.out_lo = 0;
    }

    /// Where a reader of buffer `k` will read next: the lowest row still needed.
    fn lowest_needed(&self, k: usize) -> usize {
        self.readers[k]
            .iter()
            .map(|&(step, lo)| {
                let end = if step + 1 < self.bufs.len() {
                    self.bufs[step + 1].end
                } else {
                    self.out_lo
                };
                end + lo
            })
            .min()
            .unwrap_or(0)
    }

    /// Makes every buffer hold what output rows `lo .. hi` (at most [`BAND`] rows) need;
    /// `fill` writes the padded input rows.
    #[inline(always)]
    fn advance<L: Lattice>(&mut self, lo: usize, hi: usize, fill: &mut impl Fill) {
        debug_assert!(lo >= self.out_lo && hi <= lo + BAND && hi <= self.height);
        self.out_lo = lo;
        let s = self.stride;
        for k in 0..self.bufs.len() {
            let target = (hi + self.lead[k]).min(self.rows_of(k));
            let end = self.bufs[k].end;
            if target <= end {
                continue;
            }
            let cap = BAND + self.lead[k];
            if target - self.bufs[k].base > cap {
                let keep = self.lowest_needed(k).min(end);
                let b = &mut self.bufs[k];
                let from = (keep - b.base) * s;
                b.data.copy_within(from..(end - b.base) * s, 0);
                b.base = keep;
                debug_assert!(target - b.base <= cap);
            }
            let (done, rest) = self.bufs.split_at_mut(k);
            let out = &mut rest[0];
            let at = (end - out.base) * s;
            let rows = &mut out.data[at..(target - out.base) * s];
            if k == 0 {
                fill.fill(end, target, rows);
            } else {
                let mut src: [&[u8]; MAX_TAPS] = [&[]; MAX_TAPS];
                let taps = &self.steps[k - 1].taps;
                for (slot, t) in src.iter_mut().zip(taps) {
                    let b = &done[t.src];
                    *slot = &b.data[(end + t.dy - b.base) * s + t.dx..];
                }
                fold_all::<L>(rows, &src[..taps.len()]);
            }
            out.end = target;
        }
    }

    /// Output row `y` (its first `out.len()` columns), once [`Chain::advance`] has made the rows
    /// it needs.
    #[inline(always)]
    fn output_row<L: Lattice>(&self, y: usize, out: &mut [u8]) {
        let s = self.stride;
        let mut src: [&[u8]; MAX_TAPS] = [&[]; MAX_TAPS];
        let Some(last) = self.steps.last() else {
            return;
        };
        for (slot, t) in src.iter_mut().zip(&last.taps) {
            let b = &self.bufs[t.src];
            *slot = &b.data[(y + t.dy - b.base) * s + t.dx..];
        }
        fold_all::<L>(out, &src[..last.taps.len()]);
    }
}

/// Writes padded input rows of a chain. A trait rather than a closure: a closure is compiled
/// on its own, without the target features of the instruction-set wrapper that calls it, while
/// these `#[inline(always)]` methods are compiled into it.
pub(crate) trait Fill {
    /// Writes padded input rows `z0 .. z1`, `rows.len() / (z1 - z0)` bytes each.
    fn fill(&mut self, z0: usize, z1: usize, rows: &mut [u8]);
}

/// Receives the closed frame part by part, as [`crate::fast::DiskMorph::close`] hands it over.
pub trait ClosedRows {
    /// `img` and `closed`: the same pixels of the frame and of its closing.
    fn rows(&mut self, img: &[u8], closed: &[u8]);
}

/// Nothing to do with the closed rows.
impl ClosedRows for () {
    #[inline(always)]
    fn rows(&mut self, _: &[u8], _: &[u8]) {}
}

/// A tile's padded rows of a frame: image rows `z - r`, image columns `x0 - pad + c` for column
/// `c`, the identity `id` outside the image.
struct FrameRows<'a> {
    src: &'a [u8],
    width: usize,
    height: usize,
    x0: usize,
    pad: usize,
    r: usize,
    id: u8,
}

impl Fill for FrameRows<'_> {
    #[inline(always)]
    fn fill(&mut self, z0: usize, z1: usize, rows: &mut [u8]) {
        let (width, height, x0, pad, r, id) =
            (self.width, self.height, self.x0, self.pad, self.r, self.id);
        let stride = rows.len() / (z1 - z0).max(1);
        // Columns c with 0 <= x0 - pad + c < width.
        let c0 = pad.saturating_sub(x0);
        let c1 = (width + pad - x0).min(stride);
        let x = x0 + c0 - pad;
        for (z, row) in (z0..z1).zip(rows.chunks_exact_mut(stride)) {
            if z < r || z >= r + height {
                row.fill(id);
                continue;
            }
            let line = &self.src[(z - r) * width..][..width];
            row[..c0].fill(id);
            row[c0..c1].copy_from_slice(&line[x..x + c1 - c0]);
            row[c1..].fill(id);
        }
    }
}

/// The erosion's padded rows in the closing: row `z` is the dilated image row `z - r` at image
/// columns `x0 - r + c` (the dilation's output columns `c0 .. c1`), 255 outside the image.
struct DilatedRows<'a> {
    dil: &'a mut Chain,
    frame: FrameRows<'a>,
    cols: (usize, usize),
}

impl Fill for DilatedRows<'_> {
    #[inline(always)]
    fn fill(&mut self, z0: usize, z1: usize, rows: &mut [u8]) {
        let (r, h) = (self.frame.r, self.frame.height);
        let (c0, c1) = self.cols;
        let stride = rows.len() / (z1 - z0).max(1);
        // Image rows of the dilation, in bands.
        let (y0, y1) = (z0.saturating_sub(r).min(h), z1.saturating_sub(r).min(h));
        let mut rows_iter = (z0..z1).zip(rows.chunks_exact_mut(stride));
        let mut next = y0;
        while next < y1 {
            let hi = (next + BAND).min(y1);
            self.dil.advance::<Max>(next, hi, &mut self.frame);
            for (z, row) in rows_iter.by_ref() {
                if z < r {
                    row.fill(Min::ID);
                    continue;
                }
                let y = z - r;
                self.dil.output_row::<Max>(y, &mut row[..c1]);
                row[..c0].fill(Min::ID);
                row[c1..].fill(Min::ID);
                if y + 1 == hi {
                    break;
                }
            }
            next = hi;
        }
        // Rows below the image.
        for (_, row) in rows_iter {
            row.fill(Min::ID);
        }
    }
}

/// The decomposition's dilation, erosion and closing for one frame size, with every buffer
/// allocated once.
#[derive(Debug, Clone)]
pub struct DecomposedMorph {
    width: usize,
    height: usize,
    r: usize,
    /// Output columns per tile (the last may be narrower).
    tile: usize,
    /// A tile's chain: one operation, or the erosion of the closing.
    single: Chain,
    /// The dilation of the closing: `tile + 2r` output columns, which the erosion reads.
    wide: Chain,
}

impl DecomposedMorph {
    /// The chains of `d` (an exact decomposition of disk(`r`)) for `width x height` frames.
    pub fn new(width: usize, height: usize, r: u32, d: &Decomposition) -> Self {
        let r = r as usize;
        let tiles = width.div_ceil(MAX_TILE).max(1);
        let tile = width.div_ceil(tiles).max(1);
        Self {
            width,
            height,
            r,
            tile,
            single: Chain::new(tile, height, r, d),
            wide: Chain::new(tile + 2 * r, height, r, d),
        }
    }

    /// The column tiles: `(x0, columns)`.
    fn tiles(&self) -> impl Iterator<Item = (usize, usize)> + use<> {
        let (w, t) = (self.width, self.tile);
        (0..w.div_ceil(t)).map(move |i| (i * t, t.min(w - i * t)))
    }

    /// Dilation (`L = Max`) or erosion (`L = Min`) of `src` into `dst` (both `width x height`).
    #[inline(always)]
    pub fn apply<L: Lattice>(&mut self, src: &[u8], dst: &mut [u8]) {
        let (w, h, r) = (self.width, self.height, self.r);
        debug_assert_eq!(src.len(), w * h);
        debug_assert_eq!(dst.len(), w * h);
        for (x0, tw) in self.tiles() {
            let chain = &mut self.single;
            chain.reset();
            let mut fill = FrameRows {
                src,
                width: w,
                height: h,
                x0,
                pad: r,
                r,
                id: L::ID,
            };
            for lo in (0..h).step_by(BAND) {
                let hi = (lo + BAND).min(h);
                chain.advance::<L>(lo, hi, &mut fill);
                for y in lo..hi {
                    chain.output_row::<L>(y, &mut dst[y * w + x0..][..tw]);
                }
            }
        }
    }

    /// The closing of `src` into `dst` (both `width x height`): the dilation's rows go straight
    /// into the erosion's input. `rows.rows(img, closed)` is called on each finished band of closed
    /// rows with the same part of `src` (whole rows, or each row's piece when the frame is cut
    /// into column tiles), while it is still in cache.
    #[inline(always)]
    pub fn close(&mut self, src: &[u8], dst: &mut [u8], rows: &mut impl ClosedRows) {
        let (w, h, r) = (self.width, self.height, self.r);
        debug_assert_eq!(src.len(), w * h);
        debug_assert_eq!(dst.len(), w * h);
        for (x0, tw) in self.tiles() {
            let (dil, ero) = (&mut self.wide, &mut self.single);
            dil.reset();
            ero.reset();
            // The dilation's tile: image columns x0 - r .. x0 + tw + r, from input columns
            // x0 - 2r ...; the erosion reads its columns inside the image.
            let mut ero_fill = DilatedRows {
                dil,
                frame: FrameRows {
                    src,
                    width: w,
                    height: h,
                    x0,
                    pad: 2 * r,
                    r,
                    id: Max::ID,
                },
                cols: (r.saturating_sub(x0), (w + r - x0).min(tw + 2 * r)),
            };
            for lo in (0..h).step_by(BAND) {
                let hi = (lo + BAND).min(h);
                ero.advance::<Min>(lo, hi, &mut ero_fill);
                for y in lo..hi {
                    ero.output_row::<Min>(y, &mut dst[y * w + x0..][..tw]);
                }
                if tw == w {
                    rows.rows(&src[lo * w..hi * w], &dst[lo * w..hi * w]);
                } else {
                    for y in lo..hi {
                        let at = y * w + x0;
                        rows.rows(&src[at..at + tw], &dst[at..at + tw]);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::{self, decompose::disk_decomposition};
    use image::GrayImage;

    fn noise(w: u32, h: u32, seed: u32) -> GrayImage {
        let mut x = seed.wrapping_mul(0x9E37_79B9) | 1;
        GrayImage::from_fn(w, h, |_, _| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            image::Luma([(x >> 24) as u8])
        })
    }

    #[test]
    fn fused_steps_sum_to_the_disk() {
        for r in 1..=30u32 {
            let Some(d) = disk_decomposition(r) else {
                continue;
            };
            let steps = steps_of(&d);
            // The points each buffer stands for, as sets of offsets from the output pixel.
            let mut sets: Vec<Vec<(usize, usize)>> = vec![vec![(0, 0)]];
            for s in &steps {
                let mut pts: Vec<(usize, usize)> = s
                    .taps
                    .iter()
                    .flat_map(|t| sets[t.src].iter().map(move |&(x, y)| (x + t.dx, y + t.dy)))
                    .collect();
                pts.sort_unstable();
                pts.dedup();
                sets.push(pts);
            }
            let mut disk: Vec<(usize, usize)> = vision::decompose::disk_points(r)
                .into_iter()
                .map(|(x, y)| ((x + r as i32) as usize, (y + r as i32) as usize))
                .collect();
            disk.sort_unstable();
            assert_eq!(sets.last(), Some(&disk), "r = {r}");
            assert!(steps.iter().all(|s| s.taps.len() <= MAX_TAPS));
        }
        let ten = steps_of(&disk_decomposition(10).unwrap());
        let taps: Vec<usize> = ten.iter().map(|s| s.taps.len()).collect();
        assert_eq!(taps, [9, 13, 4, 4, 3, 3]);
    }

    /// How often each pixel was handed over.
    struct Seen {
        base: usize,
        count: Vec<u32>,
    }

    impl ClosedRows for Seen {
        fn rows(&mut self, img: &[u8], closed: &[u8]) {
            assert_eq!(img.len(), closed.len());
            let at = img.as_ptr() as usize - self.base;
            for k in at..at + img.len() {
                self.count[k] += 1;
            }
        }
    }

    #[test]
    fn decomposed_dilation_erosion_and_closing_equal_the_reference() {
        let mut seed = 1;
        for &(w, h) in &[
            (1, 1),
            (5, 3),
            (23, 31),
            (70, 9),
            (1, 40),
            (64, 1),
            (33, 50),
            (2100, 20),
        ] {
            for r in [1, 2, 3, 4, 5, 6, 9, 10, 11, 12, 14] {
                seed += 1;
                let img = noise(w, h, seed);
                let re = vision::closing::effective_radius(r, w, h);
                let Some(d) = disk_decomposition(re) else {
                    continue;
                };
                let mut m = DecomposedMorph::new(w as usize, h as usize, re, &d);
                let mut out = vec![0u8; (w * h) as usize];
                m.apply::<Max>(img.as_raw(), &mut out);
                let dilated = vision::dilate(&img, r).into_raw();
                assert_eq!(out, dilated, "dilate {w}x{h} r={r}");
                m.apply::<Min>(img.as_raw(), &mut out);
                assert_eq!(
                    out,
                    vision::erode(&img, r).into_raw(),
                    "erode {w}x{h} r={r}"
                );
                let mut seen = Seen {
                    base: img.as_raw().as_ptr() as usize,
                    count: vec![0; (w * h) as usize],
                };
                m.close(img.as_raw(), &mut out, &mut seen);
                let closed = vision::close(&img, r).into_raw();
                assert_eq!(out, closed, "close {w}x{h} r={r}");
                assert!(
                    seen.count.iter().all(|&n| n == 1),
                    "every pixel handed over once"
                );
            }
        }
    }
}
