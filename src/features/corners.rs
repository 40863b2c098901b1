//! Corners of the object in a binary mask, for point-based servoing: the outer contour of the
//! largest object component (Moore-neighbour tracing), simplified by Douglas-Peucker, then each
//! corner refined to the intersection of the lines fitted to its two neighbouring edges.

use image::GrayImage;

/// Pixel coordinates `(u, v)`.
pub type Pt = (f64, f64);

/// Pixels of the largest 8-connected object component, as a 0/1 grid.
fn largest_component(mask: &GrayImage) -> Option<(Vec<u8>, usize, usize)> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let src = mask.as_raw();
    let mut label = vec![0u32; w * h];
    let mut best = (0usize, 0u32);
    let mut next = 0u32;
    let mut stack = Vec::new();
    for start in 0..w * h {
        if src[start] == 0 || label[start] != 0 {
            continue;
        }
        next += 1;
        label[start] = next;
        stack.push(start);
        let mut size = 0usize;
        while let Some(i) = stack.pop() {
            size += 1;
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let j = ny as usize * w + nx as usize;
                    if src[j] != 0 && label[j] == 0 {
                        label[j] = next;
                        stack.push(j);
                    }
                }
            }
        }
        if size > best.0 {
            best = (size, next);
        }
    }
    if best.0 == 0 {
        return None;
    }
    let grid = label.iter().map(|&l| u8::from(l == best.1)).collect();
    Some((grid, w, h))
}

/// The outer boundary pixels of the largest component, in tracing order (Moore neighbourhood,
/// stopped when the start pixel is re-entered from the same direction: Jacob's criterion).
pub fn trace_contour(mask: &GrayImage) -> Vec<(i64, i64)> {
    let Some((grid, w, h)) = largest_component(mask) else {
        return Vec::new();
    };
    let at = |x: i64, y: i64| {
        x >= 0 && y >= 0 && x < w as i64 && y < h as i64 && grid[y as usize * w + x as usize] != 0
    };
    let Some(first) = grid.iter().position(|&g| g != 0) else {
        return Vec::new();
    };
    let start = ((first % w) as i64, (first / w) as i64);
    // Neighbours clockwise in image coordinates (y down), starting west.
    const DIRS: [(i64, i64); 8] = [
        (-1, 0),
        (-1, -1),
        (0, -1),
        (1, -1),
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
    ];
    let mut contour = vec![start];
    // The raster-first pixel's west neighbour is background: start the scan there.
    let mut cur = start;
    let mut back = 0usize;
    let limit = 2 * grid.len() + 8;
    loop {
        let mut found = None;
        for k in 1..=8 {
            let d = (back + k) % 8;
            let (nx, ny) = (cur.0 + DIRS[d].0, cur.1 + DIRS[d].1);
            if at(nx, ny) {
                found = Some((d, (nx, ny)));
                break;
            }
        }
        let Some((d, next)) = found else {
            return contour; // an isolated pixel
        };
        // Stop when the first move repeats (the start may be visited twice on a thin part).
        if cur == start && contour.len() > 1 && next == contour[1] {
            contour.pop();
            break;
        }
        // The new backtrack: the background cell examined just before `next`, seen from `next`.
        let bg_dir = DIRS[(d + 7) % 8];
        let bg = (cur.0 + bg_dir.0, cur.1 + bg_dir.1);
        back = DIRS
            .iter()
            .position(|&(dx, dy)| (next.0 + dx, next.1 + dy) == bg)
            .unwrap_or((d + 4) % 8);
        contour.push(next);
        cur = next;
        if contour.len() > limit {
            break;
        }
    }
    contour
}

fn point_line_distance(p: Pt, a: Pt, b: Pt) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = (dx * dx + dy * dy).sqrt();
    if len == 0.0 {
        ((p.0 - a.0).powi(2) + (p.1 - a.1).powi(2)).sqrt()
    } else {
        ((p.0 - a.0) * dy - (p.1 - a.1) * dx).abs() / len
    }
}

/// Douglas-Peucker on the open chain `pts[lo..=hi]`: indices of the kept vertices (exclusive of `hi`).
fn douglas_peucker(pts: &[Pt], lo: usize, hi: usize, tol: f64, keep: &mut Vec<usize>) {
    let mut far = (0.0, lo);
    for i in lo + 1..hi {
        let d = point_line_distance(pts[i], pts[lo], pts[hi]);
        if d > far.0 {
            far = (d, i);
        }
    }
    if far.0 > tol {
        douglas_peucker(pts, lo, far.1, tol, keep);
        douglas_peucker(pts, far.1, hi, tol, keep);
    } else {
        keep.push(lo);
    }
}

