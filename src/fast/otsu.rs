//! Otsu's threshold and the bit-packed object mask (eq. 2.8/2.9, docs/reference.md 2.4-2.5).
//!
//! The threshold itself is the reference's exact [`crate::vision::otsu_threshold`] on the
//! histogram of `E`. The gain table is non-decreasing in `s = I + C`, so `E <= t` is the same as
//! `s < limit` for one `limit`, and the mask is a vector comparison of `I + C` packed to bits.

use super::mask::{BitMask, clear_tail};
use crate::vision::{GainTable, Polarity};

/// The number of sums `s` with `table[s] <= t`: `E <= t` exactly when `I + C < limit`.
///
/// ```
/// let g = ibvs::vision::GainTable::from_sum(100 * 4, 4).unwrap();
/// let limit = ibvs::fast::object_limit(&g, 128);
/// assert!(g.table[usize::from(limit) - 1] <= 128 && g.table[usize::from(limit)] > 128);
/// ```
pub fn object_limit(gain: &GainTable, t: u8) -> u16 {
    gain.table.partition_point(|&e| e <= t) as u16
}

/// Packs 64 bytes (0x00 / 0xFF) into a word, byte `j` to bit `j`: the top bit of each byte, as
/// [`pack64_scalar`] does, with the target's vector unit where it has one.
#[inline(always)]
fn pack64(bytes: &[u8; 64]) -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{__m128i, _mm_loadu_si128, _mm_movemask_epi8};
        let mut out = 0u64;
        for k in 0..4 {
            // SAFETY: SSE2 is part of x86_64; the load reads 16 in-bounds bytes of `bytes`.
            let m = unsafe {
                _mm_movemask_epi8(_mm_loadu_si128(bytes.as_ptr().add(16 * k) as *const __m128i))
            };
            out |= u64::from(m as u16) << (16 * k);
        }
        out
    }
    #[cfg(all(target_arch = "aarch64", target_feature = "neon"))]
    {
        use std::arch::aarch64::{
            uint8x16_t, vandq_u8, vcltzq_s8, vgetq_lane_u64, vld1q_u8, vpaddq_u8,
            vreinterpretq_s8_u8, vreinterpretq_u64_u8,
        };
        // Lane `i` of a vector weighs bit `i % 8`: after three rounds of pairwise sums of
        // disjoint bits, byte `g` of the result holds bytes `8g..8g + 8` as bits 0 to 7.
        const WEIGHTS: [u8; 16] = [1, 2, 4, 8, 16, 32, 64, 128, 1, 2, 4, 8, 16, 32, 64, 128];
        // SAFETY: NEON is enabled for this build (`target_feature = "neon"`, part of the
        // aarch64 baseline); each load reads 16 in-bounds bytes, of `WEIGHTS` or of `bytes`.
        unsafe {
            let weights = vld1q_u8(WEIGHTS.as_ptr());
            // 0xFF where the byte's top bit is set, weighed by its lane.
            let bits = |k: usize| -> uint8x16_t {
                let v = vld1q_u8(bytes.as_ptr().add(16 * k));
                vandq_u8(vcltzq_s8(vreinterpretq_s8_u8(v)), weights)
            };
            let low = vpaddq_u8(bits(0), bits(1));
            let high = vpaddq_u8(bits(2), bits(3));
            let quads = vpaddq_u8(low, high);
            vgetq_lane_u64::<0>(vreinterpretq_u64_u8(vpaddq_u8(quads, quads)))
        }
    }
    #[cfg(not(any(
        target_arch = "x86_64",
        all(target_arch = "aarch64", target_feature = "neon")
    )))]
    {
        pack64_scalar(bytes)
    }
}

/// [`pack64`] one byte at a time: the top bit of byte `j` to bit `j` (the fallback of targets
/// without a vector version, and the reference of its tests).
#[cfg(any(
    test,
    not(any(
        target_arch = "x86_64",
        all(target_arch = "aarch64", target_feature = "neon")
    ))
))]
fn pack64_scalar(bytes: &[u8; 64]) -> u64 {
    let mut out = 0u64;
    for (j, &b) in bytes.iter().enumerate() {
        out |= u64::from(b >> 7) << j;
    }
    out
}

/// Writes the object mask of a frame: pixel object where `I + C < limit` (dark polarity) or
/// `I + C >= limit` (light polarity).
#[inline(always)]
pub fn binarize_bits(img: &[u8], closed: &[u8], limit: u16, polarity: Polarity, out: &mut BitMask) {
    let w = out.width();
    let flip = if polarity == Polarity::Dark {
        0u8
    } else {
        0xFF
    };
    for y in 0..out.height() {
        let irow = &img[y * w..][..w];
        let crow = &closed[y * w..][..w];
        let bits = out.row_mut(y);
        let mut ichunks = irow.chunks_exact(64);
        let mut cchunks = crow.chunks_exact(64);
        let mut word = 0;
        for (i, c) in (&mut ichunks).zip(&mut cchunks) {
            let mut b = [0u8; 64];
            for j in 0..64 {
                let s = u16::from(i[j]) + u16::from(c[j]);
                b[j] = (if s < limit { 0xFF } else { 0 }) ^ flip;
            }
            bits[word] = pack64(&b);
            word += 1;
        }
        let (it, ct) = (ichunks.remainder(), cchunks.remainder());
        if !it.is_empty() {
            let mut v = 0u64;
            for (j, (&i, &c)) in it.iter().zip(ct).enumerate() {
                let obj = (u16::from(i) + u16::from(c) < limit) == (polarity == Polarity::Dark);
                v |= u64::from(obj) << j;
            }
            bits[word] = v;
        }
        clear_tail(bits, w);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The vector [`pack64`] equals the scalar one on every byte value in every lane, on the
    /// masks it is given (0x00 / 0xFF) and on arbitrary bytes (only the top bit counts).
    #[test]
    fn pack64_equals_the_scalar_packing() {
        let mut rng = ChaCha8Rng::seed_from_u64(64);
        let mut cases: Vec<[u8; 64]> = Vec::new();
        for j in 0..64 {
            for v in [0x00, 0x7F, 0x80, 0xFF] {
                let mut one = [0u8; 64];
                one[j] = v;
                cases.push(one);
                let mut all_but = [0xFFu8; 64];
                all_but[j] = v;
                cases.push(all_but);
            }
        }
        for _ in 0..2000 {
            let mut b = [0u8; 64];
            if rng.gen_bool(0.5) {
                b.iter_mut()
                    .for_each(|x| *x = if rng.r#gen() { 0xFF } else { 0 });
            } else {
                rng.fill(&mut b[..]);
            }
            cases.push(b);
        }
        for b in &cases {
            assert_eq!(pack64(b), pack64_scalar(b), "{b:?}");
        }
        assert_eq!(pack64(&[0xFF; 64]), u64::MAX);
        let mut first_and_last = [0u8; 64];
        (first_and_last[0], first_and_last[63]) = (0xFF, 0xFF);
        assert_eq!(pack64(&first_and_last), 1 | 1 << 63);
    }
}
