//! The renderer: what the true camera sees from a pose, as an 8-bit frame.
//!
//! The target and the occluder are clipped to the space in front of the camera, projected through
//! the true pinhole (`u = f x / z + u0`, docs/reference.md 1) and rasterized with anti-aliasing that is
//! exact along each row and supersampled across rows (`sim.supersample` sub-rows per row). Then
//! the illumination gain, the speckles and the noise are applied. Everything random comes from a
//! ChaCha stream keyed by the seed and the frame index, so a frame is a pure function of
//! (scenario, pose, index).

use super::scenario::{Illumination, Scenario, SpeckleSpec};
use super::target::outline;
use image::GrayImage;
use nalgebra::{Isometry3, Point2, Point3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Points closer to the camera than this (m) are clipped away before projection.
const NEAR: f64 = 1e-3;

/// Everything the renderer needs, resolved from a scenario once.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// True focal length (pixels).
    pub focal: f64,
    /// True principal point (pixels).
    pub principal: (f64, f64),
    /// The target's outline in the world frame.
    pub target: Vec<Point3<f64>>,
    /// The origin of the target frame (the shape's centre) in the world.
    pub target_centre: Point3<f64>,
    /// Gray level of the target.
    pub target_gray: u8,
    /// The occluder's outline in the world frame and its gray level.
    pub occluder: Option<(Vec<Point3<f64>>, u8)>,
    /// Gray level of the table.
    pub background: u8,
    /// Standard deviation of the additive noise (gray levels).
    pub noise_sigma: f64,
    /// Speckles drawn on every frame.
    pub speckles: Option<SpeckleSpec>,
    /// Sub-rows per pixel row.
    pub supersample: u32,
    /// Seed of the noise and speckles.
    pub seed: u64,
    /// Illumination gain per pixel, row-major.
    gain: Vec<f32>,
}

/// One rendered frame and the ground truth behind it.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The 8-bit image.
    pub image: GrayImage,
    /// The camera pose in the world it was rendered from.
    pub camera_pose: Isometry3<f64>,
    /// True depth of the target's centre along the optical axis (m; negative behind the camera).
    pub true_depth: f64,
    /// Area of the target's projection inside the image (pixels, anti-aliased coverage sum).
    pub target_coverage: f64,
}

impl Scene {
    /// Resolves a scenario's camera, target, occluder and disturbances.
    pub fn from_scenario(sc: &Scenario) -> Self {
        let pose = sc.target.pose.isometry();
        let target = outline(&sc.target.shape)
            .into_iter()
            .map(|p| pose * Point3::new(p.x, p.y, 0.0))
            .collect();
        let (w, h) = (sc.camera.width, sc.camera.height);
        Self {
            width: w,
            height: h,
            focal: sc.camera.focal,
            principal: sc.camera.principal(),
            target,
            target_centre: pose * Point3::origin(),
            target_gray: sc.target.gray,
            occluder: sc.occluder.as_ref().map(|o| {
                (
                    o.vertices
                        .iter()
                        .map(|v| Point3::new(v[0], v[1], v[2]))
                        .collect(),
                    o.gray,
                )
            }),
            background: sc.scene.background,
            noise_sigma: sc.scene.noise_sigma,
            speckles: sc.scene.speckles.clone(),
            supersample: sc.sim.supersample,
            seed: sc.sim.seed,
            gain: gain_field(&sc.scene.illumination, w, h),
        }
    }

    /// The projection of world points seen from `camera` (camera frame in world), clipped to
    /// `z >= NEAR`, in pixels.
    pub fn project(&self, camera: &Isometry3<f64>, world: &[Point3<f64>]) -> Vec<Point2<f64>> {
        let inv = camera.inverse();
        let cam: Vec<Point3<f64>> = world.iter().map(|p| inv * p).collect();
        clip_near(&cam)
            .into_iter()
            .map(|p| {
                Point2::new(
                    self.focal * p.x / p.z + self.principal.0,
                    self.focal * p.y / p.z + self.principal.1,
                )
            })
            .collect()
    }
}