/// Indices (into `contour`) of the vertices of the closed contour simplified with tolerance `tol`.
pub fn simplify_closed(contour: &[Pt], tol: f64) -> Vec<usize> {
    let n = contour.len();
    if n < 3 {
        return (0..n).collect();
    }
    // Split the closed curve at two far-apart points so that neither half is degenerate.
    let far_from = |a: usize| {
        (0..n)
            .max_by(|&i, &j| {
                let di =
                    (contour[i].0 - contour[a].0).powi(2) + (contour[i].1 - contour[a].1).powi(2);
                let dj =
                    (contour[j].0 - contour[a].0).powi(2) + (contour[j].1 - contour[a].1).powi(2);
                di.total_cmp(&dj)
            })
            .unwrap_or(0)
    };
    let a = far_from(0);
    let b = far_from(a);
    let (a, b) = (a.min(b), a.max(b));
    let mut ring: Vec<Pt> = contour[a..].to_vec();
    ring.extend_from_slice(&contour[..a]);
    let split = b - a;
    ring.push(ring[0]);
    let mut keep = Vec::new();
    douglas_peucker(&ring, 0, split, tol, &mut keep);
    douglas_peucker(&ring, split, ring.len() - 1, tol, &mut keep);
    // Drop vertices whose removal changes the outline by less than `tol` (DP's split points
    // are not always corners).
    loop {
        let m = keep.len();
        if m <= 3 {
            break;
        }
        let mut removed = false;
        for k in 0..m {
            let (p, c, nx) = (keep[(k + m - 1) % m], keep[k], keep[(k + 1) % m]);
            if point_line_distance(ring[c], ring[p], ring[nx]) <= tol {
                keep.remove(k);
                removed = true;
                break;
            }
        }
        if !removed {
            break;
        }
    }
    keep.into_iter().map(|i| (i + a) % n).collect()
}

/// Least-squares line through points: (centre, unit direction).
fn fit_line(pts: &[Pt]) -> Option<(Pt, Pt)> {
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p.0 - mx, p.1 - my);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some(((mx, my), (theta.cos(), theta.sin())))
}

fn intersect(l1: (Pt, Pt), l2: (Pt, Pt)) -> Option<Pt> {
    let ((p, d), (q, e)) = (l1, l2);
    let den = d.0 * e.1 - d.1 * e.0;
    if den.abs() < 1e-6 {
        return None;
    }
    let t = ((q.0 - p.0) * e.1 - (q.1 - p.1) * e.0) / den;
    Some((p.0 + t * d.0, p.1 + t * d.1))
}

/// The object's corners (pixel coordinates, contour order), refined to sub-pixel accuracy.
/// Returns an empty list for an empty mask.
pub fn detect_corners(mask: &GrayImage, tol: f64) -> Vec<Pt> {
    let contour: Vec<Pt> = trace_contour(mask)
        .into_iter()
        .map(|(x, y)| (x as f64, y as f64))
        .collect();
    let idx = simplify_closed(&contour, tol);
    let m = idx.len();
    if m < 3 {
        return idx.iter().map(|&i| contour[i]).collect();
    }
    let n = contour.len();
    // Each edge's line is fitted to its contour points away from both ends (the pixel
    // staircase rounds corners over a few pixels).
    let lines: Vec<Option<(Pt, Pt)>> = (0..m)
        .map(|k| {
            let (s, e) = (idx[k], idx[(k + 1) % m]);
            let len = (e + n - s) % n;
            let trim = (len / 8).max(1).min(len / 2);
            let pts: Vec<Pt> = (trim..=len.saturating_sub(trim))
                .map(|t| contour[(s + t) % n])
                .collect();
            fit_line(&pts)
        })
        .collect();
    (0..m)
        .map(|k| {
            let prev = lines[(k + m - 1) % m];
            let next = lines[k];
            let raw = contour[idx[k]];
            match (prev, next) {
                (Some(a), Some(b)) => match intersect(a, b) {
                    // A refined corner far from the traced one means nearly parallel edges: keep the traced one.
                    Some(p) if (p.0 - raw.0).hypot(p.1 - raw.1) <= 4.0 * tol => p,
                    _ => raw,
                },
                _ => raw,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled(poly: &[Pt], w: u32, h: u32) -> GrayImage {
        let mut img = GrayImage::new(w, h);
        for v in 0..h {
            for u in 0..w {
                let (x, y) = (u as f64, v as f64);
                let mut inside = false;
                let n = poly.len();
                for i in 0..n {
                    let (a, b) = (poly[i], poly[(i + 1) % n]);
                    if (a.1 > y) != (b.1 > y) && x < a.0 + (y - a.1) * (b.0 - a.0) / (b.1 - a.1) {
                        inside = !inside;
                    }
                }
                if inside {
                    img.put_pixel(u, v, image::Luma([255]));
                }
            }
        }
        img
    }

    #[test]
    fn quadrilateral_has_four_subpixel_corners() {
        let quad = [(20.3, 15.2), (90.7, 25.1), (80.2, 70.6), (25.5, 60.4)];
        let c = detect_corners(&filled(&quad, 120, 90), 2.0);
        assert_eq!(c.len(), 4, "{c:?}");
        for q in quad {
            let d = c
                .iter()
                .map(|p| (p.0 - q.0).hypot(p.1 - q.1))
                .fold(f64::MAX, f64::min);
            assert!(d < 1.5, "corner {q:?} found {d} px away: {c:?}");
        }
    }

    #[test]
    fn rectangle_with_a_cut_corner_has_five() {
        // Table 5-4: a hidden corner turns the rectangle into a pentagon.
        let pent = [
            (20.0, 20.0),
            (70.0, 20.0),
            (100.0, 40.0),
            (100.0, 70.0),
            (20.0, 70.0),
        ];
        assert_eq!(detect_corners(&filled(&pent, 120, 90), 2.0).len(), 5);
    }

    #[test]
    fn empty_mask_has_no_corner() {
        assert!(detect_corners(&GrayImage::new(10, 10), 2.0).is_empty());
    }
}
