// Raw moments of the mask (thesis eq. 3.1, docs/reference.md 3), reduced on the GPU to one exact
// set of 28 wide integers per frame. Twin: `gpu::moments::moments_group` (same steps on the CPU).
// `struct Params` and the constants come from params.wgsl, the wide arithmetic from wide.wgsl,
// both prepended to this source.
//
// A workgroup takes 16 tiles of MOMENT_TILE x MOMENT_TILE pixels of one tile row of frame z,
// one thread per tile:
// 1. per tile, s_kl = sum over object pixels of u'^k v'^l in tile-local coordinates (u', v') in
//    0..16, in u32, row by row in registers (the row's power sums r_k = sum u'^k, then
//    s_kl += r_k v'^l): s_kl <= (sum_{i<16} i^k)(sum_{j<16} j^l) <= 487,726,720 < 2^32
//    (checked by `moments::tests::tile_sums_fit_u32`), and every partial sum is below it;
// 2. per tile and (p, l), the shift to the frame's column origin x0 = 16 tx:
//    a_pl = sum_k C(p,k) x0^(p-k) s_kl (Horner in x0), in 4 words;
// 3. a_pl summed over the workgroup's tiles;
// 4. per (p, q), the shift to the row origin y0 = 16 ty: m_pq = sum_l C(q,l) y0^(q-l) a_pl,
//    added into the frame's record with 32-bit atomics and carries (exact, any order).
// Every intermediate is a sum of non-negative terms of m_pq, and m_pq < 2^127 for frames of
// sides up to vision::MAX_SIDE, so 4 words never wrap.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> mask: array<u32>;
@group(0) @binding(2) var<storage, read_write> results: array<atomic<u32>>;

const GROUP_TILES: u32 = 16u;

var<workgroup> acc: array<u32, 448>;
var<workgroup> part: array<array<u32, 4>, 448>;
var<workgroup> row: array<array<u32, 4>, 28>;

// Position of m_pq among the 28 (order p = 0..6, q = 0..6-p).
fn moment_index(p: u32, q: u32) -> u32 {
    return p * 7u - p * (p - 1u) / 2u + q;
}

// The (p, q) of position e.
fn moment_pq(e: u32) -> vec2<u32> {
    var p = 0u;
    var start = 0u;
    while start + 7u - p <= e {
        start += 7u - p;
        p++;
    }
    return vec2<u32>(p, e - start);
}

fn binomial(n: u32, k: u32) -> u32 {
    var c = 1u;
    for (var i = 0u; i < k; i++) {
        c = c * (n - i) / (i + 1u);
    }
    return c;
}

fn atomic_add_wide(base: u32, v: array<u32, 4>) {
    var carry = 0u;
    for (var k = 0u; k < 4u; k++) {
        var next = 0u;
        if v[k] != 0u {
            let old = atomicAdd(&results[base + k], v[k]);
            next += select(0u, 1u, old + v[k] < old);
        }
        if carry != 0u {
            let old = atomicAdd(&results[base + k], carry);
            next += select(0u, 1u, old + carry < old);
        }
        carry = next;
    }
}

// Stores s_kl for k = 0..=6 - l of a tile from its two vectors over k.
fn put_sums(base: u32, l: u32, a: vec4<u32>, b: vec4<u32>) {
    for (var k = 0u; k + l <= 6u; k++) {
        acc[base + moment_index(k, l)] = select(b[k & 3u], a[k & 3u], k < 4u);
    }
}

