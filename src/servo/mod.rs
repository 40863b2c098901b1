//! One servo step, as a real robot runs it: a camera frame and the joint positions in, joint
//! velocities (or the reason to stop) out.
//!
//! [`Servo`] holds the robot's kinematic chain, the control law and the controller's camera
//! model. Each [`Servo::step`] runs the front end on the frame, takes the depth (by default the
//! estimate of thesis eq. 3.54 from the forward kinematics, docs/reference.md section 4; or a
//! known plane, or a measured depth: [`DepthSource`]), steps the law (`u = -k J^+ e`, eq. 4.1)
//! and turns the camera twist into joint rates by damped resolved-rate control within the joint
//! limits. The [`Tick`] it returns carries what the front end saw and what the law used (moments,
//! mask, corners). The simulator's loop calls exactly this, so code that drives a real camera
//! and arm is the code the simulations test.
//!
//! ```no_run
//! use ibvs::{Action, Scenario, Servo};
//!
//! // The cell's own camera and arm drivers; here a blank frame and the arm at rest.
//! fn grab() -> ibvs::image::GrayImage { ibvs::image::GrayImage::new(640, 480) }
//! fn joints() -> Vec<f64> { vec![0.0; 6] }
//! fn command(_qdot: &[f64]) {}
//! // The servo a scenario describes: its robot, camera model, law and loop settings.
//! let scenario = Scenario::load("task1")?;
//! let mut servo = Servo::from_scenario(&scenario)?;
//! let mut front = ibvs::FastExtractor::with_params(scenario.vision);
//! // Stage 1: at the taught pose, record the desired view.
//! servo.teach(&mut front, &grab(), &joints())?;
//! loop {
//!     let tick = servo.step(&mut front, &grab(), &joints());
//!     match tick.action {
//!         Action::Move { qdot } => command(qdot.as_slice()),
//!         Action::Stop(stop) => {
//!             command(&[0.0; 6]);
//!             println!("{}", stop.detail);
//!             break;
//!         }
//!     }
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod builder;
mod stop;

pub use builder::{DEFAULT_MIN_SINGULAR_VALUE, DepthSource, ServoBuilder, ServoSettings};
pub use stop::{Stop, StopCause};

use crate::control::{CameraModel, ControlError, Method, Observation, ServoLaw, Step};
use crate::features::ThesisFeatures;
use crate::robot::{self, Chain, DepthError, RobotError};
use crate::vision::{FeatureExtractor, RawMoments, VisionError};
use image::GrayImage;
use nalgebra::{DVector, Isometry3};
use thiserror::Error;

