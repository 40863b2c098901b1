//! The parameter structs and constants shared by Rust and the shaders.
//!
//! `Params` and the constants mirror `shaders/params.wgsl` (prepended to every shader), `Step`
//! mirrors `struct Step` of `shaders/step.wgsl`; `gpu::naga_check` checks fields and constant
//! values against the WGSL with naga.

/// Uniform parameters of a frame size, one `u32` each (`struct Params` in `params.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuParams {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Words (4 pixels each) per row of the strided images.
    pub stride: u32,
    /// Words of one frame's strided image: frame `z` of a batch starts at `z * frame_words`.
    pub frame_words: u32,
    /// 0: the object is dark (`E <= t`), 1: light (`E > t`).
    pub polarity: u32,
    /// Workgroups per frame of the sum and histogram passes.
    pub groups: u32,
    /// Moment tiles per row.
    pub tiles_x: u32,
    /// Moment tiles per column.
    pub tiles_y: u32,
    /// Frame of the batch that workgroup layer 0 computes (`first_frame + z`).
    pub first_frame: u32,
}

impl GpuParams {
    /// Field names in declaration order, as the shaders spell them.
    pub const FIELDS: [&'static str; 9] = [
        "width",
        "height",
        "stride",
        "frame_words",
        "polarity",
        "groups",
        "tiles_x",
        "tiles_y",
        "first_frame",
    ];
}

/// Words handled by one workgroup of the sum and histogram passes.
pub const WORDS_PER_GROUP: u32 = 1024;
/// Entries of the gain table (`I + C` in `0..=510`).
pub const TABLE_LEN: u32 = 511;
/// Side of a moment tile in pixels.
pub const MOMENT_TILE: u32 = 16;
/// Moments per frame: every `m_pq` with `p + q <= 6`.
pub const MOMENT_COUNT: u32 = 28;
/// 32-bit words of one wide (128-bit) integer.
pub const WIDE_WORDS: u32 = 4;
/// Position of the status word in a frame's result record.
pub const RESULT_STATUS: u32 = 0;
/// Position of the threshold.
pub const RESULT_THRESHOLD: u32 = 1;
/// Position of the pixel sum (2 words, low first).
pub const RESULT_SUM: u32 = 2;
/// Position of the first moment.
pub const RESULT_MOMENTS: u32 = 4;
/// Words of a frame's result record: everything read back per frame.
pub const RESULT_WORDS: u32 = RESULT_MOMENTS + MOMENT_COUNT * WIDE_WORDS;
/// Status: the frame was processed.
pub const STATUS_OK: u32 = 0;
/// Status: the pixel sum is 0, the gain of eq. 2.7 is undefined.
pub const STATUS_ALL_BLACK: u32 = 1;
/// Status: the enhanced frame has one gray level (its level in the threshold word).
pub const STATUS_SINGLE_LEVEL: u32 = 2;

/// The constants above by their WGSL names, for the naga check.
#[cfg(test)]
pub const CONSTANTS: [(&str, u32); 15] = [
    ("WORDS_PER_GROUP", WORDS_PER_GROUP),
    ("TABLE_LEN", TABLE_LEN),
    ("MOMENT_TILE", MOMENT_TILE),
    ("MOMENT_COUNT", MOMENT_COUNT),
    ("WIDE_WORDS", WIDE_WORDS),
    ("RESULT_STATUS", RESULT_STATUS),
    ("RESULT_THRESHOLD", RESULT_THRESHOLD),
    ("RESULT_SUM", RESULT_SUM),
    ("RESULT_MOMENTS", RESULT_MOMENTS),
    ("RESULT_WORDS", RESULT_WORDS),
    ("STATUS_OK", STATUS_OK),
    ("STATUS_ALL_BLACK", STATUS_ALL_BLACK),
    ("STATUS_SINGLE_LEVEL", STATUS_SINGLE_LEVEL),
    ("GROUP_TILES", super::moments::GROUP_TILES),
    ("RUN", super::morph::RUN),
];

/// Uniform parameters of one morphology dispatch (`struct Step` in `step.wgsl`).
///
/// A "region" is a rectangle of whole words in a buffer holding one such rectangle per frame:
/// word `(cw, r)` of frame `z` is at `z * frame + base + r * stride + cw`. Offsets are pixels.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Step {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Words per row of the written region.
    pub cols: u32,
    /// Rows of the written region.
    pub rows: u32,
    /// Destination: first word of the region.
    pub dst_base: u32,
    /// Destination: words per buffer row.
    pub dst_stride: u32,
    /// Destination: words per frame.
    pub dst_frame: u32,
    /// Destination: column of the image's first pixel in the region (a multiple of 4).
    pub dst_x0: u32,
    /// Destination: row of the image's first row in the region.
    pub dst_y0: u32,
    /// Source: first word of the region.
    pub src_base: u32,
    /// Source: words per buffer row.
    pub src_stride: u32,
    /// Source: words per frame.
    pub src_frame: u32,
    /// Source: column of the image's first pixel in the region.
    pub src_x0: u32,
    /// Source: row of the image's first row in the region.
    pub src_y0: u32,
    /// `combine`: offsets used (1 to 16); `chords`: the disk radius.
    pub count: u32,
    /// `transfer`, `chords`: 0, or 0xff to invert every pixel (erosion as inverted dilation).
    pub inv: u32,
    /// Frame of the batch that workgroup layer 0 computes (`frame + z`).
    pub frame: u32,
    /// Padding to the 16-byte alignment of `off`.
    pub pad: [u32; 3],
    /// Offsets `(x, y)` in pixels of the reads, two per entry: `(x0, y0, x1, y1)`.
    pub off: [[i32; 4]; 8],
}

impl Step {
    /// Field names in declaration order, as `step.wgsl` spells them.
    pub const FIELDS: [&'static str; 21] = [
        "width",
        "height",
        "cols",
        "rows",
        "dst_base",
        "dst_stride",
        "dst_frame",
        "dst_x0",
        "dst_y0",
        "src_base",
        "src_stride",
        "src_frame",
        "src_x0",
        "src_y0",
        "count",
        "inv",
        "frame",
        "pad_a",
        "pad_b",
        "pad_c",
        "off",
    ];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_and_step_are_packed_words() {
        // WGSL lays out u32/i32 members at offsets 0, 4, ... with no padding.
        assert_eq!(
            std::mem::size_of::<GpuParams>(),
            4 * GpuParams::FIELDS.len()
        );
        assert_eq!(std::mem::size_of::<Step>(), 4 * 20 + 4 * 32);
        assert_eq!(std::mem::align_of::<GpuParams>(), 4);
        assert_eq!(RESULT_WORDS, 116);
    }
}