/// The illumination gain of every pixel.
fn gain_field(ill: &Illumination, w: u32, h: u32) -> Vec<f32> {
    let (wf, hf) = (f64::from(w), f64::from(h));
    let mut g = Vec::with_capacity((w * h) as usize);
    for v in 0..h {
        for u in 0..w {
            let (uf, vf) = (f64::from(u), f64::from(v));
            let x = match ill {
                Illumination::Uniform => 1.0,
                Illumination::Dark { level } => *level,
                Illumination::Gradient {
                    from,
                    to,
                    direction_deg,
                } => {
                    // Position along the direction, normalised to [0, 1] over the image.
                    let (c, s) = (
                        direction_deg.to_radians().cos(),
                        direction_deg.to_radians().sin(),
                    );
                    let proj = |a: f64, b: f64| a * c + b * s;
                    let corners = [
                        proj(0.0, 0.0),
                        proj(wf - 1.0, 0.0),
                        proj(0.0, hf - 1.0),
                        proj(wf - 1.0, hf - 1.0),
                    ];
                    let lo = corners.iter().copied().fold(f64::MAX, f64::min);
                    let hi = corners.iter().copied().fold(f64::MIN, f64::max);
                    let t = if hi > lo {
                        (proj(uf, vf) - lo) / (hi - lo)
                    } else {
                        0.0
                    };
                    from + (to - from) * t
                }
                Illumination::Spot {
                    base,
                    peak,
                    center,
                    radius,
                } => {
                    let d2 = (uf - center[0]).powi(2) + (vf - center[1]).powi(2);
                    base + (peak - base) * (-d2 / (2.0 * radius * radius)).exp()
                }
            };
            g.push(x as f32);
        }
    }
    g
}

/// Sutherland-Hodgman clipping of a polygon (camera frame) against the plane `z = NEAR`.
fn clip_near(poly: &[Point3<f64>]) -> Vec<Point3<f64>> {
    let n = poly.len();
    let mut out = Vec::with_capacity(n + 2);
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let (pin, qin) = (p.z >= NEAR, q.z >= NEAR);
        if pin {
            out.push(p);
        }
        if pin != qin {
            let t = (NEAR - p.z) / (q.z - p.z);
            out.push(p + (q - p) * t);
        }
    }
    out
}

/// Anti-aliased coverage (0..1 per pixel, row-major) of a polygon in pixel coordinates, with
/// the non-zero winding rule. Pixel `(u, v)` is the square `[u - 1/2, u + 1/2] x [v - 1/2, v + 1/2]`.
/// Along a sub-row the covered length of each pixel is exact; `ss` sub-rows sample each row.
pub fn coverage(poly: &[Point2<f64>], width: u32, height: u32, ss: u32) -> Vec<f32> {
    let (w, h) = (width as usize, height as usize);
    let mut cov = vec![0f32; w * h];
    if poly.len() < 3 {
        return cov;
    }
    let ymin = poly.iter().map(|p| p.y).fold(f64::MAX, f64::min);
    let ymax = poly.iter().map(|p| p.y).fold(f64::MIN, f64::max);
    let j0 = ((ymin + 0.5).floor().max(0.0) as usize).min(h);
    let j1 = ((ymax + 0.5).ceil().max(0.0) as usize).min(h);
    let wgt = 1.0 / f64::from(ss);
    let n = poly.len();
    let mut crossings: Vec<(f64, i32)> = Vec::new();
    let mut row = vec![0f64; w];
    for j in j0..j1 {
        row.iter_mut().for_each(|x| *x = 0.0);
        for k in 0..ss {
            let y = j as f64 - 0.5 + (f64::from(k) + 0.5) * wgt;
            crossings.clear();
            for i in 0..n {
                let (p, q) = (poly[i], poly[(i + 1) % n]);
                // Half-open rule: an edge counts where p.y <= y < q.y (or the reverse).
                if (p.y <= y) != (q.y <= y) {
                    let x = p.x + (y - p.y) * (q.x - p.x) / (q.y - p.y);
                    crossings.push((x, if q.y > p.y { 1 } else { -1 }));
                }
            }
            crossings.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut wind = 0;
            for c in 0..crossings.len() {
                let before = wind;
                wind += crossings[c].1;
                if before == 0 && wind != 0 {
                    // Span starts; find where the winding returns to zero.
                    let xa = crossings[c].0;
                    let mut wnd = wind;
                    let mut e = c + 1;
                    while e < crossings.len() {
                        wnd += crossings[e].1;
                        if wnd == 0 {
                            break;
                        }
                        e += 1;
                    }
                    let xb = if e < crossings.len() {
                        crossings[e].0
                    } else {
                        f64::MAX
                    };
                    add_span(&mut row, xa, xb, wgt);
                }
            }
        }
        for (c, r) in cov[j * w..(j + 1) * w].iter_mut().zip(&row) {
            *c = r.min(1.0) as f32;
        }
    }
    cov
}

