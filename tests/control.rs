//! Closed-loop tests of the control laws on a minimal kinematic camera: a planar target on the
//! table (world z = 0), projected exactly, rasterized at pixel centres, moments from the mask;
//! the camera integrates the twist. No robot and no renderer are involved.

use ibvs::control::{
    CameraModel, ControlConfig, ControlError, Method, Observation, Sequencer, ServoLaw, Step,
    make_law,
};
use ibvs::features::{Plane, ThesisFeatures};
use ibvs::vision::{CentralMoments, RawMoments};
use image::GrayImage;
use nalgebra::{Matrix3, Rotation3, Vector3, Vector6};

const W: u32 = 640;
const H: u32 = 480;
const F: f64 = 1081.0;

fn camera() -> CameraModel {
    CameraModel {
        focal: F,
        u0: (W as f64 - 1.0) / 2.0,
        v0: (H as f64 - 1.0) / 2.0,
    }
}

/// Camera pose in the world: rotation (columns = camera axes in world) and origin.
#[derive(Clone, Copy, Debug)]
struct Pose {
    r: Rotation3<f64>,
    o: Vector3<f64>,
}

impl Pose {
    /// Camera at `o` looking straight down (optical axis -z world), rotated by `yaw` about it.
    fn looking_down(o: Vector3<f64>, yaw: f64) -> Self {
        // x right = world x, y down = world -y, z forward = world -z.
        let base = Rotation3::from_matrix_unchecked(Matrix3::new(
            1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0,
        ));
        Self {
            r: base * Rotation3::from_axis_angle(&Vector3::z_axis(), yaw),
            o,
        }
    }

    /// Rotates the camera about its own axes (roll about x, pitch about y).
    fn tilted(self, rx: f64, ry: f64) -> Self {
        Self {
            r: self.r * Rotation3::from_euler_angles(rx, ry, 0.0),
            o: self.o,
        }
    }

    /// The camera turned by `yaw` about its optical axis and tilted by `(rx, ry)` about its own
    /// x and y axes, placed so that the world point `c` is seen at pixel offset `(x, y)` from the
    /// principal point, at depth `z` (m).
    fn viewing(c: Vector3<f64>, yaw: f64, rx: f64, ry: f64, x: f64, y: f64, z: f64) -> Self {
        let r = Self::looking_down(Vector3::zeros(), yaw).tilted(rx, ry).r;
        Self {
            r,
            o: c - r * Vector3::new(x / F * z, y / F * z, z),
        }
    }

    /// Integrates a body twist (camera frame) over `dt`.
    fn moved(self, t: &Vector6<f64>, dt: f64) -> Self {
        let v = Vector3::new(t[0], t[1], t[2]);
        let w = Vector3::new(t[3], t[4], t[5]);
        Self {
            o: self.o + self.r * v * dt,
            r: self.r * Rotation3::from_scaled_axis(w * dt),
        }
    }

    /// Pixel coordinates relative to the image origin, or None behind the camera.
    fn project(&self, p: &Vector3<f64>) -> Option<(f64, f64)> {
        let c = self.r.inverse() * (p - self.o);
        if c.z <= 1e-6 {
            return None;
        }
        let cam = camera();
        Some((F * c.x / c.z + cam.u0, F * c.y / c.z + cam.v0))
    }

    /// Eq. 3.54: depth along the optical axis to the table plane z = 0.
    fn depth_estimate(&self) -> f64 {
        let axis = self.r * Vector3::z();
        -self.o.z / axis.z
    }

    /// Translation (m) and rotation (deg) between two poses.
    fn error_to(&self, other: &Pose) -> (f64, f64) {
        let dt = (self.o - other.o).norm();
        let dr = (self.r.inverse() * other.r).angle().to_degrees();
        (dt, dr)
    }
}

/// A planar polygon on or above the table (world coordinates, m).
#[derive(Clone, Debug)]
struct Target {
    vertices: Vec<Vector3<f64>>,
}

impl Target {
    /// Rectangle `w x h` centred at `c`, turned by `yaw` about world z, tilted by `tilt` about
    /// its own x axis (rad).
    fn rectangle(c: Vector3<f64>, w: f64, h: f64, yaw: f64, tilt: f64) -> Self {
        let corners = [
            (-w / 2.0, -h / 2.0),
            (w / 2.0, -h / 2.0),
            (w / 2.0, h / 2.0),
            (-w / 2.0, h / 2.0),
        ];
        Self::from_local(&corners, c, yaw, tilt)
    }

