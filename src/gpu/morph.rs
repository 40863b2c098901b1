//! Dispatches `shaders/morph.wgsl`: the closing (thesis 2.2) and the speckle opening
//! (docs/reference.md 2.6) as programs of passes, and [`twin`], the CPU twin of every entry
//! point, which runs the same programs on the same words.
//!
//! A radius is done by one of four [`Scheme`]s: the identity (`r = 0` once clamped by
//! [`effective_radius`]), for radii up to [`super::sweep::MAX_RADIUS`] the generated one-pass
//! sweep of [`super::sweep`] (about 10 max operations per pixel at `r = 10`), else the
//! Minkowski factors of [`disk_decomposition`] (about 20), or, where that gives none, the
//! disk's chords from a sparse table per row (O(r) per pixel).

use super::{FrameDims, GpuContext, params::Step, sweep::Shape};
use crate::vision::closing::{disk_half_widths, effective_radius};
use crate::vision::decompose::{Factor, disk_decomposition};
use std::collections::HashMap;
use std::sync::Mutex;

/// WGSL source (with `shaders/params.wgsl` and `shaders/step.wgsl` prepended).
pub const SOURCE: &str = concat!(
    include_str!("../../shaders/params.wgsl"),
    include_str!("../../shaders/step.wgsl"),
    include_str!("../../shaders/morph.wgsl")
);

/// Largest radius the shaders' 32-bit arithmetic takes (`r^2` and indices stay far below
/// 2^31).
pub const MAX_RADIUS: u32 = 4096;

/// Workgroup size of `combine`, `transfer` and `chord_level` (`@workgroup_size(4, 64)`); the
/// `chords` pass has 16 x 16.
pub const GROUP_RUNS: (u32, u32) = (4, 64);

/// Words of one row a thread of `combine`, `transfer` and `chord_level` computes (`RUN` in
/// `morph.wgsl`).
pub const RUN: u32 = 8;

/// Offsets one `combine` pass takes at most (`off` of `Step`).
pub const MAX_OFFSETS: usize = 16;

/// Offsets per pass the extractor merges the chain's passes up to: on lavapipe a pass costs
/// far more than the reads it adds (at r = 10: 5 passes reading 43 offsets instead of 17 passes
/// of 20). 1 gives the decomposition's passes one for one.
pub const MERGE: usize = MAX_OFFSETS;

/// An entry point of `morph.wgsl`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Entry {
    /// `dst = max(sq, src at each offset)`.
    Combine,
    /// An image into or out of a region, inverted or not.
    Transfer,
    /// One level of the per-row sparse table.
    ChordLevel,
    /// The disk's chords from the sparse table.
    Chords,
    /// The whole dilation in one pass of the generated sweep shader ([`super::sweep`]).
    Sweep(Shape),
}

/// A buffer a pass reads or writes, by role.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Buf {
    /// The program's input image (strided).
    Input,
    /// The program's output image (strided).
    Output,
    /// The image between the two passes of the chord scheme.
    Tmp,
    /// One of the three padded regions of the factor scheme.
    Pad(u8),
    /// The sparse table of the chord scheme.
    Levels,
    /// The chord half widths of the program's radius.
    Half,
}

/// One dispatch of a program.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Op {
    /// The entry point.
    pub entry: Entry,
    /// Its uniform parameters.
    pub step: Step,
    /// Binding 1 (`src`), or the levels for `ChordLevel`/`Chords`.
    pub src: Buf,
    /// Binding 2 (`sq`, `Combine` only).
    pub sq: Buf,
    /// Binding 3 (`dst`).
    pub dst: Buf,
}

impl Op {
    /// Workgroups in x and y (z is the number of frames).
    pub fn groups(&self) -> (u32, u32) {
        let (x, y) = match self.entry {
            Entry::Chords => (16, 16),
            Entry::Sweep(shape) => return shape.groups(self.step.cols, self.step.rows),
            _ => (GROUP_RUNS.0 * RUN, GROUP_RUNS.1),
        };
        (self.step.cols.div_ceil(x), self.step.rows.div_ceil(y))
    }
}

/// One pass of the factor scheme: `dst = max(sq, src at each offset)`, buffers by pad index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChainStep {
    /// Pad read at the offsets.
    pub src: u8,
    /// Pad read in place.
    pub sq: u8,
    /// Pad written.
    pub dst: u8,
    /// Offsets in pixels (1 to 4).
    pub offsets: Vec<(i32, i32)>,
}

/// The disk as a chain of passes on padded regions: the input in pad 0, the result in pad
/// `out`, to be read at offset `read` from each pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chain {
    /// The passes.
    pub steps: Vec<ChainStep>,
    /// The pad holding the result.
    pub out: u8,
    /// Offset of the result: `dilate(I)(x) = pad[out](x + read)`.
    pub read: (i32, i32),
    /// Margins the padded region needs around the image: left, right, top, bottom.
    pub margins: [u32; 4],
    /// Largest offset of a pass, in x and y.
    pub apron: (u32, u32),
}

