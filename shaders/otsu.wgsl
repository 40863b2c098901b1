// Otsu's threshold (eq. 2.8/2.9, docs/reference.md 2.4) in one workgroup per frame, with the
// same exact choice as `vision::otsu_threshold`: the t in 0..=254 maximising
// (S_T n0 - N s0)^2 / (n0 n1), compared between candidates as num_a * den_b > num_b * den_a in
// multi-word integers, ties to the smallest t. Twin: `gpu::otsu::otsu_scan` (same steps on the
// CPU). `struct Params` and the constants come from params.wgsl, the wide arithmetic from
// wide.wgsl, both prepended to this source.
//
// Sizes: N < 2^32 (`FrameDims::check`), so n0, n1 < 2^32, s0, S_T < 2^40 (2 words),
// |S_T n0 - N s0| < 2^72 (3 words), num < 2^144 (6 words), den < 2^64 (2 words) and the
// cross products < 2^208 (8 words).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> hist: array<u32>;
@group(0) @binding(2) var<storage, read_write> results: array<u32>;

var<workgroup> scan_n: array<u32, 256>;
var<workgroup> scan_lo: array<u32, 256>;
var<workgroup> scan_hi: array<u32, 256>;
var<workgroup> cand_num: array<array<u32, 6>, 256>;
var<workgroup> cand_den: array<vec2<u32>, 256>;
// Candidate threshold, or 256 where the candidate is invalid (a class is empty, or t = 255).
var<workgroup> cand_t: array<u32, 256>;
var<workgroup> occupied: atomic<u32>;
var<workgroup> first_level: atomic<u32>;

fn add64(a: vec2<u32>, b: vec2<u32>) -> vec2<u32> {
    let lo = a.x + b.x;
    return vec2<u32>(lo, a.y + b.y + select(0u, 1u, lo < a.x));
}

// A 2-word number times a 32-bit one (3 words).
fn mul2x1(a: vec2<u32>, b: u32) -> array<u32, 3> {
    let lo = mul32(a.x, b);
    let hi = mul32(a.y, b);
    let mid = lo.y + hi.x;
    return array<u32, 3>(lo.x, mid, hi.y + select(0u, 1u, mid < lo.y));
}

// |a - b| for 3-word numbers.
fn absdiff3(a: array<u32, 3>, b: array<u32, 3>) -> array<u32, 3> {
    var x = a;
    var y = b;
    for (var k = 2; k >= 0; k--) {
        if a[k] != b[k] {
            if a[k] < b[k] {
                x = b;
                y = a;
            }
            break;
        }
    }
    var out: array<u32, 3>;
    var borrow = 0u;
    for (var k = 0u; k < 3u; k++) {
        let d = x[k] - y[k];
        let b1 = select(0u, 1u, x[k] < y[k]);
        let e = d - borrow;
        let b2 = select(0u, 1u, d < borrow);
        out[k] = e;
        borrow = b1 + b2;
    }
    return out;
}

// Square of a 3-word number (6 words).
fn square3(a: array<u32, 3>) -> array<u32, 6> {
    var out: array<u32, 6>;
    for (var j = 0u; j < 3u; j++) {
        var carry = 0u;
        for (var i = 0u; i < 3u; i++) {
            let p = mul32(a[i], a[j]);
            let s0 = out[i + j] + p.x;
            let c0 = select(0u, 1u, s0 < p.x);
            let s1 = s0 + carry;
            let c1 = select(0u, 1u, s1 < s0);
            out[i + j] = s1;
            carry = p.y + c0 + c1;
        }
        out[j + 3u] = carry;
    }
    return out;
}

// Whether candidate b beats candidate a: valid, and a larger variance, or an equal one at a
// smaller t.
fn beats(a: u32, b: u32) -> bool {
    if cand_t[b] > 255u {
        return false;
    }
    if cand_t[a] > 255u {
        return true;
    }
    let lhs = mul6x2(cand_num[b], cand_den[a]);
    let rhs = mul6x2(cand_num[a], cand_den[b]);
    if gt8(lhs, rhs) {
        return true;
    }
    return !gt8(rhs, lhs) && cand_t[b] < cand_t[a];
}

@compute @workgroup_size(256)
fn otsu(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) t: u32) {
    let z = wid.z + params.first_frame;
    let c = hist[z * 256u + t];
    if t == 0u {
        atomicStore(&occupied, 0u);
        atomicStore(&first_level, 256u);
    }
    // Inclusive prefix sums n0(t) = sum c_i, s0(t) = sum i c_i (Hillis-Steele).
    scan_n[t] = c;
    let sc = mul32(c, t);
    scan_lo[t] = sc.x;
    scan_hi[t] = sc.y;
    workgroupBarrier();
    if c > 0u {
        atomicAdd(&occupied, 1u);
        atomicMin(&first_level, t);
    }
    for (var span = 1u; span < 256u; span <<= 1u) {
        var n = scan_n[t];
        var s = vec2<u32>(scan_lo[t], scan_hi[t]);
        if t >= span {
            n += scan_n[t - span];
            s = add64(s, vec2<u32>(scan_lo[t - span], scan_hi[t - span]));
        }
        workgroupBarrier();
        scan_n[t] = n;
        scan_lo[t] = s.x;
        scan_hi[t] = s.y;
        workgroupBarrier();
    }
    let n0 = scan_n[t];
    let s0 = vec2<u32>(scan_lo[t], scan_hi[t]);
    let n_total = scan_n[255];
    let s_total = vec2<u32>(scan_lo[255], scan_hi[255]);
    let n1 = n_total - n0;
    cand_t[t] = 256u;
    if t < 255u && n0 > 0u && n1 > 0u {
        let diff = absdiff3(mul2x1(s_total, n0), mul2x1(s0, n_total));
        cand_num[t] = square3(diff);
        cand_den[t] = mul32(n0, n1);
        cand_t[t] = t;
    }
    workgroupBarrier();
    for (var span = 128u; span > 0u; span >>= 1u) {
        if t < span && beats(t, t + span) {
            cand_num[t] = cand_num[t + span];
            cand_den[t] = cand_den[t + span];
            cand_t[t] = cand_t[t + span];
        }
        workgroupBarrier();
    }
    if t == 0u {
        let r = z * RESULT_WORDS;
        let occ = atomicLoad(&occupied);
        if results[r + RESULT_SUM] == 0u && results[r + RESULT_SUM + 1u] == 0u {
            // The gain of eq. 2.7 is undefined: the reference stops before Otsu.
            results[r + RESULT_STATUS] = STATUS_ALL_BLACK;
        } else if occ < 2u {
            results[r + RESULT_STATUS] = STATUS_SINGLE_LEVEL;
            results[r + RESULT_THRESHOLD] = select(0u, atomicLoad(&first_level), occ == 1u);
        } else {
            results[r + RESULT_STATUS] = STATUS_OK;
            results[r + RESULT_THRESHOLD] = cand_t[0];
        }
    }
}
