//! The closed loop (eye-in-hand, dynamic look-and-move; thesis ch. 4-5).
//!
//! Teaching (stage 1): inverse kinematics places the camera at the taught pose, the frame seen
//! there is processed and the law records `s_d`. Then every iteration renders the frame at the
//! robot's current pose, runs the front end, builds the controller's [`Observation`](crate::control::Observation) (its camera
//! model, the eq. 3.54 depth estimate), steps the law, turns the camera twist into joint rates by
//! resolved-rate control and integrates them over `dt`. The loop stops with a [`StopReason`].
//!
//! [`simulate`] returns everything in memory; `sim::output` (feature `plots`) writes it.

use super::SimError;
use super::pictures::Pictures;
use super::render::{Frame, Scene, render};
use super::scenario::{PoseFrame, Scenario, Source};
use super::target;
use crate::control::CameraModel;
use crate::robot;
use crate::servo::{Action, LawTick, Servo, ServoSettings};
pub use crate::servo::{Stop, StopCause};
use crate::vision::FeatureExtractor;
use image::GrayImage;
use nalgebra::{Isometry3, Vector6};
use serde::Serialize;

/// Options of a run that are not part of the scenario.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Overrides the scenario's iteration cap.
    pub max_iterations: Option<u32>,
    /// Keep no frames (studies that only want numbers).
    pub skip_frames: bool,
}

/// Why the loop stopped, and a sentence saying what happened.
pub type StopReason = Stop;

/// One iteration of the loop.
#[derive(Debug, Clone, Serialize)]
pub struct LogRow {
    /// Iteration (0 = the first frame after teaching).
    pub iteration: u32,
    /// Simulated time (s).
    pub time: f64,
    /// The law's active stage.
    pub stage: u8,
    /// Thesis features `[xg, yg, a, alpha, sx, sy]` (controller's camera model; alpha in rad).
    pub features: [f64; 6],
    /// `features - desired` (alpha wrapped to a half turn).
    pub errors: [f64; 6],
    /// Norm of the active stage's error, as the law computes it.
    pub law_error_norm: f64,
    /// Camera twist `(vx, vy, vz, wx, wy, wz)`, camera frame (m/s, rad/s).
    pub twist: [f64; 6],
    /// Joint values at the frame (rad or m).
    pub joints: Vec<f64>,
    /// Depth estimate of eq. 3.54 (m).
    pub depth_estimate: f64,
    /// True depth of the target's centre (m).
    pub depth_true: f64,
    /// Camera position in the world (m).
    pub camera_position: [f64; 3],
    /// Camera pose error against the taught pose: (m, degrees).
    pub pose_error: (f64, f64),
}

/// First and last iteration of a stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct StageSpan {
    /// The stage (2, 3, 4).
    pub stage: u8,
    /// Its first iteration.
    pub first: u32,
    /// Its last iteration.
    pub last: u32,
}

/// Camera pose error against the taught pose, or against the nearest pose that sees the same
/// image because the target has rotational symmetry (see [`equivalent_taught_poses`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseError {
    /// Distance between the camera origins (m).
    pub translation_m: f64,
    /// Angle of the relative rotation (degrees).
    pub rotation_deg: f64,
}