impl Chain {
    /// The chain of a disk given as `shift + factors[0] (+) factors[1] (+) ...`, with at most
    /// `merge` offsets per pass.
    ///
    /// A square `[-h, h]^2` is done uncentred, as the row and column lines `[0, 2h]` from
    /// doubling offsets (1, 2, 4, ..., then the rest), which moves its centre to `(h, h)`; its
    /// tips are one more pass reading the factor's input; a pair is one pass. With `merge > 1`,
    /// consecutive sums are merged into one pass over the sum of their point sets while it has
    /// at most `merge` points besides the origin (e.g. the doubling steps of a line into one
    /// pass over the line): fewer passes, each reading more.
    pub fn new(factors: &[Factor], shift: (i32, i32), merge: usize) -> Self {
        // Logical passes: a sum over a point set (containing 0) of the current value, or the
        // tips of a square: max(current, the factor's input at the offsets).
        enum Pass {
            Sum(Vec<(i32, i32)>),
            Tips(Vec<(i32, i32)>),
        }
        let mut passes: Vec<(Pass, bool)> = Vec::new(); // (pass, its input is kept for tips)
        let (mut lo, mut hi, mut centre) = ((0i32, 0i32), (0i32, 0i32), (0i32, 0i32));
        for f in factors {
            match f {
                Factor::SquareTips { half: 0, tip } => {
                    // The 5-point cross: a plain sum.
                    let t = *tip as i32;
                    passes.push((
                        Pass::Sum(vec![(0, 0), (t, 0), (-t, 0), (0, t), (0, -t)]),
                        false,
                    ));
                    lo = (lo.0 - t, lo.1 - t);
                    hi = (hi.0 + t, hi.1 + t);
                }
                Factor::SquareTips { half, tip } => {
                    let (h, t) = (*half as i32, (*tip).max(*half) as i32);
                    let mut first = true;
                    for axis in 0..2 {
                        let mut len = 1;
                        while len < 2 * h + 1 {
                            let d = len.min(2 * h + 1 - len);
                            let off = if axis == 0 { (d, 0) } else { (0, d) };
                            passes.push((Pass::Sum(vec![(0, 0), off]), first && t > h));
                            first = false;
                            len += d;
                        }
                    }
                    if t > h {
                        let tips = vec![(h + t, h), (h - t, h), (h, h + t), (h, h - t)];
                        passes.push((Pass::Tips(tips), first));
                    }
                    centre = (centre.0 + h, centre.1 + h);
                    lo = (lo.0 + h - t, lo.1 + h - t);
                    hi = (hi.0 + h + t, hi.1 + h + t);
                }
                Factor::Pair { dx, dy } => {
                    passes.push((Pass::Sum(vec![(0, 0), (*dx, *dy)]), false));
                    lo = (lo.0 + (*dx).min(0), lo.1 + (*dy).min(0));
                    hi = (hi.0 + (*dx).max(0), hi.1 + (*dy).max(0));
                }
            }
        }
        // Merge consecutive sums, never across a value that a later tips pass reads.
        let mut merged: Vec<(Pass, bool)> = Vec::new();
        for (p, keep) in passes {
            if let (Pass::Sum(b), Some((Pass::Sum(a), _))) = (&p, merged.last_mut())
                && !keep
            {
                let mut sum: Vec<(i32, i32)> = a
                    .iter()
                    .flat_map(|&(ax, ay)| b.iter().map(move |&(bx, by)| (ax + bx, ay + by)))
                    .collect();
                sum.sort_unstable();
                sum.dedup();
                if sum.len() <= merge + 1 {
                    *a = sum;
                    continue;
                }
            }
            merged.push((p, keep));
        }
        // Pads: the current value, the input kept for a tips pass, and the one written.
        let mut steps = Vec::new();
        let mut cur: u8 = 0;
        let mut kept: Option<u8> = None;
        for (p, keep) in merged {
            if keep {
                kept = Some(cur);
            }
            let dst = (0..3u8)
                .find(|&b| b != cur && Some(b) != kept)
                .expect("three pads");
            match p {
                Pass::Sum(points) => steps.push(ChainStep {
                    src: cur,
                    sq: cur,
                    dst,
                    offsets: points.into_iter().filter(|&o| o != (0, 0)).collect(),
                }),
                Pass::Tips(offsets) => {
                    let a = kept.take().expect("a tips pass follows its square's input");
                    steps.push(ChainStep {
                        src: a,
                        sq: cur,
                        dst,
                        offsets,
                    });
                }
            }
            cur = dst;
        }
        let read = (shift.0 - centre.0, shift.1 - centre.1);
        let m = |v: i32| v.max(0) as u32;
        let margins = [
            m(hi.0.max(-read.0)),
            m((-lo.0).max(read.0)),
            m(hi.1.max(-read.1)),
            m((-lo.1).max(read.1)),
        ];
        let apron = steps
            .iter()
            .flat_map(|s| s.offsets.iter())
            .fold((0u32, 0u32), |(ax, ay), &(x, y)| {
                (ax.max(x.unsigned_abs()), ay.max(y.unsigned_abs()))
            });
        Self {
            steps,
            out: cur,
            read,
            margins,
            apron,
        }
    }

