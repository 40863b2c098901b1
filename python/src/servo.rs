//! `ibvs.Servo`: one servo step as a real robot runs it, a camera frame and the joint
//! positions in, joint rates or the reason to stop out.
//!
//! Written on `ibvs::Servo` as the library has it today: `ibvs::sim::run::setup` gives the
//! servo the simulator runs; the frame reaches `Servo::teach_frame` and `Servo::step`
//! through the front end's reused frame buffer.

use crate::arrays::{self, vector_array};
use crate::errors::{self, arg_value};
use crate::frontend::FrontEnd;
use crate::robot::Robot;
use crate::scenario::Scenario;
use ibvs::control::{CameraModel, ControlConfig, Method};
use ibvs::servo::{Action, ServoSettings, Tick as RustTick};
use numpy::PyArray1;
use pyo3::prelude::*;
use std::sync::Mutex;

struct State {
    servo: ibvs::Servo,
    /// The taught frame's size, once taught.
    taught: Option<(u32, u32)>,
}

/// An eye-in-hand visual servo: a robot chain, a control law, the controller's camera model
/// and a front end. Teach it at the desired pose, then step it once per frame.
#[pyclass(frozen, module = "ibvs")]
pub struct Servo {
    state: Mutex<State>,
    front_end: Py<FrontEnd>,
    joint_names: Vec<String>,
}

impl Servo {
    fn make(
        py: Python<'_>,
        servo: ibvs::Servo,
        front_end: Option<Py<FrontEnd>>,
        params: ibvs::Params,
    ) -> PyResult<Self> {
        if servo.needs_points() {
            return Err(crate::errors::ServoError::new_err(
                "the points-ideal law takes the simulator's true corners, which a camera does not give: use ibvs.simulate, or the \"points\" method",
            ));
        }
        let front_end = match front_end {
            Some(f) => f,
            None => Py::new(
                py,
                FrontEnd::with_params("auto", params, ibvs::gpu::DEFAULT_BATCH)?,
            )?,
        };
        let joint_names = servo
            .chain()
            .joint_names()
            .into_iter()
            .map(String::from)
            .collect();
        Ok(Servo {
            state: Mutex::new(State {
                servo,
                taught: None,
            }),
            front_end,
            joint_names,
        })
    }

