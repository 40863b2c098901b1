//! Corners of the object in a binary mask, for point-based servoing: an N-gon fitted to the
//! outer contour of the largest object component (Moore-neighbour tracing).
//!
//! Douglas-Peucker gives the contour's dominant vertices, the least significant are dropped
//! until `N` remain, and every edge's line is fitted by least squares to the contour points away
//! from its two corners; consecutive lines are intersected. The front end's closing rounds the
//! object's convex corners with an arc of up to its radius `r` (docs/reference.md 2.2), so the
//! fit is accepted when every contour point lies in the band between the fitted polygon grown by
//! the tolerance and the same polygon with its convex corners rounded by `r`, shrunk by the
//! tolerance ([`explains`]). A corner hidden by an occluder or by the image border leaves a
//! contour that no N-gon explains (Table 5-4).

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

/// How the polygon fit judges a contour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitParams {
    /// Largest distance (px) of a contour point outside the fitted polygon, or inside its
    /// rounded twin, for the polygon to explain the contour.
    pub tolerance_px: f64,
    /// Radius (px) up to which convex corners may be rounded: the front end's closing radius.
    pub rounding_px: f64,
    /// A taught view needing more corners than this is not a polygon (e.g. the date core).
    pub max_corners: usize,
    /// Every corner of a polygon turns the outline by at least this (degrees); flatter
    /// vertices are where a curve was cut into chords.
    pub min_turn_deg: f64,
}

impl Default for FitParams {
    fn default() -> Self {
        Self {
            tolerance_px: 2.5,
            rounding_px: 10.0,
            max_corners: 12,
            min_turn_deg: 25.0,
        }
    }
}

/// Why no polygon with the asked corner count explains the object's contour.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CornerError {
    /// The mask has no object pixel.
    #[error("no object in the mask")]
    NoObject,
    /// The contour is not explained by an N-gon: a corner is hidden (or a new one appeared).
    #[error(
        "no {corners}-gon explains the contour: a contour point lies {worst_px:.1} px outside the \
         band of {tolerance_px} px{border}",
        border = if *at_border { " (the object touches the image border)" } else { "" }
    )]
    Unexplained {
        /// The corner count asked for.
        corners: usize,
        /// The fewest corners of a polygon that does explain it, if one with at most
        /// [`FitParams::max_corners`] does.
        explained_by: Option<usize>,
        /// The largest deviation of a contour point from the band (px).
        worst_px: f64,
        /// The tolerance (px).
        tolerance_px: f64,
        /// Whether the contour runs along the image border.
        at_border: bool,
    },
    /// The contour has no corners: no polygon of at most `max_corners` corners, each turning
    /// by at least `min_turn_deg`, explains it.
    #[error("the object is not a polygon: {reason}")]
    NotPolygonal {
        /// What failed.
        reason: String,
    },
}

fn cross(a: Pt, b: Pt) -> f64 {
    a.0 * b.1 - a.1 * b.0
}

fn sub(a: Pt, b: Pt) -> Pt {
    (a.0 - b.0, a.1 - b.1)
}

fn norm(a: Pt) -> f64 {
    a.0.hypot(a.1)
}

/// Twice the signed area (shoelace): positive when the vertices turn clockwise in the image
/// (y down).
fn signed_area2(poly: &[Pt]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| cross(poly[i], poly[(i + 1) % n])).sum()
}

