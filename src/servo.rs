//! One servo step, as a real robot runs it: a camera frame and the joint positions in, joint
//! velocities (or the reason to stop) out.
//!
//! [`Servo`] holds the robot's kinematic chain, the control law and the controller's camera
//! model. Each [`Servo::step`] runs the front end on the frame, estimates the depth from the
//! forward kinematics (thesis eq. 3.54, docs/reference.md section 4), steps the law
//! (`u = -k J^+ e`, eq. 4.1) and turns the camera twist into joint rates by damped
//! resolved-rate control within the joint limits. The simulator's loop calls exactly this, so
//! code that drives a real camera and arm is the code the simulations test.
//!
//! ```no_run
//! use ibvs::control::{CameraModel, ControlConfig};
//! use ibvs::robot::Chain;
//! use ibvs::servo::{Action, Servo, ServoSettings};
//! use ibvs::vision::FeatureExtractor;
//!
//! // The cell's own camera and arm drivers; here a blank frame and the arm at rest.
//! fn grab() -> image::GrayImage { image::GrayImage::new(640, 480) }
//! fn joints() -> Vec<f64> { vec![0.0; 6] }
//! fn command(_qdot: &[f64]) {}
//! let urdf = std::fs::read_to_string("robots/motoman_upj.urdf")?;
//! let chain = Chain::from_urdf_str(&urdf, "base_link", "camera_optical_frame")?;
//! let camera = CameraModel { focal: 1081.0, u0: 319.5, v0: 239.5 };
//! let mut servo = Servo::new(chain, &ControlConfig::default(), camera, ServoSettings::default());
//! let mut front = ibvs::fast::FastExtractor::with_params(ibvs::vision::Params::default());
//! // Stage 1: at the taught pose, record the desired view.
//! servo.teach_frame(&mut front, &grab(), &joints())?;
//! loop {
//!     let tick = servo.step(&mut front, &grab(), &joints());
//!     match tick.action {
//!         Action::Move { qdot } => command(qdot.as_slice()),
//!         Action::Stop(stop) => {
//!             command(&vec![0.0; 6]);
//!             println!("{}", stop.detail);
//!             break;
//!         }
//!     }
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::control::{CameraModel, ControlConfig, ControlError, Observation, ServoLaw, Step};
use crate::features::ThesisFeatures;
use crate::robot::{self, Chain, DepthError, RateOptions, RobotError};
use crate::vision::{FeatureExtractor, RawMoments, VisionError};
use image::GrayImage;
use nalgebra::DVector;
use serde::Serialize;
use thiserror::Error;

/// Why the servo stopped (or, for [`StopCause::Converged`], that it finished).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopCause {
    /// The last stage's error fell below its threshold.
    Converged,
    /// No object, or too few object pixels, in the frame.
    ObjectLost,
    /// The point law found another number of corners than it was taught.
    CornerCount,
    /// The object touches the image border: the point law's corners are not all visible.
    CornerOutside,
    /// A joint reached its position limit (or no joint motion can follow the twist).
    JointLimit,
    /// The robot's Jacobian is singular (or nearly).
    Singularity,
    /// The law's interaction matrix is singular.
    SingularInteraction,
    /// A feature is undefined in the frame (e.g. a degenerate shape).
    FeatureUndefined,
    /// A non-finite value appeared (depth, twist, joint rates).
    NonFinite,
    /// The control law refused the observation for another reason.
    ControlError,
    /// The iteration cap was reached.
    IterationCap,
}

impl StopCause {
    /// The cause a control-law error stands for.
    pub fn of_control_error(e: &ControlError) -> StopCause {
        match e {
            ControlError::ObjectLost { .. } => StopCause::ObjectLost,
            ControlError::CornerCountMismatch { .. } => StopCause::CornerCount,
            ControlError::CornerOutsideImage { .. } => StopCause::CornerOutside,
            ControlError::SingularJacobian { .. } => StopCause::SingularInteraction,
            ControlError::Feature(_) => StopCause::FeatureUndefined,
            ControlError::NonFinite { .. } | ControlError::InvalidDepth { .. } => {
                StopCause::NonFinite
            }
            _ => StopCause::ControlError,
        }
    }