/// Adds `wgt` times the covered length of `[xa, xb]` to each pixel of a row.
fn add_span(row: &mut [f64], xa: f64, xb: f64, wgt: f64) {
    let w = row.len() as f64;
    let (xa, xb) = (xa.max(-0.5), xb.min(w - 0.5));
    if xb <= xa {
        return;
    }
    let i0 = (xa + 0.5).floor() as usize;
    let i1 = ((xb + 0.5).floor() as usize).min(row.len() - 1);
    if i0 == i1 {
        row[i0] += (xb - xa) * wgt;
        return;
    }
    row[i0] += (i0 as f64 + 0.5 - xa) * wgt;
    for r in &mut row[i0 + 1..i1] {
        *r += wgt;
    }
    row[i1] += (xb - (i1 as f64 - 0.5)).min(1.0) * wgt;
}

/// Standard normal samples by Box-Muller (rand 0.8 has no normal distribution without
/// `rand_distr`).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.r#gen::<f64>();
    let u2: f64 = rng.r#gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Renders the frame seen from `camera` (the camera frame in the world); `index` selects the
/// noise and speckle stream.
pub fn render(scene: &Scene, camera: &Isometry3<f64>, index: u64) -> Frame {
    let (w, h) = (scene.width, scene.height);
    let ss = scene.supersample;
    let ct = coverage(&scene.project(camera, &scene.target), w, h, ss);
    let co = scene
        .occluder
        .as_ref()
        .map(|(poly, g)| (coverage(&scene.project(camera, poly), w, h, ss), *g));
    let bg = f32::from(scene.background);
    let tg = f32::from(scene.target_gray);
    let mut refl: Vec<f32> = ct.iter().map(|c| bg + (tg - bg) * c).collect();
    if let Some((co, og)) = &co {
        let og = f32::from(*og);
        for (r, c) in refl.iter_mut().zip(co) {
            *r += (og - *r) * c;
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(scene.seed);
    rng.set_stream(index);
    if let Some(sp) = &scene.speckles {
        let g = f32::from(sp.gray);
        for _ in 0..sp.count {
            let cu = rng.r#gen::<f64>() * f64::from(w);
            let cv = rng.r#gen::<f64>() * f64::from(h);
            let r = 0.5 + rng.r#gen::<f64>() * (sp.max_radius - 0.5);
            let (u0, u1) = (
                (cu - r - 1.0).max(0.0) as u32,
                ((cu + r + 1.0) as u32).min(w - 1),
            );
            let (v0, v1) = (
                (cv - r - 1.0).max(0.0) as u32,
                ((cv + r + 1.0) as u32).min(h - 1),
            );
            for v in v0..=v1 {
                for u in u0..=u1 {
                    let d = ((f64::from(u) - cu).powi(2) + (f64::from(v) - cv).powi(2)).sqrt();
                    // Approximate area coverage of a disc edge: a one-pixel ramp.
                    let c = (r + 0.5 - d).clamp(0.0, 1.0) as f32;
                    let p = &mut refl[(v * w + u) as usize];
                    *p += (g - *p) * c;
                }
            }
        }
    }
    let sigma = scene.noise_sigma;
    let data: Vec<u8> = refl
        .iter()
        .zip(&scene.gain)
        .map(|(r, g)| {
            let mut x = f64::from(r * g);
            if sigma > 0.0 {
                x += sigma * gaussian(&mut rng);
            }
            x.round().clamp(0.0, 255.0) as u8
        })
        .collect();
    let image = GrayImage::from_raw(w, h, data).expect("buffer sized width x height");
    let inv = camera.inverse();
    Frame {
        image,
        camera_pose: *camera,
        true_depth: (inv * scene.target_centre).z,
        target_coverage: ct.iter().map(|&c| f64::from(c)).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shoelace(p: &[Point2<f64>]) -> f64 {
        let n = p.len();
        (0..n)
            .map(|i| p[i].x * p[(i + 1) % n].y - p[(i + 1) % n].x * p[i].y)
            .sum::<f64>()
            / 2.0
    }

    #[test]
    fn coverage_sums_to_the_polygon_area() {
        // A tilted quadrilateral well inside the image: exact along rows, sampled across them.
        let poly = vec![
            Point2::new(10.3, 12.7),
            Point2::new(50.9, 8.1),
            Point2::new(61.2, 40.4),
            Point2::new(14.6, 37.75),
        ];
        let cov = coverage(&poly, 80, 60, 16);
        let sum: f64 = cov.iter().map(|&c| f64::from(c)).sum();
        let area = shoelace(&poly);
        assert!((sum - area).abs() / area < 2e-4, "{sum} vs {area}");
        assert!(cov.iter().all(|&c| (0.0..=1.0).contains(&c)));
    }

    #[test]
    fn pixel_aligned_rectangle_is_exact() {
        // Pixels 2..=5 x 1..=3 exactly: edges on pixel boundaries.
        let poly = vec![
            Point2::new(1.5, 0.5),
            Point2::new(5.5, 0.5),
            Point2::new(5.5, 3.5),
            Point2::new(1.5, 3.5),
        ];
        let cov = coverage(&poly, 8, 6, 4);
        for v in 0..6 {
            for u in 0..8 {
                let inside = (2..=5).contains(&u) && (1..=3).contains(&v);
                let c = cov[v * 8 + u];
                assert!(
                    (c - if inside { 1.0 } else { 0.0 }).abs() < 1e-6,
                    "({u},{v}) {c}"
                );
            }
        }
    }

    #[test]
    fn clipping_to_the_image_keeps_the_inside_area() {
        // A square half outside the left edge: the covered area is the inside half.
        let poly = vec![
            Point2::new(-10.5, 0.5),
            Point2::new(9.5, 0.5),
            Point2::new(9.5, 10.5),
            Point2::new(-10.5, 10.5),
        ];
        let cov = coverage(&poly, 40, 30, 4);
        let sum: f64 = cov.iter().map(|&c| f64::from(c)).sum();
        assert!((sum - 100.0).abs() < 1e-4, "{sum}");
    }

    #[test]
    fn frames_are_deterministic_for_a_seed() {
        let mut sc = crate::sim::Scenario::builtin("speckles").unwrap().unwrap();
        let tp = sc.target.pose.isometry();
        let cam = tp * sc.taught.isometry();
        let a = render(&Scene::from_scenario(&sc), &cam, 7);
        let b = render(&Scene::from_scenario(&sc), &cam, 7);
        assert_eq!(a.image, b.image);
        // Another frame index or another seed draws other noise and speckles.
        assert_ne!(a.image, render(&Scene::from_scenario(&sc), &cam, 8).image);
        sc.sim.seed += 1;
        assert_ne!(a.image, render(&Scene::from_scenario(&sc), &cam, 7).image);
        // The true depth at the taught pose is the taught distance along the target's normal.
        assert!((a.true_depth - sc.taught.position[2]).abs() < 1e-12);
    }

    #[test]
    fn near_plane_clip_cuts_at_the_plane() {
        let poly = vec![
            Point3::new(0.0, 0.0, -1.0),
            Point3::new(1.0, 0.0, 1.0),
            Point3::new(0.0, 1.0, 1.0),
        ];
        let c = clip_near(&poly);
        assert!(c.iter().all(|p| p.z >= NEAR - 1e-15));
        assert_eq!(c.len(), 4);
    }
}