    fn joints(&self, arg: &str, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let names: Vec<&str> = self.joint_names.iter().map(String::as_str).collect();
        arrays::vector(arg, q, &names)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl Servo {
    /// A servo for `robot` (its tip the camera's optical frame) with the controller's camera
    /// model `camera` = (focal, u0, v0) in pixels, the law `method` ("thesis", "tahri",
    /// "points") and its `settings` (a dict of the scenario's [control] keys: "gains",
    /// "thresholds", ...). `front_end` defaults to FrontEnd("auto").
    #[new]
    #[pyo3(signature = (robot, camera, method = "thesis", settings = None, dt = 0.1, min_object_pixels = 50, min_singular_value = 1e-3, front_end = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        robot: &Robot,
        camera: (f64, f64, f64),
        method: &str,
        settings: Option<&Bound<'_, pyo3::types::PyDict>>,
        dt: f64,
        min_object_pixels: u64,
        min_singular_value: f64,
        front_end: Option<Py<FrontEnd>>,
    ) -> PyResult<Self> {
        let (focal, u0, v0) = camera;
        if !(focal.is_finite() && focal > 0.0 && u0.is_finite() && v0.is_finite()) {
            return Err(arg_value(
                "camera",
                format!(
                    "(focal {focal}, u0 {u0}, v0 {v0}): the focal length must be positive and all finite"
                ),
            ));
        }
        let method: Method = serde_json::from_value(serde_json::Value::String(method.into()))
            .ok()
            .filter(|m| *m != Method::PointsIdeal)
            .ok_or_else(|| {
                arg_value(
                    "method",
                    format!("{method:?} is not \"thesis\", \"tahri\" or \"points\""),
                )
            })?;
        let mut cfg = serde_json::Map::new();
        if let Some(s) = settings {
            let text: String = py
                .import("json")?
                .call_method1("dumps", (s,))
                .and_then(|t| t.extract())
                .map_err(|e| arg_value("settings", format!("not convertible to JSON: {e}")))?;
            let v: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| arg_value("settings", e.to_string()))?;
            if let serde_json::Value::Object(m) = v {
                cfg = m;
            }
        }
        if cfg.contains_key("method") {
            return Err(arg_value(
                "settings",
                "give the law as `method`, not in the settings",
            ));
        }
        cfg.insert(
            "method".into(),
            serde_json::to_value(method).expect("a name"),
        );
        let control: ControlConfig = serde_json::from_value(serde_json::Value::Object(cfg))
            .map_err(|e| arg_value("settings", e.to_string()))?;
        control.validate().map_err(|e| {
            crate::errors::ControlError::new_err(format!("settings: {}", ibvs::error_chain(&e)))
        })?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(arg_value(
                "dt",
                format!("{dt} s; the control period must be positive"),
            ));
        }
        if !(min_singular_value.is_finite() && min_singular_value >= 0.0) {
            return Err(arg_value(
                "min_singular_value",
                format!("{min_singular_value}; must be finite and >= 0"),
            ));
        }
        let settings = ServoSettings {
            dt,
            min_object_pixels,
            min_singular_value,
            ..ServoSettings::default()
        };
        let servo = ibvs::Servo::new(
            robot.chain.clone(),
            &control,
            CameraModel { focal, u0, v0 },
            settings,
        );
        Self::make(py, servo, front_end, ibvs::Params::default())
    }

    /// The servo the simulator runs for `scenario` (its law, camera model and settings), on
    /// `front_end` (default: the scenario's front end on "auto").
    #[staticmethod]
    #[pyo3(signature = (scenario, front_end = None))]
    fn from_scenario(
        py: Python<'_>,
        scenario: &Scenario,
        front_end: Option<Py<FrontEnd>>,
    ) -> PyResult<Self> {
        let s = py
            .detach(|| ibvs::sim::run::setup(&scenario.sc, &scenario.source))
            .map_err(|e| errors::sim(&e))?;
        Self::make(py, s.servo, front_end, scenario.sc.vision)
    }

    /// The law's name.
    #[getter]
    fn method(&self) -> String {
        self.lock().servo.law_name().to_string()
    }

    /// The controller's camera model (focal, u0, v0).
    #[getter]
    fn camera(&self) -> (f64, f64, f64) {
        let c = self.lock().servo.camera();
        (c.focal, c.u0, c.v0)
    }

    /// The front end the servo runs frames through.
    #[getter]
    fn front_end(&self, py: Python<'_>) -> Py<FrontEnd> {
        self.front_end.clone_ref(py)
    }

    /// The joint names, root to tip.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.joint_names.clone()
    }

    /// The thesis features recorded at teaching (numpy, alpha in rad), or None.
    #[getter]
    fn desired<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.lock().servo.desired().map(|d| vector_array(py, &d))
    }

    /// Stage 1: records the desired view from `frame` (H x W uint8) taken at joints `q`.
    /// Returns the taught thesis features (numpy) and the depth estimate there (m).
    fn teach<'py>(
        &self,
        py: Python<'py>,
        frame: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let arr = arrays::frame("frame", frame)?;
        let (w, h, px) = arrays::pixels(&arr)?;
        let q = self.joints("q", q)?;
        let front = self.front_end.get();
        let r = py.detach(|| {
            let mut st = self.lock();
            let r = front.with_extractor_here(|e, s| {
                st.servo.teach_frame(e.as_dyn(), s.image(w, h, px), &q)
            });
            if r.is_ok() {
                st.taught = Some((w, h));
            }
            r
        });
        let (desired, depth) = r.map_err(|e| errors::servo(&e))?;
        Ok((vector_array(py, &desired), depth))
    }

    /// One step on `frame` (H x W uint8, the taught size) taken at joints `q`: a Tick with the
    /// joint rates to apply for dt, or the reason to stop.
    fn step(
        &self,
        py: Python<'_>,
        frame: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
    ) -> PyResult<Tick> {
        let arr = arrays::frame("frame", frame)?;
        let (w, h, px) = arrays::pixels(&arr)?;
        let q = self.joints("q", q)?;
        match self.lock().taught {
            None => {
                return Err(crate::errors::ServoError::new_err(
                    "the servo is not taught: call teach(frame, q) at the desired pose first",
                ));
            }
            Some((tw, th)) if (tw, th) != (w, h) => {
                return Err(arg_value(
                    "frame",
                    format!(
                        "a {w}x{h} frame (shape ({h}, {w})); the servo was taught on {tw}x{th} frames"
                    ),
                ));
            }
            Some(_) => {}
        }
        let front = self.front_end.get();
        let tick = py.detach(|| {
            let mut st = self.lock();
            front.with_extractor_here(|e, s| st.servo.step(e.as_dyn(), s.image(w, h, px), &q))
        });
        Ok(Tick::from(tick))
    }

    fn __repr__(&self) -> String {
        let st = self.lock();
        format!(
            "Servo(method={:?}, joints={}, taught={})",
            st.servo.law_name(),
            self.joint_names.len(),
            st.taught.is_some()
        )
    }
}