    /// Min/max operations per pixel of one pass of the chain.
    pub fn ops_per_pixel(&self) -> usize {
        self.steps.iter().map(|s| s.offsets.len()).sum()
    }
}

/// How one disk radius is computed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Scheme {
    /// Radius 0: the identity.
    Identity,
    /// The decomposition's passes on padded regions.
    Chain(Chain),
    /// Two passes of the generated sweep shader.
    Sweep(Shape),
    /// Chords from a per-row sparse table with `levels` levels above level 0.
    Chords {
        /// The radius.
        radius: u32,
        /// Highest level: chords are at most `2^(levels + 1) - 1` wide.
        levels: u32,
    },
}

impl Scheme {
    /// The scheme for disk(`r`) on a `width` x `height` frame: with `sweep` = `Some(cpu)`, the
    /// sweep shaped for a CPU adapter or a GPU ([`Shape::new`]) where the radius allows, else
    /// (or with `None`) the decomposition's chain with at most `merge` offsets per pass
    /// ([`MERGE`] in the extractor), else the chords.
    pub fn new(r: u32, width: u32, height: u32, merge: usize, sweep: Option<bool>) -> Self {
        let r = effective_radius(r, width, height);
        if r == 0 {
            return Scheme::Identity;
        }
        if let Some(shape) = sweep.and_then(|cpu| Shape::new(r, cpu)) {
            return Scheme::Sweep(shape);
        }
        match disk_decomposition(r) {
            Some(d) => Scheme::Chain(Chain::new(&d.factors, d.shift, merge)),
            None => {
                let widest = (2 * r + 1).min(width);
                Scheme::Chords {
                    radius: r,
                    levels: widest.ilog2(),
                }
            }
        }
    }
}

/// The padded region shared by the closing's and the opening's chains for one frame size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PadGeom {
    /// Columns of zeros left and right of the region that no pass writes (a multiple of 4).
    pub apron_x: u32,
    /// Rows of zeros above and below the region.
    pub apron_y: u32,
    /// Columns of the region left of the image (a multiple of 4).
    pub left: u32,
    /// Rows of the region above the image.
    pub top: u32,
    /// Width of the region in pixels (a multiple of 4).
    pub width: u32,
    /// Height of the region in rows.
    pub height: u32,
}

impl PadGeom {
    /// The smallest region that serves every chain given, for a `w` x `h` frame.
    pub fn new<'a>(chains: impl IntoIterator<Item = &'a Chain>, w: u32, h: u32) -> Option<Self> {
        let mut g: Option<Self> = None;
        let mut right = 0;
        let mut bottom = 0;
        for c in chains {
            let e = g.get_or_insert_with(Self::default);
            e.left = e.left.max(c.margins[0].next_multiple_of(4));
            right = u32::max(right, c.margins[1]);
            e.top = e.top.max(c.margins[2]);
            bottom = u32::max(bottom, c.margins[3]);
            // 4 more columns so that an unaligned read of the last word stays in the row.
            e.apron_x = e.apron_x.max(c.apron.0.next_multiple_of(4) + 4);
            e.apron_y = e.apron_y.max(c.apron.1);
        }
        let mut g = g?;
        g.width = (g.left + w + right).next_multiple_of(4);
        g.height = g.top + h + bottom;
        Some(g)
    }

    /// Words per buffer row.
    pub fn stride(&self) -> u32 {
        (2 * self.apron_x + self.width) / 4
    }

    /// Words per frame.
    pub fn frame(&self) -> u32 {
        self.stride() * (2 * self.apron_y + self.height)
    }

    /// The first word of the region.
    pub fn base(&self) -> u32 {
        self.apron_y * self.stride() + self.apron_x / 4
    }
}

/// Geometry of a buffer region in a [`Step`]: base, stride, frame, x0, y0, cols, rows.
#[derive(Debug, Clone, Copy)]
struct Region {
    base: u32,
    stride: u32,
    frame: u32,
    x0: u32,
    y0: u32,
    cols: u32,
    rows: u32,
}

impl Region {
    fn image(dims: &FrameDims) -> Self {
        Self {
            base: 0,
            stride: dims.stride,
            frame: dims.stride * dims.height,
            x0: 0,
            y0: 0,
            cols: dims.stride,
            rows: dims.height,
        }
    }

    fn pad(g: &PadGeom) -> Self {
        Self {
            base: g.base(),
            stride: g.stride(),
            frame: g.frame(),
            x0: g.left,
            y0: g.top,
            cols: g.width / 4,
            rows: g.height,
        }
    }
}

