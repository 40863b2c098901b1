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

/// Packs 64 bytes (0x00 / 0xFF) into a word, byte `j` to bit `j`.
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
    #[cfg(not(target_arch = "x86_64"))]
    {
        let mut out = 0u64;
        for (j, &b) in bytes.iter().enumerate() {
            out |= u64::from(b >> 7) << j;
        }
        out
    }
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
