//! Property tests of every CPU reference stage against naive, obviously correct versions
//! (docs/reference.md sections 2 and 3), against closed-form moments, and against `imageproc`.
//!
//! Where `imageproc` and docs/reference.md differ:
//! - `grayscale_close` with `Mask::disk(r)` is the same operation (the same disk, the same
//!   in-image-only border rule), but only for `r <= 255`.
//! - `otsu_level` compares the between-class variances in `f64`, so on exact ties or near ties
//!   its choice may differ from the exact smallest-`t` rule; it returns 0 for a histogram with a
//!   single level, where docs/reference.md 2.4 has no threshold (an error).

use ibvs::features::ThesisFeatures;
use ibvs::vision::{
    self, GainTable, Params, Polarity, RawMoments, VisionError, binarize, close, dilate, enhance,
    erode, histogram, open_mask, otsu_threshold,
};
use image::{GrayImage, Luma};
use proptest::prelude::*;

// ---------------------------------------------------------------- naive references

/// Max (dilation) or min (erosion) over every in-image pixel at distance <= r: no chord table.
fn naive_morph(img: &GrayImage, r: u32, dilation: bool) -> GrayImage {
    let (w, h) = img.dimensions();
    let r2 = i64::from(r) * i64::from(r);
    GrayImage::from_fn(w, h, |x, y| {
        let mut acc = if dilation { 0u8 } else { 255u8 };
        for (xx, yy, p) in img.enumerate_pixels() {
            let (dx, dy) = (i64::from(xx) - i64::from(x), i64::from(yy) - i64::from(y));
            if dx * dx + dy * dy <= r2 {
                acc = if dilation {
                    acc.max(p[0])
                } else {
                    acc.min(p[0])
                };
            }
        }
        Luma([acc])
    })
}

fn naive_close(img: &GrayImage, r: u32) -> GrayImage {
    naive_morph(&naive_morph(img, r, true), r, false)
}

fn naive_open(img: &GrayImage, r: u32) -> GrayImage {
    naive_morph(&naive_morph(img, r, false), r, true)
}

/// Eq. 2.7 as written: round(255 / mean * (I + C)) half up, clamped, by integer division.
fn naive_enhance(img: &GrayImage, closed: &GrayImage) -> GrayImage {
    let n = u128::from(img.width() * img.height());
    let s: u128 = img.iter().map(|&p| u128::from(p)).sum();
    let data = img
        .iter()
        .zip(closed.iter())
        .map(|(&i, &c)| {
            let num = 255 * n * (u128::from(i) + u128::from(c));
            let (q, rem) = (num / s, num % s);
            let rounded = if 2 * rem >= s { q + 1 } else { q };
            rounded.min(255) as u8
        })
        .collect();
    GrayImage::from_raw(img.width(), img.height(), data).unwrap()
}

/// Otsu by exhaustive search: the variance w0 w1 (mean0 - mean1)^2 of every split as the exact
/// fraction (s0 n1 - s1 n0)^2 / (n0 n1 N^2) (without the common N^2), the first maximum wins.
/// Small histograms only (fewer than 2^18 pixels).
fn naive_otsu(hist: &[u64; 256]) -> Option<u8> {
    let n: u128 = hist.iter().map(|&c| u128::from(c)).sum();
    let mut best: Option<(u8, u128, u128)> = None;
    for t in 0..=254usize {
        let n0: u128 = hist[..=t].iter().map(|&c| u128::from(c)).sum();
        let s0: u128 = (0..=t).map(|i| i as u128 * u128::from(hist[i])).sum();
        let n1 = n - n0;
        let s1: u128 = (t + 1..256).map(|i| i as u128 * u128::from(hist[i])).sum();
        if n0 == 0 || n1 == 0 {
            continue;
        }
        let d = (s0 * n1).abs_diff(s1 * n0);
        let (num, den) = (d * d, n0 * n1);
        if best.is_none_or(|(_, bn, bd)| num * bd > bn * den) {
            best = Some((t as u8, num, den));
        }
    }
    best.map(|b| b.0)
}

