//! Exact image moments of a mask (thesis eq. 3.1, docs/reference.md 3).
//!
//! Raw moments `m_pq = sum over object pixels of u^p v^q` (u = column, v = row) for every
//! `p + q <= 6` are exact `u128` integers. Central moments are derived from them without
//! cancellation: first shifted exactly (in `i128`) to the integer pixel nearest the centroid,
//! then by the remaining sub-pixel offset in `f64`.

use super::VisionError;
use image::GrayImage;

/// Highest moment order kept (`p + q <= MAX_ORDER`).
pub const MAX_ORDER: usize = 6;

const N: usize = MAX_ORDER + 1;

/// Raw moments `m_pq` with `p + q <= 6`, exact. Entries with `p + q > 6` are 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RawMoments {
    /// `m[p][q]`.
    pub m: [[u128; N]; N],
}

/// Binomial coefficient table up to 6.
const fn binom_at(n: usize, k: usize) -> u128 {
    let mut r: u128 = 1;
    let mut i = 0;
    while i < k {
        r = r * (n - i) as u128 / (i + 1) as u128;
        i += 1;
    }
    r
}

/// Pascal's triangle up to order 6, built at compile time.
const BINOM: [[u128; N]; N] = {
    let mut t = [[0u128; N]; N];
    let mut n = 0;
    while n < N {
        let mut k = 0;
        while k <= n {
            t[n][k] = binom_at(n, k);
            k += 1;
        }
        n += 1;
    }
    t
};

/// `x as f64` (round to nearest), through 64 bits where `x` fits: the same value, without the
/// software 128-bit conversion.
#[inline]
fn u128_to_f64(x: u128) -> f64 {
    match u64::try_from(x) {
        Ok(v) => v as f64,
        Err(_) => x as f64,
    }
}

/// `x as f64` (round to nearest), through 64 bits where `x` fits.
#[inline]
fn i128_to_f64(x: i128) -> f64 {
    match i64::try_from(x) {
        Ok(v) => v as f64,
        Err(_) => x as f64,
    }
}

/// `n choose k` for `k <= n <= 6`.
fn binom(n: usize, k: usize) -> u128 {
    BINOM[n][k]
}

/// `binom(p, k) * binom(q, l)` as `f64`, for `k <= p <= 6`, `l <= q <= 6`: products of at most
/// 400, exact in `f64`, so the table gives the value the conversion of the product would.
static BINOM_PRODUCT: [[[[f64; N]; N]; N]; N] = {
    let mut t = [[[[0f64; N]; N]; N]; N];
    let mut p = 0;
    while p < N {
        let mut q = 0;
        while q < N {
            let mut k = 0;
            while k <= p {
                let mut l = 0;
                while l <= q {
                    t[p][q][k][l] = (BINOM[p][k] * BINOM[q][l]) as f64;
                    l += 1;
                }
                k += 1;
            }
            q += 1;
        }
        p += 1;
    }
    t
};

impl RawMoments {
    /// `m_pq` (0 when `p + q > 6`).
    pub fn get(&self, p: usize, q: usize) -> u128 {
        if p + q > MAX_ORDER { 0 } else { self.m[p][q] }
    }

    /// Number of object pixels, `m_00`.
    pub fn area(&self) -> u64 {
        self.m[0][0] as u64
    }

    /// Accumulates one row `v` from its power sums `s[p] = sum over object pixels u^p`.
    pub fn add_row(&mut self, v: u64, s: &[u128; N]) {
        let mut vq = [1u128; N];
        for q in 1..N {
            vq[q] = vq[q - 1] * u128::from(v);
        }
        for p in 0..N {
            for q in 0..N - p {
                self.m[p][q] += s[p] * vq[q];
            }
        }
    }

    /// Adds the moments of another region (disjoint pixels), e.g. another band of rows.
    pub fn add(&mut self, other: &RawMoments) {
        for p in 0..N {
            for q in 0..N - p {
                self.m[p][q] += other.m[p][q];
            }
        }
    }

