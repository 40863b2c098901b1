//! The envelope of initial camera poses a study samples from (documented in `docs/study.md`).
//!
//! Frames: the target frame has its origin at the target's centre on the table, `z` up along
//! the table normal; the camera frame is the optical frame (x right, y down, z forward). A start
//! is parametrised the way an operator would place the camera: the table point `A` it aims at,
//! its distance `d` to `A` along the optical axis, the tilt `beta` of the optical axis from the
//! downward normal, the azimuth `phi` of that tilt, and the roll `psi` about the optical axis.

use super::StudyError;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// What a study needs to know about a shape's scene to judge a start's visibility.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyScene {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// True focal length (px).
    pub focal: f64,
    /// True principal point column (px).
    pub u0: f64,
    /// True principal point row (px).
    pub v0: f64,
    /// The target's outline in the target plane (m), as a closed polygon (curves as polylines).
    pub outline: Vec<[f64; 2]>,
    /// Distance (m) from the camera to the target centre at the taught pose.
    pub taught_distance: f64,
}

/// Bounds of the sampled starts. Every quantity is drawn uniformly and independently; a draw
/// is kept only if at least `min_visible` of the target's area lies inside the image (the rest
/// may be outside: partial visibility) and the runner can set it up (reachability).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope {
    /// Distance to the aimed point, as a multiple of the taught distance: lower bound.
    pub distance_min: f64,
    /// Upper bound of the same.
    pub distance_max: f64,
    /// Lateral offset of the aimed point from the target centre, along each table axis, as a
    /// fraction of the half-footprint of the image at the taught distance (`(W/2) d_t / f`
    /// along x, `(H/2) d_t / f` along y).
    pub lateral: f64,
    /// Largest tilt of the optical axis from the table's downward normal (deg).
    pub max_tilt_deg: f64,
    /// Largest rotation about the optical axis, either way (deg).
    pub max_roll_deg: f64,
    /// Smallest fraction of the target's image area that must lie inside the image.
    pub min_visible: f64,
    /// Draws tried per trial before giving up.
    pub max_attempts: usize,
}

impl Default for Envelope {
    fn default() -> Self {
        Self {
            distance_min: 0.8,
            distance_max: 1.5,
            lateral: 0.8,
            max_tilt_deg: 40.0,
            max_roll_deg: 180.0,
            min_visible: 0.6,
            max_attempts: 200,
        }
    }
}

impl Envelope {
    /// Range checks, with the offending key named.
    pub fn validate(&self) -> Result<(), StudyError> {
        let bad = |key: &str, value: f64, reason: &str| StudyError::Parameter {
            key: format!("envelope.{key}"),
            value: value.to_string(),
            reason: reason.into(),
        };
        let finite_pos = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(key, v, "must be finite and > 0"))
            }
        };
        finite_pos("distance_min", self.distance_min)?;
        finite_pos("distance_max", self.distance_max)?;
        if self.distance_max < self.distance_min {
            return Err(bad(
                "distance_max",
                self.distance_max,
                "must be >= distance_min",
            ));
        }
        if !(self.lateral.is_finite() && self.lateral >= 0.0) {
            return Err(bad("lateral", self.lateral, "must be finite and >= 0"));
        }
        if !(0.0..=80.0).contains(&self.max_tilt_deg) {
            return Err(bad("max_tilt_deg", self.max_tilt_deg, "must be in [0, 80]"));
        }
        if !(0.0..=180.0).contains(&self.max_roll_deg) {
            return Err(bad(
                "max_roll_deg",
                self.max_roll_deg,
                "must be in [0, 180]",
            ));
        }
        if !(self.min_visible > 0.0 && self.min_visible <= 1.0) {
            return Err(bad("min_visible", self.min_visible, "must be in (0, 1]"));
        }
        if self.max_attempts == 0 {
            return Err(bad("max_attempts", 0.0, "must be >= 1"));
        }
        Ok(())
    }

    /// Draws one candidate start (not yet checked for visibility).
    pub fn draw(&self, scene: &StudyScene, rng: &mut ChaCha8Rng) -> Start {
        let dt = scene.taught_distance;
        let half_x = 0.5 * f64::from(scene.width) * dt / scene.focal;
        let half_y = 0.5 * f64::from(scene.height) * dt / scene.focal;
        let sym = |rng: &mut ChaCha8Rng, m: f64| if m > 0.0 { rng.gen_range(-m..=m) } else { 0.0 };
        let aim_x = sym(rng, self.lateral * half_x);
        let aim_y = sym(rng, self.lateral * half_y);
        let distance = dt * rng.gen_range(self.distance_min..=self.distance_max);
        let tilt_deg = rng.gen_range(0.0..=self.max_tilt_deg);
        let azimuth_deg = rng.gen_range(0.0..360.0);
        let roll_deg = sym(rng, self.max_roll_deg);
        Start {
            aim_x,
            aim_y,
            distance,
            tilt_deg,
            azimuth_deg,
            roll_deg,
            visible_fraction: 0.0,
        }
    }

    /// Draws starts for trial `trial` of a study seeded with `seed` until one is visible enough
    /// and `admit` accepts it (returning the runner's set-up numbers). Each trial has its own
    /// random stream, so a trial's start does not depend on the other trials.
    pub fn sample<F>(
        &self,
        scene: &StudyScene,
        seed: u64,
        trial: usize,
        shape: &str,
        mut admit: F,
    ) -> Result<(Start, Vec<f64>), StudyError>
    where
        F: FnMut(&Start) -> Result<Vec<f64>, String>,
    {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(trial as u64);
        let mut last = String::from("none drawn");
        for _ in 0..self.max_attempts {
            let mut start = self.draw(scene, &mut rng);
            match visible_fraction(scene, &start.camera_in_target()) {
                Ok(f) if f >= self.min_visible => start.visible_fraction = f,
                Ok(f) => {
                    last = format!("visible fraction {f:.3} < {}", self.min_visible);
                    continue;
                }
                Err(e) => {
                    last = e;
                    continue;
                }
            }
            match admit(&start) {
                Ok(setup) => return Ok((start, setup)),
                Err(e) => last = e,
            }
        }
        Err(StudyError::NoStart {
            trial,
            shape: shape.into(),
            attempts: self.max_attempts,
            last,
        })
    }
}