fn step(dims: &FrameDims, dst: Region, src: Region, offsets: &[(i32, i32)], inv: u32) -> Step {
    assert!(
        offsets.len() <= MAX_OFFSETS,
        "at most {MAX_OFFSETS} offsets per pass"
    );
    let mut off = [[0i32; 4]; MAX_OFFSETS / 2];
    for (k, &(x, y)) in offsets.iter().enumerate() {
        off[k / 2][2 * (k % 2)] = x;
        off[k / 2][2 * (k % 2) + 1] = y;
    }
    Step {
        width: dims.width,
        height: dims.height,
        cols: dst.cols,
        rows: dst.rows,
        dst_base: dst.base,
        dst_stride: dst.stride,
        dst_frame: dst.frame,
        dst_x0: dst.x0,
        dst_y0: dst.y0,
        src_base: src.base,
        src_stride: src.stride,
        src_frame: src.frame,
        src_x0: src.x0,
        src_y0: src.y0,
        count: offsets.len() as u32,
        inv,
        frame: 0,
        pad: [0; 3],
        off,
    }
}

/// A dilation then an erosion (`first_is_dilation`, the closing) or an erosion then a
/// dilation (the opening) with the same disk, from [`Buf::Input`] to [`Buf::Output`].
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    /// The dispatches in order.
    pub ops: Vec<Op>,
    /// Half widths of the disk's chords (chord scheme; else empty).
    pub half_widths: Vec<u32>,
    /// Levels the sparse table needs (0 when there is none).
    pub levels: u32,
}

impl Program {
    /// The program of `scheme` on frames of `dims`, on the padded region `pad` (needed by the
    /// chain scheme).
    pub fn new(
        scheme: &Scheme,
        dims: &FrameDims,
        pad: Option<&PadGeom>,
        first_is_dilation: bool,
    ) -> Self {
        let img = Region::image(dims);
        let inv1 = if first_is_dilation { 0 } else { 0xff };
        let inv2 = 0xff ^ inv1;
        let mut ops = Vec::new();
        let mut half_widths = Vec::new();
        let mut levels = 0;
        let transfer = |dst_buf, dst: Region, src_buf, src: Region, off, inv| Op {
            entry: Entry::Transfer,
            step: step(dims, dst, src, &[off], inv),
            src: src_buf,
            sq: src_buf,
            dst: dst_buf,
        };
        match scheme {
            Scheme::Identity => {
                ops.push(transfer(Buf::Output, img, Buf::Input, img, (0, 0), 0));
            }
            Scheme::Sweep(shape) => {
                for (src, dst, inv) in [(Buf::Input, Buf::Tmp, inv1), (Buf::Tmp, Buf::Output, inv2)]
                {
                    let mut s = step(dims, img, img, &[], inv);
                    s.count = shape.band;
                    ops.push(Op {
                        entry: Entry::Sweep(*shape),
                        step: s,
                        src,
                        sq: src,
                        dst,
                    });
                }
            }
            Scheme::Chain(chain) => {
                let pad = Region::pad(pad.expect("the chain scheme needs a padded region"));
                let chain_ops = |ops: &mut Vec<Op>, rot: u8| {
                    for s in &chain.steps {
                        let b = |i: u8| Buf::Pad((i + rot) % 3);
                        ops.push(Op {
                            entry: Entry::Combine,
                            step: step(dims, pad, pad, &s.offsets, 0),
                            src: b(s.src),
                            sq: b(s.sq),
                            dst: b(s.dst),
                        });
                    }
                };
                ops.push(transfer(Buf::Pad(0), pad, Buf::Input, img, (0, 0), inv1));
                chain_ops(&mut ops, 0);
                let mid = (chain.out + 1) % 3;
                // From the first pass's space to the second's: every pixel inverted.
                ops.push(transfer(
                    Buf::Pad(mid),
                    pad,
                    Buf::Pad(chain.out),
                    pad,
                    chain.read,
                    0xff,
                ));
                chain_ops(&mut ops, mid);
                let last = Buf::Pad((chain.out + mid) % 3);
                ops.push(transfer(Buf::Output, img, last, pad, chain.read, inv2));
            }
            Scheme::Chords {
                radius,
                levels: k_max,
            } => {
                levels = *k_max;
                half_widths = disk_half_widths(*radius);
                let level_words = img.frame;
                let table = Region {
                    frame: level_words * (k_max + 1),
                    ..img
                };
                let pass = |ops: &mut Vec<Op>, from: Buf, to: Buf, inv: u32| {
                    ops.push(transfer(Buf::Levels, table, from, img, (0, 0), inv));
                    for k in 1..=*k_max {
                        let mut s = step(dims, table, table, &[(1 << (k - 1), 0)], 0);
                        s.src_base = (k - 1) * level_words;
                        s.dst_base = k * level_words;
                        ops.push(Op {
                            entry: Entry::ChordLevel,
                            step: s,
                            src: Buf::Levels,
                            sq: Buf::Levels,
                            dst: Buf::Levels,
                        });
                    }
                    let mut s = step(dims, img, table, &[], inv);
                    s.src_base = level_words;
                    s.count = *radius;
                    ops.push(Op {
                        entry: Entry::Chords,
                        step: s,
                        src: Buf::Levels,
                        sq: Buf::Half,
                        dst: to,
                    });
                };
                pass(&mut ops, Buf::Input, Buf::Tmp, inv1);
                pass(&mut ops, Buf::Tmp, Buf::Output, inv2);
            }
        }
        Self {
            ops,
            half_widths,
            levels,
        }
    }