fn segment_distance(p: Pt, a: Pt, b: Pt) -> f64 {
    let ab = sub(b, a);
    let l2 = ab.0 * ab.0 + ab.1 * ab.1;
    let t = if l2 > 0.0 {
        (((p.0 - a.0) * ab.0 + (p.1 - a.1) * ab.1) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm(sub(p, (a.0 + t * ab.0, a.1 + t * ab.1)))
}

/// Signed distance of `p` to a closed polygon's outline: positive outside, negative inside
/// (even-odd rule).
fn signed_distance(p: Pt, poly: &[Pt]) -> f64 {
    let n = poly.len();
    let mut d = f64::INFINITY;
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        d = d.min(segment_distance(p, a, b));
        if (a.1 > p.1) != (b.1 > p.1) && p.0 < a.0 + (p.1 - a.1) * (b.0 - a.0) / (b.1 - a.1) {
            inside = !inside;
        }
    }
    if inside { -d } else { d }
}

/// The polygon with every convex corner replaced by a circular arc of radius `r` tangent to its
/// two edges (the opening of the polygon by a disk of radius `r`, for convex corners), sampled
/// at a few points per arc. The arc shrinks where an edge is too short for it.
pub fn rounded(poly: &[Pt], r: f64) -> Vec<Pt> {
    let n = poly.len();
    if n < 3 || r <= 0.0 {
        return poly.to_vec();
    }
    let orient = signed_area2(poly).signum();
    let mut out = Vec::with_capacity(n * 9);
    for i in 0..n {
        let (p, v, q) = (poly[(i + n - 1) % n], poly[i], poly[(i + 1) % n]);
        let (a, b) = (sub(p, v), sub(q, v));
        let (la, lb) = (norm(a), norm(b));
        let turn = cross(sub(v, p), sub(q, v));
        if la == 0.0 || lb == 0.0 || turn * orient <= 0.0 {
            out.push(v); // concave or degenerate: the opening keeps it sharp
            continue;
        }
        let (ua, ub) = ((a.0 / la, a.1 / la), (b.0 / lb, b.1 / lb));
        let half = 0.5 * (ua.0 * ub.0 + ua.1 * ub.1).clamp(-1.0, 1.0).acos();
        // Tangent length r / tan(half), at most 45 % of either edge.
        let tangent = (r / half.tan()).min(0.45 * la.min(lb));
        let rho = tangent * half.tan();
        let dist = rho / half.sin();
        let bis = (ua.0 + ub.0, ua.1 + ub.1);
        let lbis = norm(bis);
        if lbis == 0.0 {
            out.push(v);
            continue;
        }
        let c = (v.0 + bis.0 / lbis * dist, v.1 + bis.1 / lbis * dist);
        let (t1, t2) = (
            (v.0 + ua.0 * tangent, v.1 + ua.1 * tangent),
            (v.0 + ub.0 * tangent, v.1 + ub.1 * tangent),
        );
        let (s1, s2) = (
            (t1.1 - c.1).atan2(t1.0 - c.0),
            (t2.1 - c.1).atan2(t2.0 - c.0),
        );
        let mut sweep = s2 - s1;
        while sweep > std::f64::consts::PI {
            sweep -= 2.0 * std::f64::consts::PI;
        }
        while sweep < -std::f64::consts::PI {
            sweep += 2.0 * std::f64::consts::PI;
        }
        const STEPS: usize = 8;
        for k in 0..=STEPS {
            let a = s1 + sweep * k as f64 / STEPS as f64;
            out.push((c.0 + rho * a.cos(), c.1 + rho * a.sin()));
        }
    }
    out
}

/// The largest amount (px) by which a contour point leaves the band between `poly` grown by
/// `params.tolerance_px` and `rounded(poly, rounding_px)` shrunk by it; 0 when all lie inside.
pub fn explains(contour: &[Pt], poly: &[Pt], params: &FitParams) -> f64 {
    let round = rounded(poly, params.rounding_px);
    let tol = params.tolerance_px;
    contour
        .iter()
        .map(|&p| {
            let outside = signed_distance(p, poly) - tol;
            let inside = -signed_distance(p, &round) - tol;
            outside.max(inside).max(0.0)
        })
        .fold(0.0, f64::max)
}

/// Indices of `n` dominant vertices of the closed contour: Douglas-Peucker, then the vertex
/// nearest the chord of its neighbours dropped until `n` remain. `None` when fewer are found.
fn dominant_vertices(contour: &[Pt], n: usize) -> Option<Vec<usize>> {
    let mut idx = simplify_closed(contour, 1.0);
    if idx.len() < n {
        idx = simplify_closed(contour, 0.5);
    }
    if idx.len() < n {
        return None;
    }
    while idx.len() > n {
        let m = idx.len();
        let k = (0..m)
            .min_by(|&a, &b| {
                let s = |k: usize| {
                    point_line_distance(
                        contour[idx[k]],
                        contour[idx[(k + m - 1) % m]],
                        contour[idx[(k + 1) % m]],
                    )
                };
                s(a).total_cmp(&s(b))
            })
            .unwrap_or(0);
        idx.remove(k);
    }
    Some(idx)
}

/// Fits an `n`-gon to the closed contour, each edge by least squares away from its corners.
/// Returns the corners in contour order, or `None` when the contour has fewer than `n`
/// dominant vertices or two consecutive edges are parallel.
fn fit_ngon(contour: &[Pt], n: usize, params: &FitParams) -> Option<Vec<Pt>> {
    if n < 3 || contour.len() < 2 * n {
        return None;
    }
    let idx = dominant_vertices(contour, n)?;
    let len = contour.len();
    let mut corners: Vec<Pt> = idx.iter().map(|&i| contour[i]).collect();
    for _ in 0..3 {
        let orient = signed_area2(&corners).signum();
        // How far from each corner its rounding may reach along the edges.
        let reach: Vec<f64> = (0..n)
            .map(|k| {
                let (p, v, q) = (corners[(k + n - 1) % n], corners[k], corners[(k + 1) % n]);
                let (a, b) = (sub(p, v), sub(q, v));
                let (la, lb) = (norm(a), norm(b));
                if la == 0.0 || lb == 0.0 || cross(sub(v, p), sub(q, v)) * orient <= 0.0 {
                    return params.tolerance_px + 1.0;
                }
                let c = ((a.0 * b.0 + a.1 * b.1) / (la * lb)).clamp(-1.0, 1.0);
                let half = 0.5 * c.acos();
                params.rounding_px / half.tan().max(1e-3) + params.tolerance_px + 1.0
            })
            .collect();
        let mut lines = Vec::with_capacity(n);
        for k in 0..n {
            let (s, e) = (idx[k], idx[(k + 1) % n]);
            let span = (e + len - s) % len;
            let (a, b) = (corners[k], corners[(k + 1) % n]);
            let edge = norm(sub(b, a));
            let (ta, tb) = (reach[k].min(0.3 * edge), reach[(k + 1) % n].min(0.3 * edge));
            let pts: Vec<Pt> = (0..=span)
                .map(|t| contour[(s + t) % len])
                .filter(|&p| norm(sub(p, a)) >= ta && norm(sub(p, b)) >= tb)
                .collect();
            let pts = if pts.len() >= 2 {
                pts
            } else {
                (0..=span).map(|t| contour[(s + t) % len]).collect()
            };
            lines.push(fit_line(&pts)?);
        }
        corners = (0..n)
            .map(|k| intersect(lines[(k + n - 1) % n], lines[k]))
            .collect::<Option<Vec<Pt>>>()?;
    }
    corners
        .iter()
        .all(|p| p.0.is_finite() && p.1.is_finite())
        .then_some(corners)
}

/// The contour as points, and whether it runs along the image border.
fn contour_of(mask: &GrayImage) -> (Vec<Pt>, bool) {
    let (w, h) = (i64::from(mask.width()), i64::from(mask.height()));
    let c = trace_contour(mask);
    let border = c
        .iter()
        .any(|&(x, y)| x == 0 || y == 0 || x == w - 1 || y == h - 1);
    (
        c.into_iter().map(|(x, y)| (x as f64, y as f64)).collect(),
        border,
    )
}

/// The smallest turn (degrees) of the outline at any corner.
fn smallest_turn_deg(poly: &[Pt]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|k| {
            let (p, v, q) = (poly[(k + n - 1) % n], poly[k], poly[(k + 1) % n]);
            let (a, b) = (sub(v, p), sub(q, v));
            cross(a, b).atan2(a.0 * b.0 + a.1 * b.1).abs().to_degrees()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The fewest-corner polygon (3 to `max_corners` corners) that explains the contour.
fn fewest_corners(contour: &[Pt], params: &FitParams) -> Option<Vec<Pt>> {
    (3..=params.max_corners)
        .filter_map(|n| fit_ngon(contour, n, params))
        .find(|poly| explains(contour, poly, params) == 0.0)
}

/// The corners (pixel coordinates, contour order) of the fewest-corner polygon that explains
/// the object's contour: what a taught view's corners are. Fails with
/// [`CornerError::NotPolygonal`] when no polygon of at most `max_corners` does, or when one of
/// its corners turns by less than `min_turn_deg` (a curve cut into chords).
pub fn polygon_corners(mask: &GrayImage, params: &FitParams) -> Result<Vec<Pt>, CornerError> {
    let (contour, _) = contour_of(mask);
    if contour.is_empty() {
        return Err(CornerError::NoObject);
    }
    let poly = fewest_corners(&contour, params).ok_or_else(|| CornerError::NotPolygonal {
        reason: format!(
            "no polygon of at most {} corners explains its contour within {} px",
            params.max_corners, params.tolerance_px
        ),
    })?;
    let turn = smallest_turn_deg(&poly);
    if turn < params.min_turn_deg {
        return Err(CornerError::NotPolygonal {
            reason: format!(
                "its {}-gon has a corner turning by {turn:.1} deg, less than {} deg",
                poly.len(),
                params.min_turn_deg
            ),
        });
    }
    Ok(poly)
}

/// The `n` corners (pixel coordinates, contour order) of the `n`-gon fitted to the object's
/// contour, when it explains the contour (see [`explains`]) and the object does not touch the
/// image border (where the border cuts the object, the outline there is the border's, and a
/// cut-off pair of corners leaves a quadrilateral that any 4-gon explains).
pub fn fit_polygon(mask: &GrayImage, n: usize, params: &FitParams) -> Result<Vec<Pt>, CornerError> {
    let (contour, at_border) = contour_of(mask);
    if contour.is_empty() {
        return Err(CornerError::NoObject);
    }
    let fit = fit_ngon(&contour, n, params);
    let worst = fit
        .as_ref()
        .map_or(f64::INFINITY, |p| explains(&contour, p, params));
    match fit {
        Some(p) if worst == 0.0 && !at_border => Ok(p),
        _ => Err(CornerError::Unexplained {
            corners: n,
            explained_by: fewest_corners(&contour, params).map(|p| p.len()),
            worst_px: worst,
            tolerance_px: params.tolerance_px,
            at_border,
        }),
    }
}

/// The object's corners (pixel coordinates, contour order): [`polygon_corners`] with the
/// tolerance `tol` (px) and the default rounding; an empty list when the object is not a
/// polygon or the mask is empty.
#[cfg(test)]
pub fn detect_corners(mask: &GrayImage, tol: f64) -> Vec<Pt> {
    let params = FitParams {
        tolerance_px: tol,
        ..FitParams::default()
    };
    polygon_corners(mask, &params).unwrap_or_default()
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

    fn nearest(c: &[Pt], q: Pt) -> f64 {
        c.iter()
            .map(|p| (p.0 - q.0).hypot(p.1 - q.1))
            .fold(f64::MAX, f64::min)
    }

    /// A rectangle `w x h` centred at `(cx, cy)`, turned by `deg`.
    fn rect(cx: f64, cy: f64, w: f64, h: f64, deg: f64) -> Vec<Pt> {
        let (s, c) = deg.to_radians().sin_cos();
        [(-w, -h), (w, -h), (w, h), (-w, h)]
            .iter()
            .map(|&(x, y)| (cx + 0.5 * (c * x - s * y), cy + 0.5 * (s * x + c * y)))
            .collect()
    }

    #[test]
    fn quadrilateral_has_four_subpixel_corners() {
        let quad = [(20.3, 15.2), (90.7, 25.1), (80.2, 70.6), (25.5, 60.4)];
        let mask = filled(&quad, 120, 90);
        let p = FitParams::default();
        let c = fit_polygon(&mask, 4, &p).unwrap();
        for q in quad {
            assert!(nearest(&c, q) < 1.5, "corner {q:?}: {c:?}");
        }
        assert_eq!(polygon_corners(&mask, &p).unwrap().len(), 4);
    }

    #[test]
    fn corners_rounded_by_the_closing_are_still_found_at_any_roll() {
        // The front end's closing rounds convex corners with an arc of radius 10 px: the
        // fitted lines are intersected where the sharp corners were.
        let p = FitParams::default();
        for deg in (0..=180).step_by(15) {
            let sharp = rect(100.3, 80.4, 120.0, 70.0, f64::from(deg));
            let mask = filled(&rounded(&sharp, 10.0), 200, 160);
            let c = fit_polygon(&mask, 4, &p).unwrap_or_else(|e| panic!("{deg} deg: {e}"));
            for &q in &sharp {
                assert!(nearest(&c, q) < 1.5, "{deg} deg: corner {q:?}: {c:?}");
            }
            assert_eq!(polygon_corners(&mask, &p).unwrap().len(), 4, "{deg} deg");
        }
    }

    #[test]
    fn a_hidden_corner_is_a_corner_count_mismatch() {
        // Table 5-4: a card hides one corner; the outline is a pentagon no 4-gon explains.
        let pent = [
            (20.0, 20.0),
            (70.0, 20.0),
            (100.0, 40.0),
            (100.0, 70.0),
            (20.0, 70.0),
        ];
        let mask = filled(&pent, 120, 90);
        let p = FitParams::default();
        match fit_polygon(&mask, 4, &p) {
            Err(CornerError::Unexplained {
                explained_by,
                at_border,
                worst_px,
                ..
            }) => {
                assert_eq!(explained_by, Some(5));
                assert!(!at_border && worst_px > 1.0);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(detect_corners(&mask, 2.5).len(), 5);
    }

    #[test]
    fn a_corner_outside_the_image_is_a_mismatch_at_the_border() {
        let sharp = rect(10.0, 50.0, 60.0, 40.0, 20.0);
        let mask = filled(&sharp, 120, 90);
        assert!(matches!(
            fit_polygon(&mask, 4, &FitParams::default()),
            Err(CornerError::Unexplained {
                at_border: true,
                ..
            })
        ));
    }

    #[test]
    fn a_curved_outline_is_not_a_polygon() {
        // A lens (two circular arcs meeting at two tips), like the date core.
        let mut lens = Vec::new();
        for k in 0..=40 {
            let a = (-60.0 + 3.0 * f64::from(k)).to_radians();
            lens.push((100.0 + 120.0 * a.sin(), 80.0 - 120.0 * a.cos() + 90.0));
        }
        for k in 0..=40 {
            let a = (120.0 + 3.0 * f64::from(k)).to_radians();
            lens.push((100.0 + 120.0 * a.sin(), 80.0 - 120.0 * a.cos() - 90.0));
        }
        let mask = filled(&lens, 200, 160);
        assert!(matches!(
            polygon_corners(&mask, &FitParams::default()),
            Err(CornerError::NotPolygonal { .. })
        ));
    }

    #[test]
    fn rounding_keeps_concave_corners_and_cuts_convex_ones() {
        // An L shape: five convex corners, one concave.
        let l = [
            (0.0, 0.0),
            (40.0, 0.0),
            (40.0, 20.0),
            (20.0, 20.0),
            (20.0, 40.0),
            (0.0, 40.0),
        ];
        let r = rounded(&l, 5.0);
        assert!(r.contains(&(20.0, 20.0)));
        assert!(!r.contains(&(0.0, 0.0)));
        // The arc at (0, 0) passes r (sqrt 2 - 1) from the corner along the bisector.
        let d = r.iter().map(|p| p.0.hypot(p.1)).fold(f64::MAX, f64::min);
        assert!((d - 5.0 * (2f64.sqrt() - 1.0)).abs() < 0.05, "{d}");
    }

    #[test]
    fn empty_mask_has_no_corner() {
        assert!(detect_corners(&GrayImage::new(10, 10), 2.0).is_empty());
        assert_eq!(
            fit_polygon(&GrayImage::new(10, 10), 4, &FitParams::default()),
            Err(CornerError::NoObject)
        );
    }
}
