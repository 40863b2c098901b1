//! The studies on the closed-loop simulator: [`SimRunner`] runs Monte-Carlo trials from the
//! built-in scenario of each shape, [`SimOcclusion`] is the occlusion comparison's bench.

use super::StudyError;
use super::compare::{OcclusionBench, OcclusionView};
use super::envelope::{Start, StudyScene};
use super::montecarlo::{Category, Outcome, TrialRunner};
use crate::backend::{self, BackendKind};
use crate::control::{ControlError, Method};
use crate::robot::{self, Chain};
use crate::servo::{Seen, Servo, ServoError};
use crate::sim::run::RunResult;
use crate::sim::scenario::{InitialSpec, PoseFrame};
use crate::sim::{RunOptions, Scenario, SimError, simulate};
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
    chain: Chain,
    q_taught: Vec<f64>,
    target_pose: Isometry3<f64>,
}

impl Prepared {
    fn load(scenario: &str) -> Result<Self, StudyError> {
        let sc = Scenario::load(scenario).map_err(|e| sim_error(scenario, e))?;
        // The simulator's placement of the taught pose by IK.
        let chain = sc.chain().map_err(|e| sim_error(scenario, e))?;
        let placement = sc.place(&chain).map_err(|e| sim_error(scenario, e))?;
        let target_pose = sc.target.pose.isometry();
        Ok(Self {
            q_taught: placement.q_taught,
            sc,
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

/// Runs `sc` on a fresh front end of `backend`, without keeping frames. A run that does not get
/// going says how, typed ([`Category::NotApplicable`] or [`Category::SetUpError`]).
fn simulate_quietly(
    sc: &Scenario,
    backend: BackendKind,
    max_iterations: Option<u32>,
) -> Result<RunResult, (Category, String)> {
    let mut ex = backend::open(backend, sc.vision)
        .map_err(|e| (Category::SetUpError, e.to_string()))?
        .extractor;
    let opts = RunOptions {
        max_iterations,
        skip_frames: true,
    };
    simulate(sc, ex.as_mut(), &opts, &mut |_, _, _| {}).map_err(|e| {
        let not_applicable = matches!(
            &e,
            SimError::Teach { source, .. }
                if matches!(**source, ServoError::Control(ControlError::NotApplicable { .. }))
        );
        let category = if not_applicable {
            Category::NotApplicable
        } else {
            Category::SetUpError
        };
        (category, crate::error_chain(&e))
    })
}

/// How a simulator run maps onto a study outcome.
fn outcome(r: Result<RunResult, (Category, String)>) -> Outcome {
    match r {
        Ok(r) => {
            let category = Category::Stop(r.reason.cause);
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
        Err((category, e)) => Outcome {
            converged: false,
            category,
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
pub(crate) const MIN_LIMIT_MARGIN: f64 = 15.0 * std::f64::consts::PI / 180.0;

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
    fn scene(&self, shape: &str) -> Result<StudyScene, StudyError> {
        let p = self.get(shape)?;
        let (u0, v0) = p.sc.camera.principal();
        let outline = crate::sim::target::outline(&p.sc.target.shape)
            .iter()
            .map(|q| [q.x, q.y])
            .collect();
        let t = p.sc.taught.position;
        Ok(StudyScene {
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
            .map_err(|e| (Category::SetUpError, e))
            .and_then(|sc| simulate_quietly(&sc, self.backend, self.max_iterations));
        outcome(r)
    }

    fn replay(&self, shape: &str, method: Method, setup: &[f64], seed: u64) -> Option<String> {
        let mut sc = self.trial_scenario(shape, method, setup, seed).ok()?;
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
    ) -> Result<Scenario, String> {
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
        Ok(sc)
    }
}

/// The occlusion comparison on a scenario with an occluder (the built-in `occlusion`).
pub struct SimOcclusion {
    sc: Scenario,
    corner_tolerance: Option<f64>,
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
        let sc = Scenario::load(scenario).map_err(|e| sim_error(scenario, e))?;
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

    /// What the point law sees at the taught pose and at the first frame (with or without the
    /// occluder): the corners the scenario's point law records when taught on the frame the
    /// simulator renders there (its rule for a view it has not seen: the fewest-corner polygon
    /// that explains the contour).
    fn views(&self, occluded: bool) -> Result<(OcclusionView, OcclusionView), StudyError> {
        let sc = self.variant(Method::Points, occluded);
        let name = sc.name.clone();
        let chain = sc.chain().map_err(|e| sim_error(&name, e))?;
        let placement = sc.place(&chain).map_err(|e| sim_error(&name, e))?;
        let scene = crate::sim::Scene::from_scenario(&sc);
        let cam = chain
            .fk(&placement.q_initial)
            .map_err(|e| sim_error(&name, e))?;
        // The frame indices the simulator renders them with (0: taught, 1: the first).
        let taught = crate::sim::render(&scene, &placement.camera_taught, 0).image;
        let first = crate::sim::render(&scene, &cam, 1).image;
        let mut servo = Servo::from_scenario(&sc).map_err(|e| sim_error(&name, e))?;
        let mut ex = backend::open(self.backend, sc.vision)
            .map_err(|e| sim_error("backend", e))?
            .extractor;
        let model = servo.camera();
        let taught = servo
            .teach(ex.as_mut(), &taught, &placement.q_taught)
            .map_err(|e| sim_error("teaching", e))?;
        let desired = view_of(&taught.seen, model.u0, model.v0)?;
        let mut fresh = Servo::from_scenario(&sc).map_err(|e| sim_error(&name, e))?;
        let initial = match fresh.teach(ex.as_mut(), &first, &placement.q_initial) {
            Ok(t) => view_of(&t.seen, model.u0, model.v0)?,
            Err(e) => {
                let seen = Seen::of_frame(ex.as_mut(), &first, false)
                    .map_err(|e| sim_error("front end", e))?;
                let mut v = view_of(&seen, model.u0, model.v0)?;
                v.corners = Err(format!("no corners: {}", crate::error_chain(&e)));
                v
            }
        };
        Ok((desired, initial))
    }
}

/// The occlusion table's view of what the servo saw: the thesis features and the point law's
/// corners relative to the principal point (or why it had none).
fn view_of(seen: &Seen, u0: f64, v0: f64) -> Result<OcclusionView, StudyError> {
    let f = crate::features::ThesisFeatures::from_raw(&seen.moments, u0, v0)
        .map_err(|e| sim_error("features", e))?;
    let corners = match &seen.corners {
        Some(c) if !c.is_empty() => Ok(c.iter().map(|&(u, v)| [u - u0, v - v0]).collect()),
        _ => Err("no corners found".to_string()),
    };
    Ok(OcclusionView {
        corners,
        moments: f.to_array(),
    })
}

impl OcclusionBench for SimOcclusion {
    fn scenario(&self) -> String {
        self.sc.name.clone()
    }

    fn desired(&self) -> Result<OcclusionView, StudyError> {
        Ok(self.views(true)?.0)
    }

    fn initial(&self, occluded: bool) -> Result<OcclusionView, StudyError> {
        Ok(self.views(occluded)?.1)
    }

    fn run(&self, method: Method, occluded: bool) -> Outcome {
        let sc = self.variant(method, occluded);
        outcome(simulate_quietly(&sc, self.backend, self.max_iterations))
    }
}
