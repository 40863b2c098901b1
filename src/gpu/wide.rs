//! CPU twin of `shaders/wide.wgsl`: unsigned integers wider than 32 bits as arrays of 32-bit
//! words, least significant first, with the same functions and the same steps as the shaders,
//! so the CPU twins of the Otsu scan and the moment reduction compute exactly what the GPU does.

/// Full 32x32 -> 64-bit product from 16-bit halves, as `(low, high)`.
#[cfg(test)]
pub fn mul32(a: u32, b: u32) -> (u32, u32) {
    let (a0, a1) = (a & 0xffff, a >> 16);
    let (b0, b1) = (b & 0xffff, b >> 16);
    let p00 = a0 * b0;
    let p01 = a0 * b1;
    let p10 = a1 * b0;
    let mid = p01.wrapping_add(p10);
    let mid_carry = if mid < p01 { 0x10000 } else { 0 };
    let lo = p00.wrapping_add(mid << 16);
    let lo_carry = u32::from(lo < p00);
    (
        lo,
        (a1 * b1)
            .wrapping_add(mid >> 16)
            .wrapping_add(mid_carry)
            .wrapping_add(lo_carry),
    )
}

/// `a + b` for 4-word numbers (modulo 2^128).
#[cfg(test)]
pub fn add4(a: [u32; 4], b: [u32; 4]) -> [u32; 4] {
    let mut out = [0u32; 4];
    let mut carry = 0u32;
    for k in 0..4 {
        let s = a[k].wrapping_add(b[k]);
        let c1 = u32::from(s < a[k]);
        let t = s.wrapping_add(carry);
        let c2 = u32::from(t < s);
        out[k] = t;
        carry = c1 + c2;
    }
    out
}

/// `a * m` for a 4-word number and a 32-bit factor (modulo 2^128).
#[cfg(test)]
pub fn mul4(a: [u32; 4], m: u32) -> [u32; 4] {
    let mut out = [0u32; 4];
    let mut carry = 0u32;
    for k in 0..4 {
        let (plo, phi) = mul32(a[k], m);
        let lo = plo.wrapping_add(carry);
        out[k] = lo;
        carry = phi.wrapping_add(u32::from(lo < plo));
    }
    out
}

/// Full product of a 6-word and a 2-word number (8 words).
#[cfg(test)]
pub fn mul6x2(a: [u32; 6], b: (u32, u32)) -> [u32; 8] {
    let mut out = [0u32; 8];
    for (j, bj) in [b.0, b.1].into_iter().enumerate() {
        let mut carry = 0u32;
        for i in 0..6 {
            let (plo, phi) = mul32(a[i], bj);
            let s0 = out[i + j].wrapping_add(plo);
            let c0 = u32::from(s0 < plo);
            let s1 = s0.wrapping_add(carry);
            let c1 = u32::from(s1 < s0);
            out[i + j] = s1;
            carry = phi.wrapping_add(c0).wrapping_add(c1);
        }
        out[j + 6] = carry;
    }
    out
}

/// `a > b` for 8-word numbers.
#[cfg(test)]
pub fn gt8(a: [u32; 8], b: [u32; 8]) -> bool {
    for k in (0..8).rev() {
        if a[k] != b[k] {
            return a[k] > b[k];
        }
    }
    false
}

/// The value of a word array (for tests and the readback).
pub fn to_u128(words: &[u32]) -> u128 {
    words
        .iter()
        .rev()
        .fold(0u128, |acc, &w| (acc << 32) | u128::from(w))
}

/// The wider value of an 8-word array as (high 128 bits, low 128 bits).
#[cfg(test)]
pub fn to_u256(words: [u32; 8]) -> (u128, u128) {
    (to_u128(&words[4..]), to_u128(&words[..4]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn words<const K: usize>(v: u128) -> [u32; K] {
        std::array::from_fn(|k| if k < 4 { (v >> (32 * k)) as u32 } else { 0 })
    }

    #[test]
    fn word_arithmetic_equals_native_arithmetic() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let edge = [0u32, 1, 0xffff, 0x1_0000, u32::MAX - 1, u32::MAX];
        for i in 0..20_000 {
            let (a, b): (u32, u32) = if i < 36 {
                (edge[i % 6], edge[i / 6])
            } else {
                (rng.r#gen(), rng.r#gen())
            };
            let (lo, hi) = mul32(a, b);
            assert_eq!(
                u64::from(lo) | (u64::from(hi) << 32),
                u64::from(a) * u64::from(b)
            );
            let x: u128 = rng.r#gen::<u128>() >> rng.gen_range(0..128);
            let y: u128 = rng.r#gen::<u128>() >> rng.gen_range(0..128);
            assert_eq!(to_u128(&add4(words(x), words(y))), x.wrapping_add(y));
            assert_eq!(to_u128(&mul4(words(x), a)), x.wrapping_mul(u128::from(a)));
            // 6x2 words: x < 2^128 stands in for the low part, checked against u128 halves.
            let x96 = x >> 32;
            let b64 = (u128::from(a) << 32) | u128::from(b);
            let p = mul6x2(words(x96), (b, a));
            let (phi, plo) = to_u256(p);
            let (xl, xh) = (x96 & u128::from(u64::MAX), x96 >> 64);
            let low = xl * b64;
            let high = xh * b64 + (low >> 64);
            assert_eq!(plo & u128::from(u64::MAX), low & u128::from(u64::MAX));
            assert_eq!((plo >> 64) | (phi << 64), high);
        }
    }

    #[test]
    fn gt8_orders_by_the_most_significant_word() {
        let mut a = [0u32; 8];
        let mut b = [u32::MAX; 8];
        b[7] = 0;
        a[7] = 1;
        assert!(gt8(a, b));
        assert!(!gt8(b, a));
        assert!(!gt8(a, a));
    }
}