/// Everything a run produced, in memory.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Scenario name.
    pub scenario: String,
    /// Where it came from.
    pub source: String,
    /// The law's name.
    pub law: String,
    /// The front end's name.
    pub backend: String,
    /// Whether the law reached its final threshold.
    pub converged: bool,
    /// Why it stopped.
    pub reason: StopReason,
    /// Iterations run.
    pub iterations: u32,
    /// Simulated time (s).
    pub sim_time: f64,
    /// Stages in the order visited.
    pub stages: Vec<StageSpan>,
    /// Thesis features at the taught pose (`s_d`).
    pub desired: [f64; 6],
    /// Thesis features of the first frame.
    pub initial: Option<[f64; 6]>,
    /// Thesis features of the last frame.
    pub final_features: Option<[f64; 6]>,
    /// The law's own feature vector, desired values and errors at the last step.
    pub final_law: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    /// Final camera pose error (nearest of the taught poses that see the taught image).
    pub final_pose_error: PoseError,
    /// Order of the target's rotational symmetry about its normal (1: none).
    pub target_symmetry: u32,
    /// Final depth estimate and true depth (m).
    pub final_depth: (f64, f64),
    /// Depth estimate and true depth at the taught pose (m).
    pub taught_depth: (f64, f64),
    /// One row per iteration.
    pub log: Vec<LogRow>,
    /// Named frames: taught, initial, the first frame of each stage, final.
    pub frames: Vec<(String, GrayImage)>,
    /// Image size.
    pub image_size: (u32, u32),
    /// The controller's principal point.
    pub principal: (f64, f64),
    /// Target outline in the world (for the 3-D plot).
    pub target_outline: Vec<[f64; 3]>,
    /// Target centre in the world.
    pub target_centre: [f64; 3],
    /// Camera position at the taught pose.
    pub taught_position: [f64; 3],
    /// Joint values at the taught pose and at the start.
    pub taught_joints: Vec<f64>,
    /// What the pictures need beyond the log (empty when frames are skipped).
    pub pictures: Pictures,
}

/// The JSON summary of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary<'a> {
    scenario: &'a str,
    source: &'a str,
    method: &'a str,
    backend: &'a str,
    converged: bool,
    stop: StopCause,
    reason: &'a str,
    iterations: u32,
    simulated_time_s: f64,
    stages: &'a [StageSpan],
    feature_names: [&'static str; 6],
    desired_features: [f64; 6],
    initial_features: Option<[f64; 6]>,
    final_features: Option<[f64; 6]>,
    final_feature_errors: Option<[f64; 6]>,
    final_law: Option<serde_json::Value>,
    final_pose_error: PoseError,
    target_symmetry: u32,
    final_depth_estimate_m: f64,
    final_depth_true_m: f64,
    taught_depth_estimate_m: f64,
    taught_depth_true_m: f64,
}

impl RunResult {
    /// The summary written to `summary.json` (alpha in degrees).
    pub fn summary(&self) -> Summary<'_> {
        let deg = |f: [f64; 6]| {
            let mut g = f;
            g[3] = g[3].to_degrees();
            g
        };
        Summary {
            scenario: &self.scenario,
            source: &self.source,
            method: &self.law,
            backend: &self.backend,
            converged: self.converged,
            stop: self.reason.cause,
            reason: &self.reason.detail,
            iterations: self.iterations,
            simulated_time_s: self.sim_time,
            stages: &self.stages,
            feature_names: ["xg", "yg", "area", "alpha_deg", "sx", "sy"],
            desired_features: deg(self.desired),
            initial_features: self.initial.map(deg),
            final_features: self.final_features.map(deg),
            final_feature_errors: self.log.last().map(|r| deg(r.errors)),
            final_law: self
                .final_law
                .as_ref()
                .map(|(s, d, e)| serde_json::json!({ "features": s, "desired": d, "errors": e })),
            final_pose_error: self.final_pose_error,
            target_symmetry: self.target_symmetry,
            final_depth_estimate_m: self.final_depth.0,
            final_depth_true_m: self.final_depth.1,
            taught_depth_estimate_m: self.taught_depth.0,
            taught_depth_true_m: self.taught_depth.1,
        }
    }
}

/// Angle wrapped to `(-pi/2, pi/2]`: alpha is an axis orientation, defined modulo a half turn.
fn wrap_half_turn(a: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let mut x = a % PI;
    if x > FRAC_PI_2 {
        x -= PI;
    } else if x <= -FRAC_PI_2 {
        x += PI;
    }
    x
}

/// The taught camera pose turned about the target's normal (through the target frame's origin)
/// by every step of the target's rotational symmetry of order `n`: every pose that sees the
/// taught image. The first is the taught pose itself.
pub fn equivalent_taught_poses(
    taught: &Isometry3<f64>,
    target: &Isometry3<f64>,
    n: u32,
) -> Vec<Isometry3<f64>> {
    let mut poses = vec![*taught];
    poses.extend((1..n).map(|k| {
        let turn = Isometry3::rotation(
            nalgebra::Vector3::z() * (2.0 * std::f64::consts::PI * f64::from(k) / f64::from(n)),
        );
        target * turn * target.inverse() * taught
    }));
    poses
}