    /// A short label for reports ("corner count mismatch", "joint limit", ...).
    pub fn label(&self) -> &'static str {
        match self {
            StopCause::Converged => "converged",
            StopCause::ObjectLost => "object lost",
            StopCause::CornerCount => "corner count mismatch",
            StopCause::CornerOutside => "corner outside the image",
            StopCause::JointLimit => "joint limit",
            StopCause::Singularity => "singularity",
            StopCause::SingularInteraction => "singular interaction matrix",
            StopCause::FeatureUndefined => "feature undefined",
            StopCause::NonFinite => "non-finite value",
            StopCause::ControlError => "control law error",
            StopCause::IterationCap => "iteration cap",
        }
    }
}

/// The cause and a sentence saying what happened, for people.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stop {
    /// The cause, to match on.
    pub cause: StopCause,
    /// What happened, with the values involved.
    pub detail: String,
}

/// Why the servo could not be taught.
#[derive(Debug, Error)]
pub enum ServoError {
    /// The front end found no usable object in the frame.
    #[error("the front end")]
    Vision(#[from] VisionError),
    /// The kinematics failed (wrong joint count, joints out of range).
    #[error("the robot")]
    Robot(#[from] RobotError),
    /// No depth estimate at the taught pose (the optical axis misses the table).
    #[error("the depth estimate")]
    Depth(#[from] DepthError),
    /// The law refused the taught view.
    #[error("the control law")]
    Control(#[from] ControlError),
    /// The thesis features are undefined in the taught frame.
    #[error("the thesis features are undefined in the taught image")]
    UndefinedFeatures,
}

/// Settings of the loop around the law.
#[derive(Debug, Clone, Copy)]
pub struct ServoSettings {
    /// Control period (s): joint rates are limited so that one period stays within the limits.
    pub dt: f64,
    /// Fewer object pixels than this is a lost object.
    pub min_object_pixels: u64,
    /// Below this smallest singular value of the robot Jacobian the servo stops.
    pub min_singular_value: f64,
    /// The resolved-rate controller's damping and limits.
    pub rate: RateOptions,
}

impl Default for ServoSettings {
    fn default() -> Self {
        Self {
            dt: 0.1,
            min_object_pixels: 50,
            min_singular_value: 1e-3,
            rate: RateOptions::default(),
        }
    }
}

/// What the front end made of a frame: the moments and, for laws that need it, the mask.
#[derive(Debug, Clone)]
pub struct View {
    /// Exact raw moments of the object mask.
    pub moments: RawMoments,
    /// The object mask, when the law needs it (see [`ServoLaw::needs_mask`]).
    pub mask: Option<GrayImage>,
    /// The true image points of the target's corners (px), when the source knows them and the
    /// law needs them (see [`ServoLaw::needs_points`]).
    pub points: Option<Vec<(f64, f64)>>,
}

impl View {
    /// Runs the front end on `frame`, keeping the mask only when `with_mask`.
    pub fn of_frame(
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        with_mask: bool,
    ) -> Result<View, VisionError> {
        if with_mask {
            let s = extractor.stages(frame)?;
            Ok(View {
                moments: RawMoments::of_mask(&s.mask),
                mask: Some(s.mask),
                points: None,
            })
        } else {
            Ok(View {
                moments: extractor.extract(frame)?.moments,
                mask: None,
                points: None,
            })
        }
    }
}

/// What the law did in a step that got as far as a finite twist.
#[derive(Debug, Clone)]
pub struct LawTick {
    /// The law's step (stage, features, errors, twist).
    pub step: Step,
    /// The thesis features of the frame in the controller's camera model (alpha in rad), when
    /// defined.
    pub features: Option<[f64; 6]>,
}

/// One step's outcome.
#[derive(Debug, Clone)]
pub struct Tick {
    /// The index of this step (0 = the first after teaching).
    pub iteration: u32,
    /// The depth estimate used (m), when the step got that far.
    pub depth: Option<f64>,
    /// The law's output, when it produced a finite twist.
    pub law: Option<LawTick>,
    /// What the robot must do.
    pub action: Action,
}

/// Move the joints, or stop them.
#[derive(Debug, Clone)]
pub enum Action {
    /// Joint velocities (rad/s or m/s, chain order) for the next period.
    Move {
        /// The velocities.
        qdot: DVector<f64>,
    },
    /// Stop the robot: the task is done or cannot go on.
    Stop(Stop),
}

/// The thesis features of `m` in the camera model's image coordinates, if all are finite.
pub fn thesis_features(m: &RawMoments, cam: &CameraModel) -> Option<[f64; 6]> {
    let mu = m.central().ok()?;
    let f = ThesisFeatures::from_central(&mu, cam.u0, cam.v0).ok()?;
    let a = f.to_array();
    a.iter().all(|x| x.is_finite()).then_some(a)
}

/// An eye-in-hand visual servo: robot chain, control law and camera model.
pub struct Servo {
    chain: Chain,
    law: Box<dyn ServoLaw>,
    camera: CameraModel,
    settings: ServoSettings,
    desired: Option<[f64; 6]>,
    iteration: u32,
}

impl std::fmt::Debug for Servo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Servo")
            .field("law", &self.law.name())
            .field("camera", &self.camera)
            .field("settings", &self.settings)
            .field("iteration", &self.iteration)
            .finish_non_exhaustive()
    }
}

impl Servo {
    /// A servo for `chain` (root to camera frame) with the law `control` selects. Validate the
    /// configuration first ([`ControlConfig::validate`]).
    pub fn new(
        chain: Chain,
        control: &ControlConfig,
        camera: CameraModel,
        settings: ServoSettings,
    ) -> Servo {
        Servo {
            chain,
            law: crate::control::make_law(control),
            camera,
            settings,
            desired: None,
            iteration: 0,
        }
    }

    /// The robot's chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The law's name (`thesis`, `tahri`, `points`).
    pub fn law_name(&self) -> &str {
        self.law.name()
    }

    /// The controller's camera model.
    pub fn camera(&self) -> CameraModel {
        self.camera
    }

    /// Whether the law needs the object mask besides the moments.
    pub fn needs_mask(&self) -> bool {
        self.law.needs_mask()
    }

    /// Whether the law needs the true image points of the corners ([`View::points`]).
    pub fn needs_points(&self) -> bool {
        self.law.needs_points()
    }

    /// The thesis features recorded at teaching (alpha in rad).
    pub fn desired(&self) -> Option<[f64; 6]> {
        self.desired
    }

    /// The depth estimate of eq. 3.54 at the joint positions `q` (m).
    pub fn depth(&self, q: &[f64]) -> Result<f64, ServoError> {
        Ok(robot::optical_axis_depth(&self.chain.fk(q)?)?)
    }

    /// Stage 1: records the desired view at the taught joint positions `q`. Returns the taught
    /// thesis features and the depth estimate there.
    pub fn teach(&mut self, view: &View, q: &[f64]) -> Result<([f64; 6], f64), ServoError> {
        let depth = self.depth(q)?;
        let desired =
            thesis_features(&view.moments, &self.camera).ok_or(ServoError::UndefinedFeatures)?;
        self.law.teach(&Observation {
            moments: &view.moments,
            mask: view.mask.as_ref(),
            points: view.points.as_deref(),
            camera: self.camera,
            depth,
        })?;
        self.desired = Some(desired);
        self.iteration = 0;
        Ok((desired, depth))
    }

    /// Stage 1 from a camera frame: the front end, then [`Servo::teach`].
    pub fn teach_frame(
        &mut self,
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        q: &[f64],
    ) -> Result<([f64; 6], f64), ServoError> {
        self.teach_frame_with_points(extractor, frame, q, None)
    }

    /// [`Servo::teach_frame`] with the true image points of the target's corners (px), for a
    /// law that needs them.
    pub fn teach_frame_with_points(
        &mut self,
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        q: &[f64],
        points: Option<Vec<(f64, f64)>>,
    ) -> Result<([f64; 6], f64), ServoError> {
        let mut view = View::of_frame(extractor, frame, self.needs_mask())?;
        view.points = points;
        self.teach(&view, q)
    }

    /// One step on a camera frame taken at the joint positions `q`.
    pub fn step(
        &mut self,
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        q: &[f64],
    ) -> Tick {
        self.step_with_points(extractor, frame, q, None)
    }

    /// [`Servo::step`] with the true image points of the target's corners (px) when the source
    /// knows them (a simulator), for a law that needs them.
    pub fn step_with_points(
        &mut self,
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        q: &[f64],
        points: Option<Vec<(f64, f64)>>,
    ) -> Tick {
        match View::of_frame(extractor, frame, self.needs_mask()) {
            Ok(mut view) => {
                view.points = points;
                self.step_view(&view, q)
            }
            Err(e) => {
                let it = self.next_iteration();
                Tick {
                    iteration: it,
                    depth: None,
                    law: None,
                    action: stop(
                        StopCause::ObjectLost,
                        format!("object lost at iteration {it}: {}", crate::error_chain(&e)),
                    ),
                }
            }
        }
    }

    fn next_iteration(&mut self) -> u32 {
        let it = self.iteration;
        self.iteration += 1;
        it
    }

    /// One step on what the front end saw (the control part: moments in, joint rates out).
    pub fn step_view(&mut self, view: &View, q: &[f64]) -> Tick {
        let it = self.next_iteration();
        let mut tick = Tick {
            iteration: it,
            depth: None,
            law: None,
            action: stop(StopCause::IterationCap, String::new()),
        };
        let area = view.moments.area();
        if area < self.settings.min_object_pixels {
            tick.action = stop(
                StopCause::ObjectLost,
                format!(
                    "object lost at iteration {it}: {area} object pixels (fewer than {})",
                    self.settings.min_object_pixels
                ),
            );
            return tick;
        }
        let depth = match self.chain.fk(q).map(|c| robot::optical_axis_depth(&c)) {
            Ok(Ok(z)) => Ok(z),
            Ok(Err(e)) => Err(e.to_string()),
            Err(e) => Err(e.to_string()),
        };
        let depth = match depth {
            Ok(z) if z.is_finite() && z > 0.0 => z,
            Ok(z) => {
                tick.action = stop(
                    StopCause::NonFinite,
                    format!("depth estimate {z} at iteration {it}"),
                );
                return tick;
            }
            Err(e) => {
                tick.action = stop(
                    StopCause::NonFinite,
                    format!("no depth estimate at iteration {it}: {e}"),
                );
                return tick;
            }
        };
        tick.depth = Some(depth);
        let features = thesis_features(&view.moments, &self.camera);
        let step = match self.law.step(&Observation {
            moments: &view.moments,
            mask: view.mask.as_ref(),
            points: view.points.as_deref(),
            camera: self.camera,
            depth,
        }) {
            Ok(s) => s,
            Err(e) => {
                tick.action = stop(
                    StopCause::of_control_error(&e),
                    format!(
                        "the control law stopped at iteration {it}: {}",
                        crate::error_chain(&e)
                    ),
                );
                return tick;
            }
        };
        if !step.twist.iter().all(|x| x.is_finite()) {
            tick.action = stop(
                StopCause::NonFinite,
                format!("non-finite camera twist at iteration {it}"),
            );
            return tick;
        }
        let twist = step.twist;
        let (stage, norm, converged) = (step.stage, step.error_norm, step.converged);
        tick.law = Some(LawTick { step, features });
        if converged {
            tick.action = stop(
                StopCause::Converged,
                format!("stage {stage} error {norm:.4} below its threshold at iteration {it}"),
            );
            return tick;
        }
        tick.action = self.joint_rates(q, &twist, it);
        tick
    }

    /// Resolved-rate control of the camera twist, with the stop rules of the loop.
    fn joint_rates(&self, q: &[f64], twist: &nalgebra::Vector6<f64>, it: u32) -> Action {
        let rate = match robot::resolved_rate(
            &self.chain,
            q,
            twist,
            self.settings.dt,
            &self.settings.rate,
        ) {
            Ok(r) => r,
            Err(e) => {
                return stop(
                    StopCause::JointLimit,
                    format!("resolved-rate control failed at iteration {it}: {e}"),
                );
            }
        };
        if rate.min_singular_value < self.settings.min_singular_value {
            return stop(
                StopCause::Singularity,
                format!(
                    "the robot is at a singularity at iteration {it} (smallest singular value {:.2e})",
                    rate.min_singular_value
                ),
            );
        }
        if !rate.qdot.iter().all(|x| x.is_finite()) {
            return stop(
                StopCause::NonFinite,
                format!("non-finite joint rates at iteration {it}"),
            );
        }
        if let Some(j) = rate
            .limits_hit
            .iter()
            .find(|h| h.kind != robot::LimitKind::Velocity)
        {
            return stop(
                StopCause::JointLimit,
                format!(
                    "joint {} reached its {:?} limit at iteration {it}",
                    j.joint, j.kind
                ),
            );
        }
        Action::Move { qdot: rate.qdot }
    }
}

fn stop(cause: StopCause, detail: String) -> Action {
    Action::Stop(Stop { cause, detail })
}