/// One sampled initial camera pose (see the module documentation for the parameters).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Start {
    /// Aimed table point, x in the target frame (m).
    pub aim_x: f64,
    /// Aimed table point, y in the target frame (m).
    pub aim_y: f64,
    /// Distance from the camera to the aimed point along the optical axis (m).
    pub distance: f64,
    /// Tilt of the optical axis from the downward normal (deg).
    pub tilt_deg: f64,
    /// Azimuth of the tilt in the table plane, from the target's x axis (deg).
    pub azimuth_deg: f64,
    /// Rotation about the optical axis (deg).
    pub roll_deg: f64,
    /// Fraction of the target's image area inside the image at this start.
    pub visible_fraction: f64,
}

impl Start {
    /// The camera pose in the target frame. With no tilt and no roll the camera looks straight
    /// down with its x axis along the target's x axis (so its y axis along the target's -y).
    pub fn camera_in_target(&self) -> Isometry3<f64> {
        let (beta, phi, psi) = (
            self.tilt_deg.to_radians(),
            self.azimuth_deg.to_radians(),
            self.roll_deg.to_radians(),
        );
        // Unit vector from the aimed point to the camera.
        let n = Vector3::new(beta.sin() * phi.cos(), beta.sin() * phi.sin(), beta.cos());
        let centre = Point3::new(self.aim_x, self.aim_y, 0.0) + n * self.distance;
        let down = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
            1.0, 0.0, 0.0, //
            0.0, -1.0, 0.0, //
            0.0, 0.0, -1.0,
        ));
        // The tilt turns the target's +z into n, about a horizontal axis.
        let tilt = Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(-phi.sin(), phi.cos(), 0.0)),
            beta,
        );
        let roll = Rotation3::from_axis_angle(&Vector3::z_axis(), psi);
        let r = tilt * down * roll;
        Isometry3::from_parts(
            Translation3::from(centre.coords),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }
}

/// Projects the target outline through the true camera at `camera_in_target`.
pub fn project_outline(
    scene: &StudyScene,
    camera_in_target: &Isometry3<f64>,
) -> Result<Vec<[f64; 2]>, String> {
    let inv = camera_in_target.inverse();
    let mut out = Vec::with_capacity(scene.outline.len());
    for p in &scene.outline {
        let pc = inv * Point3::new(p[0], p[1], 0.0);
        if pc.z <= 1e-6 {
            return Err(format!(
                "outline point at depth {:.4} m, behind the camera",
                pc.z
            ));
        }
        out.push([
            scene.u0 + scene.focal * pc.x / pc.z,
            scene.v0 + scene.focal * pc.y / pc.z,
        ]);
    }
    Ok(out)
}

/// Signed area of a polygon (shoelace).
pub fn polygon_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