/// `m_pq` straight from the definition.
fn naive_moment(mask: &GrayImage, p: u32, q: u32) -> u128 {
    mask.enumerate_pixels()
        .filter(|(_, _, px)| px[0] != 0)
        .map(|(u, v, _)| u128::from(u).pow(p) * u128::from(v).pow(q))
        .sum()
}

/// `mu_pq` straight from the definition in `f64`, and the sum of the absolute terms (its scale).
fn naive_central(mask: &GrayImage, p: i32, q: i32) -> (f64, f64) {
    let pts: Vec<(f64, f64)> = mask
        .enumerate_pixels()
        .filter(|(_, _, px)| px[0] != 0)
        .map(|(u, v, _)| (f64::from(u), f64::from(v)))
        .collect();
    let n = pts.len() as f64;
    let ug = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let vg = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let terms = pts
        .iter()
        .map(|&(u, v)| (u - ug).powi(p) * (v - vg).powi(q));
    let (sum, abs) = terms.fold((0.0, 0.0), |(s, a), t| (s + t, a + t.abs()));
    (sum, abs)
}

// ---------------------------------------------------------------- strategies

/// Random frames with sides 1..=max (so 1x1, 1xN and Nx1 occur) and random pixels.
fn frame(max: u32) -> impl Strategy<Value = GrayImage> {
    (1..=max, 1..=max).prop_flat_map(|(w, h)| {
        prop::collection::vec(any::<u8>(), (w * h) as usize)
            .prop_map(move |d| GrayImage::from_raw(w, h, d).unwrap())
    })
}

/// Frames with a few gray levels, a dark rectangle that touches a random border and noise:
/// closer to camera frames than uniform noise, so Otsu and the opening have real objects.
fn scene(max: u32) -> impl Strategy<Value = GrayImage> {
    (2..=max, 2..=max, 0..4u8, 1..=8u32, 0..=40u8, any::<u64>()).prop_map(
        |(w, h, side, size, noise, seed)| {
            GrayImage::from_fn(w, h, |u, v| {
                let touching = match side {
                    0 => u < size,
                    1 => v < size,
                    2 => u + size >= w,
                    _ => v + size >= h,
                };
                let hash = (u64::from(u) * 31 + u64::from(v) * 17 + seed)
                    .wrapping_mul(0x9E37_79B9_7F4A_7C15);
                let jitter = ((hash >> 40) % (u64::from(noise) + 1)) as u8;
                let base = if touching {
                    40
                } else {
                    150 + (u * 60 / w) as u8
                };
                Luma([base.saturating_add(jitter)])
            })
        },
    )
}

fn mask_of(img: &GrayImage, level: u8) -> GrayImage {
    GrayImage::from_fn(img.width(), img.height(), |u, v| {
        Luma([if img.get_pixel(u, v)[0] < level {
            255
        } else {
            0
        }])
    })
}

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig::with_cases(cases)
}

// ---------------------------------------------------------------- stages (docs/reference.md 2)

