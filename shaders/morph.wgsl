// Grayscale dilation and erosion with the flat disk (thesis 2.2, docs/reference.md 2.2), equal
// to `vision::closing`: only in-image pixels take part. Twin: `gpu::morph::twin` (the same
// entry points on the CPU, same steps, same words).
//
// Erosion is computed as 255 - dilate(255 - I), exact for u8, which turns the erosion's 255
// border into the dilation's 0 border: every pass below is a dilation (a max).
//
// Two schemes, chosen per radius in `gpu::morph::Plan`:
// - The disk as a Minkowski sum of small factors (`vision::decompose::disk_decomposition`):
//   `combine` passes, each the max over a point set (a pair, a square's row or column line, or
//   several consecutive factors summed, up to 16 offsets), or a square's four tips. The passes
//   run on a padded region around the image (0 outside the image, margins as wide as the
//   whole sum reaches), so each intermediate is exact wherever a later pass reads it;
//   `transfer` moves images in and out of that region.
// - Otherwise the disk's chords with a sparse table per row: `chord_level` builds level k
//   (max over 2^k pixels) from level k - 1, `chords` takes each chord of the disk, clipped to
//   the image, as the max of two entries of one level: O(r) per pixel.
// `struct Params` comes from params.wgsl and `struct Step` from step.wgsl, both prepended to
// this source.

@group(0) @binding(0) var<uniform> step: Step;
@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read> sq: array<u32>;
@group(0) @binding(3) var<storage, read_write> dst: array<u32>;
@group(0) @binding(4) var<storage, read_write> levels: array<u32>;
@group(0) @binding(5) var<storage, read> half_widths: array<u32>;

// Words of one row a thread of `combine`, `transfer` and `chord_level` computes, one after the
// other (keep in sync with `gpu::morph::RUN`): fewer, longer threads cost less per word.
const RUN: u32 = 8u;

// Byte-wise maximum of two words of 4 pixels.
fn max4(a: u32, b: u32) -> u32 {
    // Per byte 0x80 + low7(a) - low7(b): no borrow crosses a byte; bit 7 is low7(a) >= low7(b).
    let x = (a | 0x80808080u) - (b & 0x7f7f7f7fu);
    let ge = ((a & ~b) | (~(a ^ b) & x)) & 0x80808080u;
    let m = (ge >> 7u) * 0xffu;
    return (a & m) | (b & ~m);
}

// The 4 pixels of `src` from column x (any alignment) of row y, relative to word `origin`.
fn read_src(origin: u32, stride: u32, x: i32, y: i32) -> u32 {
    let wi = u32(i32(origin) + y * i32(stride) + (x >> 2u));
    let sh = u32(x & 3) * 8u;
    let lo = src[wi];
    if sh == 0u {
        return lo;
    }
    return (lo >> sh) | (src[wi + 1u] << (32u - sh));
}

// dst = max(sq, src at each of the `count` offsets), on regions of the same geometry. A thread
// takes RUN consecutive words of a row, offset by offset: an unaligned offset reads RUN + 1
// words for the RUN results (each word read serves two neighbours). Reads past the region's
// last word stay in the row's apron or are results that are not stored.
@compute @workgroup_size(4, 64)
fn combine(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.y;
    let cw0 = gid.x * RUN;
    if r >= step.rows || cw0 >= step.cols {
        return;
    }
    let row = (gid.z + step.frame) * step.src_frame + step.src_base + r * step.src_stride;
    var v: array<u32, RUN>;
    for (var j = 0u; j < RUN; j++) {
        v[j] = sq[row + cw0 + j];
    }
    for (var i = 0u; i < step.count; i++) {
        let o = step.off[i / 2u];
        let d = select(o.xy, o.zw, (i & 1u) == 1u);
        let x = i32(4u * cw0) + d.x;
        let wi = u32(i32(row) + d.y * i32(step.src_stride) + (x >> 2u));
        let sh = u32(x & 3) * 8u;
        var lo = src[wi];
        for (var j = 0u; j < RUN; j++) {
            let hi = src[wi + j + 1u];
            var w = lo;
            if sh != 0u {
                w = (lo >> sh) | (hi << (32u - sh));
            }
            v[j] = max4(v[j], w);
            lo = hi;
        }
    }
    let out = (gid.z + step.frame) * step.dst_frame + step.dst_base + r * step.dst_stride + cw0;
    for (var j = 0u; j < RUN; j++) {
        if cw0 + j < step.cols {
            dst[out + j] = v[j];
        }
    }
}

