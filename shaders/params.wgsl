// The uniform parameters of a frame size and the constants every pass shares. Prepended to each
// shader's source by its dispatch file in `src/gpu/` (`concat!` with this file), so there is one
// copy. Keep in sync with `src/gpu/params.rs` (`Params` and the constants of the same names):
// same fields, same order, all u32; `tests/shaders.rs` checks both with naga.
struct Params {
    width: u32,
    height: u32,
    // Words (4 pixels each) per row of the strided images.
    stride: u32,
    // Words of one frame's strided image (stride * height): frame z of a batch starts at
    // z * frame_words.
    frame_words: u32,
    // 0: the object is dark (E <= t), 1: light (E > t).
    polarity: u32,
    // Workgroups per frame of the sum and histogram passes (WORDS_PER_GROUP words each).
    groups: u32,
    // Moment tiles (MOMENT_TILE pixels square) per row and per column.
    tiles_x: u32,
    tiles_y: u32,
    // Frame of the batch that workgroup layer 0 computes: frame = first_frame + z.
    first_frame: u32,
}

// Words handled by one workgroup of the sum and histogram passes.
const WORDS_PER_GROUP: u32 = 1024u;
// Entries of the gain table (I + C in 0..=510).
const TABLE_LEN: u32 = 511u;
// Side of a moment tile in pixels.
const MOMENT_TILE: u32 = 16u;
// Moments per frame: every m_pq with p + q <= 6.
const MOMENT_COUNT: u32 = 28u;
// 32-bit words of one wide (128-bit) integer, least significant first.
const WIDE_WORDS: u32 = 4u;
// A frame's result record: status, threshold, pixel sum (2 words), then the 28 moments in the
// order p = 0..6, q = 0..6-p, WIDE_WORDS words each.
const RESULT_STATUS: u32 = 0u;
const RESULT_THRESHOLD: u32 = 1u;
const RESULT_SUM: u32 = 2u;
const RESULT_MOMENTS: u32 = 4u;
const RESULT_WORDS: u32 = 116u;
// Values of the status word.
const STATUS_OK: u32 = 0u;
const STATUS_ALL_BLACK: u32 = 1u;
const STATUS_SINGLE_LEVEL: u32 = 2u;