    /// Moments about the integer origin `(a, b)`: `sum (u - a)^p (v - b)^q`, exact.
    ///
    /// The binomial shift is separable: first along `u` for every `q`, then along `v`.
    pub fn shifted(&self, a: i64, b: i64) -> [[i128; N]; N] {
        let powers = |x: i64| {
            let mut p = [1i128; N];
            for k in 1..N {
                p[k] = p[k - 1] * i128::from(-x);
            }
            p
        };
        let (pa, pb) = (powers(a), powers(b));
        let mut along_u = [[0i128; N]; N];
        for q in 0..N {
            for p in 0..N - q {
                along_u[p][q] = (0..=p)
                    .map(|k| binom(p, k) as i128 * self.m[k][q] as i128 * pa[p - k])
                    .sum();
            }
        }
        let mut out = [[0i128; N]; N];
        for p in 0..N {
            for q in 0..N - p {
                out[p][q] = (0..=q)
                    .map(|l| binom(q, l) as i128 * along_u[p][l] * pb[q - l])
                    .sum();
            }
        }
        out
    }

    /// Central moments `mu_pq` for `p + q <= 6`; an empty mask has none.
    pub fn central(&self) -> Result<CentralMoments, VisionError> {
        let m00 = self.m[0][0];
        if m00 == 0 {
            return Err(VisionError::NoObject);
        }
        // Integer origin nearest the centroid (round half up), exact; in 64 bits when the sums
        // fit (every frame the crate reads), which is far cheaper than a 128-bit division.
        let nearest = |m: u128| match (u64::try_from(2 * m + m00), u64::try_from(2 * m00)) {
            (Ok(n), Ok(d)) => (n / d) as i64,
            _ => ((2 * m + m00) / (2 * m00)) as i64,
        };
        let (a, b) = (nearest(self.m[1][0]), nearest(self.m[0][1]));
        let s = self.shifted(a, b);
        // Remaining offset of the centroid from (a, b), |d| <= 1/2.
        let m00f = u128_to_f64(m00);
        let du = i128_to_f64(s[1][0]) / m00f;
        let dv = i128_to_f64(s[0][1]) / m00f;
        // The same terms, in the same order, as the direct double sum; the powers and the
        // conversions are only computed once.
        let (mut pu, mut pv) = ([0f64; N], [0f64; N]);
        for k in 0..N {
            pu[k] = (-du).powi(k as i32);
            pv[k] = (-dv).powi(k as i32);
        }
        let mut sf = [[0f64; N]; N];
        for p in 0..N {
            for q in 0..N - p {
                sf[p][q] = i128_to_f64(s[p][q]);
            }
        }
        let mut mu = [[0f64; N]; N];
        for p in 0..N {
            for q in 0..N - p {
                let mut acc = 0f64;
                for k in 0..=p {
                    for l in 0..=q {
                        let c = BINOM_PRODUCT[p][q][k][l];
                        acc += c * sf[k][l] * pu[p - k] * pv[q - l];
                    }
                }
                mu[p][q] = acc;
            }
        }
        mu[1][0] = 0.0;
        mu[0][1] = 0.0;
        Ok(CentralMoments {
            mu,
            centroid: (
                u128_to_f64(self.m[1][0]) / m00f,
                u128_to_f64(self.m[0][1]) / m00f,
            ),
            m00: m00f,
        })
    }

