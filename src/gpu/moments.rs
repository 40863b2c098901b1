//! Dispatches `shaders/moments.wgsl` and combines its per-tile sums into exact raw moments
//! (thesis eq. 3.1, docs/reference.md 3).
//!
//! A tile at origin `(x0, y0)` holds `s_kl = sum u'^k v'^l` in tile-local coordinates, so its
//! moments are `m_pq = sum_k sum_l C(p,k) C(q,l) x0^(p-k) y0^(q-l) s_kl`: every term is
//! non-negative and at most the frame's `m_pq`, so `u128` (the reference's type) holds them all.

use super::{
    FrameDims, GpuContext,
    frame::{Dispatch, Kernel, MOMENT_COUNT, MOMENT_TILE},
};
use crate::vision::{MAX_ORDER, RawMoments};

/// WGSL source (with `shaders/params.wgsl` prepended).
pub const SOURCE: &str = shader_source!("moments.wgsl");

const N: usize = MAX_ORDER + 1;

/// The moments pipeline.
#[derive(Debug)]
pub struct Moments(Kernel);

impl Moments {
    /// Compiles the shader.
    pub fn new(ctx: &GpuContext) -> Self {
        Self(Kernel::new(ctx, "moments.wgsl", SOURCE, "moments"))
    }

    /// Per-tile sums of `mask` into `tiles`.
    pub fn pass(
        &self,
        ctx: &GpuContext,
        dims: &FrameDims,
        params: &wgpu::Buffer,
        mask: &wgpu::Buffer,
        tiles: &wgpu::Buffer,
    ) -> Dispatch {
        let groups = (dims.tiles_x.div_ceil(16), dims.tiles_y);
        self.0.dispatch(ctx, &[params, mask, tiles], groups)
    }
}

/// Position of `s_pq` among a tile's 28 sums (order p = 0..6, q = 0..6-p, as the shader).
pub fn moment_index(p: usize, q: usize) -> usize {
    (0..p).map(|k| N - k).sum::<usize>() + q
}

fn binomials() -> [[u128; N]; N] {
    let mut c = [[0u128; N]; N];
    for n in 0..N {
        c[n][0] = 1;
        for k in 1..=n {
            c[n][k] = c[n - 1][k - 1] + if k < n { c[n - 1][k] } else { 0 };
        }
    }
    c
}

fn powers(x: u64) -> [u128; N] {
    let mut p = [1u128; N];
    for k in 1..N {
        p[k] = p[k - 1] * u128::from(x);
    }
    p
}

/// Combines the per-tile sums of a frame into its raw moments, exactly.
///
/// Tiles of one tile row share `y0`: each tile is shifted in `u` into the row's sums, and each
/// row once in `v`.
pub fn combine(tiles: &[u32], dims: &FrameDims) -> RawMoments {
    let c = binomials();
    let mut out = RawMoments::default();
    let (tx_n, ty_n) = (dims.tiles_x as usize, dims.tiles_y as usize);
    for ty in 0..ty_n {
        // row[p][l] = sum over the row's pixels of u^p v'^l (u global, v' tile-local).
        let mut row = [[0u128; N]; N];
        let mut any = false;
        for tx in 0..tx_n {
            let s = &tiles[(ty * tx_n + tx) * MOMENT_COUNT..][..MOMENT_COUNT];
            if s[0] == 0 {
                continue;
            }
            any = true;
            let xp = powers(tx as u64 * u64::from(MOMENT_TILE));
            for p in 0..N {
                for l in 0..N - p {
                    let mut acc = 0u128;
                    for k in 0..=p {
                        acc += c[p][k] * xp[p - k] * u128::from(s[moment_index(k, l)]);
                    }
                    row[p][l] += acc;
                }
            }
        }
        if !any {
            continue;
        }
        let yp = powers(ty as u64 * u64::from(MOMENT_TILE));
        for p in 0..N {
            for q in 0..N - p {
                let mut acc = 0u128;
                for l in 0..=q {
                    acc += c[q][l] * yp[q - l] * row[p][l];
                }
                out.m[p][q] += acc;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound quoted in moments.wgsl: every per-tile sum of docs/reference.md 3's `m_pq` fits u32.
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
        let mut seen = [false; MOMENT_COUNT];
        for p in 0..N {
            for q in 0..N - p {
                assert!(!seen[moment_index(p, q)]);
                seen[moment_index(p, q)] = true;
            }
        }
        assert!(seen.iter().all(|&s| s));
    }

    /// The shader's sums, computed here in the shader's shape, combine to eq. 3.1's moments.
    #[test]
    fn combined_tiles_equal_the_reference_moments() {
        let (w, h) = (37u32, 21u32);
        let mask = image::GrayImage::from_fn(w, h, |u, v| {
            image::Luma([if (u * 7 + v * 3) % 5 < 2 || u == 36 {
                255
            } else {
                0
            }])
        });
        let dims = FrameDims::new(w, h);
        let mut tiles = vec![0u32; (dims.tiles_x * dims.tiles_y) as usize * MOMENT_COUNT];
        for v in 0..h {
            for u in 0..w {
                if mask.get_pixel(u, v)[0] == 0 {
                    continue;
                }
                let (tx, ty) = ((u / 16) as usize, (v / 16) as usize);
                let (ul, vl) = (u % 16, v % 16);
                for p in 0..N {
                    for q in 0..N - p {
                        tiles[(ty * dims.tiles_x as usize + tx) * MOMENT_COUNT
                            + moment_index(p, q)] += ul.pow(p as u32) * vl.pow(q as u32);
                    }
                }
            }
        }
        assert_eq!(combine(&tiles, &dims), RawMoments::of_mask(&mask));
    }
}
