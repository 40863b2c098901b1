// The 256-bin histogram of the enhanced frame (input of Otsu's method, eq. 2.8), equal to
// `vision::histogram`: counts in workgroup atomics, then one global atomic add per bin.
// `struct Params` and the constants come from params.wgsl, prepended to this source.

@group(0) @binding(0) var<uniform> params: Params;

@group(0) @binding(1) var<storage, read> src: array<u32>;
// 256 bins per frame of the batch.
@group(0) @binding(2) var<storage, read_write> hist: array<atomic<u32>>;

var<workgroup> local_hist: array<atomic<u32>, 256>;

@compute @workgroup_size(256)
fn histogram(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    atomicStore(&local_hist[lid], 0u);
    workgroupBarrier();
    let total = params.frame_words;
    let frame = (wid.z + params.first_frame) * params.frame_words;
    for (var j = 0u; j < 4u; j++) {
        let k = wid.x * WORDS_PER_GROUP + j * 256u + lid;
        if k < total {
            let word = src[frame + k];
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
        atomicAdd(&hist[(wid.z + params.first_frame) * 256u + lid], c);
    }
}