    /// The date core of Table 5-3: two circular arcs of chord `l` meeting at two sharp tips,
    /// `w` wide in the middle, as a polygon of 2 x 48 vertices.
    fn date_core(l: f64, w: f64) -> Self {
        let r = (l * l / 4.0 + w * w / 4.0) / w;
        let half = (l / 2.0 / r).asin();
        let mut pts = Vec::new();
        for side in [1.0, -1.0] {
            for k in 0..48 {
                let a = -half + 2.0 * half * k as f64 / 48.0;
                // Upper arc from the right tip to the left, then the lower arc back.
                let (x, y) = (r * a.sin(), r * a.cos() - (r - w / 2.0));
                pts.push((-side * x, side * y));
            }
        }
        Self::from_local(&pts, Vector3::zeros(), 0.3, 0.0)
    }

    fn from_local(pts: &[(f64, f64)], c: Vector3<f64>, yaw: f64, tilt: f64) -> Self {
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), tilt);
        Self {
            vertices: pts
                .iter()
                .map(|&(x, y)| c + r * Vector3::new(x, y, 0.0))
                .collect(),
        }
    }

    fn image(&self, pose: &Pose) -> Option<Vec<(f64, f64)>> {
        self.vertices.iter().map(|p| pose.project(p)).collect()
    }
}

/// Even-odd scanline fill at pixel centres (a pixel is object when its centre is inside).
fn rasterize(poly: &[(f64, f64)]) -> GrayImage {
    let mut img = GrayImage::new(W, H);
    let n = poly.len();
    for v in 0..H {
        let y = v as f64;
        let mut xs = Vec::new();
        for i in 0..n {
            let (x0, y0) = poly[i];
            let (x1, y1) = poly[(i + 1) % n];
            if (y0 <= y && y < y1) || (y1 <= y && y < y0) {
                xs.push(x0 + (y - y0) * (x1 - x0) / (y1 - y0));
            }
        }
        xs.sort_by(|a, b| a.total_cmp(b));
        for pair in xs.chunks_exact(2) {
            let lo = pair[0].ceil().max(0.0);
            let hi = pair[1].floor().min(W as f64 - 1.0);
            let mut u = lo;
            while u <= hi {
                img.put_pixel(u as u32, v, image::Luma([255]));
                u += 1.0;
            }
        }
    }
    img
}

/// Exact central moments of a polygon (pixel coordinates, Green's theorem).
fn polygon_central(poly: &[(f64, f64)]) -> CentralMoments {
    ibvs::features::polygon::central_moments(poly).unwrap()
}

struct Run {
    steps: Vec<Step>,
    final_pose: Pose,
    result: Result<(), ControlError>,
}

/// Teaches at `goal`, then servoes from `start` for at most `max` steps of `dt`.
fn servo_loop(
    law: &mut dyn ServoLaw,
    target: &Target,
    goal: Pose,
    start: Pose,
    dt: f64,
    max: usize,
) -> Run {
    let view = |pose: &Pose| -> (GrayImage, RawMoments) {
        let mask = target
            .image(pose)
            .map(|p| rasterize(&p))
            .unwrap_or_else(|| GrayImage::new(W, H));
        let m = RawMoments::of_mask(&mask);
        (mask, m)
    };
    let (mask, m) = view(&goal);
    let taught = law.teach(&Observation {
        moments: &m,
        mask: Some(&mask),
        camera: camera(),
        depth: goal.depth_estimate(),
    });
    let mut run = Run {
        steps: Vec::new(),
        final_pose: start,
        result: taught.map(|_| ()),
    };
    if run.result.is_err() {
        return run;
    }
    let mut pose = start;
    for _ in 0..max {
        let (mask, m) = view(&pose);
        let obs = Observation {
            moments: &m,
            mask: Some(&mask),
            camera: camera(),
            depth: pose.depth_estimate(),
        };
        match law.step(&obs) {
            Ok(st) => {
                assert!(st.twist.iter().all(|v| v.is_finite()));
                let done = st.converged;
                pose = pose.moved(&st.twist, dt);
                run.steps.push(st);
                if done {
                    break;
                }
            }
            Err(e) => {
                for st in run.steps.iter().rev().take(3) {
                    eprintln!(
                        "before {e}: stage {} features {:?} twist {:?}",
                        st.stage,
                        st.features,
                        st.twist.as_slice()
                    );
                }
                run.result = Err(e);
                break;
            }
        }
    }
    run.final_pose = pose;
    run
}

