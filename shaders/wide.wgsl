// Unsigned integers wider than 32 bits as arrays of 32-bit words, least significant first: the
// shaders use 32-bit integers only. Twin: `src/gpu/wide.rs` (same functions, same steps).
// Prepended (after params.wgsl) to the shaders that need it.

// Full 32x32 -> 64-bit product from 16-bit halves, as (low, high).
fn mul32(a: u32, b: u32) -> vec2<u32> {
    let a0 = a & 0xffffu;
    let a1 = a >> 16u;
    let b0 = b & 0xffffu;
    let b1 = b >> 16u;
    let p00 = a0 * b0;
    let p01 = a0 * b1;
    let p10 = a1 * b0;
    let mid = p01 + p10;
    let mid_carry = select(0u, 0x10000u, mid < p01);
    let lo = p00 + (mid << 16u);
    let lo_carry = select(0u, 1u, lo < p00);
    return vec2<u32>(lo, a1 * b1 + (mid >> 16u) + mid_carry + lo_carry);
}

// a + b for 4-word numbers (modulo 2^128).
fn add4(a: array<u32, 4>, b: array<u32, 4>) -> array<u32, 4> {
    var out: array<u32, 4>;
    var carry = 0u;
    for (var k = 0u; k < 4u; k++) {
        let s = a[k] + b[k];
        let c1 = select(0u, 1u, s < a[k]);
        let t = s + carry;
        let c2 = select(0u, 1u, t < s);
        out[k] = t;
        carry = c1 + c2;
    }
    return out;
}

// a * m for a 4-word number and a 32-bit factor (modulo 2^128).
fn mul4(a: array<u32, 4>, m: u32) -> array<u32, 4> {
    var out: array<u32, 4>;
    var carry = 0u;
    for (var k = 0u; k < 4u; k++) {
        let p = mul32(a[k], m);
        let lo = p.x + carry;
        out[k] = lo;
        carry = p.y + select(0u, 1u, lo < p.x);
    }
    return out;
}

// Full product of a 6-word and a 2-word number (8 words).
fn mul6x2(a: array<u32, 6>, b: vec2<u32>) -> array<u32, 8> {
    var out: array<u32, 8>;
    for (var j = 0u; j < 2u; j++) {
        var carry = 0u;
        for (var i = 0u; i < 6u; i++) {
            let p = mul32(a[i], b[j]);
            // out[i + j] + p + carry < 2^64: no loss.
            let s0 = out[i + j] + p.x;
            let c0 = select(0u, 1u, s0 < p.x);
            let s1 = s0 + carry;
            let c1 = select(0u, 1u, s1 < s0);
            out[i + j] = s1;
            carry = p.y + c0 + c1;
        }
        out[j + 6u] = carry;
    }
    return out;
}

// a > b for 8-word numbers.
fn gt8(a: array<u32, 8>, b: array<u32, 8>) -> bool {
    for (var k = 7; k >= 0; k--) {
        if a[k] != b[k] {
            return a[k] > b[k];
        }
    }
    return false;
}
