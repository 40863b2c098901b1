// Binarization with Otsu's threshold (docs/reference.md 2.5), equal to `vision::binarize`:
// 255 where the pixel is object (E <= t for a dark object, E > t for a light one), else 0.
// The speckle opening that follows reuses morph.wgsl on this mask.
// `struct Params` and the constants come from params.wgsl, prepended to this source.

@group(0) @binding(0) var<uniform> params: Params;

@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read_write> dst: array<u32>;
// The frames' result records, with the threshold the Otsu pass chose.
@group(0) @binding(3) var<storage, read> results: array<u32>;

@compute @workgroup_size(16, 16)
fn binarize(@builtin(global_invocation_id) gid: vec3<u32>) {
    let xw = gid.x;
    let y = gid.y;
    if xw >= params.stride || y >= params.height {
        return;
    }
    let k = (gid.z + params.first_frame) * params.frame_words + y * params.stride + xw;
    let e = src[k];
    let threshold = results[(gid.z + params.first_frame) * RESULT_WORDS + RESULT_THRESHOLD];
    var word = 0u;
    for (var b = 0u; b < 4u; b++) {
        if 4u * xw + b < params.width {
            let dark = ((e >> (8u * b)) & 0xffu) <= threshold;
            if dark == (params.polarity == 0u) {
                word |= 0xffu << (8u * b);
            }
        }
    }
    dst[k] = word;
}