/// Goal: camera 0.5 m above the target centre, looking down, turned so that alpha_d = 45 deg.
fn goal_pose() -> Pose {
    Pose::looking_down(Vector3::new(0.0, 0.0, 0.5), std::f64::consts::FRAC_PI_4)
}

fn rect() -> Target {
    Target::rectangle(Vector3::zeros(), 0.14, 0.075, 0.0, 0.0)
}

fn assert_stage_order(steps: &[Step]) {
    let mut last = 2;
    for s in steps {
        assert!(
            s.stage >= last,
            "stage went back from {last} to {}",
            s.stage
        );
        assert!(s.stage <= last + 2);
        last = s.stage;
    }
}

/// The norm of each stage's error at its first and last step.
fn stage_span(steps: &[Step], stage: u8) -> Option<(f64, f64, usize)> {
    let v: Vec<f64> = steps
        .iter()
        .filter(|s| s.stage == stage)
        .map(|s| s.error_norm)
        .collect();
    Some((*v.first()?, *v.last()?, v.len()))
}

#[test]
fn thesis_sequencer_converges_from_task1_like_start() {
    // Far, off to the top-left, tilted about the camera's y axis by 30 deg: the object starts
    // partly outside the image, as in Table 5-1's task 1.
    let start = Pose::viewing(Vector3::zeros(), 0.0, 0.0, -0.52, -278.0, -200.0, 1.0);
    let mut law = Sequencer::new(ControlConfig::default().thesis());
    let initial = rect().image(&start).unwrap();
    let outside = initial
        .iter()
        .any(|&(u, v)| u < 0.0 || v < 0.0 || u > W as f64 || v > H as f64);
    let run = servo_loop(&mut law, &rect(), goal_pose(), start, 0.1, 3000);
    run.result.clone().unwrap();
    let last = run.steps.last().unwrap();
    assert!(
        last.converged,
        "not converged after {} steps: {:?}",
        run.steps.len(),
        last
    );
    assert_stage_order(&run.steps);
    let (dt, dr) = run.final_pose.error_to(&goal_pose());
    eprintln!(
        "task1-like: partly outside {outside}, {} steps, stages {:?} {:?} {:?}, pose error {:.2} mm {:.3} deg",
        run.steps.len(),
        stage_span(&run.steps, 2),
        stage_span(&run.steps, 3),
        stage_span(&run.steps, 4),
        dt * 1e3,
        dr
    );
    for stage in 2..=4 {
        let (first, last, n) = stage_span(&run.steps, stage).expect("every stage visited");
        assert!(n >= 1 && last <= first, "stage {stage}: {first} -> {last}");
    }
    // Stage 3 ends here with sx, sy matched while still tilted by about 3 deg (far away, sx, sy
    // barely see one tilt direction); stage 4 keeps sx, sy regulated and removes it
    // (`stage4_holds_tilt`). Without that the run ends about 29 mm and 3.3 deg off.
    assert!(dt < 5e-3 && dr < 1.0, "pose error {dt} m {dr} deg");
    let mut thesis_only = Sequencer::new(
        ControlConfig {
            stage4_tilt: ibvs::control::Stage4Tilt::Free,
            ..ControlConfig::default()
        }
        .thesis(),
    );
    let run = servo_loop(&mut thesis_only, &rect(), goal_pose(), start, 0.1, 3000);
    assert!(run.steps.last().unwrap().converged);
    let (dt4, dr4) = run.final_pose.error_to(&goal_pose());
    eprintln!(
        "task1-like, thesis stage 4: pose error {:.2} mm {:.3} deg",
        dt4 * 1e3,
        dr4
    );
    assert!(dr4 > dr, "holding sx, sy in stage 4 should help here");
}

/// Features of the exact polygon moments seen from `pose`.
fn exact_features(target: &Target, pose: &Pose) -> [f64; 6] {
    let mu = polygon_central(&target.image(pose).unwrap());
    let cam = camera();
    ThesisFeatures::from_central(&mu, cam.u0, cam.v0)
        .unwrap()
        .to_array()
}