proptest! {
    #![proptest_config(config(96))]

    /// docs/reference.md 2.2: dilation, erosion and closing with disk(r), including r larger than the
    /// frame, equal the definitions.
    #[test]
    fn closing_equals_the_naive_disk_closing(img in frame(14), r in 0u32..20) {
        prop_assert_eq!(dilate(&img, r), naive_morph(&img, r, true));
        prop_assert_eq!(erode(&img, r), naive_morph(&img, r, false));
        prop_assert_eq!(close(&img, r), naive_close(&img, r));
    }

    /// docs/reference.md 2.2: the closing is extensive (C >= I) and idempotent.
    #[test]
    fn closing_is_extensive_and_idempotent(img in frame(16), r in 0u32..6) {
        let c = close(&img, r);
        prop_assert!(c.iter().zip(img.iter()).all(|(c, i)| c >= i));
        prop_assert_eq!(close(&c, r), c);
    }

    /// docs/reference.md 2.2: `imageproc::grayscale_close` with `Mask::disk(r)` is the same closing.
    #[test]
    fn closing_agrees_with_imageproc(img in frame(24), r in 0u8..12) {
        let mask = imageproc::morphology::Mask::disk(r);
        prop_assert_eq!(close(&img, u32::from(r)), imageproc::morphology::grayscale_close(&img, &mask));
    }

    /// docs/reference.md 2.3 (eq. 2.7): the integer gain table equals round-half-up of 255 (I+C) / mean.
    #[test]
    fn gain_equals_eq_2_7_rounded_half_up(img in frame(20), r in 0u32..4) {
        prop_assume!(img.iter().any(|&p| p > 0));
        let c = close(&img, r);
        let table = GainTable::of_image(&img).unwrap();
        prop_assert_eq!(enhance(&img, &c, &table), naive_enhance(&img, &c));
    }

    /// docs/reference.md 2.3 (eq. 2.7): the whole table for small sums, where exact halves
    /// (`255 N (I+C) / S = k + 1/2`) are frequent and must round up.
    #[test]
    fn gain_table_rounds_exact_halves_up(pixels in 1u64..64, frac in 0.0..1.0f64) {
        let sum = 1 + (frac * (255 * pixels - 1) as f64) as u64;
        let t = GainTable::from_sum(sum, pixels).unwrap();
        for x in 0..511u64 {
            let num = 255 * pixels * x;
            let (q, rem) = (num / sum, num % sum);
            let want = if 2 * rem >= sum { q + 1 } else { q }.min(255);
            prop_assert_eq!(u64::from(t.table[x as usize]), want, "S = {}, N = {}, I + C = {}", sum, pixels, x);
        }
    }

    /// docs/reference.md 2.4 (eq. 2.8/2.9): Otsu's threshold is the first maximiser of the exact
    /// between-class variance, on frames and on arbitrary small histograms.
    #[test]
    fn otsu_equals_the_exhaustive_exact_search(
        img in scene(20),
        counts in prop::collection::vec(0u64..1024, 256),
        sparse in prop::collection::vec((any::<u8>(), 1u64..1000), 2..5),
    ) {
        let h = histogram(&img);
        match naive_otsu(&h) {
            Some(t) => prop_assert_eq!(otsu_threshold(&h), Ok(t)),
            None => prop_assert!(otsu_threshold(&h).is_err()),
        }
        let h: [u64; 256] = counts.try_into().unwrap();
        prop_assert_eq!(otsu_threshold(&h).ok(), naive_otsu(&h));
        // A few occupied bins: many exact ties between the empty bins.
        let mut h = [0u64; 256];
        for (bin, c) in sparse {
            h[usize::from(bin)] += c;
        }
        prop_assert_eq!(otsu_threshold(&h).ok(), naive_otsu(&h));
    }

    /// docs/reference.md 2.4 vs `imageproc::otsu_level` (f64): equal except where the two exact
    /// variances are so close that f64 cannot order them.
    #[test]
    fn otsu_agrees_with_imageproc_away_from_ties(img in scene(32)) {
        let h = histogram(&img);
        if let Ok(t) = otsu_threshold(&h) {
            let theirs = imageproc::contrast::otsu_level(&img);
            if theirs != t {
                let var = |t: u8| {
                    let n0: f64 = h[..=usize::from(t)].iter().map(|&c| c as f64).sum();
                    let s0: f64 = (0..=usize::from(t)).map(|i| i as f64 * h[i] as f64).sum();
                    let n: f64 = h.iter().map(|&c| c as f64).sum();
                    let s: f64 = (0..256).map(|i| i as f64 * h[i] as f64).sum();
                    (s * n0 - n * s0).powi(2) / (n0 * (n - n0))
                };
                let (a, b) = (var(t), var(theirs));
                prop_assert!((a - b).abs() <= 1e-12 * a, "t = {}, imageproc {}: {} vs {}", t, theirs, a, b);
            }
        }
    }

    /// docs/reference.md 2.5-2.6: the mask is the opening of the Otsu binarization, object = 255.
    #[test]
    fn speckle_opening_equals_the_naive_opening(img in frame(14), rs in 0u32..8, level in any::<u8>()) {
        let b = mask_of(&img, level);
        prop_assert_eq!(open_mask(&b, rs), naive_open(&b, rs));
    }

    /// The whole front end is the composition of the naive stages (docs/reference.md 2.1-2.6).
    #[test]
    fn pipeline_equals_the_naive_composition(img in scene(18), r in 0u32..7, rs in 0u32..3, light in any::<bool>()) {
        let polarity = if light { Polarity::Light } else { Polarity::Dark };
        let params = Params { radius: r, speckle_radius: rs, polarity };
        let c = naive_close(&img, r);
        let e = naive_enhance(&img, &c);
        match (vision::preprocess(&img, &params), naive_otsu(&histogram(&e))) {
            (Ok(s), Some(t)) => {
                prop_assert_eq!(&s.closed, &c);
                prop_assert_eq!(&s.enhanced, &e);
                prop_assert_eq!(s.threshold, t);
                let b = GrayImage::from_fn(e.width(), e.height(), |u, v| {
                    let dark = e.get_pixel(u, v)[0] <= t;
                    Luma([if dark != light { 255 } else { 0 }])
                });
                prop_assert_eq!(&s.binary, &b);
                prop_assert_eq!(&s.mask, &naive_open(&b, rs));
            }
            (Err(VisionError::SingleLevel { .. }), None) => {}
            (got, want) => prop_assert!(false, "pipeline {:?} vs naive {:?}", got.map(|s| s.threshold), want),
        }
    }

    /// docs/reference.md 3: every raw moment up to order 6 is the exact sum, and the central moments
    /// agree with the direct sums to 1e-11 of their scale.
    #[test]
    fn moments_equal_the_direct_sums(img in frame(16), level in 1u8..=255) {
        let mask = mask_of(&img, level);
        let m = RawMoments::of_mask(&mask);
        for p in 0..=6u32 {
            for q in 0..=6 - p {
                prop_assert_eq!(m.get(p as usize, q as usize), naive_moment(&mask, p, q), "m{}{}", p, q);
            }
        }
        match m.central() {
            Err(e) => prop_assert_eq!((e, m.get(0, 0)), (VisionError::NoObject, 0)),
            Ok(mu) => {
                for p in 0..=6i32 {
                    for q in 0..=6 - p {
                        let (want, scale) = naive_central(&mask, p, q);
                        let got = mu.get(p as usize, q as usize);
                        prop_assert!((got - want).abs() <= 1e-11 * scale.max(1.0), "mu{}{}: {} vs {}", p, q, got, want);
                    }
                }
            }
        }
    }

    /// docs/reference.md 3 (eq. 3.5, 3.6): the thesis features are the formulas of the central moments.
    #[test]
    fn thesis_features_follow_eq_3_6(img in scene(24), level in 60u8..140, u0 in -50.0..50.0f64, v0 in -50.0..50.0f64) {
        let mask = mask_of(&img, level);
        let m = RawMoments::of_mask(&mask);
        prop_assume!(m.get(0, 0) > 1);
        let mu = |p, q| naive_central(&mask, p, q).0;
        match ThesisFeatures::from_raw(&m, u0, v0) {
            Ok(f) => {
                let (c1, s1) = (mu(2, 0) - mu(0, 2), 2.0 * mu(1, 1));
                let (c2, s2) = (mu(0, 3) - 3.0 * mu(2, 1), mu(3, 0) - 3.0 * mu(1, 2));
                let k = (mu(2, 0) + mu(0, 2)).powf(2.25);
                let n = m.get(0, 0) as f64;
                prop_assert!((f.xg - (m.get(1, 0) as f64 / n - u0)).abs() < 1e-9);
                prop_assert!((f.yg - (m.get(0, 1) as f64 / n - v0)).abs() < 1e-9);
                prop_assert_eq!(f.area, n);
                // alpha is ill-conditioned where mu11 and mu20 - mu02 both nearly vanish.
                if c1.hypot(s1) > 1e-6 * (mu(2, 0) + mu(0, 2)) {
                    prop_assert!((f.alpha - 0.5 * s1.atan2(c1)).abs() < 1e-9);
                }
                prop_assert!((f.sx - (0.1 - (c1 * c2 + s1 * s2) / k)).abs() < 1e-9);
                prop_assert!((f.sy - (s1 * c2 - c1 * s2) / k).abs() < 1e-9);
            }
            Err(e) => prop_assert!(matches!(e, ibvs::features::FeatureError::AlphaUndefined | ibvs::features::FeatureError::ZeroSpread), "{}", e),
        }
    }
}