/// The pose error of `cam` against the nearest (smallest rotation) of `taught`.
pub fn pose_error_nearest(cam: &Isometry3<f64>, taught: &[Isometry3<f64>]) -> PoseError {
    taught
        .iter()
        .map(|t| pose_error(cam, t))
        .min_by(|a, b| a.rotation_deg.total_cmp(&b.rotation_deg))
        .unwrap_or(PoseError {
            translation_m: f64::NAN,
            rotation_deg: f64::NAN,
        })
}

/// The pose error of `cam` against `taught`.
pub fn pose_error(cam: &Isometry3<f64>, taught: &Isometry3<f64>) -> PoseError {
    let d = taught.inverse() * cam;
    PoseError {
        translation_m: (cam.translation.vector - taught.translation.vector).norm(),
        rotation_deg: d.rotation.angle().to_degrees(),
    }
}

/// Below this smallest singular value of the robot Jacobian the loop stops: the arm cannot
/// follow a general camera twist any more. The resolved-rate control is damped wherever the
/// smallest singular value is below 0.05 (`robot::RateOptions::singular_region`), so a path
/// that passes near the wrist singularity (joint 5 near 0) is carried through it; stopping
/// already at 1e-3 ended runs the damping would have finished (docs/study.md).
const SINGULAR: f64 = 1e-6;

fn robot_err(file: &str, e: robot::RobotError) -> SimError {
    SimError::Robot {
        file: file.to_string(),
        source: Box::new(e),
    }
}

fn fk(chain: &robot::Chain, q: &[f64], file: &str) -> Result<Isometry3<f64>, SimError> {
    chain.fk(q).map_err(|e| robot_err(file, e))
}

/// Degrees (rotational joints) or metres (prismatic) to the chain's units.
fn joint_units(chain: &robot::Chain, values: &[f64]) -> Vec<f64> {
    values
        .iter()
        .zip(chain.joints())
        .map(|(x, j)| {
            if j.kind.is_rotational() {
                x.to_radians()
            } else {
                *x
            }
        })
        .collect()
}

/// The inverse-kinematics seed: the scenario's, or the middle of every joint's range with the
/// wrist bent (a camera looking down for the UPJ-class arm).
fn ik_seed(sc: &Scenario, chain: &robot::Chain, file: &str) -> Result<Vec<f64>, SimError> {
    match &sc.robot.ik_seed_deg {
        Some(s) => {
            let q = joint_units(chain, s);
            chain.check_joints(&q).map_err(|e| SimError::Invalid {
                file: file.to_string(),
                key: "robot.ik_seed_deg".into(),
                value: format!("{s:?}"),
                why: e.to_string(),
            })?;
            Ok(q)
        }
        None => {
            let mut q: Vec<f64> = chain
                .limits()
                .iter()
                .map(|l| {
                    if l.lower.is_finite() && l.upper.is_finite() {
                        0.5 * (l.lower + l.upper)
                    } else {
                        0.0
                    }
                })
                .collect();
            chain.clamp_to_limits(&mut q);
            Ok(q)
        }
    }
}

/// The smallest distance of any joint to one of its position limits.
fn limit_margin(chain: &robot::Chain, q: &[f64]) -> f64 {
    chain
        .limits()
        .iter()
        .zip(q)
        .map(|(l, x)| (x - l.lower).min(l.upper - x))
        .fold(f64::INFINITY, f64::min)
}

fn p3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Everything a scenario's loop starts from, short of the first frame: the servo (not yet
/// taught), the scene, and the taught and initial joint positions placed by inverse kinematics.
#[derive(Debug)]
pub struct Setup {
    /// The servo: chain, law, the controller's camera model and the loop settings.
    pub servo: Servo,
    /// What the camera sees.
    pub scene: Scene,
    /// Joint positions at the taught pose (stage 1).
    pub q_taught: Vec<f64>,
    /// Camera pose at the taught joint positions.
    pub cam_taught: Isometry3<f64>,
    /// Every camera pose that sees the taught image (the target's rotational symmetry).
    pub taught_poses: Vec<Isometry3<f64>>,
    /// Order of the target's rotational symmetry about its normal (1: none).
    pub target_symmetry: u32,
    /// Joint positions at the start.
    pub q_initial: Vec<f64>,
}