#[test]
fn controller_rows_match_the_kinematic_camera_finite_differences() {
    // The rows the sequencer uses (docs/reference.md section 3: Chaumette 2004 mu_ij rows, eq. 3.32,
    // 3.35, 3.43, 3.51 derived again) against this file's camera integration, which fixes the
    // twist's sign convention: central differences of the features of an exactly projected polygon under small camera
    // twists, fronto-parallel (plane known exactly) and tilted.
    let quad = Target::from_local(
        &[
            (-0.06, -0.03),
            (0.07, -0.035),
            (0.05, 0.04),
            (-0.045, 0.03),
            (-0.07, 0.0),
        ],
        Vector3::new(0.01, -0.02, 0.0),
        0.3,
        0.0,
    );
    let poses = [
        Pose::looking_down(Vector3::new(0.02, 0.01, 0.5), 0.4),
        Pose::looking_down(Vector3::new(-0.05, 0.04, 0.6), -0.2).tilted(0.25, -0.3),
    ];
    for pose in poses {
        // The table plane z = 0 in the camera frame: n . P = d, so 1/Z = (n / d) . (x, y, 1).
        let n_c = pose.r.inverse() * Vector3::z();
        let d = -pose.o.z;
        let plane = Plane {
            a: n_c.x / d,
            b: n_c.y / d,
            c: n_c.z / d,
        };
        let mu = polygon_central(&quad.image(&pose).unwrap());
        let cam = camera();
        let j = ThesisFeatures::interaction(&mu, cam.u0, cam.v0, cam.focal, &plane).unwrap();
        let h = 1e-6;
        for col in 0..6 {
            let mut t = Vector6::zeros();
            t[col] = 1.0;
            let fp = exact_features(&quad, &pose.moved(&t, h));
            let fm = exact_features(&quad, &pose.moved(&t, -h));
            for row in 0..6 {
                let fd = (fp[row] - fm[row]) / (2.0 * h);
                let scale = j.row(row).abs().max().max(1e-12);
                assert!(
                    (fd - j[(row, col)]).abs() <= 1e-5 * scale,
                    "row {row} col {col}: analytic {} vs finite difference {fd}",
                    j[(row, col)]
                );
            }
        }
        // docs/reference.md section 3: d sx / d wz = sy and d sy / d wz = -(sx - 0.1).
        let s = exact_features(&quad, &pose);
        assert!((j[(4, 5)] - s[5]).abs() < 1e-7 * (1.0 + s[5].abs()));
        assert!((j[(5, 5)] + (s[4] - 0.1)).abs() < 1e-7 * (1.0 + s[4].abs()));
    }
}

fn rect_obs_run(start: Pose, cfg: ControlConfig, max: usize) -> Run {
    let mut law = make_law(&cfg.law().unwrap(), 10).unwrap();
    servo_loop(law.as_mut(), &rect(), goal_pose(), start, 0.1, max)
}

#[test]
fn stage2_is_translation_only_and_centres_the_object_eq_4_7() {
    // Object to the right of and below the centre: the camera must move right (+x) and down (+y)
    // without rotating, and without moving along the axis (the three points move rigidly).
    let start = Pose::viewing(Vector3::zeros(), 0.5, 0.0, 0.0, 150.0, 80.0, 0.7);
    let run = rect_obs_run(start, ControlConfig::default(), 400);
    let first = &run.steps[0];
    assert_eq!(first.stage, 2);
    assert!(
        first.features[0] > 100.0 && first.features[1] > 50.0,
        "{:?}",
        first.features
    );
    assert!(
        first.twist[0] > 0.0 && first.twist[1] > 0.0,
        "{:?}",
        first.twist
    );
    for s in run.steps.iter().filter(|s| s.stage == 2) {
        assert!(
            s.twist.fixed_rows::<3>(3).norm() == 0.0,
            "stage 2 rotates: {:?}",
            s.twist
        );
        assert!(
            s.twist[2].abs() < 1e-4 * s.twist.norm(),
            "stage 2 moves along z: {:?}",
            s.twist
        );
    }
    // Descends: each stage-2 step shrinks the centring error.
    let e2: Vec<f64> = run
        .steps
        .iter()
        .filter(|s| s.stage == 2)
        .map(|s| s.error_norm)
        .collect();
    assert!(e2.windows(2).all(|w| w[1] < w[0]), "{e2:?}");
    // and hands over once |e2| <= stage2_px.
    let sw = run
        .steps
        .iter()
        .position(|s| s.stage == 3)
        .expect("reaches stage 3");
    assert!(run.steps[sw].switched);
    assert!(run.steps[sw].features[0].hypot(run.steps[sw].features[1]) * 3f64.sqrt() <= 3.0);
}