@compute @workgroup_size(16)
fn moments(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lin: u32) {
    let z = (wid.z + params.first_frame);
    // 1. Thread t sums tile t of the group, row by row, in vectors over k (no private arrays,
    // which a software adapter would keep in memory): r{a,b} = (r_0..r_3), (r_4..r_6, 0) of
    // the row, s{l}{a,b} = s_kl for k = 0..3, 4..7 (those with k + l <= 6 are moments).
    let tx = wid.x * GROUP_TILES + lin;
    var s0a = vec4<u32>(); var s0b = vec4<u32>();
    var s1a = vec4<u32>(); var s1b = vec4<u32>();
    var s2a = vec4<u32>(); var s2b = vec4<u32>();
    var s3a = vec4<u32>(); var s3b = vec4<u32>();
    var s4a = vec4<u32>(); var s4b = vec4<u32>();
    var s5a = vec4<u32>(); var s5b = vec4<u32>();
    var s6a = vec4<u32>(); var s6b = vec4<u32>();
    if tx < params.tiles_x {
        let words = MOMENT_TILE / 4u;
        for (var vl = 0u; vl < MOMENT_TILE; vl++) {
            let v = wid.y * MOMENT_TILE + vl;
            if v >= params.height {
                break;
            }
            let row_base = z * params.frame_words + v * params.stride;
            var ra = vec4<u32>();
            var rb = vec4<u32>();
            for (var w = 0u; w < words; w++) {
                let cw = tx * words + w;
                if cw >= params.stride {
                    break;
                }
                let word = mask[row_base + cw];
                if word == 0u {
                    continue;
                }
                for (var b = 0u; b < 4u; b++) {
                    let on = select(0u, 1u, 4u * cw + b < params.width && ((word >> (8u * b)) & 0xffu) != 0u);
                    let i = 4u * w + b;
                    let i2 = i * i;
                    let i3 = i2 * i;
                    ra += on * vec4<u32>(1u, i, i2, i3);
                    rb += on * vec4<u32>(i2 * i2, i2 * i3, i3 * i3, 0u);
                }
            }
            if ra.x > 0u {
                let v2 = vl * vl;
                let v3 = v2 * vl;
                s0a += ra; s0b += rb;
                s1a += ra * vl; s1b += rb * vl;
                s2a += ra * v2; s2b += rb * v2;
                s3a += ra * v3; s3b += rb * v3;
                s4a += ra * (v2 * v2); s4b += rb * (v2 * v2);
                s5a += ra * (v2 * v3); s5b += rb * (v2 * v3);
                s6a += ra * (v3 * v3); s6b += rb * (v3 * v3);
            }
        }
    }
    let base = lin * MOMENT_COUNT;
    put_sums(base, 0u, s0a, s0b);
    put_sums(base, 1u, s1a, s1b);
    put_sums(base, 2u, s2a, s2b);
    put_sums(base, 3u, s3a, s3b);
    put_sums(base, 4u, s4a, s4b);
    put_sums(base, 5u, s5a, s5b);
    put_sums(base, 6u, s6a, s6b);
    workgroupBarrier();
    // 2. Shift each tile to its column origin.
    for (var idx = lin; idx < GROUP_TILES * MOMENT_COUNT; idx += GROUP_TILES) {
        let t = idx / MOMENT_COUNT;
        let pl = moment_pq(idx % MOMENT_COUNT);
        var a = array<u32, 4>(0u, 0u, 0u, 0u);
        if acc[t * MOMENT_COUNT] > 0u {
            let x0 = (wid.x * GROUP_TILES + t) * MOMENT_TILE;
            for (var k = 0u; k <= pl.x; k++) {
                let c = mul32(binomial(pl.x, k), acc[t * MOMENT_COUNT + moment_index(k, pl.y)]);
                a = add4(mul4(a, x0), array<u32, 4>(c.x, c.y, 0u, 0u));
            }
        }
        part[idx] = a;
    }
    workgroupBarrier();
    // 3. Sum over the group's tiles.
    for (var e = lin; e < MOMENT_COUNT; e += GROUP_TILES) {
        var a = array<u32, 4>(0u, 0u, 0u, 0u);
        for (var t = 0u; t < GROUP_TILES; t++) {
            a = add4(a, part[t * MOMENT_COUNT + e]);
        }
        row[e] = a;
    }
    workgroupBarrier();
    // 4. Shift to the row origin and add into the frame's record.
    for (var e = lin; e < MOMENT_COUNT; e += GROUP_TILES) {
        let pq = moment_pq(e);
        let y0 = wid.y * MOMENT_TILE;
        var m = array<u32, 4>(0u, 0u, 0u, 0u);
        for (var l = 0u; l <= pq.y; l++) {
            m = add4(mul4(m, y0), mul4(row[moment_index(pq.x, l)], binomial(pq.y, l)));
        }
        if (m[0] | m[1] | m[2] | m[3]) != 0u {
            atomic_add_wide(z * RESULT_WORDS + RESULT_MOMENTS + e * WIDE_WORDS, m);
        }
    }
}
