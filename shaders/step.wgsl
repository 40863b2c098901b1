// The uniform parameters of one morphology dispatch, shared by morph.wgsl and the sweep
// shaders of `gpu::sweep` (prepended to both).
// Keep in sync with `gpu::params::Step` (same fields, same order, all 32-bit).
struct Step {
    width: u32,
    height: u32,
    cols: u32,
    rows: u32,
    dst_base: u32,
    dst_stride: u32,
    dst_frame: u32,
    dst_x0: u32,
    dst_y0: u32,
    src_base: u32,
    src_stride: u32,
    src_frame: u32,
    src_x0: u32,
    src_y0: u32,
    count: u32,
    inv: u32,
    // Frame of the batch that workgroup layer 0 computes (the others follow).
    frame: u32,
    pad_a: u32,
    pad_b: u32,
    pad_c: u32,
    // Offsets (x, y) in pixels, two per entry: (x0, y0, x1, y1).
    off: array<vec4<i32>, 8>,
}