#[test]
fn sequencer_converges_from_offsets_and_tilts_with_stages_in_order() {
    let starts = [
        // A fronto-parallel offset, turned by 30 deg about the optical axis.
        Pose::viewing(Vector3::zeros(), 0.25, 0.0, 0.0, 120.0, -90.0, 0.65),
        // Tilted about x by 20 deg, turned the other way, closer than the goal.
        Pose::viewing(Vector3::zeros(), 1.2, 0.35, 0.0, -60.0, 40.0, 0.45),
        // Tilted about both axes, far.
        Pose::viewing(Vector3::zeros(), 0.6, -0.3, 0.25, 150.0, 100.0, 0.9),
    ];
    for (k, start) in starts.into_iter().enumerate() {
        let run = rect_obs_run(start, ControlConfig::default(), 3000);
        run.result
            .clone()
            .unwrap_or_else(|e| panic!("start {k}: {e}"));
        let last = run.steps.last().unwrap();
        assert!(
            last.converged,
            "start {k}: not converged in {} steps: {last:?}",
            run.steps.len()
        );
        assert_stage_order(&run.steps);
        let (dt, dr) = run.final_pose.error_to(&goal_pose());
        eprintln!(
            "start {k}: {} steps, stage lengths {:?}, pose error {:.2} mm {:.3} deg",
            run.steps.len(),
            (2..=4)
                .map(|s| stage_span(&run.steps, s).map(|x| x.2))
                .collect::<Vec<_>>(),
            dt * 1e3,
            dr
        );
        assert!(
            dt < 5e-3 && dr < 1.0,
            "start {k}: pose error {dt} m {dr} deg"
        );
    }
}

#[test]
fn stage_switch_rules_eq_4_8_4_10_4_12() {
    // Started at the goal: all three rules hold at once, the first step switches through to
    // a converged stage 4 with a zero twist.
    let run = rect_obs_run(goal_pose(), ControlConfig::default(), 5);
    let s = &run.steps[0];
    assert!(
        s.converged && s.switched && s.stage == 4 && s.twist == Vector6::zeros(),
        "{s:?}"
    );
    // Centred but tilted: stage 2's rule holds, stage 3's does not.
    let tilted = Pose::looking_down(Vector3::new(0.0, 0.0, 0.5), 0.785).tilted(0.0, 0.0);
    let tilted = Pose {
        r: tilted.r * Rotation3::from_euler_angles(0.2, 0.0, 0.0),
        o: tilted.o,
    };
    let mut cfg = ControlConfig::default();
    cfg.thresholds.stage2_px = 1e6;
    let run = rect_obs_run(tilted, cfg, 1);
    assert_eq!((run.steps[0].stage, run.steps[0].switched), (3, true));
    // With a very strict stage-3 tilt tolerance the sequencer stays in stage 3.
    let mut cfg = ControlConfig::default();
    cfg.thresholds.stage2_px = 1e6;
    cfg.thresholds.stage3_s = 1e-12;
    let run = rect_obs_run(tilted, cfg, 50);
    assert!(run.steps.iter().all(|s| s.stage == 3));
}

/// Stage 3 (eq. 4.9) with `stage3_depth`: `"hold"` (the thesis) leaves the distance alone,
/// `"approach"` also drives the area to the taught one, so the camera ends stage 3 at the
/// taught distance.
#[test]
fn stage3_approach_regulates_the_area_and_hold_does_not() {
    // Centred, 0.8 m away instead of 0.5 m, tilted 0.2 rad about x: stage 2's rule holds at once.
    let far = Pose::looking_down(Vector3::new(0.0, 0.0, 0.8), 0.785);
    let start = Pose {
        r: far.r * Rotation3::from_euler_angles(0.2, 0.0, 0.0),
        o: far.o,
    };
    let area_error = |s: &Step| s.errors[2] / s.desired[2];
    for (depth, shrinks) in [
        (ibvs::control::Stage3Depth::Hold, false),
        (ibvs::control::Stage3Depth::Approach, true),
    ] {
        let mut cfg = ControlConfig {
            stage3_depth: depth,
            ..ControlConfig::default()
        };
        cfg.thresholds.stage2_px = 1e6;
        cfg.thresholds.stage3_s = 1e-12; // stay in stage 3
        let run = rect_obs_run(start, cfg, 60);
        run.result.clone().unwrap();
        assert!(run.steps.iter().all(|s| s.stage == 3));
        let (first, last) = (&run.steps[0], run.steps.last().unwrap());
        eprintln!(
            "{depth:?}: relative area error {:.3} -> {:.3}, first vz {:.4} m/s",
            area_error(first),
            area_error(last),
            first.twist[2]
        );
        assert!(area_error(first) < -0.5, "the object starts small");
        if shrinks {
            // Moving in (vz > 0 along the optical axis) and ending near the taught area.
            assert!(first.twist[2] > 0.0, "{first:?}");
            assert!(area_error(last).abs() < 0.02, "{last:?}");
        } else {
            assert!(area_error(last) < -0.5, "{last:?}");
        }
    }
}

