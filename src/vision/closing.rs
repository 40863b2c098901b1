//! Grayscale dilation, erosion and closing with the flat disk (thesis 2.2, docs/reference.md 2.2).
//!
//! The disk of radius `r` is `{(dx, dy): dx^2 + dy^2 <= r^2}`. Only in-image pixels of the
//! footprint take part (dilation pads with 0, erosion with 255), as OpenCV's default border.
//! This is the plain O(r^2) reference; `crate::fast` has the O(r) twin.

use image::GrayImage;

/// Half widths of the disk's chords: entry `dy + r` is the largest `dx` with `dx^2 + dy^2 <= r^2`.
///
/// ```
/// assert_eq!(ibvs::vision::disk_half_widths(2), vec![0, 1, 2, 1, 0]);
/// let pixels: u32 = ibvs::vision::disk_half_widths(10).iter().map(|w| 2 * w + 1).sum();
/// assert_eq!(pixels, 317);
/// ```
pub fn disk_half_widths(r: u32) -> Vec<u32> {
    let r = i64::from(r);
    (-r..=r)
        .map(|dy| {
            let rem = r * r - dy * dy;
            // Integer square root, exact: the largest w with w^2 <= rem.
            let mut w = (rem as f64).sqrt() as i64;
            while w * w > rem {
                w -= 1;
            }
            while (w + 1) * (w + 1) <= rem {
                w += 1;
            }
            w as u32
        })
        .collect()
}

/// The radius that gives the same morphology as `r` on a `w x h` frame: a disk of radius
/// `>= (w - 1) + (h - 1)` already covers the whole frame from every pixel, so a larger one gives
/// the same result. Every backend clamps with this, which keeps huge radii cheap and overflow-free.
///
/// ```
/// assert_eq!(ibvs::vision::closing::effective_radius(u32::MAX, 5, 3), 6);
/// assert_eq!(ibvs::vision::closing::effective_radius(2, 5, 3), 2);
/// ```
pub fn effective_radius(r: u32, w: u32, h: u32) -> u32 {
    r.min(w.saturating_sub(1).saturating_add(h.saturating_sub(1)))
}

fn morph(img: &GrayImage, r: u32, dilation: bool) -> GrayImage {
    let (w, h) = img.dimensions();
    let r = effective_radius(r, w, h);
    let half = disk_half_widths(r);
    let ri = r as i64;
    let src = img.as_raw();
    let mut out = GrayImage::new(w, h);
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let mut acc: u8 = if dilation { 0 } else { 255 };
            for dy in -ri..=ri {
                let yy = y + dy;
                if yy < 0 || yy >= h as i64 {
                    continue;
                }
                let hw = half[(dy + ri) as usize] as i64;
                let x0 = (x - hw).max(0);
                let x1 = (x + hw).min(w as i64 - 1);
                let row = &src[(yy as usize) * w as usize..][..w as usize];
                for &p in &row[x0 as usize..=x1 as usize] {
                    acc = if dilation { acc.max(p) } else { acc.min(p) };
                }
            }
            out.as_mut()[(y as usize) * w as usize + x as usize] = acc;
        }
    }
    out
}

/// Grayscale dilation: the maximum over the in-image pixels of the disk around each pixel.
pub fn dilate(img: &GrayImage, r: u32) -> GrayImage {
    morph(img, r, true)
}

/// Grayscale erosion: the minimum over the in-image pixels of the disk around each pixel.
pub fn erode(img: &GrayImage, r: u32) -> GrayImage {
    morph(img, r, false)
}

/// Grayscale closing (dilation, then erosion) with the disk of radius `r`; `r = 0` is the identity.
///
/// ```
/// let img = image::GrayImage::from_raw(3, 1, vec![9, 0, 9]).unwrap();
/// assert_eq!(ibvs::vision::close(&img, 1).into_raw(), vec![9, 9, 9]);
/// ```
pub fn close(img: &GrayImage, r: u32) -> GrayImage {
    erode(&dilate(img, r), r)
}