// ---------------------------------------------------------------- closed forms and edge cases

/// Faulhaber: `sum_{k=0}^{n} k^p` in closed form for p = 0..=6.
fn power_sum(n: i128, p: u32) -> i128 {
    let (n2, n3) = (n * n, n * n * n);
    match p {
        0 => n + 1,
        1 => n * (n + 1) / 2,
        2 => n * (n + 1) * (2 * n + 1) / 6,
        3 => (n * (n + 1) / 2).pow(2),
        4 => n * (n + 1) * (2 * n + 1) * (3 * n2 + 3 * n - 1) / 30,
        5 => n2 * (n + 1) * (n + 1) * (2 * n2 + 2 * n - 1) / 12,
        6 => n * (n + 1) * (2 * n + 1) * (3 * n2 * n2 + 6 * n3 - 3 * n + 1) / 42,
        _ => unreachable!(),
    }
}

/// `sum_{k=a}^{b} k^p` for 0 <= a <= b.
fn range_sum(a: i128, b: i128, p: u32) -> u128 {
    let below = if a == 0 { 0 } else { power_sum(a - 1, p) };
    (power_sum(b, p) - below) as u128
}

proptest! {
    #![proptest_config(config(64))]

    /// docs/reference.md 3 / eq. 3.31: moments of rectangles, also touching the border and filling a
    /// frame of up to 4000 x 3000 pixels, equal the Faulhaber closed forms; mu20, mu02 and mu40
    /// equal `H W (W^2-1)/12`, `W H (H^2-1)/12`, `H W (W^2-1)(3W^2-7)/240`, the odd ones vanish.
    #[test]
    fn rectangle_moments_have_closed_forms(
        (fw, fh) in (1u32..4000, 1u32..3000),
        a in 0.0..1.0f64, b in 0.0..1.0f64, c in 0.0..1.0f64, d in 0.0..1.0f64,
    ) {
        let (u0, u1) = ((a * fw as f64) as u32, (b * fw as f64) as u32);
        let (v0, v1) = ((c * fh as f64) as u32, (d * fh as f64) as u32);
        let (u0, u1) = (u0.min(u1), u0.max(u1));
        let (v0, v1) = (v0.min(v1), v0.max(v1));
        // Row power sums of the rectangle, accumulated the way a backend does (RawMoments::add_row).
        let mut m = RawMoments::default();
        let mut s = [0u128; 7];
        for (p, sp) in s.iter_mut().enumerate() {
            *sp = range_sum(i128::from(u0), i128::from(u1), p as u32);
        }
        for v in v0..=v1 {
            m.add_row(u64::from(v), &s);
        }
        for p in 0..=6u32 {
            for q in 0..=6 - p {
                let want = range_sum(i128::from(u0), i128::from(u1), p) * range_sum(i128::from(v0), i128::from(v1), q);
                prop_assert_eq!(m.get(p as usize, q as usize), want);
            }
        }
        let (w, h) = (f64::from(u1 - u0 + 1), f64::from(v1 - v0 + 1));
        let mu = m.central().unwrap();
        let close = |got: f64, want: f64, scale: f64| (got - want).abs() <= 1e-12 * scale;
        let scale = |k: i32| (w * h) * (w.max(h)).powi(k);
        prop_assert!(close(mu.get(2, 0), h * w * (w * w - 1.0) / 12.0, scale(2)));
        prop_assert!(close(mu.get(0, 2), w * h * (h * h - 1.0) / 12.0, scale(2)));
        prop_assert!(close(mu.get(4, 0), h * w * (w * w - 1.0) * (3.0 * w * w - 7.0) / 240.0, scale(4)));
        for (p, q) in [(1, 1), (3, 0), (2, 1), (1, 2), (0, 3), (5, 0), (3, 2), (1, 4)] {
            let order = (p + q) as i32;
            prop_assert!(close(mu.get(p, q), 0.0, scale(order)), "mu{}{} = {}", p, q, mu.get(p, q));
        }
    }
}

