// Raw moments of the mask (thesis eq. 3.1, REFERENCE.md 3) per 16x16 tile, in tile-local
// coordinates (u', v') in 0..16: s_pq = sum over object pixels of u'^p v'^q for p + q <= 6, the
// 28 values in the order p = 0..6, q = 0..6-p. The CPU shifts each tile to its origin exactly in
// u128 (`moments::combine`).
//
// Why u32 cannot overflow: s_pq <= (sum_{i<16} i^p) * (sum_{j<16} j^q), whose largest value over
// p + q <= 6 is 16 * sum_{i<16} i^6 = 487,726,720 < 2^32 (checked by
// `moments::tests::tile_sums_fit_u32`); every partial sum below is bounded by it too.
// `struct Params` comes from params.wgsl, prepended to this source.

@group(0) @binding(0) var<uniform> params: Params;

@group(0) @binding(1) var<storage, read> mask: array<u32>;
@group(0) @binding(2) var<storage, read_write> tiles: array<u32>;

const TILE: u32 = 16u;
const NM: u32 = 28u;

// 16 tiles of one tile row per workgroup: thread (x, y) sums row x of tile y.
var<workgroup> acc: array<atomic<u32>, 448>;

@compute @workgroup_size(16, 16)
fn moments(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let lin = lid.y * 16u + lid.x;
    atomicStore(&acc[lin], 0u);
    if lin + 256u < 16u * NM {
        atomicStore(&acc[lin + 256u], 0u);
    }
    workgroupBarrier();
    let tx = wid.x * 16u + lid.y;
    let vl = lid.x;
    let v = wid.y * TILE + vl;
    if tx < params.tiles_x && v < params.height {
        // Power sums of the row, s[p] = sum of u'^p over its object pixels.
        var s = array<u32, 7>(0u, 0u, 0u, 0u, 0u, 0u, 0u);
        for (var i = 0u; i < TILE; i++) {
            let u = tx * TILE + i;
            if u < params.width && ((mask[v * params.stride + u / 4u] >> (8u * (u % 4u))) & 0xffu) != 0u {
                var pw = 1u;
                for (var p = 0u; p < 7u; p++) {
                    s[p] += pw;
                    pw *= i;
                }
            }
        }
        if s[0] > 0u {
            var k = 0u;
            for (var p = 0u; p < 7u; p++) {
                var vq = 1u;
                for (var q = 0u; q < 7u - p; q++) {
                    atomicAdd(&acc[lid.y * NM + k], s[p] * vq);
                    vq *= vl;
                    k++;
                }
            }
        }
    }
    workgroupBarrier();
    for (var e = lin; e < 16u * NM; e += 256u) {
        let t = wid.x * 16u + e / NM;
        if t < params.tiles_x {
            tiles[(wid.y * params.tiles_x + t) * NM + e % NM] = atomicLoad(&acc[e]);
        }
    }
}
