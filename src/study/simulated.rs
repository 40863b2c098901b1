//! The studies on the closed-loop simulator: [`SimRunner`] runs Monte-Carlo trials from the
//! built-in scenario of each shape, [`SimOcclusion`] is the occlusion comparison's bench.

use super::StudyError;
use super::compare::{OcclusionBench, View};
use super::envelope::{Scene, Start};
use super::montecarlo::{NOT_APPLICABLE, Outcome, TrialRunner};
use crate::backend::{self, BackendKind};
use crate::control::{ControlError, Method};
use crate::features::ThesisFeatures;
use crate::features::corners::detect_corners;
use crate::robot::{self, Chain};
use crate::sim::run::RunResult;
use crate::sim::scenario::{InitialSpec, PoseFrame, Source};
use crate::sim::{RunOptions, Scenario, simulate};
use crate::vision::RawMoments;
use image::GrayImage;
use nalgebra::Isometry3;
use std::collections::BTreeMap;

/// The study's shapes and the built-in scenario each comes from.
pub const SHAPES: &[(&str, &str)] = &[
    ("rectangle", "task1"),
    ("star", "task3"),
    ("datecore", "task4"),
];

fn sim_error(what: &str, e: impl std::error::Error) -> StudyError {
    StudyError::Measurement(format!("{what}: {}", crate::error_chain(&e)))
}

fn check_tolerance(t: Option<f64>) -> Result<(), StudyError> {
    match t {
        Some(t) if !(t.is_finite() && t > 0.0) => Err(StudyError::Parameter {
            key: "corner_tolerance".into(),
            value: t.to_string(),
            reason: "must be finite and > 0 (px)".into(),
        }),
        _ => Ok(()),
    }
}

/// A shape's scenario, robot and taught configuration, loaded once.
struct Prepared {
    sc: Scenario,
    source: Source,
    chain: Chain,
    q_taught: Vec<f64>,
    target_pose: Isometry3<f64>,
}

impl Prepared {
    fn load(scenario: &str) -> Result<Self, StudyError> {
        let (sc, source) = Scenario::load(scenario).map_err(|e| sim_error(scenario, e))?;
        // The simulator's set-up places the taught pose by IK.
        let setup = crate::sim::run::setup(&sc, &source).map_err(|e| sim_error(scenario, e))?;
        let chain = setup.servo.chain().clone();
        let target_pose = sc.target.pose.isometry();
        Ok(Self {
            q_taught: setup.q_taught,
            sc,
            source,
            chain,
            target_pose,
        })
    }

    fn joints_deg(&self, q: &[f64]) -> Vec<f64> {
        q.iter()
            .zip(self.chain.joints())
            .map(|(x, j)| {
                if j.kind.is_rotational() {
                    x.to_degrees()
                } else {
                    *x
                }
            })
            .collect()
    }
}

/// How a simulator run maps onto a study outcome.
/// Runs `sc` on a fresh front end of `backend`, without keeping frames.
fn simulate_quietly(
    sc: &Scenario,
    source: &Source,
    backend: BackendKind,
    max_iterations: Option<u32>,
) -> Result<RunResult, String> {
    let mut ex = backend::open(backend, sc.vision)
        .map_err(|e| e.to_string())?
        .extractor;
    let opts = RunOptions {
        max_iterations,
        skip_frames: true,
    };
    simulate(sc, source, ex.as_mut(), &opts, &mut |_, _, _| {}).map_err(|e| {
        let not_applicable = matches!(
            &e,
            crate::sim::SimError::Teach { source, .. }
                if matches!(**source, crate::servo::ServoError::Control(ControlError::NotApplicable { .. }))
        );
        let text = crate::error_chain(&e);
        if not_applicable {
            format!("{NOT_APPLICABLE}: {text}")
        } else {
            text
        }
    })
}

