//! Exact raw moments from the runs of the bit-packed mask (eq. 3.31, docs/reference.md 3).
//!
//! A run `a <= u < b` of row `v` adds `sum_{u=a}^{b-1} u^p = F_p(b) - F_p(a)` to the row's power
//! sums, with `F_p(n) = sum_{u<n} u^p` in closed form (Faulhaber), exactly in integers; each row
//! with object pixels then goes through [`RawMoments::add_row`], as in the reference.

use super::mask::BitMask;
use crate::vision::{MAX_ORDER, RawMoments};

/// Widths up to which the closed forms cannot overflow u128 (`7 n^7 < 2^128` with margin).
const CLOSED_FORM_MAX_WIDTH: usize = 1 << 16;

/// `F_p(n) = sum_{u=0}^{n-1} u^p` for `p = 0..=6`, exact (Faulhaber's formulas with `m = n - 1`).
///
/// ```
/// let f = ibvs::fast::prefix_power_sums(5); // u = 0..=4
/// assert_eq!(f, [5, 10, 30, 100, 354, 1300, 4890]);
/// ```
pub fn prefix_power_sums(n: u64) -> [u128; MAX_ORDER + 1] {
    if n == 0 {
        return [0; MAX_ORDER + 1];
    }
    let m = u128::from(n - 1);
    let m1 = m + 1;
    let s1 = m * m1 / 2;
    let t = m * m1 * (2 * m + 1);
    [
        u128::from(n),
        s1,
        t / 6,
        s1 * s1,
        // 3m^2 + 3m - 1 > 0 for m >= 1; m = 0 gives 0 through the factor m.
        t * (3 * m * m + 3 * m).saturating_sub(1) / 30,
        // m^2 (m+1)^2 (2m^2 + 2m - 1) / 12 = s1^2 (2m^2 + 2m - 1) / 3.
        s1 * s1 * (2 * m * m + 2 * m).saturating_sub(1) / 3,
        // 3m^4 + 6m^3 - 3m + 1, ordered so that no intermediate is negative.
        t * (3 * m * m * m * m + 6 * m * m * m + 1 - 3 * m) / 42,
    ]
}

/// Adds the power sums of the run `a <= u < b` to `s`.
#[inline(always)]
fn add_run(s: &mut [u128; MAX_ORDER + 1], a: usize, b: usize, closed_form: bool) {
    if closed_form {
        let (fa, fb) = (prefix_power_sums(a as u64), prefix_power_sums(b as u64));
        for p in 0..=MAX_ORDER {
            s[p] += fb[p] - fa[p];
        }
    } else {
        for u in a..b {
            let mut up = 1u128;
            for sp in s.iter_mut() {
                *sp += up;
                up *= u as u128;
            }
        }
    }
}

/// The index of the first set bit at or after `from` in a bit row, or `width`.
#[inline(always)]
fn next_one(row: &[u64], from: usize, width: usize) -> usize {
    let mut j = from / 64;
    if j >= row.len() {
        return width;
    }
    let mut word = row[j] & (!0u64 << (from % 64));
    loop {
        if word != 0 {
            return (j * 64 + word.trailing_zeros() as usize).min(width);
        }
        j += 1;
        if j >= row.len() {
            return width;
        }
        word = row[j];
    }
}

/// The index of the first clear bit at or after `from`, or `width`.
#[inline(always)]
fn next_zero(row: &[u64], from: usize, width: usize) -> usize {
    let mut j = from / 64;
    if j >= row.len() {
        return width;
    }
    let mut word = !row[j] & (!0u64 << (from % 64));
    loop {
        if word != 0 {
            return (j * 64 + word.trailing_zeros() as usize).min(width);
        }
        j += 1;
        if j >= row.len() {
            return width;
        }
        word = !row[j];
    }
}

/// Prefix power sums `F_p(x)` for every column boundary `x` of one frame width, so that a run
/// costs two table lookups instead of two closed forms (whose u128 divisions are slow).
#[derive(Debug, Clone, Default)]
pub struct PowerSumTable {
    width: usize,
    prefix: Vec<[u128; MAX_ORDER + 1]>,
}

impl PowerSumTable {
    /// Widths up to which a table is kept (larger frames use the closed forms directly).
    const MAX_WIDTH: usize = 8192;

    /// The table for rows of `width` pixels.
    pub fn new(width: usize) -> Self {
        let prefix = if width <= Self::MAX_WIDTH {
            (0..=width as u64).map(prefix_power_sums).collect()
        } else {
            Vec::new()
        };
        Self { width, prefix }
    }

    /// Raw moments `m_pq` (`p + q <= 6`) of a bit mask, equal to [`RawMoments::of_mask`] of
    /// its 0/255 image.
    pub fn moments(&self, mask: &BitMask) -> RawMoments {
        let w = mask.width();
        let table = (w == self.width && !self.prefix.is_empty()).then_some(&self.prefix);
        let closed_form = w <= CLOSED_FORM_MAX_WIDTH;
        let mut out = RawMoments::default();
        for v in 0..mask.height() {
            let row = mask.row(v);
            if row.iter().all(|&x| x == 0) {
                continue;
            }
            let mut s = [0u128; MAX_ORDER + 1];
            let mut u = next_one(row, 0, w);
            while u < w {
                let end = next_zero(row, u, w);
                match table {
                    Some(t) => {
                        for p in 0..=MAX_ORDER {
                            s[p] += t[end][p] - t[u][p];
                        }
                    }
                    None => add_run(&mut s, u, end, closed_form),
                }
                u = next_one(row, end, w);
            }
            out.add_row(v as u64, &s);
        }
        out
    }
}

/// Raw moments `m_pq` (`p + q <= 6`) of a bit mask, equal to [`RawMoments::of_mask`] of its
/// 0/255 image (closed forms per run; `PowerSumTable` is the faster form for repeated use).
pub fn moments_of_bits(mask: &BitMask) -> RawMoments {
    PowerSumTable::default().moments(mask)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faulhaber_sums_equal_direct_sums() {
        for n in [0u64, 1, 2, 3, 7, 64, 641, 4097, 65_536] {
            let f = prefix_power_sums(n);
            let mut direct = [0u128; MAX_ORDER + 1];
            for u in 0..n {
                let mut up = 1u128;
                for d in direct.iter_mut() {
                    *d += up;
                    up *= u128::from(u);
                }
            }
            assert_eq!(f, direct, "n = {n}");
        }
    }

    #[test]
    fn run_moments_equal_the_reference_eq_3_31() {
        let img = image::GrayImage::from_fn(150, 9, |x, y| {
            image::Luma([if (x * 7 + y * 3) % 11 < 5 || x > 140 {
                255
            } else {
                0
            }])
        });
        let m = moments_of_bits(&BitMask::from_gray(&img));
        assert_eq!(m, RawMoments::of_mask(&img));
        assert_eq!(
            PowerSumTable::new(150).moments(&BitMask::from_gray(&img)),
            m
        );
    }
}
