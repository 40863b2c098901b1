// The uniform parameters every pass reads, one u32 each. Prepended to each shader's source by
// its dispatch file in `src/gpu/` (`concat!` with this file), so there is one copy.
// Keep in sync with `src/gpu/params.rs` (`Params`): same fields, same order, all u32;
// `tests/shaders.rs` checks the declaration against `Params::FIELDS`.
struct Params {
    width: u32,
    height: u32,
    // Words (4 pixels each) per row of the strided images.
    stride: u32,
    // Disk radius of the morphology pass that reads this buffer.
    radius: u32,
    threshold: u32,
    // 0: the object is dark (E <= t), 1: light (E > t).
    polarity: u32,
    // Workgroups of the sum and histogram passes (1024 words each).
    groups: u32,
    // Moment tiles (16x16 pixels) per row.
    tiles_x: u32,
}
