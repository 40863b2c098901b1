//! Dispatches `shaders/otsu.wgsl` (Otsu's threshold in one workgroup per frame); its CPU twin
//! `otsu_scan` (built with the tests) runs the shader's steps in the same 32-bit words.

#[cfg(test)]
use super::wide::{gt8, mul6x2, mul32};
use super::{GpuContext, dispatch::Dispatch};

/// WGSL source (with `shaders/params.wgsl` and `shaders/wide.wgsl` prepended).
pub const SOURCE: &str = concat!(
    include_str!("../../shaders/params.wgsl"),
    include_str!("../../shaders/wide.wgsl"),
    include_str!("../../shaders/otsu.wgsl")
);

/// The Otsu pipeline.
#[derive(Debug)]
pub struct Otsu(wgpu::ComputePipeline);

impl Otsu {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        Self(ctx.pipeline(&ctx.module("otsu.wgsl", SOURCE), "otsu"))
    }

    /// One workgroup per frame: the threshold (or the error status) of each frame's histogram
    /// into its result record, which holds the frame's pixel sum already.
    pub fn pass(
        &self,
        ctx: &GpuContext,
        params: &wgpu::Buffer,
        hist: &wgpu::Buffer,
        results: &wgpu::Buffer,
    ) -> Dispatch {
        Dispatch {
            label: "otsu",
            pipeline: self.0.clone(),
            bind_group: ctx.bind(&self.0, &[(0, params), (1, hist), (2, results)]),
            groups: (1, 1),
        }
    }
}

/// What the Otsu pass decides for one histogram (the pixel sum being non-zero).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg(test)]
pub enum OtsuOutcome {
    /// The threshold.
    Threshold(u8),
    /// Fewer than two occupied bins: the level of the one occupied bin (0 if none).
    SingleLevel(u8),
}

/// A candidate of the reduction: `(t, num, den)`, `t = 256` when invalid.
#[cfg(test)]
type Candidate = (u32, [u32; 6], (u32, u32));

#[cfg(test)]
fn add64(a: (u32, u32), b: (u32, u32)) -> (u32, u32) {
    let lo = a.0.wrapping_add(b.0);
    (lo, a.1.wrapping_add(b.1).wrapping_add(u32::from(lo < a.0)))
}

#[cfg(test)]
fn mul2x1(a: (u32, u32), b: u32) -> [u32; 3] {
    let lo = mul32(a.0, b);
    let hi = mul32(a.1, b);
    let mid = lo.1.wrapping_add(hi.0);
    [lo.0, mid, hi.1.wrapping_add(u32::from(mid < lo.1))]
}

#[cfg(test)]
fn absdiff3(a: [u32; 3], b: [u32; 3]) -> [u32; 3] {
    let (mut x, mut y) = (a, b);
    for k in (0..3).rev() {
        if a[k] != b[k] {
            if a[k] < b[k] {
                (x, y) = (b, a);
            }
            break;
        }
    }
    let mut out = [0u32; 3];
    let mut borrow = 0u32;
    for k in 0..3 {
        let d = x[k].wrapping_sub(y[k]);
        let b1 = u32::from(x[k] < y[k]);
        let e = d.wrapping_sub(borrow);
        let b2 = u32::from(d < borrow);
        out[k] = e;
        borrow = b1 + b2;
    }
    out
}

#[cfg(test)]
fn square3(a: [u32; 3]) -> [u32; 6] {
    let mut out = [0u32; 6];
    for j in 0..3 {
        let mut carry = 0u32;
        for i in 0..3 {
            let (plo, phi) = mul32(a[i], a[j]);
            let s0 = out[i + j].wrapping_add(plo);
            let c0 = u32::from(s0 < plo);
            let s1 = s0.wrapping_add(carry);
            let c1 = u32::from(s1 < s0);
            out[i + j] = s1;
            carry = phi.wrapping_add(c0).wrapping_add(c1);
        }
        out[j + 3] = carry;
    }
    out
}