/// Validates a scenario and places its robot: loads the chain, builds the servo and solves the
/// taught and initial poses. Everything [`simulate`] does before its first frame.
pub fn setup(sc: &Scenario, source: &Source) -> Result<Setup, SimError> {
    let file = source.label.clone();
    sc.validate(&file)?;
    check_memory(sc, &file)?;
    let urdf = sc.urdf_text(source)?;
    let chain = robot::UrdfTree::from_str_named(&urdf, &sc.urdf_origin(source))
        .and_then(|t| t.chain(&sc.robot.root, &sc.robot.tip))
        .map_err(|e| robot_err(&file, e))?;
    let scene = Scene::from_scenario(sc);
    let target_pose = sc.target.pose.isometry();
    let (u0, v0) = sc.camera.principal();
    let model = CameraModel {
        focal: sc.camera.focal * sc.model.focal_scale,
        u0: u0 + sc.model.principal_point_offset[0],
        v0: v0 + sc.model.principal_point_offset[1],
    };

    // The taught pose, placed by inverse kinematics.
    let taught_goal = target_pose * sc.taught.isometry();
    let seed = ik_seed(sc, &chain, &file)?;
    let q_taught = robot::ik(&chain, &taught_goal, &seed, &robot::IkOptions::default())
        .map_err(|e| SimError::Unreachable {
            file: file.clone(),
            which: "taught",
            source: Box::new(e),
        })?
        .q;
    let q_taught: Vec<f64> = q_taught.iter().copied().collect();
    let cam_taught = fk(&chain, &q_taught, &file)?;
    let target_symmetry = target::rotational_symmetry(&target::outline(&sc.target.shape));
    let taught_poses = equivalent_taught_poses(&cam_taught, &target_pose, target_symmetry);

    // The start: joint values, or a camera pose through IK seeded at the taught configuration.
    let q_initial: Vec<f64> = match (&sc.initial.joints_deg, &sc.initial.camera) {
        (Some(j), _) => {
            if j.len() != chain.dof() {
                return Err(SimError::Invalid {
                    file: file.clone(),
                    key: "initial.joints_deg".into(),
                    value: format!("{} values", j.len()),
                    why: format!("the robot has {} joints", chain.dof()),
                });
            }
            let q = joint_units(&chain, j);
            chain
                .check_within_limits(&q, 1e-9)
                .map_err(|e| SimError::Invalid {
                    file: file.clone(),
                    key: "initial.joints_deg".into(),
                    value: format!("{j:?}"),
                    why: e.to_string(),
                })?;
            q
        }
        (None, Some(p)) => {
            let goal = match sc.initial.frame {
                PoseFrame::Target => target_pose * p.isometry(),
                PoseFrame::World => p.isometry(),
            };
            // Both the scenario's seed and the taught configuration start the IK; the solution
            // farther from every joint limit wins (one exactly at a limit cannot move off it).
            let mut best: Option<(f64, Vec<f64>)> = None;
            let mut last_err = None;
            for start in [&seed, &q_taught] {
                match robot::ik(&chain, &goal, start, &robot::IkOptions::default()) {
                    Ok(sol) => {
                        let q: Vec<f64> = sol.q.iter().copied().collect();
                        let m = limit_margin(&chain, &q);
                        if best.as_ref().is_none_or(|(bm, _)| m > *bm) {
                            best = Some((m, q));
                        }
                    }
                    Err(e) => last_err = Some(e),
                }
            }
            match (best, last_err) {
                (Some((_, q)), _) => q,
                (None, Some(e)) => {
                    return Err(SimError::Unreachable {
                        file: file.clone(),
                        which: "initial",
                        source: Box::new(e),
                    });
                }
                (None, None) => unreachable!("two IK attempts, each Ok or Err"),
            }
        }
        (None, None) => {
            return Err(SimError::Invalid {
                file: file.clone(),
                key: "initial".into(),
                value: "{}".into(),
                why: "give either joints_deg or camera".into(),
            });
        }
    };
    let settings = ServoSettings {
        dt: sc.sim.dt,
        min_object_pixels: sc.sim.min_object_pixels,
        min_singular_value: SINGULAR,
        rate: robot::RateOptions::default(),
    };
    Ok(Setup {
        servo: Servo::new(chain, &sc.control, model, settings),
        scene,
        q_taught,
        cam_taught,
        taught_poses,
        target_symmetry,
        q_initial,
    })
}

