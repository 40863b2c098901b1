//! Grayscale dilation and erosion by the disk through its exact Minkowski-sum decomposition
//! ([`crate::vision::decompose`], docs/reference.md 2.2), streamed row by row.
//!
//! `disk(r) = shift + F1 (+) F2 (+) ...`, so the dilation by the disk is the chain of dilations
//! by the factors (erosion alike). Each factor becomes one or more *steps*, each step one u8
//! max/min per pixel of two rows (or five for the square's tips): a two-point factor is one
//! step, and the square of a `SquareTips` factor is separable into row and column lines, each a
//! chain of two-point steps with offsets 1, 2, 4, ... (`{0, 1} (+) {0, 2} (+) {0, 4} (+) {0, 1}`
//! is the 9-point line). For r = 10 that is 20 operations per pixel per pass.
//!
//! Every step's points are moved by their minimum corner so that all offsets are `>= 0`: step
//! `k` reads rows `y .. y + E_k` and columns `c .. c + D_k` of the step before it. The moves add
//! up to the disk's own minimum corner `(-r, -r)`, which the padding absorbs: the input is padded
//! with `r` rows and columns of the operation's identity (0 for max, 255 for min) on every side,
//! which is the in-image-only border rule (docs/reference.md 2.2), and each step's output is
//! computed on the part of the padded domain that its successors still read.
//!
//! Rows are pulled through the chain: producing an output row asks each step for the rows it
//! needs, and every step keeps only the last few rows its successor reads in a small ring, so
//! the whole working set (a few dozen rows) stays in L1 for camera-size frames.

use super::closing::Lattice;
use crate::vision::decompose::{Decomposition, Factor};

/// One step: output row `y`, column `c` is the lattice operation over the taps.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Step {
    /// `op(in[y + a.1][c + a.0], in[y + b.1][c + b.0])` of one source.
    Pair {
        src: usize,
        a: (usize, usize),
        b: (usize, usize),
    },
    /// A square united with its four tips: `op(centre[y + t - h][c + t - h], tips of `src`)`
    /// where `centre` is the square's row-and-column lines of `src` and the tips are
    /// `src[y + t][c]`, `src[y + t][c + 2t]`, `src[y][c + t]`, `src[y + 2t][c + t]`.
    Tips {
        src: usize,
        centre: usize,
        t: usize,
        h: usize,
    },
}

impl Step {
    /// The (source ring, lowest row offset, highest row offset) pairs this step reads.
    fn reads(&self) -> [(usize, usize, usize); 2] {
        match *self {
            Step::Pair { src, a, b } => {
                let (lo, hi) = (a.1.min(b.1), a.1.max(b.1));
                [(src, lo, hi), (src, lo, hi)]
            }
            Step::Tips { src, centre, t, h } => [(src, 0, 2 * t), (centre, t - h, t - h)],
        }
    }

    /// How many columns narrower the output is than the first source.
    fn width_loss(&self) -> usize {
        match *self {
            Step::Pair { a, b, .. } => a.0.max(b.0),
            Step::Tips { t, .. } => 2 * t,
        }
    }
}

/// Columns per block of a step's row: a multiple of every vector width (and of the compiler's
/// unrolled loop bodies), so that rows end without a scalar tail.
const BLOCK: usize = 128;

/// `x` of `{0, x}` steps along one axis that sum to the line `0 ..= n - 1`.
fn line_offsets(n: usize) -> Vec<usize> {
    if n <= 1 {
        return Vec::new();
    }
    let k = usize::BITS - 1 - n.leading_zeros();
    let mut v: Vec<usize> = (0..k).map(|i| 1 << i).collect();
    let rest = n - (1 << k);
    if rest > 0 {
        v.push(rest);
    }
    v
}

/// A ring of the last `rows` rows a step produced, each `stride` bytes.
#[derive(Debug, Clone)]
struct Ring {
    data: Vec<u8>,
    /// Where the 64-byte aligned rows start in `data`.
    base: usize,
    rows: usize,
    /// Rows produced so far (row `i` lives in slot `i % rows`).
    produced: usize,
    /// The slot of row `produced` (kept so that no row lookup divides).
    next_slot: usize,
}

impl Ring {
    /// The slot of row `y`, one of the last `rows` produced.
    #[inline(always)]
    fn slot(&self, y: usize) -> usize {
        debug_assert!(y < self.produced && y + self.rows >= self.produced);
        let back = self.produced - y;
        if back <= self.next_slot {
            self.next_slot - back
        } else {
            self.next_slot + self.rows - back
        }
    }

    /// Counts the row just written into `next_slot`.
    #[inline(always)]
    fn advance(&mut self) {
        self.produced += 1;
        self.next_slot += 1;
        if self.next_slot == self.rows {
            self.next_slot = 0;
        }
    }
}

