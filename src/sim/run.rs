//! The closed loop (eye-in-hand, dynamic look-and-move; thesis ch. 4-5).
//!
//! Teaching (stage 1): inverse kinematics places the camera at the taught pose, the frame seen
//! there is processed and the law records `s_d`. Then every iteration renders the frame at the
//! robot's current pose, runs the front end, builds the controller's [`Observation`](crate::control::Observation) (its camera
//! model, the eq. 3.54 depth estimate), steps the law, turns the camera twist into joint rates by
//! resolved-rate control and integrates them over `dt`. The loop stops with a [`Stop`].
//!
//! [`simulate`] returns everything in memory; `report::output` (feature `plots`) writes it.

use super::SimError;
use super::pictures::Pictures;
use super::pose::{PoseError, pose_error_nearest};
use super::render::{Frame, Scene, render};
use super::scenario::Scenario;
use super::setup::{Placement, Setup, Truth, fk, setup};
use crate::servo::{Action, LawTick};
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
pub(crate) type StopReason = Stop;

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
    /// Iterations that reached the law: the rows of the log (0 when the first frame stops the
    /// servo before its law runs).
    pub iterations: u32,
    /// Frames given to the servo, the one it stopped on included.
    pub steps: u32,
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
    steps: u32,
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
            steps: self.steps,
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

fn p3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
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

/// Writes the target's corners projected through the true camera at `cam` (px, outline order)
/// where a `points-ideal` law reads them: the outline's vertices for a polygonal target
/// (rectangle, star, polygon), none for the date core, whose outline is a sampled curve.
fn tell_truth(sc: &Scenario, scene: &Scene, cam: &Isometry3<f64>, truth: Option<&Truth>) {
    let Some(truth) = truth else { return };
    let corners = if matches!(sc.target.shape, super::scenario::Shape::DateCore { .. }) {
        Vec::new()
    } else {
        scene
            .project(cam, &scene.target)
            .iter()
            .map(|p| (p.x, p.y))
            .collect()
    };
    if let Ok(mut t) = truth.lock() {
        *t = corners;
    }
}

/// Everything [`simulate`] does before its loop and on its first frame, without keeping
/// anything: the set-up, the taught frame rendered and taught to the servo on `extractor`, then
/// the first frame at the initial pose rendered and given to the servo. `Ok` exactly when a run
/// gets past its set-up and does not stop at its first frame (other than by converging).
pub fn check(sc: &Scenario, extractor: &mut dyn FeatureExtractor) -> Result<(), SimError> {
    let file = sc.source().label.clone();
    let Setup {
        mut servo,
        scene,
        placement,
        truth,
    } = setup(sc)?;
    let taught_frame = render(&scene, &placement.camera_taught, 0);
    tell_truth(sc, &scene, &placement.camera_taught, truth.as_ref());
    servo
        .teach(extractor, &taught_frame.image, &placement.q_taught)
        .map_err(|e| SimError::Teach {
            file: file.clone(),
            source: Box::new(e),
        })?;
    let cam = fk(servo.chain(), &placement.q_initial, &file)?;
    let first = render(&scene, &cam, 1);
    if first.true_depth.is_nan() || first.true_depth <= 0.0 {
        return Err(SimError::FirstFrame {
            file,
            detail: format!(
                "the target is behind the camera at the initial pose (its centre at depth {:.4} m)",
                first.true_depth
            ),
        });
    }
    tell_truth(sc, &scene, &cam, truth.as_ref());
    if let Action::Stop(stop) = servo
        .step(extractor, &first.image, &placement.q_initial)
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

/// Runs a scenario's closed loop with the given front end: the set-up, teaching at the taught
/// pose, then one [`Servo::step`](crate::Servo::step) per rendered frame. `progress` is called
/// after every iteration with (iteration, stage, law error norm).
pub fn simulate(
    sc: &Scenario,
    extractor: &mut dyn FeatureExtractor,
    opts: &RunOptions,
    progress: &mut dyn FnMut(u32, u8, f64),
) -> Result<RunResult, SimError> {
    let file = sc.source().label.clone();
    let Setup {
        mut servo,
        scene,
        placement,
        truth,
    } = setup(sc)?;
    let Placement {
        q_taught,
        camera_taught: cam_taught,
        q_initial,
        target_symmetry,
        taught_poses,
    } = placement;

    // Stage 1: teaching at the taught pose.
    let taught_frame = render(&scene, &cam_taught, 0);
    tell_truth(sc, &scene, &cam_taught, truth.as_ref());
    let taught = servo
        .teach(extractor, &taught_frame.image, &q_taught)
        .map_err(|e| SimError::Teach {
            file: file.clone(),
            source: Box::new(e),
        })?;
    let (desired, taught_depth) = (taught.features, taught.depth);
    let model = servo.camera();
    let mut pictures = Pictures::new();
    if !opts.skip_frames {
        let outline = scene.project(&cam_taught, &scene.target);
        let outline = outline.iter().map(|p| [p.x, p.y]).collect();
        pictures.teach(outline, taught.seen.corners.as_deref());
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
    let mut steps = 0;

    for it in 0..cap {
        let cam = fk(servo.chain(), &q, &file)?;
        last_cam = cam;
        let frame = render(&scene, &cam, u64::from(it) + 1);
        let pe = pose_error_nearest(&cam, &taught_poses);
        tell_truth(sc, &scene, &cam, truth.as_ref());
        let tick = servo.step(extractor, &frame.image, &q);
        steps = it + 1;
        if !opts.skip_frames {
            let corners = tick.seen.as_ref().and_then(|s| s.corners.as_deref());
            pictures.frame(it, &frame.image, corners);
        }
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
        source: sc.source().label.clone(),
        law: servo.law_name().to_string(),
        backend: extractor.name().to_string(),
        converged,
        reason,
        iterations,
        steps,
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
}
