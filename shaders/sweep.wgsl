// Grayscale dilation with the flat disk of radius R in one pass (thesis 2.2, docs/reference.md
// 2.2), equal to `vision::closing`'s: only in-image pixels take part. Erosion is the same pass
// with every pixel inverted on the way in and out (`step.inv` = 0xff): 255 - dilate(255 - I).
//
// This file is the fixed part; `gpu::sweep::source` appends the entry point `sweep`, generated
// for one radius R and one strip width RUN (words per thread), as straight-line code on named
// values. Twin: `gpu::sweep::twin::sweep` (the same steps on the CPU).
//
// A thread owns a strip of RUN words (4 RUN pixels) of a band of `step.count` output rows and
// sweeps down the source rows from R above the band to R below it. For each source row it
//   1. fetches the strip and ceil(R / 4) words either side (0 outside the image),
//   2. builds the row's sparse table in registers: level k is the max over 2^k pixels,
//   3. takes each chord of the disk, [x - w, x + w] for every half width w the disk has, as the
//      max of two entries of one level,
//   4. folds the row into 2R + 1 running maxima, one per output row the row reaches (output row
//      y takes the chord of half width w(y' - y) of source row y'),
// and writes the running maximum that has now seen all its 2R + 1 rows. Each source word is
// read once per thread and each output word written once: the passes' cost is registers, not
// memory.
// `struct Step` comes from step.wgsl, prepended to this source; the pass uses width, height,
// cols (words per row), rows, src_*/dst_* (base, stride, frame), count (rows per band), inv and
// frame.

@group(0) @binding(0) var<uniform> step: Step;
@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(3) var<storage, read_write> dst: array<u32>;

// Byte-wise maximum of two words of 4 pixels.
fn max4(a: u32, b: u32) -> u32 {
    // Per byte 0x80 + low7(a) - low7(b): no borrow crosses a byte; bit 7 is low7(a) >= low7(b).
    let x = (a | 0x80808080u) - (b & 0x7f7f7f7fu);
    let ge = ((a & ~b) | (~(a ^ b) & x)) & 0x80808080u;
    let m = (ge >> 7u) * 0xffu;
    return (a & m) | (b & ~m);
}

// The 4 pixels starting `s` bytes (1..=3) into word `lo`, continuing into `hi`.
fn funnel(lo: u32, hi: u32, s: u32) -> u32 {
    return (lo >> (8u * s)) | (hi << (32u - 8u * s));
}

// Word `cw` of row `y` of frame `z`'s source, each pixel XOR `inv`, with 0 for the pixels
// outside the image (above, below, left, right, and past its last column in the last word).
fn fetch(z: u32, cw: i32, y: i32) -> u32 {
    if y < 0 || y >= i32(step.height) || cw < 0 || cw >= i32(step.cols) {
        return 0u;
    }
    var v = src[z * step.src_frame + step.src_base + u32(y) * step.src_stride + u32(cw)];
    v ^= step.inv * 0x01010101u;
    let valid = step.width - 4u * u32(cw);
    if valid < 4u {
        v &= (1u << (8u * valid)) - 1u;
    }
    return v;
}

// Writes output word `cw` of row `y` of frame `z`, each pixel XOR `inv` and the pixels past the
// image's last column 0; words past the row are not written.
fn emit(z: u32, cw: i32, y: i32, w: u32) {
    if cw >= i32(step.cols) {
        return;
    }
    var v = w ^ (step.inv * 0x01010101u);
    let valid = step.width - 4u * u32(cw);
    if valid < 4u {
        v &= (1u << (8u * valid)) - 1u;
    }
    dst[z * step.dst_frame + step.dst_base + u32(y) * step.dst_stride + u32(cw)] = v;
}