    /// Whether a pass reads or writes `buf`.
    pub fn uses(&self, buf: Buf) -> bool {
        self.ops
            .iter()
            .any(|o| o.src == buf || o.sq == buf || o.dst == buf)
    }
}

/// The closing's and the opening's programs for one frame size, with their shared region.
#[derive(Debug, Clone, PartialEq)]
pub struct Plans {
    /// Closing with disk(r).
    pub closing: Program,
    /// Opening with disk(rs).
    pub opening: Program,
    /// The padded region, if a chain needs one.
    pub pad: Option<PadGeom>,
}

impl Plans {
    /// The programs for radii `r` (closing) and `rs` (opening) on frames of `dims`, at most
    /// `merge` offsets per chain pass, with the sweep where `sweep` asks for it
    /// ([`Scheme::new`]).
    pub fn new(r: u32, rs: u32, dims: &FrameDims, merge: usize, sweep: Option<bool>) -> Self {
        let close = Scheme::new(r, dims.width, dims.height, merge, sweep);
        let open = Scheme::new(rs, dims.width, dims.height, merge, sweep);
        let chains = [&close, &open].into_iter().filter_map(|s| match s {
            Scheme::Chain(c) => Some(c),
            _ => None,
        });
        let pad = PadGeom::new(chains, dims.width, dims.height);
        Self {
            closing: Program::new(&close, dims, pad.as_ref(), true),
            opening: Program::new(&open, dims, pad.as_ref(), false),
            pad,
        }
    }

    /// Words per frame of the sparse table (0 when neither program has one).
    pub fn level_words(&self, dims: &FrameDims) -> u64 {
        let levels = [&self.closing, &self.opening]
            .iter()
            .filter(|p| p.uses(Buf::Levels))
            .map(|p| p.levels + 1)
            .max()
            .unwrap_or(0);
        u64::from(levels) * dims.words()
    }
}

/// The morphology pipelines: those of `morph.wgsl`, and the sweep's, compiled per radius and
/// run when first used.
#[derive(Debug)]
pub struct Morph {
    combine: wgpu::ComputePipeline,
    transfer: wgpu::ComputePipeline,
    chord_level: wgpu::ComputePipeline,
    chords: wgpu::ComputePipeline,
    sweeps: Mutex<HashMap<(u32, u32, u32), wgpu::ComputePipeline>>,
}

/// Resolves a [`Buf`] to a device buffer.
pub type Resolve<'a> = dyn Fn(Buf) -> &'a wgpu::Buffer + 'a;

impl Morph {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        let m = ctx.module("morph.wgsl", SOURCE);
        Self {
            combine: ctx.pipeline(&m, "combine"),
            transfer: ctx.pipeline(&m, "transfer"),
            chord_level: ctx.pipeline(&m, "chord_level"),
            chords: ctx.pipeline(&m, "chords"),
            sweeps: Mutex::new(HashMap::new()),
        }
    }

    /// The sweep pipeline of `shape` (its radius, run and group), compiled once.
    fn sweep(&self, ctx: &GpuContext, shape: &Shape) -> wgpu::ComputePipeline {
        let mut cache = self.sweeps.lock().unwrap_or_else(|e| e.into_inner());
        cache
            .entry((shape.radius, shape.run, shape.group))
            .or_insert_with(|| {
                let m = ctx.module("sweep.wgsl", &super::sweep::source(shape));
                ctx.pipeline(&m, "sweep")
            })
            .clone()
    }

    /// The dispatches of a program whose workgroup layer 0 computes frame `frame` of the
    /// batch: one uniform buffer per pass, made here once.
    pub fn dispatches(
        &self,
        ctx: &GpuContext,
        program: &Program,
        label: &'static str,
        frame: u32,
        buffer: &Resolve<'_>,
    ) -> Vec<super::dispatch::Dispatch> {
        use wgpu::util::DeviceExt;
        program
            .ops
            .iter()
            .map(|op| {
                let sweep;
                let uniform = ctx
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("morph step"),
                        contents: bytemuck::bytes_of(&Step { frame, ..op.step }),
                        usage: wgpu::BufferUsages::UNIFORM,
                    });
                let (pipeline, entries): (_, Vec<(u32, &wgpu::Buffer)>) = match op.entry {
                    Entry::Sweep(shape) => {
                        sweep = self.sweep(ctx, &shape);
                        (
                            &sweep,
                            vec![(0, &uniform), (1, buffer(op.src)), (3, buffer(op.dst))],
                        )
                    }
                    Entry::Combine => (
                        &self.combine,
                        vec![
                            (0, &uniform),
                            (1, buffer(op.src)),
                            (2, buffer(op.sq)),
                            (3, buffer(op.dst)),
                        ],
                    ),
                    Entry::Transfer => (
                        &self.transfer,
                        vec![(0, &uniform), (1, buffer(op.src)), (3, buffer(op.dst))],
                    ),
                    Entry::ChordLevel => {
                        (&self.chord_level, vec![(0, &uniform), (4, buffer(op.src))])
                    }
                    Entry::Chords => (
                        &self.chords,
                        vec![
                            (0, &uniform),
                            (3, buffer(op.dst)),
                            (4, buffer(op.src)),
                            (5, buffer(op.sq)),
                        ],
                    ),
                };
                super::dispatch::Dispatch {
                    label,
                    pipeline: pipeline.clone(),
                    bind_group: ctx.bind(pipeline, &entries),
                    groups: op.groups(),
                }
            })
            .collect()
    }
}