/// Frame-sized buffers a run holds at most: the front end's copies, the rendered frame and its
/// source, the taught frame, and the pictures it keeps for its outputs (up to
/// [`super::pictures::MAX_KEPT`], plus one being added).
pub const RUN_FRAME_COPIES: u64 =
    crate::vision::FRONT_END_COPIES + 3 + super::pictures::MAX_KEPT as u64 + 1;

/// Refuses a camera whose run would not fit the memory budget, before anything is made.
fn check_memory(sc: &Scenario, file: &str) -> Result<(), SimError> {
    let (width, height) = (sc.camera.width, sc.camera.height);
    let over = |source: Box<dyn std::error::Error + Send + Sync>| SimError::OverBudget {
        file: file.to_string(),
        width,
        height,
        source,
    };
    let budget = crate::vision::MemoryBudget::from_env().map_err(|e| over(Box::new(e)))?;
    budget
        .check_frame(width, height, RUN_FRAME_COPIES)
        .map_err(|e| over(Box::new(e)))
}

/// The target's corners projected through the true camera at `cam` (px), in outline order, when
/// `wanted` (the `points-ideal` law): the outline's vertices for a polygonal target (rectangle,
/// star, polygon), none for the date core, whose outline is a sampled curve.
fn true_corners(
    sc: &Scenario,
    scene: &Scene,
    cam: &Isometry3<f64>,
    wanted: bool,
) -> Option<Vec<(f64, f64)>> {
    if !wanted {
        return None;
    }
    if matches!(sc.target.shape, super::scenario::Shape::DateCore { .. }) {
        return Some(Vec::new());
    }
    Some(
        scene
            .project(cam, &scene.target)
            .iter()
            .map(|p| (p.x, p.y))
            .collect(),
    )
}

/// Everything [`simulate`] does before its loop and on its first frame, without keeping
/// anything: [`setup`], the taught frame rendered and taught to the servo on `extractor`, then
/// the first frame at the initial pose rendered and given to the servo. `Ok` exactly when a run
/// gets past its set-up and does not stop at its first frame (other than by converging).
pub fn check(
    sc: &Scenario,
    source: &Source,
    extractor: &mut dyn FeatureExtractor,
) -> Result<(), SimError> {
    let file = source.label.clone();
    let mut s = setup(sc, source)?;
    let taught_frame = render(&s.scene, &s.cam_taught, 0);
    let points = true_corners(sc, &s.scene, &s.cam_taught, s.servo.needs_points());
    s.servo
        .teach_frame_with_points(extractor, &taught_frame.image, &s.q_taught, points)
        .map_err(|e| SimError::Teach {
            file: file.clone(),
            source: Box::new(e),
        })?;
    let cam = fk(s.servo.chain(), &s.q_initial, &file)?;
    let first = render(&s.scene, &cam, 1);
    if first.true_depth.is_nan() || first.true_depth <= 0.0 {
        return Err(SimError::FirstFrame {
            file,
            detail: format!(
                "the target is behind the camera at the initial pose (its centre at depth {:.4} m)",
                first.true_depth
            ),
        });
    }
    let points = true_corners(sc, &s.scene, &cam, s.servo.needs_points());
    if let Action::Stop(stop) = s
        .servo
        .step_with_points(extractor, &first.image, &s.q_initial, points)
        .action
        && stop.cause != StopCause::Converged
    {
        return Err(SimError::FirstFrame {
            file,
            detail: stop.detail,
        });
    }
    Ok(())
}