#[cfg(test)]
fn beats(a: &Candidate, b: &Candidate) -> bool {
    if b.0 > 255 {
        return false;
    }
    if a.0 > 255 {
        return true;
    }
    let lhs = mul6x2(b.1, a.2);
    let rhs = mul6x2(a.1, b.2);
    gt8(lhs, rhs) || (!gt8(rhs, lhs) && b.0 < a.0)
}

/// CPU twin of `otsu.wgsl`: the same prefix scan, per-threshold fractions and tree reduction in
/// 32-bit words. The histogram's total must be below 2^32 (as on the GPU).
#[cfg(test)]
pub fn otsu_scan(hist: &[u32; 256]) -> OtsuOutcome {
    // Hillis-Steele inclusive scans of n0 and s0, as the workgroup does them.
    let mut n: [u32; 256] = *hist;
    let mut s: [(u32, u32); 256] = std::array::from_fn(|t| mul32(hist[t], t as u32));
    let mut span = 1;
    while span < 256 {
        let (pn, ps) = (n, s);
        for t in span..256 {
            n[t] = pn[t].wrapping_add(pn[t - span]);
            s[t] = add64(ps[t], ps[t - span]);
        }
        span <<= 1;
    }
    let occupied = hist.iter().filter(|&&c| c > 0).count();
    if occupied < 2 {
        let level = hist.iter().position(|&c| c > 0).unwrap_or(0);
        return OtsuOutcome::SingleLevel(level as u8);
    }
    let (n_total, s_total) = (n[255], s[255]);
    let mut cand: Vec<Candidate> = (0..256)
        .map(|t| {
            let (n0, s0) = (n[t], s[t]);
            let n1 = n_total.wrapping_sub(n0);
            if t < 255 && n0 > 0 && n1 > 0 {
                let diff = absdiff3(mul2x1(s_total, n0), mul2x1(s0, n_total));
                (t as u32, square3(diff), mul32(n0, n1))
            } else {
                (256, [0; 6], (0, 0))
            }
        })
        .collect();
    let mut span = 128;
    while span > 0 {
        for t in 0..span {
            if beats(&cand[t], &cand[t + span]) {
                cand[t] = cand[t + span];
            }
        }
        span >>= 1;
    }
    OtsuOutcome::Threshold(cand[0].0 as u8)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::{VisionError, otsu_threshold};
    use rand::{Rng, SeedableRng};

    fn reference(h: &[u32; 256]) -> OtsuOutcome {
        let wide: [u64; 256] = std::array::from_fn(|i| u64::from(h[i]));
        match otsu_threshold(&wide) {
            Ok(t) => OtsuOutcome::Threshold(t),
            Err(VisionError::SingleLevel { level }) => OtsuOutcome::SingleLevel(level),
            Err(e) => panic!("unexpected {e}"),
        }
    }

    /// The twin's choice equals eq. 2.8/2.9's exact argmax (`vision::otsu_threshold`) on random
    /// histograms of every shape: sparse, dense, huge counts (totals near 2^32), exact ties.
    #[test]
    fn otsu_scan_equals_the_reference() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for case in 0..3000 {
            let mut h = [0u32; 256];
            let bins = [1, 2, 3, 5, 17, 256][case % 6];
            let cap: u32 = [1, 10, 1000, 1 << 20, (u32::MAX / 256)][(case / 6) % 5];
            for _ in 0..bins {
                h[rng.gen_range(0..256)] = rng.gen_range(0..=cap);
            }
            if case % 7 == 0 {
                // Symmetric two-level histograms: every t between the levels ties.
                h = [0; 256];
                let (a, b) = (rng.gen_range(0..128), rng.gen_range(128..256));
                let c = rng.gen_range(1..=cap);
                h[a] = c;
                h[b] = c;
            }
            if h.iter().all(|&c| c == 0) {
                h[rng.gen_range(0..256)] = 1;
            }
            assert_eq!(otsu_scan(&h), reference(&h), "case {case}: {h:?}");
        }
        // A total just below 2^32 in two far bins and a full spread.
        let mut h = [0u32; 256];
        h[0] = u32::MAX / 2;
        h[255] = u32::MAX / 2;
        assert_eq!(otsu_scan(&h), reference(&h));
        let h = [(u32::MAX / 256); 256];
        assert_eq!(otsu_scan(&h), reference(&h));
    }
}