fn outcome(r: Result<RunResult, String>) -> Outcome {
    match r {
        Ok(r) => {
            let category = r.reason.cause.label().to_string();
            let pe = r.final_pose_error;
            let finite = pe.translation_m.is_finite() && pe.rotation_deg.is_finite();
            Outcome {
                converged: r.converged,
                category,
                reason: r.reason.detail,
                iterations: r.iterations,
                sim_time_s: r.sim_time,
                final_translation_m: finite.then_some(pe.translation_m),
                final_rotation_deg: finite.then_some(pe.rotation_deg),
            }
        }
        Err(e) => Outcome {
            converged: false,
            category: if e.starts_with(NOT_APPLICABLE) {
                NOT_APPLICABLE
            } else {
                "set-up error"
            }
            .into(),
            reason: e,
            iterations: 0,
            sim_time_s: 0.0,
            final_translation_m: None,
            final_rotation_deg: None,
        },
    }
}

/// A start is admitted only when every joint is at least this far from its limits (rad): a
/// start closer to a limit is outside the arm's comfortable workspace, and any law stops there
/// within a few iterations.
pub const MIN_LIMIT_MARGIN: f64 = 15.0 * std::f64::consts::PI / 180.0;

/// ... and when the smallest singular value of the arm's Jacobian is at least this (m or rad
/// per rad; the loop stops below 1e-3).
pub const MIN_SINGULAR_VALUE: f64 = 0.02;

/// The configurations with the same tool pose as `q` for a six-joint arm with a spherical wrist:
/// `(q4 + pi, -q5, q6 + pi)` and the tool joint turned by a full turn either way.
fn wrist_variants(q: &[f64]) -> Vec<Vec<f64>> {
    use std::f64::consts::PI;
    let mut out = vec![q.to_vec()];
    if q.len() != 6 {
        return out;
    }
    for flip in [false, true] {
        for turn in [-2.0 * PI, 0.0, 2.0 * PI] {
            let mut v = q.to_vec();
            if flip {
                v[3] += if v[3] > 0.0 { -PI } else { PI };
                v[4] = -v[4];
                v[5] += PI;
            }
            v[5] += turn;
            if flip || turn != 0.0 {
                out.push(v);
            }
        }
    }
    out
}

/// The smallest distance of a joint to its limits (rad) and the smallest singular value of the
/// arm's Jacobian at `q`.
fn workspace_margins(chain: &Chain, q: &[f64]) -> (f64, f64) {
    let margin = chain
        .limits()
        .iter()
        .zip(q)
        .map(|(l, x)| (x - l.lower).min(l.upper - x))
        .fold(f64::INFINITY, f64::min);
    let sigma = chain.jacobian(q).map_or(0.0, |j| j.singular_values().min());
    (margin, sigma)
}

/// The largest joint difference between two configurations (rad).
fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Monte-Carlo trials on the simulator.
pub struct SimRunner {
    shapes: BTreeMap<String, Prepared>,
    corner_tolerance: Option<f64>,
    backend: BackendKind,
    max_iterations: Option<u32>,
}