// Writes every word of the destination region: the source image read at offset off[0].xy
// where the word holds image pixels (bytes past the image's last column 0), else 0; each pixel
// XOR `inv`.
@compute @workgroup_size(4, 64)
fn transfer(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.y;
    if r >= step.rows {
        return;
    }
    let end = min(step.cols, (gid.x + 1u) * RUN);
    for (var cw = gid.x * RUN; cw < end; cw++) {
        transfer_word((gid.z + step.frame), cw, r);
    }
}

fn transfer_word(z: u32, cw: u32, r: u32) {
    let px = i32(4u * cw) - i32(step.dst_x0);
    let py = i32(r) - i32(step.dst_y0);
    var v = 0u;
    if px >= 0 && py >= 0 && px < i32(step.width) && py < i32(step.height) {
        let origin = z * step.src_frame + step.src_base;
        v = read_src(origin, step.src_stride, i32(step.src_x0) + px + step.off[0].x, i32(step.src_y0) + py + step.off[0].y);
        v ^= step.inv * 0x01010101u;
        let valid = step.width - u32(px);
        if valid < 4u {
            v &= (1u << (8u * valid)) - 1u;
        }
    }
    dst[z * step.dst_frame + step.dst_base + r * step.dst_stride + cw] = v;
}

// Level k of the sparse table from level k - 1 (regions at src_base and dst_base of `levels`):
// max of the pixel and the one off[0].x = 2^(k-1) to its right; pixels past the row read 0.
@compute @workgroup_size(4, 64)
fn chord_level(@builtin(global_invocation_id) gid: vec3<u32>) {
    let r = gid.y;
    if r >= step.rows {
        return;
    }
    let end = min(step.cols, (gid.x + 1u) * RUN);
    for (var cw = gid.x * RUN; cw < end; cw++) {
        chord_level_word((gid.z + step.frame), cw, r);
    }
}

fn chord_level_word(z: u32, cw: u32, r: u32) {
    let row = z * step.src_frame + step.src_base + r * step.src_stride;
    let a = levels[row + cw];
    let x = 4u * cw + u32(step.off[0].x);
    let wi = x / 4u;
    let sh = (x % 4u) * 8u;
    var lo = 0u;
    var hi = 0u;
    if wi < step.cols {
        lo = levels[row + wi];
    }
    if wi + 1u < step.cols {
        hi = levels[row + wi + 1u];
    }
    var b = lo;
    if sh != 0u {
        b = (lo >> sh) | (hi << (32u - sh));
    }
    levels[z * step.src_frame + step.dst_base + r * step.src_stride + cw] = max4(a, b);
}

// Pixel x of row y of level k (`src_base` = words per level).
fn level_pixel(frame: u32, k: u32, y: u32, x: u32) -> u32 {
    let w = levels[frame + k * step.src_base + y * step.src_stride + x / 4u];
    return (w >> (8u * (x % 4u))) & 0xffu;
}

// The dilation with disk(count) from the sparse table: per pixel and chord row, the chord
// clipped to the image is the max of two level entries; each pixel XOR `inv`.
@compute @workgroup_size(16, 16)
fn chords(@builtin(global_invocation_id) gid: vec3<u32>) {
    let cw = gid.x;
    let y = gid.y;
    if cw >= step.cols || y >= step.rows {
        return;
    }
    let frame = (gid.z + step.frame) * step.src_frame;
    let r = i32(step.count);
    let h = i32(step.height);
    let w = i32(step.width);
    let dy0 = max(-r, -i32(y));
    let dy1 = min(r, h - 1 - i32(y));
    var word = 0u;
    for (var b = 0u; b < 4u; b++) {
        let x = i32(4u * cw + b);
        if x >= w {
            break;
        }
        var acc = 0u;
        for (var dy = dy0; dy <= dy1; dy++) {
            let hw = i32(half_widths[u32(dy + r)]);
            let a = max(x - hw, 0);
            let e = min(x + hw, w - 1);
            let k = firstLeadingBit(u32(e - a + 1));
            let yy = u32(i32(y) + dy);
            acc = max(acc, max(level_pixel(frame, k, yy, u32(a)), level_pixel(frame, k, yy, u32(e + 1 - (1 << k)))));
        }
        word |= (acc ^ step.inv) << (8u * b);
    }
    dst[(gid.z + step.frame) * step.dst_frame + step.dst_base + y * step.dst_stride + cw] = word;
}
