//! From a scenario to what its loop starts from: the robot's chain, the controller's camera
//! model and loop settings, the taught and initial joint positions (inverse kinematics), and the
//! servo, built exactly as a real cell builds it ([`Servo::from_scenario`]) except for
//! `points-ideal`, whose law reads the simulator's ground truth.

use super::SimError;
use super::pose::equivalent_taught_poses;
use super::render::Scene;
use super::scenario::{PoseFrame, Scenario};
use super::target;
use crate::control::{CameraModel, ControlError, Method, Observation, PointsLaw, ServoLaw, Step};
use crate::robot;
use crate::servo::{Servo, ServoError, ServoSettings};
use nalgebra::Isometry3;
use std::sync::{Arc, Mutex};

fn robot_err(file: &str, e: robot::RobotError) -> SimError {
    SimError::Robot {
        file: file.to_string(),
        source: Box::new(e),
    }
}

pub(super) fn fk(chain: &robot::Chain, q: &[f64], file: &str) -> Result<Isometry3<f64>, SimError> {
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

/// Where a scenario's robot is taught and where it starts, placed by inverse kinematics.
#[derive(Debug, Clone)]
pub struct Placement {
    /// Joint positions at the taught pose (stage 1).
    pub q_taught: Vec<f64>,
    /// Camera pose (root frame) at the taught joint positions.
    pub camera_taught: Isometry3<f64>,
    /// Joint positions at the start.
    pub q_initial: Vec<f64>,
    /// Order of the target's rotational symmetry about its normal (1: none).
    pub target_symmetry: u32,
    /// Every camera pose that sees the taught image (the target's rotational symmetry); the
    /// first is `camera_taught`.
    pub taught_poses: Vec<Isometry3<f64>>,
}

impl Scenario {
    /// The robot's chain, from the scenario's URDF, root and tip.
    pub fn chain(&self) -> Result<robot::Chain, SimError> {
        let file = self.source().label.clone();
        let urdf = self.urdf_text()?;
        robot::UrdfTree::from_str_named(&urdf, &self.urdf_origin())
            .and_then(|t| t.chain(&self.robot.root, &self.robot.tip))
            .map_err(|e| robot_err(&file, e))
    }

    /// The controller's camera model: the true camera with the `[model]` table's calibration
    /// errors.
    pub fn camera_model(&self) -> CameraModel {
        let (u0, v0) = self.camera.principal();
        CameraModel {
            focal: self.camera.focal * self.model.focal_scale,
            u0: u0 + self.model.principal_point_offset[0],
            v0: v0 + self.model.principal_point_offset[1],
        }
    }

    /// The servo loop's settings: `[sim] dt`, `[control] min_area_px`, the rest the defaults.
    pub fn servo_settings(&self) -> ServoSettings {
        ServoSettings {
            dt: self.sim.dt,
            min_object_pixels: self.control.min_area_px,
            ..ServoSettings::default()
        }
    }

    /// Places the robot: the taught pose and the start, solved by inverse kinematics on
    /// `chain` (the scenario's, [`Scenario::chain`]).
    pub fn place(&self, chain: &robot::Chain) -> Result<Placement, SimError> {
        let file = self.source().label.clone();
        let sc = self;
        let target_pose = sc.target.pose.isometry();
        let chain = chain.clone();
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
        Ok(Placement {
            q_taught,
            camera_taught: cam_taught,
            q_initial,
            target_symmetry,
            taught_poses,
        })
    }
}

impl Servo {
    /// The servo a scenario describes, exactly as the simulator runs it: the scenario's robot,
    /// the controller's camera model ([`Scenario::camera_model`]), the `[control]` law with the
    /// `[vision]` front end's radius, and the loop settings ([`Scenario::servo_settings`]).
    /// Not yet taught. `points-ideal` needs the simulator's ground truth and is refused.
    pub fn from_scenario(sc: &Scenario) -> Result<Servo, ServoError> {
        sc.validate(&sc.source().label)
            .map_err(|e| ServoError::Scenario(crate::error_chain(&e)))?;
        let chain = sc
            .chain()
            .map_err(|e| ServoError::Scenario(crate::error_chain(&e)))?;
        Servo::builder(chain, sc.camera_model())
            .law(sc.control.law()?)
            .front_end(&sc.vision)
            .settings(sc.servo_settings())
            .build()
    }
}

/// The truth a `points-ideal` law reads: the target's corners projected through the true
/// camera, which the simulator writes before every step.
pub(crate) type Truth = Arc<Mutex<Vec<(f64, f64)>>>;

/// `points-ideal`: the point law on the true corners (a simulator's ground truth).
struct IdealPoints {
    law: PointsLaw,
    truth: Truth,
}

impl IdealPoints {
    fn truth(&self) -> Vec<(f64, f64)> {
        self.truth.lock().map(|t| t.clone()).unwrap_or_default()
    }
}

impl ServoLaw for IdealPoints {
    fn name(&self) -> &str {
        Method::PointsIdeal.name()
    }

    fn teach(&mut self, obs: &Observation) -> Result<Option<Vec<(f64, f64)>>, ControlError> {
        let t = self.truth();
        self.law.teach_on(obs, Some(&t))
    }

    fn step(&mut self, obs: &Observation) -> Result<Step, ControlError> {
        let t = self.truth();
        self.law.step_on(obs, Some(&t))
    }
}

/// Everything a scenario's loop starts from, short of the first frame: the servo (not yet
/// taught), the scene, and the taught and initial joint positions placed by inverse kinematics.
#[derive(Debug)]
pub(crate) struct Setup {
    /// The servo: chain, law, the controller's camera model and the loop settings.
    pub servo: Servo,
    /// What the camera sees.
    pub scene: Scene,
    /// The taught and initial poses.
    pub placement: Placement,
    /// Where a `points-ideal` law reads the true corners (`None` for the other laws).
    pub truth: Option<Truth>,
}

/// Validates a scenario and places its robot: loads the chain, builds the servo and solves the
/// taught and initial poses. Everything `simulate` does before its first frame.
pub(crate) fn setup(sc: &Scenario) -> Result<Setup, SimError> {
    let file = sc.source().label.clone();
    sc.validate(&file)?;
    check_memory(sc, &file)?;
    let chain = sc.chain()?;
    let placement = sc.place(&chain)?;
    let builder = Servo::builder(chain, sc.camera_model())
        .front_end(&sc.vision)
        .settings(sc.servo_settings());
    let (builder, truth) = match sc.control.method {
        Method::PointsIdeal => {
            let truth: Truth = Arc::default();
            let law = PointsLaw::new(sc.control.points(), sc.vision.radius).named("points-ideal");
            let ideal = IdealPoints {
                law,
                truth: Arc::clone(&truth),
            };
            (builder.custom_law(Box::new(ideal)), Some(truth))
        }
        _ => (
            builder.law(sc.control.law().map_err(|e| control_err(&file, e))?),
            None,
        ),
    };
    let servo = builder.build().map_err(|e| SimError::Teach {
        source: Box::new(e),
    })?;
    Ok(Setup {
        servo,
        scene: Scene::from_scenario(sc),
        placement,
        truth,
    })
}

fn control_err(file: &str, e: ControlError) -> SimError {
    SimError::Parse {
        file: file.to_string(),
        message: crate::error_chain(&e),
    }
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
