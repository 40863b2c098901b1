//! Dispatches `shaders/moments.wgsl`, which reduces the mask to one exact set of raw moments
//! per frame (thesis eq. 3.1, docs/reference.md 3) on the GPU, and its CPU twins
//! ([`tile_sums`], [`moments_group`], [`frame_moments`]), which run the shader's steps in the
//! same 32-bit words.
//!
//! A tile at origin `(x0, y0)` holds `s_kl = sum u'^k v'^l` in tile-local coordinates, so its
//! moments are `m_pq = sum_k sum_l C(p,k) C(q,l) x0^(p-k) y0^(q-l) s_kl`: the shader applies
//! the `x0` shift per tile and the `y0` shift once per group of tiles of one tile row.

use super::{
    FrameDims, GpuContext,
    dispatch::{Dispatch, Kernel},
    params::{MOMENT_COUNT, RESULT_MOMENTS, WIDE_WORDS},
    wide::to_u128,
};
#[cfg(test)]
use super::{
    params::MOMENT_TILE,
    wide::{add4, mul4, mul32},
};
use crate::vision::{MAX_ORDER, RawMoments};
#[cfg(test)]
use image::GrayImage;

/// WGSL source (with `shaders/params.wgsl` and `shaders/wide.wgsl` prepended).
pub const SOURCE: &str = concat!(
    include_str!("../../shaders/params.wgsl"),
    include_str!("../../shaders/wide.wgsl"),
    include_str!("../../shaders/moments.wgsl")
);

/// Tiles per workgroup (keep in sync with `GROUP_TILES` in `moments.wgsl`).
pub const GROUP_TILES: u32 = 16;

const N: usize = MAX_ORDER + 1;
const COUNT: usize = MOMENT_COUNT as usize;

/// The moments pipeline.
#[derive(Debug)]
pub struct Moments(Kernel);

impl Moments {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        Self(Kernel::new(ctx, "moments.wgsl", SOURCE, "moments"))
    }

    /// Adds the moments of each frame's `mask` into its result record (zeroed beforehand).
    pub fn pass(
        &self,
        ctx: &GpuContext,
        dims: &FrameDims,
        params: &wgpu::Buffer,
        mask: &wgpu::Buffer,
        results: &wgpu::Buffer,
    ) -> Dispatch {
        let groups = (dims.tiles_x.div_ceil(GROUP_TILES), dims.tiles_y);
        self.0.dispatch(ctx, &[params, mask, results], groups)
    }
}

/// Position of `m_pq` among the 28 (order p = 0..6, q = 0..6-p, as the shader).
#[cfg(test)]
pub fn moment_index(p: usize, q: usize) -> usize {
    (0..p).map(|k| N - k).sum::<usize>() + q
}

/// The `(p, q)` at position `e` (inverse of [`moment_index`]).
pub fn moment_pq(e: usize) -> (usize, usize) {
    let (mut p, mut start) = (0, 0);
    while start + N - p <= e {
        start += N - p;
        p += 1;
    }
    (p, e - start)
}

#[cfg(test)]
fn binomial(n: u32, k: u32) -> u32 {
    (0..k).fold(1, |c, i| c * (n - i) / (i + 1))
}

/// Step 1 of the shader: the 28 tile-local sums `s_kl` of tile `(tx, ty)` of a mask.
#[cfg(test)]
pub fn tile_sums(mask: &GrayImage, tx: u32, ty: u32) -> [u32; COUNT] {
    let mut acc = [0u32; COUNT];
    let (w, h) = mask.dimensions();
    for vl in 0..MOMENT_TILE {
        let v = ty * MOMENT_TILE + vl;
        if v >= h {
            break;
        }
        let mut s = [0u32; N];
        for i in 0..MOMENT_TILE {
            let u = tx * MOMENT_TILE + i;
            if u < w && mask.get_pixel(u, v)[0] != 0 {
                let mut pw = 1u32;
                for sp in &mut s {
                    *sp += pw;
                    pw = pw.wrapping_mul(i);
                }
            }
        }
        if s[0] > 0 {
            let mut k = 0;
            for (p, sp) in s.iter().enumerate() {
                let mut vq = 1u32;
                for _ in 0..N - p {
                    acc[k] = acc[k].wrapping_add(sp.wrapping_mul(vq));
                    vq = vq.wrapping_mul(vl);
                    k += 1;
                }
            }
        }
    }
    acc
}

/// Steps 2-4 of the shader for one workgroup: the tile sums of tiles `group_x * 16 ..` of tile
/// row `ty`, shifted to the frame origin, as 4-word integers.
#[cfg(test)]
pub fn moments_group(sums: &[[u32; COUNT]], group_x: u32, ty: u32) -> [[u32; 4]; COUNT] {
    let mut row = [[0u32; 4]; COUNT];
    for (t, s) in sums.iter().enumerate() {
        if s[0] == 0 {
            continue;
        }
        let x0 = (group_x * GROUP_TILES + t as u32) * MOMENT_TILE;
        for (e, r) in row.iter_mut().enumerate() {
            let (p, l) = moment_pq(e);
            let mut a = [0u32; 4];
            for k in 0..=p {
                let (lo, hi) = mul32(binomial(p as u32, k as u32), s[moment_index(k, l)]);
                a = add4(mul4(a, x0), [lo, hi, 0, 0]);
            }
            *r = add4(*r, a);
        }
    }
    let y0 = ty * MOMENT_TILE;
    std::array::from_fn(|o| {
        let (p, q) = moment_pq(o);
        let mut m = [0u32; 4];
        for l in 0..=q {
            m = add4(
                mul4(m, y0),
                mul4(row[moment_index(p, l)], binomial(q as u32, l as u32)),
            );
        }
        m
    })
}