/// The decomposition as a chain of steps, with its rings, for one frame size.
#[derive(Debug, Clone)]
pub struct DecomposedMorph {
    width: usize,
    height: usize,
    r: usize,
    /// Bytes per ring row: the padded width.
    stride: usize,
    steps: Vec<Step>,
    /// Output width of ring `i` (ring 0 is the padded input).
    widths: Vec<usize>,
    /// Output row `y` needs ring `i` up to row `y + lead[i]`.
    lead: Vec<usize>,
    rings: Vec<Ring>,
}

impl DecomposedMorph {
    /// The chain of `d` (an exact decomposition of disk(`r`)) for `width x height` frames.
    pub fn new(width: usize, height: usize, r: u32, d: &Decomposition) -> Self {
        let r = r as usize;
        let mut steps = Vec::new();
        // Ring 0 is the input; step k writes ring k + 1.
        let mut last = 0;
        let push = |steps: &mut Vec<Step>, s: Step| {
            steps.push(s);
            steps.len()
        };
        for f in &d.factors {
            match *f {
                Factor::Pair { dx, dy } => {
                    let (mx, my) = (dx.min(0), dy.min(0));
                    let a = ((-mx) as usize, (-my) as usize);
                    let b = ((dx - mx) as usize, (dy - my) as usize);
                    last = push(&mut steps, Step::Pair { src: last, a, b });
                }
                Factor::SquareTips { half, tip } => {
                    let (h, t) = (half as usize, tip as usize);
                    let src = last;
                    for x in line_offsets(2 * h + 1) {
                        let s = Step::Pair {
                            src: last,
                            a: (0, 0),
                            b: (x, 0),
                        };
                        last = push(&mut steps, s);
                    }
                    for y in line_offsets(2 * h + 1) {
                        let s = Step::Pair {
                            src: last,
                            a: (0, 0),
                            b: (0, y),
                        };
                        last = push(&mut steps, s);
                    }
                    if t > h {
                        let s = Step::Tips {
                            src,
                            centre: last,
                            t,
                            h,
                        };
                        last = push(&mut steps, s);
                    }
                }
            }
        }
        let last = steps.len();
        let padded = width + 2 * r;
        let mut widths = vec![padded];
        for s in &steps {
            widths.push(widths[s.reads()[0].0] - s.width_loss());
        }
        debug_assert_eq!(
            widths.last(),
            Some(&width),
            "the chain's reach is the disk's"
        );
        // Steps into rings compute whole blocks of `BLOCK` columns (the extra columns are never
        // read for a valid output), so that no row ends in a scalar loop; the stride leaves room
        // for the reads of the last block.
        for w in &mut widths[1..last] {
            *w = w.next_multiple_of(BLOCK);
        }
        // Rows start on cache lines: a load at a row's own offsets never splits a line.
        let stride = (padded + BLOCK).next_multiple_of(64);
        // Output row y needs ring i up to row y + lead[i]: the most any reader of it needs.
        let mut lead = vec![0usize; last + 1];
        for (k, s) in steps.iter().enumerate().rev() {
            for (src, _, hi) in s.reads() {
                lead[src] = lead[src].max(lead[k + 1] + hi);
            }
        }
        // Ring i keeps its rows from the lowest one a reader still reads up to the newest.
        let mut rows = vec![1usize; last + 1];
        for (k, s) in steps.iter().enumerate() {
            for (src, lo, _) in s.reads() {
                rows[src] = rows[src].max(lead[src] + 1 - (lead[k + 1] + lo));
            }
        }
        let rings = rows
            .iter()
            .take(steps.len())
            .map(|&n| {
                let data = vec![0; n * stride + 64];
                Ring {
                    base: data.as_ptr().align_offset(64).min(64),
                    data,
                    rows: n,
                    produced: 0,
                    next_slot: 0,
                }
            })
            .collect();
        Self {
            width,
            height,
            r,
            stride,
            steps,
            widths,
            lead,
            rings,
        }
    }

    /// Row `y` of ring `i` (it must still be in the ring).
    #[inline(always)]
    fn row(&self, i: usize, y: usize) -> &[u8] {
        let ring = &self.rings[i];
        &ring.data[ring.base + ring.slot(y) * self.stride..][..self.stride]
    }