/// Right triangle `{0 <= u <= v <= n}`: `m_pq = sum_v v^q S_p(v)` with Faulhaber's `S_p`.
#[test]
fn triangle_moments_equal_nested_closed_forms() {
    let n = 37u32;
    let mask = GrayImage::from_fn(n + 1, n + 1, |u, v| Luma([if u <= v { 255 } else { 0 }]));
    let m = RawMoments::of_mask(&mask);
    for p in 0..=6u32 {
        for q in 0..=6 - p {
            let want: i128 = (0..=i128::from(n))
                .map(|v| v.pow(q) * power_sum(v, p))
                .sum();
            assert_eq!(m.get(p as usize, q as usize) as i128, want, "m{p}{q}");
        }
    }
}

/// docs/reference.md 2.2: any radius beyond the frame's extent is the same whole-frame disk.
#[test]
fn huge_radii_equal_the_whole_frame_disk() {
    let img = GrayImage::from_fn(11, 4, |u, v| Luma([((u * 53 + v * 29) % 251) as u8]));
    let whole = naive_close(&img, 11 + 4);
    assert_eq!(close(&img, u32::MAX), whole);
    assert_eq!(close(&img, 13), whole);
    assert_eq!(
        open_mask(&binarize(&img, 99, Polarity::Dark), u32::MAX),
        naive_open(&binarize(&img, 99, Polarity::Dark), 15)
    );
}

