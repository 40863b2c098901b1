// The brightness gain of eq. 2.7 in exact integers (docs/reference.md 2.3), equal to `vision::gain`:
// E = table[I + C], table[v] = min(255, floor((2*255*N*v + S) / (2*S))).
// 64-bit quantities are vec2<u32>(low, high) words: the shaders use 32-bit integers only.
// `struct Params` and the constants come from params.wgsl, prepended to this source.

@group(0) @binding(0) var<uniform> params: Params;

@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read> closed: array<u32>;
@group(0) @binding(3) var<storage, read_write> partials: array<u32>;
@group(0) @binding(4) var<storage, read_write> table: array<u32>;
@group(0) @binding(5) var<storage, read_write> dst: array<u32>;
@group(0) @binding(6) var<storage, read_write> results: array<u32>;

// A workgroup sums WORDS_PER_GROUP words: 4096 pixels * 255 < 2^20, so a u32 partial cannot
// overflow. Frame z of a batch is workgroup row z (the sum, the table) or z (the apply).

var<workgroup> group_sum: atomic<u32>;

fn byte_sum(w: u32) -> u32 {
    return (w & 0xffu) + ((w >> 8u) & 0xffu) + ((w >> 16u) & 0xffu) + (w >> 24u);
}

// Partial pixel sums S (padding bytes are 0).
@compute @workgroup_size(256)
fn sum(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    if lid == 0u {
        atomicStore(&group_sum, 0u);
    }
    workgroupBarrier();
    let total = params.frame_words;
    let frame = (wid.z + params.first_frame) * params.frame_words;
    var s = 0u;
    for (var j = 0u; j < 4u; j++) {
        let k = wid.x * WORDS_PER_GROUP + j * 256u + lid;
        if k < total {
            s += byte_sum(src[frame + k]);
        }
    }
    atomicAdd(&group_sum, s);
    workgroupBarrier();
    if lid == 0u {
        partials[(wid.z + params.first_frame) * params.groups + wid.x] = atomicLoad(&group_sum);
    }
}

fn add64(a: vec2<u32>, b: vec2<u32>) -> vec2<u32> {
    let lo = a.x + b.x;
    return vec2<u32>(lo, a.y + b.y + select(0u, 1u, lo < a.x));
}

// mul32 (the full 32x32 -> 64-bit product) comes from shaders/wide.wgsl.
// a * e for products known to be below 2^64.
fn mul64x32(a: vec2<u32>, e: u32) -> vec2<u32> {
    let m = mul32(a.x, e);
    return vec2<u32>(m.x, m.y + a.y * e);
}

fn le64(a: vec2<u32>, b: vec2<u32>) -> bool {
    return a.y < b.y || (a.y == b.y && a.x <= b.x);
}

var<workgroup> red_lo: array<u32, 256>;
var<workgroup> red_hi: array<u32, 256>;

// One workgroup per frame: S from the partials (also written to the frame's result record),
// then the 511 entries. With N < 2^32 and S < 2^40 every quantity (510 * 510 * N + S, 255 * 2S)
// is below 2^64.
@compute @workgroup_size(256)
fn build_table(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let z = (wid.z + params.first_frame);
    var s = vec2<u32>(0u, 0u);
    for (var k = lid; k < params.groups; k += 256u) {
        s = add64(s, vec2<u32>(partials[z * params.groups + k], 0u));
    }
    red_lo[lid] = s.x;
    red_hi[lid] = s.y;
    workgroupBarrier();
    for (var span = 128u; span > 0u; span >>= 1u) {
        if lid < span {
            let t = add64(vec2<u32>(red_lo[lid], red_hi[lid]), vec2<u32>(red_lo[lid + span], red_hi[lid + span]));
            red_lo[lid] = t.x;
            red_hi[lid] = t.y;
        }
        workgroupBarrier();
    }
    let total = vec2<u32>(red_lo[0], red_hi[0]);
    if lid == 0u {
        results[z * RESULT_WORDS + RESULT_SUM] = total.x;
        results[z * RESULT_WORDS + RESULT_SUM + 1u] = total.y;
    }
    let two_s = add64(total, total);
    let n = params.width * params.height;
    for (var v = lid; v < TABLE_LEN; v += 256u) {
        let x = add64(mul32(510u * v, n), total);
        // Largest e in 0..=255 with e * 2S <= x, i.e. min(255, floor(x / 2S)), bit by bit.
        var e = 0u;
        for (var bit = 128u; bit > 0u; bit >>= 1u) {
            if le64(mul64x32(two_s, e | bit), x) {
                e |= bit;
            }
        }
        table[z * TABLE_LEN + v] = e;
    }
}

@compute @workgroup_size(16, 16)
fn apply(@builtin(global_invocation_id) gid: vec3<u32>) {
    let xw = gid.x;
    let y = gid.y;
    if xw >= params.stride || y >= params.height {
        return;
    }
    let k = (gid.z + params.first_frame) * params.frame_words + y * params.stride + xw;
    let i = src[k];
    let c = closed[k];
    let t = (gid.z + params.first_frame) * TABLE_LEN;
    var word = 0u;
    for (var b = 0u; b < 4u; b++) {
        if 4u * xw + b < params.width {
            let v = ((i >> (8u * b)) & 0xffu) + ((c >> (8u * b)) & 0xffu);
            word |= table[t + v] << (8u * b);
        }
    }
    dst[k] = word;
}