/// The whole shader on the CPU: every workgroup's moments added into one record with 4-word
/// additions (the shader's atomic adds with carries give the same sum in any order).
#[cfg(test)]
pub fn frame_moments(mask: &GrayImage) -> RawMoments {
    let dims = FrameDims::new(mask.width(), mask.height());
    let mut total = [[0u32; 4]; COUNT];
    for ty in 0..dims.tiles_y {
        for gx in 0..dims.tiles_x.div_ceil(GROUP_TILES) {
            let sums: Vec<[u32; COUNT]> = (gx * GROUP_TILES
                ..((gx + 1) * GROUP_TILES).min(dims.tiles_x))
                .map(|tx| tile_sums(mask, tx, ty))
                .collect();
            for (t, m) in total.iter_mut().zip(moments_group(&sums, gx, ty)) {
                *t = add4(*t, m);
            }
        }
    }
    let words: Vec<u32> = total.iter().flatten().copied().collect();
    read_moments(&words)
}

/// The raw moments from the 28 x 4 words of a result record's moment part.
pub fn read_moments(words: &[u32]) -> RawMoments {
    let mut out = RawMoments::default();
    for e in 0..COUNT {
        let (p, q) = moment_pq(e);
        let w = WIDE_WORDS as usize;
        out.m[p][q] = to_u128(&words[e * w..][..w]);
    }
    out
}

/// Offset of the moments in a result record, in words.
pub const MOMENTS_OFFSET: usize = RESULT_MOMENTS as usize;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The bound quoted in moments.wgsl: every per-tile sum of eq. 3.1's `m_pq` fits u32.
    #[test]
    fn tile_sums_fit_u32() {
        let t = u128::from(MOMENT_TILE);
        let s = |p: u32| (0..t).map(|i| i.pow(p)).sum::<u128>();
        let worst = (0..=6u32)
            .flat_map(|p| (0..=6 - p).map(move |q| (p, q)))
            .map(|(p, q)| s(p) * s(q))
            .max()
            .unwrap();
        assert_eq!(worst, 487_726_720);
        assert!(worst < 1u128 << 32);
    }

    #[test]
    fn index_covers_the_28_moments_once() {
        let mut seen = [false; COUNT];
        for p in 0..N {
            for q in 0..N - p {
                let e = moment_index(p, q);
                assert!(!seen[e]);
                seen[e] = true;
                assert_eq!(moment_pq(e), (p, q));
            }
        }
        assert!(seen.iter().all(|&s| s));
    }

    /// The twin of the shader's reduction equals eq. 3.1's moments of `RawMoments::of_mask`,
    /// on random masks of sizes that are not multiples of the tile or of the group.
    #[test]
    fn frame_moments_equal_the_reference() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for (w, h) in [(1, 1), (37, 21), (300, 17), (5, 290), (257, 33)] {
            let density = rng.gen_range(0.05..1.0);
            let mask = GrayImage::from_fn(w, h, |_, _| {
                image::Luma([if rng.gen_bool(density) { 255 } else { 0 }])
            });
            assert_eq!(frame_moments(&mask), RawMoments::of_mask(&mask), "{w}x{h}");
        }
    }

    /// A full mask at the largest side: the 4-word sums reach ~2^120 and stay exact.
    #[test]
    fn far_tiles_shift_exactly() {
        let side = crate::vision::MAX_SIDE;
        // One tile row at the bottom-right corner of a MAX_SIDE frame, all object.
        let (tx, ty) = ((side - 1) / MOMENT_TILE, (side - 1) / MOMENT_TILE);
        let full = [0u32; COUNT].map(|_| 0);
        let mut sums = full;
        for vl in 0..MOMENT_TILE {
            for ul in 0..MOMENT_TILE {
                for e in 0..COUNT {
                    let (p, q) = moment_pq(e);
                    sums[e] += ul.pow(p as u32) * vl.pow(q as u32);
                }
            }
        }
        let gx = tx / GROUP_TILES;
        let mut group = vec![[0u32; COUNT]; (tx % GROUP_TILES) as usize];
        group.push(sums);
        let got = moments_group(&group, gx, ty);
        for (e, m) in got.iter().enumerate() {
            let (p, q) = moment_pq(e);
            let want: u128 = (0..MOMENT_TILE)
                .flat_map(|vl| (0..MOMENT_TILE).map(move |ul| (ul, vl)))
                .map(|(ul, vl)| {
                    u128::from(tx * MOMENT_TILE + ul).pow(p as u32)
                        * u128::from(ty * MOMENT_TILE + vl).pow(q as u32)
                })
                .sum();
            assert_eq!(to_u128(m), want, "m{p}{q}");
        }
    }
}
