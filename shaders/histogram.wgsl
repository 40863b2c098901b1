// The 256-bin histogram of the enhanced frame (input of Otsu's method, eq. 2.8), equal to
// `vision::histogram`: counts in workgroup atomics, then one global atomic add per bin.
// Keep in sync with `src/gpu/params.rs` (`Params`): same fields, same order, all u32.
struct Params {
    width: u32,
    height: u32,
    // Words (4 pixels each) per row of the strided images.
    stride: u32,
    // Disk radius of the morphology pass that reads this copy of the struct.
    radius: u32,
    threshold: u32,
    // 0: the object is dark (E <= t), 1: light (E > t).
    polarity: u32,
    // Workgroups of the sum and histogram passes (1024 words each).
    groups: u32,
    // Moment tiles (16x16 pixels) per row.
    tiles_x: u32,
}

@group(0) @binding(0) var<uniform> params: Params;

@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read_write> hist: array<atomic<u32>, 256>;

// Keep in sync with `frame::WORDS_PER_GROUP`.
const WORDS_PER_GROUP: u32 = 1024u;

var<workgroup> local_hist: array<atomic<u32>, 256>;

@compute @workgroup_size(256)
fn histogram(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    atomicStore(&local_hist[lid], 0u);
    workgroupBarrier();
    let total = params.stride * params.height;
    for (var j = 0u; j < 4u; j++) {
        let k = wid.x * WORDS_PER_GROUP + j * 256u + lid;
        if k < total {
            let word = src[k];
            let x0 = 4u * (k % params.stride);
            for (var b = 0u; b < 4u; b++) {
                // Padding bytes past the row's end are not pixels.
                if x0 + b < params.width {
                    atomicAdd(&local_hist[(word >> (8u * b)) & 0xffu], 1u);
                }
            }
        }
    }
    workgroupBarrier();
    let c = atomicLoad(&local_hist[lid]);
    if c > 0u {
        atomicAdd(&hist[lid], c);
    }
}