fn obs<'a>(m: &'a RawMoments, depth: f64) -> Observation<'a> {
    Observation {
        moments: m,
        mask: None,
        camera: camera(),
        depth,
    }
}

#[test]
fn degenerate_inputs_are_errors_never_nan() {
    let view = |t: &Target, p: &Pose| RawMoments::of_mask(&rasterize(&t.image(p).unwrap()));
    let m = view(&rect(), &goal_pose());
    let mut law = Sequencer::new(ControlConfig::default().thesis());
    assert_eq!(law.step(&obs(&m, 0.5)), Err(ControlError::NotTaught));
    assert!(matches!(
        law.teach(&obs(&m, f64::NAN)),
        Err(ControlError::InvalidDepth { .. })
    ));
    assert!(matches!(
        law.teach(&obs(&m, -1.0)),
        Err(ControlError::InvalidDepth { .. })
    ));
    let mut bad = obs(&m, 0.5);
    bad.camera.focal = 0.0;
    assert!(matches!(
        law.teach(&bad),
        Err(ControlError::InvalidCamera { .. })
    ));
    law.teach(&obs(&m, 0.5)).unwrap();
    let empty = RawMoments::default();
    assert!(matches!(
        law.step(&obs(&empty, 0.5)),
        Err(ControlError::ObjectLost { area: 0, .. })
    ));
    // A square seen fronto-parallel: alpha is undefined, it cannot be taught.
    let square = Target::rectangle(Vector3::zeros(), 0.1, 0.1, 0.0, 0.0);
    let sq = view(
        &square,
        &Pose::looking_down(Vector3::new(0.0, 0.0, 0.5), 0.0),
    );
    let mut law2 = Sequencer::new(ControlConfig::default().thesis());
    let e = law2.teach(&obs(&sq, 0.5)).unwrap_err();
    assert!(
        matches!(
            e,
            ControlError::Feature(_) | ControlError::SingularJacobian { .. }
        ),
        "{e}"
    );
    // The point law needs the mask and says so.
    let mut pts = make_law(
        &ControlConfig {
            method: Method::Points,
            ..ControlConfig::default()
        }
        .law()
        .unwrap(),
        10,
    )
    .unwrap();
    assert!(matches!(
        pts.teach(&obs(&m, 0.5)),
        Err(ControlError::MaskRequired { .. })
    ));
}

#[test]
fn config_rejects_unknown_keys_and_out_of_range_values_naming_the_key() {
    let e =
        ControlConfig::from_toml_str("method = \"thesis\"\n[gains]\nstage2 = -1.0\n").unwrap_err();
    assert!(e.to_string().contains("gains.stage2"), "{e}");
    let e = ControlConfig::from_toml_str("c3 = 5.0\n").unwrap_err();
    assert!(e.to_string().contains("c3"), "{e}");
    let e = ControlConfig::from_toml_str("[thresholds]\nstage3_s = 0.0\n").unwrap_err();
    assert!(e.to_string().contains("thresholds.stage3_s"), "{e}");
    let e = ControlConfig::from_toml_str("method = \"ransac\"\n").unwrap_err();
    assert!(e.to_string().contains("ransac"), "{e}");
    let cfg = ControlConfig::from_toml_str("method = \"points\"\nc1 = 4.0\n").unwrap();
    assert_eq!((cfg.method, cfg.c1, cfg.c2), (Method::Points, 4.0, 10.0));
    assert_eq!(make_law(&cfg.law().unwrap(), 10).unwrap().name(), "points");
}