#[cfg(test)]
pub mod twin {
    //! The entry points of `morph.wgsl` on the CPU, statement for statement, and a runner for
    //! whole programs on one frame: the tests run every program here against the reference.

    use super::{Buf, Entry, FrameDims, Program};
    use crate::gpu::params::Step;
    use image::GrayImage;

    /// Byte-wise maximum of two words of 4 pixels (`max4`).
    pub fn max4(a: u32, b: u32) -> u32 {
        let x = (a | 0x8080_8080).wrapping_sub(b & 0x7f7f_7f7f);
        let ge = ((a & !b) | (!(a ^ b) & x)) & 0x8080_8080;
        let m = (ge >> 7).wrapping_mul(0xff);
        (a & m) | (b & !m)
    }

    fn read_src(src: &[u32], origin: u32, stride: u32, x: i32, y: i32) -> u32 {
        let wi = (origin as i32 + y * stride as i32 + (x >> 2)) as usize;
        let sh = (x & 3) as u32 * 8;
        let lo = src[wi];
        if sh == 0 {
            return lo;
        }
        (lo >> sh) | (src[wi + 1] << (32 - sh))
    }

    fn offset(s: &Step, k: usize) -> (i32, i32) {
        let o = s.off[k / 2];
        if k.is_multiple_of(2) {
            (o[0], o[1])
        } else {
            (o[2], o[3])
        }
    }

    /// `combine` for frame 0: runs of [`RUN`](super::RUN) words, offset by offset.
    pub fn combine(s: &Step, src: &[u32], sq: &[u32], dst: &mut [u32]) {
        let run = super::RUN;
        // The shader's reads past the region (results not stored) may leave the buffer, where
        // wgpu clamps them; here they read 0.
        let at = |b: &[u32], i: u32| b.get(i as usize).copied().unwrap_or(0);
        for r in 0..s.rows {
            for cw0 in (0..s.cols).step_by(run as usize) {
                let row = s.src_base + r * s.src_stride;
                let mut v: Vec<u32> = (0..run).map(|j| at(sq, row + cw0 + j)).collect();
                for i in 0..s.count as usize {
                    let (ox, oy) = offset(s, i);
                    let x = (4 * cw0) as i32 + ox;
                    let wi = (row as i32 + oy * s.src_stride as i32 + (x >> 2)) as u32;
                    let sh = (x & 3) as u32 * 8;
                    let mut lo = at(src, wi);
                    for vj in v.iter_mut().zip(0..) {
                        let hi = at(src, wi + vj.1 + 1);
                        let w = if sh != 0 {
                            (lo >> sh) | (hi << (32 - sh))
                        } else {
                            lo
                        };
                        *vj.0 = max4(*vj.0, w);
                        lo = hi;
                    }
                }
                let out = s.dst_base + r * s.dst_stride + cw0;
                for (j, &w) in (0..run).zip(&v) {
                    if cw0 + j < s.cols {
                        dst[(out + j) as usize] = w;
                    }
                }
            }
        }
    }

    /// `transfer` for frame 0.
    pub fn transfer(s: &Step, src: &[u32], dst: &mut [u32]) {
        for r in 0..s.rows {
            for cw in 0..s.cols {
                let px = (4 * cw) as i32 - s.dst_x0 as i32;
                let py = r as i32 - s.dst_y0 as i32;
                let mut v = 0;
                if px >= 0 && py >= 0 && px < s.width as i32 && py < s.height as i32 {
                    v = read_src(
                        src,
                        s.src_base,
                        s.src_stride,
                        s.src_x0 as i32 + px + s.off[0][0],
                        s.src_y0 as i32 + py + s.off[0][1],
                    );
                    v ^= s.inv * 0x0101_0101;
                    let valid = s.width - px as u32;
                    if valid < 4 {
                        v &= (1 << (8 * valid)) - 1;
                    }
                }
                dst[(s.dst_base + r * s.dst_stride + cw) as usize] = v;
            }
        }
    }

    /// `chord_level` for frame 0.
    pub fn chord_level(s: &Step, levels: &mut [u32]) {
        for r in 0..s.rows {
            for cw in 0..s.cols {
                let row = (s.src_base + r * s.src_stride) as usize;
                let a = levels[row + cw as usize];
                let x = 4 * cw + s.off[0][0] as u32;
                let (wi, sh) = (x / 4, (x % 4) * 8);
                let lo = if wi < s.cols {
                    levels[row + wi as usize]
                } else {
                    0
                };
                let hi = if wi + 1 < s.cols {
                    levels[row + wi as usize + 1]
                } else {
                    0
                };
                let b = if sh == 0 {
                    lo
                } else {
                    (lo >> sh) | (hi << (32 - sh))
                };
                levels[(s.dst_base + r * s.src_stride + cw) as usize] = max4(a, b);
            }
        }
    }