/// Why the servo stopped (or that it converged): `cause` to match on, `detail` for people.
#[pyclass(frozen, get_all, module = "ibvs")]
pub struct Stop {
    /// "converged", "object_lost", "corner_count", "corner_outside", "joint_limit",
    /// "singularity", "singular_interaction", "feature_undefined", "non_finite",
    /// "control_error" or "iteration_cap".
    cause: String,
    /// What happened, with the values involved.
    detail: String,
}

#[pymethods]
impl Stop {
    fn __repr__(&self) -> String {
        format!("Stop(cause={:?}, detail={:?})", self.cause, self.detail)
    }
}

/// One step's outcome: joint rates (`qdot`) or a stop (`stop`), and what the law saw.
#[pyclass(frozen, module = "ibvs")]
pub struct Tick {
    qdot: Option<Vec<f64>>,
    stop: Option<(String, String)>,
    /// The index of this step (0: the first after teaching).
    #[pyo3(get)]
    iteration: u32,
    /// The law's active stage, when the step reached the law.
    #[pyo3(get)]
    stage: Option<u8>,
    /// The norm of the active stage's error, when the step reached the law.
    #[pyo3(get)]
    error_norm: Option<f64>,
    /// The depth estimate used (m), when the step got that far.
    #[pyo3(get)]
    depth: Option<f64>,
    features: Option<[f64; 6]>,
    twist: Option<[f64; 6]>,
}

impl From<RustTick> for Tick {
    fn from(t: RustTick) -> Tick {
        let (qdot, stop) = match t.action {
            Action::Move { qdot } => (Some(qdot.iter().copied().collect()), None),
            Action::Stop(s) => {
                let cause = serde_json::to_value(s.cause)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_else(|| format!("{:?}", s.cause));
                (None, Some((cause, s.detail)))
            }
        };
        let law = t.law.as_ref();
        Tick {
            qdot,
            stop,
            iteration: t.iteration,
            stage: law.map(|l| l.step.stage),
            error_norm: law.map(|l| l.step.error_norm),
            depth: t.depth,
            features: law.and_then(|l| l.features),
            twist: law.map(|l| {
                let mut a = [0.0; 6];
                a.copy_from_slice(l.step.twist.as_slice());
                a
            }),
        }
    }
}

#[pymethods]
impl Tick {
    /// Joint velocities for the next period (numpy, rad/s or m/s), or None when stopping.
    #[getter]
    fn qdot<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.qdot.as_ref().map(|q| vector_array(py, q))
    }

    /// Why the servo stops, or None while it moves.
    #[getter]
    fn stop(&self) -> Option<Stop> {
        self.stop.as_ref().map(|(cause, detail)| Stop {
            cause: cause.clone(),
            detail: detail.clone(),
        })
    }

    /// True when the step converged (stop.cause == "converged").
    #[getter]
    fn converged(&self) -> bool {
        self.stop.as_ref().is_some_and(|(c, _)| c == "converged")
    }

    /// The thesis features of the frame in the controller's camera model (numpy, alpha in
    /// rad), when defined.
    #[getter]
    fn features<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.features.as_ref().map(|f| vector_array(py, f))
    }

    /// The camera twist (vx, vy, vz, wx, wy, wz) the law asked for (camera frame).
    #[getter]
    fn twist<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.twist.as_ref().map(|f| vector_array(py, f))
    }

    fn __repr__(&self) -> String {
        match &self.stop {
            Some((c, _)) => format!("Tick(iteration={}, stop={c:?})", self.iteration),
            None => format!(
                "Tick(iteration={}, stage={:?}, error_norm={:?})",
                self.iteration, self.stage, self.error_norm
            ),
        }
    }
}