    /// Moments of a 0/nonzero mask (any nonzero pixel is object).
    ///
    /// Exact for masks of at most [`crate::vision::MAX_SIDE`] pixels per side (checked by
    /// [`crate::vision::check_frame_size`] on every frame the crate reads).
    ///
    /// ```
    /// let mask = image::GrayImage::from_raw(3, 2, vec![0, 255, 255, 0, 0, 255]).unwrap();
    /// let m = ibvs::vision::RawMoments::of_mask(&mask);
    /// assert_eq!(m.get(0, 0), 3);
    /// assert_eq!(m.get(1, 0), 1 + 2 + 2);
    /// assert_eq!(m.get(0, 1), 1);
    /// ```
    pub fn of_mask(mask: &GrayImage) -> Self {
        let w = mask.width() as usize;
        let mut out = Self::default();
        if w == 0 {
            return out;
        }
        for (v, row) in mask.as_raw().chunks_exact(w).enumerate() {
            let mut s = [0u128; N];
            let mut any = false;
            for (u, &px) in row.iter().enumerate() {
                if px != 0 {
                    any = true;
                    let mut up = 1u128;
                    for sp in s.iter_mut() {
                        *sp += up;
                        up *= u as u128;
                    }
                }
            }
            if any {
                out.add_row(v as u64, &s);
            }
        }
        out
    }
}

/// Central moments `mu_pq` (pixels) of an object, with its centroid and area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentralMoments {
    /// `mu[p][q]` for `p + q <= 6` (`mu_00 = m_00`, `mu_10 = mu_01 = 0`).
    pub mu: [[f64; N]; N],
    /// Centroid `(u_g, v_g)` in pixel coordinates.
    pub centroid: (f64, f64),
    /// Area `m_00`.
    pub m00: f64,
}

impl CentralMoments {
    /// `mu_pq` (0 when `p + q > 6`).
    pub fn get(&self, p: usize, q: usize) -> f64 {
        if p + q > MAX_ORDER {
            0.0
        } else {
            self.mu[p][q]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 64-bit fast paths of the conversions round exactly as the 128-bit ones, at the
    /// edges of the 64-bit range and at values whose low bits need rounding.
    #[test]
    fn wide_conversions_round_as_128_bit() {
        let mut cases: Vec<u128> = vec![0, 1, (1 << 53) + 1, (1 << 54) + 3, u128::from(u64::MAX)];
        cases.extend([u128::from(u64::MAX) + 1, (1u128 << 100) + 12345, u128::MAX]);
        let mut x: u128 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..1000 {
            x = x
                .wrapping_mul(0x5851_f42d_4c95_7f2d)
                .wrapping_add(0x1405_7b7e_f767_814f);
            cases.push(x >> (x % 128) as u32);
        }
        for &c in &cases {
            assert_eq!(u128_to_f64(c).to_bits(), (c as f64).to_bits(), "{c}");
            for v in [
                c as i128,
                -(c as i128),
                (c >> 1) as i128,
                -((c >> 1) as i128),
            ] {
                assert_eq!(i128_to_f64(v).to_bits(), (v as f64).to_bits(), "{v}");
            }
        }
    }

    #[test]
    fn rectangle_moments_are_exact() {
        // Rectangle u in 2..=5, v in 1..=3 in a 8x6 mask.
        let mut mask = GrayImage::new(8, 6);
        for v in 1..=3 {
            for u in 2..=5 {
                mask.put_pixel(u, v, image::Luma([255]));
            }
        }
        let m = RawMoments::of_mask(&mask);
        let su = |p: u32| (2..=5u128).map(|u| u.pow(p)).sum::<u128>();
        let sv = |q: u32| (1..=3u128).map(|v| v.pow(q)).sum::<u128>();
        for p in 0..=6 {
            for q in 0..=(6 - p) {
                assert_eq!(m.get(p, q), su(p as u32) * sv(q as u32), "m{p}{q}");
            }
        }
        let c = m.central().unwrap();
        // mu20 of 4 columns 2..5 (centre 3.5) times 3 rows: 3 * (2.25+0.25+0.25+2.25) = 15.
        assert!((c.get(2, 0) - 15.0).abs() < 1e-12);
        assert!((c.get(0, 2) - 8.0).abs() < 1e-12); // 4 * (1 + 0 + 1)
        assert!(c.get(1, 1).abs() < 1e-12);
        assert!(c.get(3, 0).abs() < 1e-12);
    }

    #[test]
    fn empty_mask_has_no_central_moments() {
        let m = RawMoments::of_mask(&GrayImage::new(4, 4));
        assert_eq!(m.central(), Err(VisionError::NoObject));
    }
}