    /// Fills ring `i` up to row `y` (its sources are already filled far enough).
    #[inline(always)]
    fn fill<L: Lattice>(&mut self, i: usize, y: usize, src: &[u8]) {
        debug_assert!(self.rings[i].produced >= y);
        while self.rings[i].produced <= y {
            let z = self.rings[i].produced;
            if i == 0 {
                self.input_row::<L>(z, src);
            } else {
                let step = &self.steps[i - 1];
                let mut out = std::mem::take(&mut self.rings[i].data);
                let at = self.rings[i].base + self.rings[i].next_slot * self.stride;
                let n = self.widths[i];
                self.step_row::<L>(step, z, &mut out[at..][..n]);
                self.rings[i].data = out;
            }
            self.rings[i].advance();
        }
    }

    /// Padded input row `z`: image row `z - r` between `r` identity columns on each side, or an
    /// identity row above and below the image.
    #[inline(always)]
    fn input_row<L: Lattice>(&mut self, z: usize, src: &[u8]) {
        let (w, r, stride) = (self.width, self.r, self.stride);
        let ring = &mut self.rings[0];
        let row = &mut ring.data[ring.base + ring.next_slot * stride..][..stride];
        if z < r || z >= r + self.height {
            row.fill(L::ID);
        } else {
            row[..r].fill(L::ID);
            row[r..r + w].copy_from_slice(&src[(z - r) * w..][..w]);
            row[r + w..].fill(L::ID);
        }
    }

    /// Row `z` of `step` into `out` (the step's output width).
    #[inline(always)]
    fn step_row<L: Lattice>(&self, step: &Step, z: usize, out: &mut [u8]) {
        let n = out.len();
        match *step {
            Step::Pair { src, a, b } => {
                let ra = &self.row(src, z + a.1)[a.0..][..n];
                let rb = &self.row(src, z + b.1)[b.0..][..n];
                for ((o, &x), &y) in out.iter_mut().zip(ra).zip(rb) {
                    *o = L::op(x, y);
                }
            }
            Step::Tips { src, centre, t, h } => {
                let c = &self.row(centre, z + t - h)[t - h..][..n];
                let mid = self.row(src, z + t);
                let (left, right) = (&mid[..n], &mid[2 * t..][..n]);
                let up = &self.row(src, z)[t..][..n];
                let down = &self.row(src, z + 2 * t)[t..][..n];
                for (((((o, &c), &l), &r), &u), &d) in
                    out.iter_mut().zip(c).zip(left).zip(right).zip(up).zip(down)
                {
                    *o = L::op(L::op(c, L::op(l, r)), L::op(u, d));
                }
            }
        }
    }

    /// Dilation (`L = Max`) or erosion (`L = Min`) of `src` into `dst` (both `width x height`).
    #[inline(always)]
    pub fn apply<L: Lattice>(&mut self, src: &[u8], dst: &mut [u8]) {
        let (w, h) = (self.width, self.height);
        debug_assert_eq!(src.len(), w * h);
        debug_assert_eq!(dst.len(), w * h);
        for ring in &mut self.rings {
            (ring.produced, ring.next_slot) = (0, 0);
        }
        let Some(last) = self.steps.last().cloned() else {
            dst.copy_from_slice(src);
            return;
        };
        // One row per ring per round, ring 0 `lead[0]` rows ahead of the output, so that each
        // ring only holds the rows its readers span. Flat loops (no recursion), so that
        // everything inlines into the caller's target features.
        let ahead = self.lead[0];
        for t in 0..h + ahead {
            for i in 0..self.rings.len() {
                if let Some(z) = (t + self.lead[i]).checked_sub(ahead) {
                    self.fill::<L>(i, z, src);
                }
            }
            if let Some(y) = t.checked_sub(ahead) {
                self.step_row::<L>(&last, y, &mut dst[y * w..][..w]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fast::closing::{Max, Min};
    use crate::vision::{self, decompose::disk_decomposition};
    use image::GrayImage;

    #[test]
    fn line_offsets_sum_to_the_line() {
        for n in 1..40usize {
            let mut set = vec![0usize];
            for x in line_offsets(n) {
                let mut next: Vec<usize> = set.iter().flat_map(|&s| [s, s + x]).collect();
                next.sort_unstable();
                next.dedup();
                set = next;
            }
            assert_eq!(set, (0..n).collect::<Vec<_>>(), "n = {n}");
        }
    }

    #[test]
    fn decomposed_dilation_and_erosion_equal_the_reference() {
        let mut x = 0x1234_5678u32;
        for &(w, h) in &[(1, 1), (5, 3), (23, 31), (70, 9), (1, 40), (64, 1)] {
            let img = GrayImage::from_fn(w, h, |_, _| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                image::Luma([(x >> 24) as u8])
            });
            for r in 1..=12 {
                let Some(d) = disk_decomposition(r) else {
                    continue;
                };
                let mut m = DecomposedMorph::new(w as usize, h as usize, r, &d);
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
}