    /// `chords` for frame 0.
    pub fn chords(s: &Step, levels: &[u32], half: &[u32], dst: &mut [u32]) {
        let pixel = |k: u32, y: u32, x: u32| {
            let w = levels[(k * s.src_base + y * s.src_stride + x / 4) as usize];
            (w >> (8 * (x % 4))) & 0xff
        };
        let (r, h, w) = (s.count as i32, s.height as i32, s.width as i32);
        for y in 0..s.rows {
            for cw in 0..s.cols {
                let dy0 = (-r).max(-(y as i32));
                let dy1 = r.min(h - 1 - y as i32);
                let mut word = 0u32;
                for b in 0..4u32 {
                    let x = (4 * cw + b) as i32;
                    if x >= w {
                        break;
                    }
                    let mut acc = 0;
                    for dy in dy0..=dy1 {
                        let hw = half[(dy + r) as usize] as i32;
                        let a = (x - hw).max(0);
                        let e = (x + hw).min(w - 1);
                        let k = ((e - a + 1) as u32).ilog2();
                        let yy = (y as i32 + dy) as u32;
                        acc = acc.max(pixel(k, yy, a as u32)).max(pixel(
                            k,
                            yy,
                            (e + 1 - (1 << k)) as u32,
                        ));
                    }
                    word |= (acc ^ s.inv) << (8 * b);
                }
                dst[(s.dst_base + y * s.dst_stride + cw) as usize] = word;
            }
        }
    }

    /// A frame in the device's strided layout: rows of whole words, 4 pixels each, the bytes
    /// past a row's end 0.
    pub fn pack(img: &GrayImage) -> Vec<u32> {
        let dims = FrameDims::new(img.width(), img.height());
        let (w, stride) = (img.width() as usize, dims.stride as usize);
        let mut words = vec![0u32; dims.words() as usize];
        for (i, &p) in img.as_raw().iter().enumerate() {
            let (x, y) = (i % w, i / w);
            words[y * stride + x / 4] |= u32::from(p) << (8 * (x % 4));
        }
        words
    }

    /// The `width` x `height` frame held by strided `words` (the inverse of [`pack`]).
    pub fn unpack(words: &[u32], width: u32, height: u32) -> GrayImage {
        let stride = FrameDims::new(width, height).stride as usize;
        GrayImage::from_fn(width, height, |x, y| {
            let word = words[y as usize * stride + x as usize / 4];
            image::Luma([(word >> (8 * (x % 4))) as u8])
        })
    }