#[test]
fn points_law_converges_on_an_easy_case() {
    let cfg = ControlConfig {
        method: Method::Points,
        ..ControlConfig::default()
    };
    let start = Pose::viewing(Vector3::zeros(), 0.55, 0.1, -0.08, 60.0, -40.0, 0.6);
    let run = rect_obs_run(start, cfg, 1500);
    run.result.clone().unwrap();
    let last = run.steps.last().unwrap();
    assert!(last.converged, "{} steps: {last:?}", run.steps.len());
    let (dt, dr) = run.final_pose.error_to(&goal_pose());
    eprintln!(
        "points: {} steps, pose error {:.2} mm {:.3} deg",
        run.steps.len(),
        dt * 1e3,
        dr
    );
    // Measured: about 5 mm and 0.54 deg, with every corner within 0.5 px. The residual lies
    // along the classic ambiguity of a small object: a sideways shift dx and a rotation
    // dx / Z about the perpendicular axis move all points alike to first order
    // (0.5 m x 0.54 deg = 4.7 mm).
    assert!(dt < 0.01 && dr < 1.5, "pose error {dt} m {dr} deg");
    // e = s - s_d decreases overall.
    assert!(last.error_norm < 0.05 * run.steps[0].error_norm);
}

#[test]
fn points_law_stops_on_a_corner_count_mismatch_table_5_4() {
    // The taught rectangle has 4 corners; a pentagon (one corner cut off, as by an occluder) has 5.
    let cfg = ControlConfig {
        method: Method::Points,
        ..ControlConfig::default()
    };
    let mut law = make_law(&cfg.law().unwrap(), 10).unwrap();
    let goal = goal_pose();
    let mask = rasterize(&rect().image(&goal).unwrap());
    let m = RawMoments::of_mask(&mask);
    law.teach(&Observation {
        moments: &m,
        mask: Some(&mask),
        camera: camera(),
        depth: 0.5,
    })
    .unwrap();
    let mut cut = rect().image(&goal).unwrap();
    let (a, b) = (cut[0], cut[1]);
    let c = cut[3];
    let p1 = (a.0 + 0.3 * (b.0 - a.0), a.1 + 0.3 * (b.1 - a.1));
    let p2 = (a.0 + 0.3 * (c.0 - a.0), a.1 + 0.3 * (c.1 - a.1));
    cut.remove(0);
    cut.insert(0, p1);
    cut.push(p2);
    let mask5 = rasterize(&cut);
    let m5 = RawMoments::of_mask(&mask5);
    let e = law
        .step(&Observation {
            moments: &m5,
            mask: Some(&mask5),
            camera: camera(),
            depth: 0.5,
        })
        .unwrap_err();
    assert_eq!(
        e,
        ControlError::CornerCountMismatch {
            found: 5,
            taught: 4
        }
    );
    assert!(
        e.to_string()
            .contains("5 corners found where 4 were taught")
    );
    // The moment law is not stopped by the same view.
    let mut thesis = Sequencer::new(ControlConfig::default().thesis());
    thesis
        .teach(&Observation {
            moments: &m,
            mask: None,
            camera: camera(),
            depth: 0.5,
        })
        .unwrap();
    assert!(
        thesis
            .step(&Observation {
                moments: &m5,
                mask: None,
                camera: camera(),
                depth: 0.5
            })
            .is_ok()
    );
}

#[test]
fn tahri_law_converges_on_an_easy_case() {
    let cfg = ControlConfig {
        method: Method::Tahri,
        ..ControlConfig::default()
    };
    let start = Pose::viewing(Vector3::zeros(), 0.45, 0.12, -0.1, 70.0, 50.0, 0.62);
    let run = rect_obs_run(start, cfg, 1500);
    run.result.clone().unwrap();
    let last = run.steps.last().unwrap();
    assert!(last.converged, "{} steps: {last:?}", run.steps.len());
    assert!(
        run.steps
            .iter()
            .all(|s| s.stage == 1 && s.features.len() == 6)
    );
    let (dt, dr) = run.final_pose.error_to(&goal_pose());
    eprintln!(
        "tahri: {} steps, pose error {:.2} mm {:.3} deg",
        run.steps.len(),
        dt * 1e3,
        dr
    );
    // Measured: about 9 mm and 1.0 deg with every feature error within 2e-5: the same
    // shift-rotation ambiguity as the point law (0.5 m x 1.0 deg = 8.7 mm).
    assert!(dt < 0.015 && dr < 2.0, "pose error {dt} m {dr} deg");
}

