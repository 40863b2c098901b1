//! Otsu's threshold (eq. 2.8/2.9) with exact comparisons, and binarization (docs/reference.md 2.4-2.5).

use super::VisionError;
use image::GrayImage;

/// Which side of the threshold is the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Polarity {
    /// The object is darker than the background: object = `E <= t` (the thesis' case).
    #[default]
    Dark,
    /// The object is lighter than the background: object = `E > t`.
    Light,
}

/// The 256-bin histogram of an image.
pub fn histogram(img: &GrayImage) -> [u64; 256] {
    let mut h = [0u64; 256];
    for &p in img.as_raw() {
        h[usize::from(p)] += 1;
    }
    h
}

/// Otsu's threshold: the `t` in 0..=254 that maximises the between-class variance with class 0
/// = `{E <= t}`; ties go to the smallest `t`.
///
/// The between-class variance is `(mu_T w0 - mu0)^2 / (w0 (1 - w0))` with normalised weights;
/// multiplied by `N^2` it is `(S_T n0 - N s0)^2 / (n0 n1)` (counts `n0`, `n1`, sums `s0`, `S_T`),
/// which is compared between candidates exactly: `num/den > best_num/best_den` as
/// `num * best_den > best_num * den` in 512-bit integers, so no rounding can pick a different `t`.
/// Exact for histograms of fewer than 2^56 pixels (every frame this crate accepts, see
/// [`crate::vision::MAX_SIDE`]).
///
/// ```
/// let mut h = [0u64; 256];
/// h[10] = 5;
/// h[200] = 5;
/// assert_eq!(ibvs::vision::otsu_threshold(&h).unwrap(), 10);
/// ```
pub fn otsu_threshold(hist: &[u64; 256]) -> Result<u8, VisionError> {
    // Counted without allocating: the fast front end calls this once per frame.
    let mut occupied = (0..256).filter(|&i| hist[i] > 0);
    let first = occupied.next();
    if occupied.next().is_none() {
        return Err(VisionError::SingleLevel {
            level: first.unwrap_or(0) as u8,
        });
    }
    let n: u128 = hist.iter().map(|&c| u128::from(c)).sum();
    let s_total: u128 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as u128 * u128::from(c))
        .sum();
    // Best candidate so far as the fraction num / den (den > 0).
    let mut best: Option<(u8, U256, U256)> = None;
    let (mut n0, mut s0) = (0u128, 0u128);
    for t in 0..255usize {
        n0 += u128::from(hist[t]);
        s0 += t as u128 * u128::from(hist[t]);
        let n1 = n - n0;
        if n0 == 0 || n1 == 0 {
            continue;
        }
        // |S_T n0 - N s0|, both terms < 2^64 * 2^8 * 2^64: fits u128 for frames below 2^56 pixels.
        let a = s_total * n0;
        let b = n * s0;
        let diff = a.abs_diff(b);
        let num = U256::mul(diff, diff);
        let den = U256::mul(n0, n1);
        let better = match &best {
            None => true,
            // num/den > bnum/bden  <=>  num * bden > bnum * den (strict: ties keep the smaller t).
            Some((_, bnum, bden)) => cmp_fractions(&num, &den, bnum, bden),
        };
        if better {
            best = Some((t as u8, num, den));
        }
    }
    // Two occupied bins guarantee at least one candidate with both classes non-empty.
    Ok(best.map(|(t, _, _)| t).unwrap_or(0))
}

/// An unsigned 256-bit integer as (high, low) 128-bit halves; only what Otsu needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct U256 {
    hi: u128,
    lo: u128,
}

impl U256 {
    fn mul(a: u128, b: u128) -> Self {
        let (a1, a0) = (a >> 64, a & u128::from(u64::MAX));
        let (b1, b0) = (b >> 64, b & u128::from(u64::MAX));
        let p00 = a0 * b0;
        let p01 = a0 * b1;
        let p10 = a1 * b0;
        let p11 = a1 * b1;
        let (mid, carry_mid) = p01.overflowing_add(p10);
        let (lo, carry_lo) = p00.overflowing_add(mid << 64);
        let hi = p11 + (mid >> 64) + (u128::from(carry_mid) << 64) + u128::from(carry_lo);
        Self { hi, lo }
    }
}

/// `a/b > c/d` for 256-bit numerators and denominators, exactly, via 512-bit products.
fn cmp_fractions(a: &U256, b: &U256, c: &U256, d: &U256) -> bool {
    mul512(a, d) > mul512(c, b)
}

/// Full 512-bit product as four 128-bit limbs, most significant first (so `>` compares values).
fn mul512(x: &U256, y: &U256) -> [u128; 4] {
    // Schoolbook on 64-bit limbs.
    let xl = [
        x.lo as u64,
        (x.lo >> 64) as u64,
        x.hi as u64,
        (x.hi >> 64) as u64,
    ];
    let yl = [
        y.lo as u64,
        (y.lo >> 64) as u64,
        y.hi as u64,
        (y.hi >> 64) as u64,
    ];
    let mut r = [0u64; 8];
    for i in 0..4 {
        let mut carry = 0u128;
        for j in 0..4 {
            let cur = u128::from(r[i + j]) + u128::from(xl[i]) * u128::from(yl[j]) + carry;
            r[i + j] = cur as u64;
            carry = cur >> 64;
        }
        r[i + 4] = carry as u64;
    }
    let limb = |k: usize| u128::from(r[2 * k]) | (u128::from(r[2 * k + 1]) << 64);
    [limb(3), limb(2), limb(1), limb(0)]
}

/// The object mask of `E` for threshold `t`: 255 where the pixel is object, 0 elsewhere.
pub fn binarize(enhanced: &GrayImage, t: u8, polarity: Polarity) -> GrayImage {
    let data = enhanced
        .as_raw()
        .iter()
        .map(|&e| {
            let dark = e <= t;
            if dark == (polarity == Polarity::Dark) {
                255
            } else {
                0
            }
        })
        .collect();
    GrayImage::from_raw(enhanced.width(), enhanced.height(), data).expect("same size")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn u256_mul_matches_small_products() {
        let p = U256::mul(u128::MAX, u128::MAX);
        // (2^128 - 1)^2 = 2^256 - 2^129 + 1
        assert_eq!(p.lo, 1);
        assert_eq!(p.hi, u128::MAX - 1);
        assert_eq!(U256::mul(3, 7), U256 { hi: 0, lo: 21 });
    }

    #[test]
    fn ties_take_the_smallest_threshold() {
        // Two bins far apart: every t between them gives the same variance.
        let mut h = [0u64; 256];
        h[3] = 7;
        h[250] = 7;
        assert_eq!(otsu_threshold(&h).unwrap(), 3);
    }

    #[test]
    fn single_level_is_an_error() {
        let mut h = [0u64; 256];
        h[77] = 10;
        assert_eq!(
            otsu_threshold(&h),
            Err(VisionError::SingleLevel { level: 77 })
        );
    }
}