/// Clips a polygon to the axis-aligned box `[x0, x1] x [y0, y1]` (Sutherland-Hodgman; a
/// non-convex polygon may leave zero-width slivers, which do not change the area).
pub fn clip_to_box(p: &[[f64; 2]], x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<[f64; 2]> {
    type Edge = (usize, f64, bool);
    // (coordinate index, bound, keep values >= bound)
    let edges: [Edge; 4] = [(0, x0, true), (0, x1, false), (1, y0, true), (1, y1, false)];
    let mut poly = p.to_vec();
    for (axis, bound, keep_ge) in edges {
        if poly.is_empty() {
            break;
        }
        let inside = |q: &[f64; 2]| {
            if keep_ge {
                q[axis] >= bound
            } else {
                q[axis] <= bound
            }
        };
        let mut next = Vec::with_capacity(poly.len() + 4);
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let (ia, ib) = (inside(&a), inside(&b));
            if ia {
                next.push(a);
            }
            if ia != ib {
                let t = (bound - a[axis]) / (b[axis] - a[axis]);
                next.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        poly = next;
    }
    poly
}

/// Fraction of the target's image area that lies inside the image (pixel centres span
/// `0..W-1`, so the image covers `[-0.5, W-0.5] x [-0.5, H-0.5]`).
pub(crate) fn visible_fraction(
    scene: &StudyScene,
    camera_in_target: &Isometry3<f64>,
) -> Result<f64, String> {
    let img = project_outline(scene, camera_in_target)?;
    let full = polygon_area(&img).abs();
    if !(full.is_finite() && full > 0.0) {
        return Err("the target's image has no area".into());
    }
    let (w, h) = (f64::from(scene.width), f64::from(scene.height));
    let clipped = clip_to_box(&img, -0.5, w - 0.5, -0.5, h - 0.5);
    Ok((polygon_area(&clipped).abs() / full).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> StudyScene {
        StudyScene {
            width: 640,
            height: 480,
            focal: 1000.0,
            u0: 319.5,
            v0: 239.5,
            outline: vec![
                [-0.05, -0.025],
                [0.05, -0.025],
                [0.05, 0.025],
                [-0.05, 0.025],
            ],
            taught_distance: 0.5,
        }
    }

    #[test]
    fn straight_down_start_projects_the_outline_centred_and_mirrored_in_y() {
        let s = Start {
            aim_x: 0.0,
            aim_y: 0.0,
            distance: 0.5,
            tilt_deg: 0.0,
            azimuth_deg: 0.0,
            roll_deg: 0.0,
            visible_fraction: 0.0,
        };
        let img = project_outline(&scene(), &s.camera_in_target()).unwrap();
        // Target (0.05, -0.025) at 0.5 m: u = 319.5 + 100, v = 239.5 + 50 (camera y = -target y).
        assert!((img[1][0] - 419.5).abs() < 1e-9 && (img[1][1] - 289.5).abs() < 1e-9);
        assert!((visible_fraction(&scene(), &s.camera_in_target()).unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn tilt_keeps_the_aimed_point_on_the_optical_axis_at_the_given_distance() {
        let s = Start {
            aim_x: 0.03,
            aim_y: -0.02,
            distance: 0.6,
            tilt_deg: 35.0,
            azimuth_deg: 120.0,
            roll_deg: -70.0,
            visible_fraction: 0.0,
        };
        let a = s.camera_in_target().inverse() * Point3::new(0.03, -0.02, 0.0);
        assert!(a.x.abs() < 1e-12 && a.y.abs() < 1e-12 && (a.z - 0.6).abs() < 1e-12);
        // The optical axis makes the tilt angle with the downward normal.
        let axis = s.camera_in_target().rotation * Vector3::z();
        assert!((axis.dot(&-Vector3::z()).acos().to_degrees() - 35.0).abs() < 1e-9);
    }

    #[test]
    fn half_outside_target_is_half_visible() {
        // The camera moves 0.16 m along the target's x (320 px at 0.5 m and f = 1000): the
        // target's centre projects onto the image's left border, u = -0.5.
        let s = Start {
            aim_x: 0.16,
            aim_y: 0.0,
            distance: 0.5,
            tilt_deg: 0.0,
            azimuth_deg: 0.0,
            roll_deg: 0.0,
            visible_fraction: 0.0,
        };
        let f = visible_fraction(&scene(), &s.camera_in_target()).unwrap();
        assert!((f - 0.5).abs() < 1e-9, "{f}");
    }

    #[test]
    fn sampling_is_reproducible_per_trial_and_respects_the_envelope() {
        let env = Envelope::default();
        let a = env.sample(&scene(), 7, 3, "r", |_| Ok(vec![])).unwrap();
        let b = env.sample(&scene(), 7, 3, "r", |_| Ok(vec![])).unwrap();
        let c = env.sample(&scene(), 7, 4, "r", |_| Ok(vec![])).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.0, c.0);
        for t in 0..50 {
            let (s, _) = env.sample(&scene(), 11, t, "r", |_| Ok(vec![])).unwrap();
            assert!(s.tilt_deg <= 40.0 && s.roll_deg.abs() <= 180.0);
            assert!(s.visible_fraction >= env.min_visible && s.visible_fraction <= 1.0);
            assert!(s.distance >= 0.4 - 1e-12 && s.distance <= 0.75 + 1e-12);
        }
    }

    #[test]
    fn a_start_no_runner_admits_is_an_error_naming_the_trial() {
        let env = Envelope {
            max_attempts: 5,
            ..Envelope::default()
        };
        let e = env
            .sample(&scene(), 1, 9, "star", |_| Err("unreachable".into()))
            .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("trial 9") && msg.contains("star") && msg.contains("unreachable"),
            "{msg}"
        );
    }
}