impl SimRunner {
    /// Loads the scenarios of the named shapes (see [`SHAPES`]). `corner_tolerance` overrides
    /// the scenarios' `control.corner_tolerance_px` (px) for the point-based method.
    pub fn new(
        shapes: &[String],
        backend: BackendKind,
        max_iterations: Option<u32>,
        corner_tolerance: Option<f64>,
    ) -> Result<Self, StudyError> {
        check_tolerance(corner_tolerance)?;
        let mut map = BTreeMap::new();
        for s in shapes {
            let Some((_, scenario)) = SHAPES.iter().find(|(n, _)| n == s) else {
                return Err(StudyError::Parameter {
                    key: "shapes".into(),
                    value: s.clone(),
                    reason: format!(
                        "unknown shape; known: {}",
                        SHAPES
                            .iter()
                            .map(|(n, _)| *n)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            };
            map.insert(s.clone(), Prepared::load(scenario)?);
        }
        Ok(Self {
            shapes: map,
            corner_tolerance,
            backend,
            max_iterations,
        })
    }

    fn get(&self, shape: &str) -> Result<&Prepared, StudyError> {
        self.shapes.get(shape).ok_or_else(|| StudyError::Parameter {
            key: "shapes".into(),
            value: shape.into(),
            reason: "not loaded".into(),
        })
    }
}

impl TrialRunner for SimRunner {
    fn scene(&self, shape: &str) -> Result<Scene, StudyError> {
        let p = self.get(shape)?;
        let (u0, v0) = p.sc.camera.principal();
        let outline = crate::sim::target::outline(&p.sc.target.shape)
            .iter()
            .map(|q| [q.x, q.y])
            .collect();
        let t = p.sc.taught.position;
        Ok(Scene {
            width: p.sc.camera.width,
            height: p.sc.camera.height,
            focal: p.sc.camera.focal,
            u0,
            v0,
            outline,
            taught_distance: (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt(),
        })
    }

    fn admit(&self, shape: &str, start: &Start) -> Result<Vec<f64>, String> {
        let p = self.get(shape).map_err(|e| e.to_string())?;
        let goal = p.target_pose * start.camera_in_target();
        let sol = robot::ik(&p.chain, &goal, &p.q_taught, &robot::IkOptions::default())
            .map_err(|e| format!("unreachable: {e}"))?;
        let q: Vec<f64> = sol.q.iter().copied().collect();
        // The same camera pose on the other branch of the wrist, and the tool joint turned by a
        // full turn: the configuration nearest the taught one is the start (the law ends on the
        // branch it starts on).
        let best = wrist_variants(&q)
            .into_iter()
            .filter(|v| p.chain.check_within_limits(v, 0.0).is_ok())
            .filter(|v| {
                p.chain.fk(v).is_ok_and(|c| {
                    (c.translation.vector - goal.translation.vector).norm() < 1e-6
                        && c.rotation.angle_to(&goal.rotation) < 1e-6
                })
            })
            .map(|v| (distance(&v, &p.q_taught), v))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map_or((0.0, q), |b| b);
        let (margin, sigma) = workspace_margins(&p.chain, &best.1);
        if margin < MIN_LIMIT_MARGIN {
            return Err(format!(
                "uncomfortable: a joint is {:.1} deg from its limit (at least {:.0} needed)",
                margin.to_degrees(),
                MIN_LIMIT_MARGIN.to_degrees()
            ));
        }
        if sigma < MIN_SINGULAR_VALUE {
            return Err(format!(
                "uncomfortable: the arm's Jacobian has a singular value of {sigma:.3} (at least {MIN_SINGULAR_VALUE} needed)"
            ));
        }
        Ok(best.1)
    }

    fn run(
        &self,
        shape: &str,
        method: Method,
        _start: &Start,
        setup: &[f64],
        seed: u64,
    ) -> Outcome {
        let r = self
            .trial_scenario(shape, method, setup, seed)
            .and_then(|(sc, source)| {
                simulate_quietly(&sc, source, self.backend, self.max_iterations)
            });
        outcome(r)
    }

    fn replay(&self, shape: &str, method: Method, setup: &[f64], seed: u64) -> Option<String> {
        let (mut sc, _) = self.trial_scenario(shape, method, setup, seed).ok()?;
        if let Some(n) = self.max_iterations {
            sc.sim.max_iterations = n;
        }
        sc.name = format!("{}-{}", sc.name, method.name());
        sc.description = format!(
            "a failed Monte-Carlo trial: {} from the start of trial seed {seed}",
            method.name()
        );
        toml::to_string(&sc).ok()
    }
}

impl SimRunner {
    /// The scenario one trial runs: the shape's, with the method, the start's joints and the
    /// trial's noise seed.
    fn trial_scenario(
        &self,
        shape: &str,
        method: Method,
        setup: &[f64],
        seed: u64,
    ) -> Result<(Scenario, &Source), String> {
        let p = self.get(shape).map_err(|e| e.to_string())?;
        let mut sc = p.sc.clone();
        sc.control.method = method;
        if let Some(t) = self.corner_tolerance {
            sc.control.corner_tolerance_px = t;
        }
        sc.initial = InitialSpec {
            joints_deg: Some(p.joints_deg(setup)),
            camera: None,
            frame: PoseFrame::Target,
        };
        sc.sim.seed = seed;
        Ok((sc, &p.source))
    }
}

/// The occlusion comparison on a scenario with an occluder (the built-in `occlusion`).
pub struct SimOcclusion {
    sc: Scenario,
    corner_tolerance: Option<f64>,
    source: Source,
    backend: BackendKind,
    max_iterations: Option<u32>,
}

impl SimOcclusion {
    /// Loads the scenario (a built-in name or a file); it must have an occluder.
    /// `corner_tolerance` overrides the scenario's `control.corner_tolerance_px` (px).
    pub fn new(
        scenario: &str,
        backend: BackendKind,
        max_iterations: Option<u32>,
        corner_tolerance: Option<f64>,
    ) -> Result<Self, StudyError> {
        check_tolerance(corner_tolerance)?;
        let (sc, source) = Scenario::load(scenario).map_err(|e| sim_error(scenario, e))?;
        if sc.occluder.is_none() {
            return Err(StudyError::Parameter {
                key: "scenario".into(),
                value: scenario.into(),
                reason: "has no [occluder]: nothing to compare".into(),
            });
        }
        Ok(Self {
            sc,
            corner_tolerance,
            source,
            backend,
            max_iterations,
        })
    }

    fn tolerance(&self) -> f64 {
        self.corner_tolerance
            .unwrap_or(self.sc.control.corner_tolerance_px)
    }

    fn variant(&self, method: Method, occluded: bool) -> Scenario {
        let mut sc = self.sc.clone();
        sc.control.method = method;
        sc.control.corner_tolerance_px = self.tolerance();
        if !occluded {
            sc.occluder = None;
        }
        sc
    }

    /// One iteration of the loop: the taught and the first frame, as the simulator renders them.
    fn first_frames(&self, occluded: bool) -> Result<(GrayImage, GrayImage), StudyError> {
        let sc = self.variant(Method::Thesis, occluded);
        let setup =
            crate::sim::run::setup(&sc, &self.source).map_err(|e| sim_error(&sc.name, e))?;
        let scene = crate::sim::Scene::from_scenario(&sc);
        let cam = setup
            .servo
            .chain()
            .fk(&setup.q_initial)
            .map_err(|e| sim_error(&sc.name, e))?;
        // The frame indices the simulator renders them with (0: taught, 1: the first).
        let taught = crate::sim::render(&scene, &setup.cam_taught, 0).image;
        let first = crate::sim::render(&scene, &cam, 1).image;
        Ok((taught, first))
    }

    fn view(&self, frame: &GrayImage) -> Result<View, StudyError> {
        let mut ex = backend::open(self.backend, self.sc.vision)
            .map_err(|e| sim_error("backend", e))?
            .extractor;
        let stages = ex.stages(frame).map_err(|e| sim_error("front end", e))?;
        let (u0, v0) = self.sc.camera.principal();
        let (u0, v0) = (
            u0 + self.sc.model.principal_point_offset[0],
            v0 + self.sc.model.principal_point_offset[1],
        );
        let raw = RawMoments::of_mask(&stages.mask);
        let f = ThesisFeatures::from_raw(&raw, u0, v0).map_err(|e| sim_error("features", e))?;
        let c = detect_corners(&stages.mask, self.tolerance());
        let corners = if c.is_empty() {
            Err("no corners found".into())
        } else {
            Ok(c.iter().map(|&(u, v)| [u - u0, v - v0]).collect())
        };
        Ok(View {
            corners,
            moments: f.to_array(),
        })
    }
}

impl OcclusionBench for SimOcclusion {
    fn scenario(&self) -> String {
        self.sc.name.clone()
    }

    fn desired(&self) -> Result<View, StudyError> {
        self.view(&self.first_frames(true)?.0)
    }

    fn initial(&self, occluded: bool) -> Result<View, StudyError> {
        self.view(&self.first_frames(occluded)?.1)
    }

    fn run(&self, method: Method, occluded: bool) -> Outcome {
        let sc = self.variant(method, occluded);
        outcome(simulate_quietly(
            &sc,
            &self.source,
            self.backend,
            self.max_iterations,
        ))
    }
}