/// docs/reference.md 2.2/2.6: r = 0 and rs = 0 are the identity.
#[test]
fn zero_radii_are_the_identity() {
    let img = GrayImage::from_fn(13, 7, |u, v| Luma([((u * 37 + v * 91) % 256) as u8]));
    assert_eq!(close(&img, 0), img);
    assert_eq!(dilate(&img, 0), img);
    assert_eq!(erode(&img, 0), img);
    let b = binarize(&img, 100, Polarity::Dark);
    assert_eq!(open_mask(&b, 0), b);
}

/// docs/reference.md 2.3-2.4: an all-white frame enhances to a single level (no Otsu threshold);
/// an all-black one has no gain; its full-frame mask has the moments of a rectangle.
#[test]
fn all_white_and_all_black_frames() {
    let white = GrayImage::from_pixel(9, 5, Luma([255]));
    assert_eq!(
        vision::preprocess(&white, &Params::default()).unwrap_err(),
        VisionError::SingleLevel { level: 255 }
    );
    assert_eq!(close(&white, 3), white);
    let m = RawMoments::of_mask(&white);
    assert_eq!(m.get(0, 0), 45);
    assert_eq!(m.get(3, 2), range_sum(0, 8, 3) * range_sum(0, 4, 2));
    let black = GrayImage::new(9, 5);
    assert_eq!(
        vision::preprocess(&black, &Params::default()).unwrap_err(),
        VisionError::AllBlack
    );
}

/// docs/reference.md 2.2: a dark object touching the border keeps its border pixels under the
/// closing: outside pixels are ignored, not read as black or white.
#[test]
fn objects_touching_the_border_are_not_grown_or_shrunk() {
    let img = GrayImage::from_fn(30, 20, |u, _| Luma([if u < 12 { 20 } else { 200 }]));
    let c = close(&img, 5);
    assert_eq!(c, img, "a half-plane edge is unchanged by a closing");
    let s = vision::preprocess(&img, &Params::default()).unwrap();
    assert_eq!(RawMoments::of_mask(&s.mask).get(0, 0), 12 * 20);
}

/// The frame size limit of the exact moments (`MAX_SIDE`).
#[test]
fn frames_larger_than_max_side_are_refused() {
    let wide = GrayImage::new(vision::MAX_SIDE + 1, 1);
    assert!(matches!(
        vision::check_frame_size(&wide),
        Err(VisionError::TooLarge { .. })
    ));
    assert!(vision::check_frame_size(&GrayImage::new(vision::MAX_SIDE, 1)).is_ok());
}