/// Runs a scenario's closed loop with the given front end: [`setup`], teaching at the taught
/// pose, then one [`Servo::step`] per rendered frame. `progress` is called after every
/// iteration with (iteration, stage, law error norm).
pub fn simulate(
    sc: &Scenario,
    source: &Source,
    extractor: &mut dyn FeatureExtractor,
    opts: &RunOptions,
    progress: &mut dyn FnMut(u32, u8, f64),
) -> Result<RunResult, SimError> {
    let file = source.label.clone();
    let Setup {
        mut servo,
        scene,
        q_taught,
        cam_taught,
        taught_poses,
        target_symmetry,
        q_initial,
    } = setup(sc, source)?;

    // Stage 1: teaching at the taught pose.
    let taught_frame = render(&scene, &cam_taught, 0);
    let ideal = servo.needs_points();
    let (desired, taught_depth) = servo
        .teach_frame_with_points(
            extractor,
            &taught_frame.image,
            &q_taught,
            true_corners(sc, &scene, &cam_taught, ideal),
        )
        .map_err(|e| SimError::Teach {
            file: source.label.clone(),
            source: Box::new(e),
        })?;
    let model = servo.camera();
    let mut pictures = Pictures::new(servo.needs_mask().then_some(sc.control.corner_tolerance_px));
    if !opts.skip_frames {
        let outline = scene.project(&cam_taught, &scene.target);
        let outline = outline.iter().map(|p| [p.x, p.y]).collect();
        pictures.teach(outline, extractor, &taught_frame.image);
    }

    let mut q = q_initial;
    let cap = opts.max_iterations.unwrap_or(sc.sim.max_iterations);
    let dt = sc.sim.dt;
    let mut frames: Vec<(String, GrayImage)> = Vec::new();
    if !opts.skip_frames {
        frames.push(("taught".into(), taught_frame.image.clone()));
    }
    let mut log: Vec<LogRow> = Vec::new();
    let mut stages: Vec<StageSpan> = Vec::new();
    let mut initial = None;
    let mut last_features = None;
    let mut final_law = None;
    let mut converged = false;
    let mut reason = StopReason {
        cause: StopCause::IterationCap,
        detail: format!("the iteration cap ({cap}) was reached before convergence"),
    };
    let mut last_frame: Option<Frame> = None;
    let mut last_cam = fk(servo.chain(), &q, &file)?;
    let mut last_depth = (f64::NAN, f64::NAN);
    let mut iterations = 0;

    for it in 0..cap {
        let cam = fk(servo.chain(), &q, &file)?;
        last_cam = cam;
        let frame = render(&scene, &cam, u64::from(it) + 1);
        if !opts.skip_frames {
            pictures.frame(it, &frame.image, extractor);
        }
        let pe = pose_error_nearest(&cam, &taught_poses);
        let tick = servo.step_with_points(
            extractor,
            &frame.image,
            &q,
            true_corners(sc, &scene, &cam, ideal),
        );
        if let Some(depth) = tick.depth {
            last_depth = (depth, frame.true_depth);
        }
        if let Some(LawTick { step, features }) = &tick.law {
            let f = features.unwrap_or([f64::NAN; 6]);
            if initial.is_none() {
                initial = *features;
            }
            last_features = features.or(last_features);
            let mut errors = [0.0; 6];
            for k in 0..6 {
                errors[k] = f[k] - desired[k];
            }
            errors[3] = wrap_half_turn(errors[3]);
            let tw: Vector6<f64> = step.twist;
            log.push(LogRow {
                iteration: it,
                time: f64::from(it) * dt,
                stage: step.stage,
                features: f,
                errors,
                law_error_norm: step.error_norm,
                twist: [tw[0], tw[1], tw[2], tw[3], tw[4], tw[5]],
                joints: q.clone(),
                depth_estimate: tick.depth.unwrap_or(f64::NAN),
                depth_true: frame.true_depth,
                camera_position: p3(&cam.translation.vector),
                pose_error: (pe.translation_m, pe.rotation_deg),
            });
            final_law = Some((
                step.features.clone(),
                step.desired.clone(),
                step.errors.clone(),
            ));
            iterations = it + 1;
            match stages.last_mut() {
                Some(s) if s.stage == step.stage => s.last = it,
                _ => {
                    stages.push(StageSpan {
                        stage: step.stage,
                        first: it,
                        last: it,
                    });
                    if !opts.skip_frames {
                        let name = if it == 0 {
                            "initial".to_string()
                        } else {
                            format!("stage{}_start_{it:05}", step.stage)
                        };
                        frames.push((name, frame.image.clone()));
                    }
                }
            }
            progress(it, step.stage, step.error_norm);
        }
        match tick.action {
            Action::Stop(stop) => {
                converged = stop.cause == StopCause::Converged;
                reason = stop;
                last_frame = Some(frame);
                break;
            }
            Action::Move { qdot } => {
                for (qi, di) in q.iter_mut().zip(qdot.iter()) {
                    *qi += di * dt;
                }
                last_frame = Some(frame);
            }
        }
    }
    if !opts.skip_frames
        && let Some(fr) = &last_frame
    {
        frames.push(("final".into(), fr.image.clone()));
    }
    let target_outline = scene.target.iter().map(|p| [p.x, p.y, p.z]).collect();
    Ok(RunResult {
        scenario: sc.name.clone(),
        source: source.label.clone(),
        law: servo.law_name().to_string(),
        backend: extractor.name().to_string(),
        converged,
        reason,
        iterations,
        sim_time: f64::from(iterations) * dt,
        stages,
        desired,
        initial,
        final_features: last_features,
        final_law,
        final_pose_error: pose_error_nearest(&last_cam, &taught_poses),
        target_symmetry,
        final_depth: last_depth,
        taught_depth: (taught_depth, taught_frame.true_depth),
        log,
        frames,
        image_size: (sc.camera.width, sc.camera.height),
        principal: (model.u0, model.v0),
        target_outline,
        target_centre: [
            scene.target_centre.x,
            scene.target_centre.y,
            scene.target_centre.z,
        ],
        taught_position: p3(&cam_taught.translation.vector),
        taught_joints: q_taught,
        pictures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alpha_error_wraps_to_a_half_turn() {
        use std::f64::consts::PI;
        assert!((wrap_half_turn(PI - 0.1) + 0.1).abs() < 1e-12);
        assert!((wrap_half_turn(-PI + 0.1) - 0.1).abs() < 1e-12);
        assert!((wrap_half_turn(0.3) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn a_half_turn_about_a_symmetric_targets_normal_is_no_error() {
        // Target tilted and moved; the taught camera 0.3 m along its normal.
        let target = Isometry3::new(
            nalgebra::Vector3::new(0.5, 0.1, 0.03),
            nalgebra::Vector3::new(0.0, -0.5, 0.2),
        );
        let taught = target
            * Isometry3::new(
                nalgebra::Vector3::new(0.0, 0.0, 0.3),
                nalgebra::Vector3::new(std::f64::consts::PI, 0.0, 0.0),
            );
        let half_turn = target
            * Isometry3::rotation(nalgebra::Vector3::z() * std::f64::consts::PI)
            * target.inverse()
            * taught;
        let raw = pose_error(&half_turn, &taught);
        assert!((raw.rotation_deg - 180.0).abs() < 1e-9, "{raw:?}");
        let one = equivalent_taught_poses(&taught, &target, 1);
        assert_eq!(pose_error_nearest(&half_turn, &one), raw);
        let two = equivalent_taught_poses(&taught, &target, 2);
        let e = pose_error_nearest(&half_turn, &two);
        assert!(e.translation_m < 1e-12 && e.rotation_deg < 1e-6, "{e:?}");
        // A quarter turn is not equivalent for a two-fold target: 90 deg either way.
        let quarter = target
            * Isometry3::rotation(nalgebra::Vector3::z() * std::f64::consts::FRAC_PI_2)
            * target.inverse()
            * taught;
        assert!((pose_error_nearest(&quarter, &two).rotation_deg - 90.0).abs() < 1e-9);
    }

    #[test]
    fn pose_error_measures_distance_and_angle() {
        let a = Isometry3::identity();
        let b = Isometry3::new(
            nalgebra::Vector3::new(0.003, 0.004, 0.0),
            nalgebra::Vector3::new(0.0, 0.0, 2f64.to_radians()),
        );
        let e = pose_error(&b, &a);
        assert!((e.translation_m - 0.005).abs() < 1e-12);
        assert!((e.rotation_deg - 2.0).abs() < 1e-9);
    }
}