/// Why a servo could not be built or taught.
#[derive(Debug, Error)]
pub enum ServoError {
    /// The front end found no usable object in the frame, or its parameters are out of range.
    #[error("the front end")]
    Vision(#[from] VisionError),
    /// The kinematics failed (wrong joint count, joints out of range) or the rate control's
    /// options are out of range.
    #[error("the robot")]
    Robot(#[from] RobotError),
    /// No depth estimate at the taught pose (the optical axis misses the object's plane).
    #[error("the depth estimate")]
    Depth(#[from] DepthError),
    /// The law refused its settings or the taught view, or the camera model is unusable.
    #[error("the control law")]
    Control(#[from] ControlError),
    /// The thesis features are undefined in the taught frame.
    #[error("the thesis features are undefined in the taught image")]
    UndefinedFeatures,
    /// A loop setting is out of range.
    #[error("servo setting `{name}` = {value}: {reason}")]
    Setting {
        /// The setting's name.
        name: &'static str,
        /// The value given.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A depth the caller gave is not a positive finite number, or none was given to a servo
    /// whose depth is measured.
    #[error("depth {depth} m: {reason}")]
    BadDepth {
        /// The depth given (NaN when none).
        depth: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// Something the scenario holds could not be turned into a servo (its robot, say).
    #[error("{0}")]
    Scenario(String),
}

/// What the front end made of a frame, and what the law used of it: the view a picture of the
/// step shows.
#[derive(Debug, Clone)]
pub struct Seen {
    /// Exact raw moments of the object mask.
    pub moments: RawMoments,
    /// The object mask, for laws that use it (the point law; [`ServoLaw::needs_mask`]).
    pub mask: Option<GrayImage>,
    /// The image points (px) a point law used, in its taught order; `None` for moment laws.
    pub corners: Option<Vec<(f64, f64)>>,
}

impl Seen {
    /// Runs the front end on `frame`, keeping the mask only when `with_mask`.
    pub fn of_frame(
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        with_mask: bool,
    ) -> Result<Seen, VisionError> {
        if with_mask {
            let s = extractor.stages(frame)?;
            Ok(Seen {
                moments: RawMoments::of_mask(&s.mask),
                mask: Some(s.mask),
                corners: None,
            })
        } else {
            Ok(Seen {
                moments: extractor.extract(frame)?.moments,
                mask: None,
                corners: None,
            })
        }
    }
}

/// What teaching recorded.
#[derive(Debug, Clone)]
pub struct Taught {
    /// The thesis features of the taught view (`xg, yg` px, `a` px^2, `alpha` rad, `sx, sy`).
    pub features: [f64; 6],
    /// The depth used at the taught pose (m).
    pub depth: f64,
    /// What the front end saw and the law recorded.
    pub seen: Seen,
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
    /// The index of this step (0 = the first after teaching). Every call to a step counts,
    /// also one that stops before the law runs.
    pub iteration: u32,
    /// The depth used (m), when the step got that far.
    pub depth: Option<f64>,
    /// What the front end saw and the law used, when the front end found an object.
    pub seen: Option<Seen>,
    /// The law's output, when it produced a finite twist.
    pub law: Option<LawTick>,
    /// What the robot must do.
    pub action: Action,
}

impl Tick {
    /// The law's active stage, when the law ran.
    pub fn stage(&self) -> Option<u8> {
        self.law.as_ref().map(|l| l.step.stage)
    }

    /// The norm of the error the law's active stage regulates, when the law ran.
    pub fn error_norm(&self) -> Option<f64> {
        self.law.as_ref().map(|l| l.step.error_norm)
    }

    /// The thesis features of the frame (alpha in rad), when defined.
    pub fn features(&self) -> Option<[f64; 6]> {
        self.law.as_ref().and_then(|l| l.features)
    }

    /// The stop, if the robot must stop.
    pub fn stop(&self) -> Option<&Stop> {
        match &self.action {
            Action::Stop(s) => Some(s),
            Action::Move { .. } => None,
        }
    }
}

/// Move the joints, or stop them.
#[derive(Debug, Clone)]
pub enum Action {
    /// Joint velocities (rad/s or m/s, chain order) for the next period.
    Move {
        /// The velocities.
        qdot: DVector<f64>,
    },
    /// Stop the robot (zero velocity): the task is done or cannot go on.
    Stop(Stop),
}

/// The thesis features of `m` in the camera model's image coordinates, if all are finite.
pub fn thesis_features(m: &RawMoments, cam: &CameraModel) -> Option<[f64; 6]> {
    let mu = m.central().ok()?;
    let f = ThesisFeatures::from_central(&mu, cam.u0, cam.v0).ok()?;
    let a = f.to_array();
    a.iter().all(|x| x.is_finite()).then_some(a)
}

/// The optical-axis depth (eq. 3.54) to the horizontal plane at `height` (m) in the root frame.
fn depth_to_plane(camera: &Isometry3<f64>, height: f64) -> Result<f64, DepthError> {
    if height == 0.0 {
        robot::optical_axis_depth(camera)
    } else {
        robot::optical_axis_depth(&(Isometry3::translation(0.0, 0.0, -height) * camera))
    }
}

/// An eye-in-hand visual servo: robot chain, control law and camera model.
pub struct Servo {
    chain: Chain,
    law: Box<dyn ServoLaw>,
    camera: CameraModel,
    settings: ServoSettings,
    desired: Option<[f64; 6]>,
    taught_size: Option<(u32, u32)>,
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
    /// A builder for a servo of `chain` (root to camera frame) with the controller's camera
    /// model; every default is the simulator's.
    pub fn builder(chain: Chain, camera: CameraModel) -> ServoBuilder {
        ServoBuilder::new(chain, camera)
    }

    fn assemble(
        chain: Chain,
        law: Box<dyn ServoLaw>,
        camera: CameraModel,
        settings: ServoSettings,
    ) -> Servo {
        Servo {
            chain,
            law,
            camera,
            settings,
            desired: None,
            taught_size: None,
            iteration: 0,
        }
    }

    /// The robot's chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The law's name (`thesis`, `tahri`, `points`, or a custom law's).
    pub fn law_name(&self) -> &str {
        self.law.name()
    }

    /// The law's method, when it is one of the built-in ones.
    pub fn method(&self) -> Option<Method> {
        Method::from_name(self.law.name())
    }

    /// The controller's camera model.
    pub fn camera(&self) -> CameraModel {
        self.camera
    }

    /// The loop's settings.
    pub fn settings(&self) -> &ServoSettings {
        &self.settings
    }

    /// Whether the law needs the object mask besides the moments.
    pub fn needs_mask(&self) -> bool {
        self.law.needs_mask()
    }

    /// The thesis features recorded at teaching (alpha in rad).
    pub fn desired(&self) -> Option<[f64; 6]> {
        self.desired
    }

    /// The depth the servo's [`DepthSource`] gives at the joint positions `q` (m): the
    /// kinematic estimate; an error for a measured depth, which only the caller knows.
    pub fn depth(&self, q: &[f64]) -> Result<f64, ServoError> {
        match self.settings.depth {
            DepthSource::Kinematic { plane_height_m } => {
                Ok(depth_to_plane(&self.chain.fk(q)?, plane_height_m)?)
            }
            DepthSource::Measured => Err(ServoError::BadDepth {
                depth: f64::NAN,
                reason: "this servo's depth is measured: give it (teach_with_depth, step_with_depth)",
            }),
        }
    }

    /// Stage 1 from a camera frame at the taught joint positions `q`: the front end, then the
    /// law records the desired view. Returns what it recorded.
    pub fn teach(
        &mut self,
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        q: &[f64],
    ) -> Result<Taught, ServoError> {
        self.chain.check_joints(q)?;
        let depth = self.depth(q)?;
        self.teach_with_depth(extractor, frame, q, depth)
    }

    /// [`Servo::teach`] with the depth (m) measured at the taught pose.
    pub fn teach_with_depth(
        &mut self,
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        q: &[f64],
        depth: f64,
    ) -> Result<Taught, ServoError> {
        self.chain.check_joints(q)?;
        let seen = Seen::of_frame(extractor, frame, self.needs_mask())?;
        let taught = self.teach_seen(seen, depth)?;
        self.taught_size = Some(frame.dimensions());
        Ok(taught)
    }

    /// Teaching on what the front end saw, at `depth` (m).
    pub fn teach_seen(&mut self, mut seen: Seen, depth: f64) -> Result<Taught, ServoError> {
        if !(depth.is_finite() && depth > 0.0) {
            return Err(ServoError::BadDepth {
                depth,
                reason: "must be finite and > 0",
            });
        }
        let features =
            thesis_features(&seen.moments, &self.camera).ok_or(ServoError::UndefinedFeatures)?;
        seen.corners = self.law.teach(&Observation {
            moments: &seen.moments,
            mask: seen.mask.as_ref(),
            camera: self.camera,
            depth,
        })?;
        self.desired = Some(features);
        self.iteration = 0;
        Ok(Taught {
            features,
            depth,
            seen,
        })
    }

    /// One step on a camera frame taken at the joint positions `q`, with the depth from the
    /// servo's [`DepthSource`].
    pub fn step(
        &mut self,
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        q: &[f64],
    ) -> Tick {
        self.step_frame(extractor, frame, q, None)
    }

    /// [`Servo::step`] with the depth (m) measured for this frame.
    pub fn step_with_depth(
        &mut self,
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        q: &[f64],
        depth: f64,
    ) -> Tick {
        self.step_frame(extractor, frame, q, Some(depth))
    }

    fn step_frame(
        &mut self,
        extractor: &mut dyn FeatureExtractor,
        frame: &GrayImage,
        q: &[f64],
        depth: Option<f64>,
    ) -> Tick {
        if let Some((w, h)) = self.taught_size
            && frame.dimensions() != (w, h)
        {
            let it = self.next_iteration();
            let (fw, fh) = frame.dimensions();
            return Tick::stopped(
                it,
                StopCause::FrameSize,
                format!(
                    "the frame at iteration {it} is {fw}x{fh} pixels, the taught one {w}x{h}: \
                     the features would not compare"
                ),
            );
        }
        if let Err(tick) = self.check_joints(q) {
            return *tick;
        }
        match Seen::of_frame(extractor, frame, self.needs_mask()) {
            Ok(seen) => self.step_seen(seen, q, depth),
            Err(e) => {
                let it = self.next_iteration();
                Tick::stopped(
                    it,
                    StopCause::ObjectLost,
                    format!("object lost at iteration {it}: {}", crate::error_chain(&e)),
                )
            }
        }
    }

    fn check_joints(&mut self, q: &[f64]) -> Result<(), Box<Tick>> {
        let n = self.chain.dof();
        let why = if q.len() != n {
            format!("{} joint values given, the chain has {n} joints", q.len())
        } else if let Some(i) = q.iter().position(|x| !x.is_finite()) {
            format!("joint {} ({}) is {}", i, self.chain.joints()[i].name, q[i])
        } else {
            return Ok(());
        };
        let it = self.next_iteration();
        Err(Box::new(Tick::stopped(
            it,
            StopCause::InvalidJoints,
            format!("invalid joint values at iteration {it}: {why}"),
        )))
    }

    fn next_iteration(&mut self) -> u32 {
        let it = self.iteration;
        self.iteration += 1;
        it
    }

    /// One step on what the front end saw (the control part: moments in, joint rates out),
    /// with `depth` (m) when measured, else the servo's [`DepthSource`].
    pub fn step_seen(&mut self, seen: Seen, q: &[f64], depth: Option<f64>) -> Tick {
        if let Err(tick) = self.check_joints(q) {
            return *tick;
        }
        let it = self.next_iteration();
        let mut tick = Tick {
            iteration: it,
            depth: None,
            seen: None,
            law: None,
            action: stop(StopCause::IterationCap, String::new()),
        };
        let area = seen.moments.area();
        if area < self.settings.min_object_pixels {
            tick.action = stop(
                StopCause::ObjectLost,
                format!(
                    "object lost at iteration {it}: {area} object pixels (fewer than {})",
                    self.settings.min_object_pixels
                ),
            );
            tick.seen = Some(seen);
            return tick;
        }
        let depth = match depth {
            Some(z) => Ok(z),
            None => self.depth(q).map_err(|e| crate::error_chain(&e)),
        };
        let depth = match depth {
            Ok(z) if z.is_finite() && z > 0.0 => z,
            Ok(z) => {
                tick.action = stop(
                    StopCause::NoDepth,
                    format!("depth {z} m at iteration {it}: it must be finite and > 0"),
                );
                tick.seen = Some(seen);
                return tick;
            }
            Err(e) => {
                tick.action = stop(
                    StopCause::NoDepth,
                    format!("no depth at iteration {it}: {e}"),
                );
                tick.seen = Some(seen);
                return tick;
            }
        };
        tick.depth = Some(depth);
        let features = thesis_features(&seen.moments, &self.camera);
        let result = self.law.step(&Observation {
            moments: &seen.moments,
            mask: seen.mask.as_ref(),
            camera: self.camera,
            depth,
        });
        let mut seen = seen;
        let step = match result {
            Ok(s) => s,
            Err(e) => {
                tick.action = stop(
                    StopCause::of_control_error(&e),
                    format!(
                        "the control law stopped at iteration {it}: {}",
                        crate::error_chain(&e)
                    ),
                );
                tick.seen = Some(seen);
                return tick;
            }
        };
        seen.corners.clone_from(&step.corners);
        tick.seen = Some(seen);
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

impl Tick {
    fn stopped(iteration: u32, cause: StopCause, detail: String) -> Tick {
        Tick {
            iteration,
            depth: None,
            seen: None,
            law: None,
            action: stop(cause, detail),
        }
    }
}

fn stop(cause: StopCause, detail: String) -> Action {
    Action::Stop(Stop { cause, detail })
}
