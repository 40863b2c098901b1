// Frame layout: the upload is the frame's raw bytes (4 pixels per u32, rows back to back); the
// other passes use rows padded to whole words, so a thread writes one word of one row.
// `struct Params` comes from params.wgsl, prepended to this source.

@group(0) @binding(0) var<uniform> params: Params;

@group(0) @binding(1) var<storage, read> raw: array<u32>;
@group(0) @binding(2) var<storage, read_write> dst: array<u32>;

@compute @workgroup_size(16, 16)
fn unpack(@builtin(global_invocation_id) gid: vec3<u32>) {
    let xw = gid.x;
    let y = gid.y;
    if xw >= params.stride || y >= params.height {
        return;
    }
    // Frame z's bytes start at word z * ceil(width * height / 4) of the upload.
    let raw_base = (gid.z + params.first_frame) * ((params.width * params.height + 3u) / 4u);
    var word = 0u;
    for (var b = 0u; b < 4u; b++) {
        let x = 4u * xw + b;
        // Padding bytes stay 0 so the pixel sum can read whole words.
        if x < params.width {
            let j = y * params.width + x;
            word |= ((raw[raw_base + j / 4u] >> (8u * (j % 4u))) & 0xffu) << (8u * b);
        }
    }
    dst[(gid.z + params.first_frame) * params.frame_words + y * params.stride + xw] = word;
}