#[test]
fn stage3_with_the_desired_pose_jacobian_eq_4_9() {
    // The thesis' constant stage-3 matrix works from a moderate start ...
    let cfg = ControlConfig {
        stage3_jacobian: ibvs::control::JacobianAt::Desired,
        ..ControlConfig::default()
    };
    let start = Pose::viewing(Vector3::zeros(), 1.2, 0.35, 0.0, -60.0, 40.0, 0.45);
    let run = rect_obs_run(start, cfg, 3000);
    run.result.clone().unwrap();
    assert!(run.steps.last().unwrap().converged);
    assert_stage_order(&run.steps);
    let (dt, dr) = run.final_pose.error_to(&goal_pose());
    eprintln!(
        "desired-pose stage 3: pose error {:.2} mm {:.3} deg",
        dt * 1e3,
        dr
    );
    assert!(dt < 5e-3 && dr < 1.0);
    // ... but from the far, tilted, turned task-1 start the thesis' stage 3 (the distance held)
    // turns the object out of the image, which is why the current view's matrix is the default.
    let far = Pose::viewing(Vector3::zeros(), 0.0, 0.0, -0.52, -278.0, -200.0, 1.0);
    let thesis = ControlConfig {
        stage3_depth: ibvs::control::Stage3Depth::Hold,
        ..cfg
    };
    let run = rect_obs_run(far, thesis, 3000);
    assert!(
        matches!(run.result, Err(ControlError::ObjectLost { .. })),
        "{:?}",
        run.result
    );
}

#[test]
fn date_core_converges_with_the_thesis_sequencer() {
    // Table 5-3's shape, the camera tilted by 23 deg about its x axis and off to one side.
    let date = Target::date_core(0.12, 0.06);
    let goal = Pose::looking_down(Vector3::new(0.0, 0.0, 0.5), 0.0);
    let start = Pose::viewing(Vector3::zeros(), -0.2, 0.4, 0.0, -160.0, -110.0, 0.8);
    let mut law = Sequencer::new(ControlConfig::default().thesis());
    let run = servo_loop(&mut law, &date, goal, start, 0.1, 3000);
    run.result.clone().unwrap();
    assert!(
        run.steps.last().unwrap().converged,
        "{:?}",
        run.steps.last()
    );
    assert_stage_order(&run.steps);
    let (dt, dr) = run.final_pose.error_to(&goal);
    eprintln!(
        "date core: {} steps, pose error {:.2} mm {:.3} deg",
        run.steps.len(),
        dt * 1e3,
        dr
    );
    assert!(dt < 5e-3 && dr < 1.0, "pose error {dt} m {dr} deg");
}

/// A servo taught on one frame size refuses another (it would compare features of different
/// images: a 4000x3000 frame gave joint rates 40 times too large), and joint values that are not
/// one finite value per joint stop it with their own cause, not as a non-finite value.
#[test]
fn a_servo_refuses_another_frame_size_and_wrong_joints_by_their_own_causes() {
    use ibvs::{FastExtractor, Scenario, Servo, StopCause};
    let sc = Scenario::load("task1").unwrap();
    let chain = sc.chain().unwrap();
    let placement = sc.place(&chain).unwrap();
    let scene = ibvs::sim::Scene::from_scenario(&sc);
    let frame = |q: &[f64]| ibvs::sim::render(&scene, &chain.fk(q).unwrap(), 0).image;
    let mut servo = Servo::from_scenario(&sc).unwrap();
    let mut front = FastExtractor::with_params(sc.vision);
    let taught = frame(&placement.q_taught);
    servo
        .teach(&mut front, &taught, &placement.q_taught)
        .unwrap();
    let start = frame(&placement.q_initial);
    // The right size moves.
    let tick = servo.step(&mut front, &start, &placement.q_initial);
    assert!(tick.stop().is_none(), "{:?}", tick.stop());
    for (w, h) in [(320, 240), (1280, 960), (4000, 3000)] {
        let other =
            ibvs::image::imageops::resize(&start, w, h, ibvs::image::imageops::FilterType::Nearest);
        let tick = servo.step(&mut front, &other, &placement.q_initial);
        let stop = tick.stop().expect("a frame of another size stops");
        assert_eq!(stop.cause, StopCause::FrameSize, "{}", stop.detail);
        assert!(stop.detail.contains(&format!("{w}x{h}")), "{}", stop.detail);
    }
    for n in [0usize, 1, 5, 7, 100] {
        let q = vec![0.1; n];
        let stop = servo.step(&mut front, &start, &q).stop().cloned().unwrap();
        assert_eq!(stop.cause, StopCause::InvalidJoints, "{}", stop.detail);
        assert!(
            stop.detail.contains(&format!("{n} joint values")),
            "{}",
            stop.detail
        );
    }
    let mut q = placement.q_initial.clone();
    q[2] = f64::NAN;
    let stop = servo.step(&mut front, &start, &q).stop().cloned().unwrap();
    assert_eq!(stop.cause, StopCause::InvalidJoints, "{}", stop.detail);
}