    /// Runs a program on one frame, with zero-initialised buffers of the sizes the extractor
    /// allocates.
    pub fn run(program: &Program, pad_words: usize, img: &GrayImage) -> GrayImage {
        let words = FrameDims::new(img.width(), img.height()).words() as usize;
        let input = pack(img);
        let mut bufs: Vec<(Buf, Vec<u32>)> = vec![
            (Buf::Input, input),
            (Buf::Output, vec![0; words]),
            (Buf::Tmp, vec![0; words]),
            (Buf::Pad(0), vec![0; pad_words]),
            (Buf::Pad(1), vec![0; pad_words]),
            (Buf::Pad(2), vec![0; pad_words]),
            (Buf::Levels, vec![0; words * (program.levels as usize + 1)]),
            (Buf::Half, program.half_widths.clone()),
        ];
        let take = |bufs: &mut Vec<(Buf, Vec<u32>)>, b: Buf| {
            let i = bufs.iter().position(|(k, _)| *k == b).expect("buffer");
            std::mem::take(&mut bufs[i].1)
        };
        let put = |bufs: &mut Vec<(Buf, Vec<u32>)>, b: Buf, v: Vec<u32>| {
            let i = bufs.iter().position(|(k, _)| *k == b).expect("buffer");
            bufs[i].1 = v;
        };
        for op in &program.ops {
            match op.entry {
                Entry::Combine => {
                    let src = take(&mut bufs, op.src);
                    let mut dst = take(&mut bufs, op.dst);
                    if op.sq == op.src {
                        combine(&op.step, &src, &src, &mut dst);
                    } else {
                        let sq = take(&mut bufs, op.sq);
                        combine(&op.step, &src, &sq, &mut dst);
                        put(&mut bufs, op.sq, sq);
                    }
                    put(&mut bufs, op.src, src);
                    put(&mut bufs, op.dst, dst);
                }
                Entry::Transfer => {
                    let src = take(&mut bufs, op.src);
                    let mut dst = take(&mut bufs, op.dst);
                    transfer(&op.step, &src, &mut dst);
                    put(&mut bufs, op.src, src);
                    put(&mut bufs, op.dst, dst);
                }
                Entry::ChordLevel => {
                    let mut levels = take(&mut bufs, op.src);
                    chord_level(&op.step, &mut levels);
                    put(&mut bufs, op.src, levels);
                }
                Entry::Sweep(shape) => {
                    let src = take(&mut bufs, op.src);
                    let mut dst = take(&mut bufs, op.dst);
                    crate::gpu::sweep::twin::sweep(&shape, &op.step, &src, &mut dst);
                    put(&mut bufs, op.src, src);
                    put(&mut bufs, op.dst, dst);
                }
                Entry::Chords => {
                    let levels = take(&mut bufs, op.src);
                    let half = take(&mut bufs, op.sq);
                    let mut dst = take(&mut bufs, op.dst);
                    chords(&op.step, &levels, &half, &mut dst);
                    put(&mut bufs, op.src, levels);
                    put(&mut bufs, op.sq, half);
                    put(&mut bufs, op.dst, dst);
                }
            }
        }
        unpack(&take(&mut bufs, Buf::Output), img.width(), img.height())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::{close, open_mask};
    use image::GrayImage;
    use rand::{Rng, SeedableRng};

    fn pad_words(p: &Plans) -> usize {
        p.pad.map(|g| g.frame() as usize).unwrap_or(0)
    }

    /// `max4` is the byte-wise maximum for every pair of bytes.
    #[test]
    fn max4_is_the_bytewise_maximum() {
        for a in 0..=255u32 {
            for b in 0..=255u32 {
                let (x, y) = (
                    a | (b << 8) | (a << 16) | (255 << 24),
                    b | (a << 8) | (b << 24),
                );
                let want = a.max(b) | (a.max(b) << 8) | (a << 16) | (255 << 24);
                assert_eq!(twin::max4(x, y), want, "{a} {b}");
            }
        }
    }

    /// The closing (thesis 2.2) and the speckle opening (docs/reference.md 2.6) of the twin,
    /// which runs the GPU's programs pass for pass, equal the reference for every radius in
    /// 0..=30, on frames whose sizes are not multiples of 4 or 16: with the sweep (shaped for a
    /// CPU adapter and for a GPU), and without it, the chain scheme where a decomposition
    /// exists and the chord scheme elsewhere.
    #[test]
    fn twin_programs_equal_the_reference() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for r in 0..=30u32 {
            let (w, h) = (rng.gen_range(1..70), rng.gen_range(1..50));
            let img = GrayImage::from_fn(w, h, |_, _| image::Luma([rng.r#gen()]));
            let mask = GrayImage::from_fn(w, h, |_, _| {
                image::Luma([if rng.gen_bool(0.6) { 255 } else { 0 }])
            });
            let dims = FrameDims::new(w, h);
            for (merge, sweep) in [
                (1, None),
                (MERGE, None),
                (MERGE, Some(true)),
                (MERGE, Some(false)),
            ] {
                let plans = Plans::new(r, r, &dims, merge, sweep);
                let words = pad_words(&plans);
                assert_eq!(
                    twin::run(&plans.closing, words, &img),
                    close(&img, r),
                    "closing r = {r}, {w}x{h}, merge {merge}, sweep {sweep:?}"
                );
                assert_eq!(
                    twin::run(&plans.opening, words, &mask),
                    open_mask(&mask, r),
                    "opening r = {r}, {w}x{h}, merge {merge}, sweep {sweep:?}"
                );
            }
        }
    }

    /// Both schemes at the default radius on one frame, and the extreme shapes.
    #[test]
    fn chain_and_chords_agree_at_radius_10() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for (w, h) in [(1, 1), (1, 40), (40, 1), (37, 23)] {
            let img = GrayImage::from_fn(w, h, |_, _| image::Luma([rng.r#gen()]));
            let dims = FrameDims::new(w, h);
            let want = close(&img, 10);
            let plans = Plans::new(10, 2, &dims, MERGE, None);
            assert_eq!(twin::run(&plans.closing, pad_words(&plans), &img), want);
            let r = effective_radius(10, w, h);
            let chords = Program::new(
                &Scheme::Chords {
                    radius: r,
                    levels: (2 * r + 1).min(w).ilog2(),
                },
                &dims,
                None,
                true,
            );
            assert_eq!(twin::run(&chords, 0, &img), want, "{w}x{h}");
        }
    }

    /// At r = 10 the unmerged chain does the decomposition's 20 operations per pixel in 17
    /// passes (8 line steps, the tips, 8 pairs); merged, 5 passes (row line, column line, tips,
    /// two groups of pairs).
    #[test]
    fn radius_10_chain_costs() {
        let Scheme::Chain(c) = Scheme::new(10, 640, 480, 1, None) else {
            panic!("r = 10 has a decomposition");
        };
        assert_eq!((c.steps.len(), c.ops_per_pixel()), (17, 20));
        let Scheme::Chain(c) = Scheme::new(10, 640, 480, MERGE, None) else {
            panic!("r = 10 has a decomposition");
        };
        assert_eq!((c.steps.len(), c.ops_per_pixel()), (5, 43));
    }
}
