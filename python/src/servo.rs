//! `ibvs.Servo`: one servo step as a real robot runs it, a camera frame and the joint
//! positions in, joint rates or the reason to stop out.
//!
//! On `ibvs::Servo`: `Servo::from_scenario` (the servo the simulator runs) or
//! `Servo::builder`; the frame reaches `Servo::teach` and `Servo::step` through the front
//! end's reused frame buffer, with the GIL released.

use crate::arrays::{self, vector_array};
use crate::errors::{self, arg_value};
use crate::frontend::FrontEnd;
use crate::robot::Robot;
use crate::scenario::Scenario;
use ibvs::control::{CameraModel, ControlConfig, Method};
use ibvs::{Action, DepthSource, ServoSettings, Tick as RustTick};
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
    /// The front end `front_end`, or a new one on "auto" with `params`.
    fn front_end_or(
        py: Python<'_>,
        front_end: Option<Py<FrontEnd>>,
        params: ibvs::Params,
    ) -> PyResult<Py<FrontEnd>> {
        match front_end {
            Some(f) => Ok(f),
            None => Py::new(
                py,
                FrontEnd::with_params("auto", params, ibvs::gpu::DEFAULT_BATCH)?,
            ),
        }
    }

    fn make(servo: ibvs::Servo, front_end: Py<FrontEnd>) -> PyResult<Self> {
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

/// A measured depth, when given, is a positive finite number of metres.
fn check_depth(depth: Option<f64>) -> PyResult<()> {
    match depth {
        Some(z) if !(z.is_finite() && z > 0.0) => Err(arg_value(
            "depth",
            format!("{z} m; a measured depth is finite and > 0"),
        )),
        _ => Ok(()),
    }
}

#[pymethods]
impl Servo {
    /// A servo for `robot` (its tip the camera's optical frame) with the controller's camera
    /// model `camera` = (focal, u0, v0) in pixels, the law `method` ("thesis", "tahri",
    /// "points") and its `settings` (a dict of the scenario's [control] keys: "gains",
    /// "thresholds", ...). `depth`: "kinematic" (the optical-axis depth to the object's plane,
    /// at `plane_height` m over the root frame's z = 0, from the forward kinematics) or
    /// "measured" (every teach and step takes `depth=`). `front_end` defaults to
    /// FrontEnd("auto").
    #[new]
    #[pyo3(signature = (robot, camera, method = "thesis", settings = None, dt = 0.1, min_object_pixels = 50, min_singular_value = ibvs::servo::DEFAULT_MIN_SINGULAR_VALUE, depth = "kinematic", plane_height = 0.0, front_end = None))]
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
        depth: &str,
        plane_height: f64,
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
        let law = control.law().map_err(|e| {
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
        if !plane_height.is_finite() {
            return Err(arg_value(
                "plane_height",
                format!("{plane_height} m is not finite"),
            ));
        }
        let depth = match depth {
            "kinematic" => DepthSource::Kinematic {
                plane_height_m: plane_height,
            },
            "measured" => DepthSource::Measured,
            other => {
                return Err(arg_value(
                    "depth",
                    format!("{other:?} is not \"kinematic\" or \"measured\""),
                ));
            }
        };
        let settings = ServoSettings {
            dt,
            min_object_pixels,
            min_singular_value,
            depth,
            ..ServoSettings::default()
        };
        let front_end = Self::front_end_or(py, front_end, ibvs::Params::default())?;
        let servo = ibvs::Servo::builder(robot.chain.clone(), CameraModel { focal, u0, v0 })
            .law(law)
            .front_end(&front_end.get().params)
            .settings(settings)
            .build()
            .map_err(|e| match &e {
                // The law's settings out of range: the `settings` argument's fault.
                ibvs::ServoError::Control(c) => crate::errors::ControlError::new_err(format!(
                    "settings: {}",
                    ibvs::error_chain(c)
                )),
                _ => errors::servo(&e),
            })?;
        Self::make(servo, front_end)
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
        let servo = py
            .detach(|| ibvs::Servo::from_scenario(&scenario.sc))
            .map_err(|e| errors::servo(&e))?;
        let front_end = Self::front_end_or(py, front_end, scenario.sc.vision)?;
        Self::make(servo, front_end)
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

    /// Stage 1: records the desired view from `frame` (H x W uint8) taken at joints `q`, with
    /// the measured `depth` (m) for a servo built with depth="measured". Returns the taught
    /// thesis features (numpy) and the depth used (m).
    #[pyo3(signature = (frame, q, depth = None))]
    fn teach<'py>(
        &self,
        py: Python<'py>,
        frame: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        depth: Option<f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let arr = arrays::frame("frame", frame)?;
        let (w, h, px) = arrays::pixels(&arr)?;
        let q = self.joints("q", q)?;
        check_depth(depth)?;
        let front = self.front_end.get();
        let r = py.detach(|| {
            let mut st = self.lock();
            let r = front.with_extractor_here(|e, s| {
                let img = s.image(w, h, px);
                match depth {
                    None => st.servo.teach(e.as_dyn(), img, &q),
                    Some(z) => st.servo.teach_with_depth(e.as_dyn(), img, &q, z),
                }
            });
            if r.is_ok() {
                st.taught = Some((w, h));
            }
            r
        });
        let taught = r.map_err(|e| errors::servo(&e))?;
        Ok((vector_array(py, &taught.features), taught.depth))
    }

    /// One step on `frame` (H x W uint8, the taught size) taken at joints `q` (with the
    /// measured `depth` in m for a depth="measured" servo): a Tick with the joint rates to
    /// apply for dt, or the reason to stop.
    #[pyo3(signature = (frame, q, depth = None))]
    fn step(
        &self,
        py: Python<'_>,
        frame: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        depth: Option<f64>,
    ) -> PyResult<Tick> {
        let arr = arrays::frame("frame", frame)?;
        let (w, h, px) = arrays::pixels(&arr)?;
        let q = self.joints("q", q)?;
        check_depth(depth)?;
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
            front.with_extractor_here(|e, s| {
                let img = s.image(w, h, px);
                match depth {
                    None => st.servo.step(e.as_dyn(), img, &q),
                    Some(z) => st.servo.step_with_depth(e.as_dyn(), img, &q, z),
                }
            })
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
    /// "frame_size", "invalid_joints", "no_depth", "control_error" or "iteration_cap".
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
    /// The number of object pixels the front end found, when it found an object.
    #[pyo3(get)]
    object_pixels: Option<u64>,
    corners: Option<Vec<(f64, f64)>>,
    mask: Option<ibvs::image::GrayImage>,
}

impl From<RustTick> for Tick {
    fn from(mut t: RustTick) -> Tick {
        let seen = t.seen.take();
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
        let (object_pixels, corners, mask) = match seen {
            Some(s) => (Some(s.moments.area()), s.corners, s.mask),
            None => (None, None, None),
        };
        Tick {
            object_pixels,
            corners,
            mask,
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

    /// The image points (N x 2, px) the point law used, in its taught order; None for the
    /// moment laws.
    #[getter]
    fn corners<'py>(&self, py: Python<'py>) -> Option<Bound<'py, numpy::PyArray2<f64>>> {
        self.corners.as_ref().map(|c| {
            let rows: Vec<Vec<f64>> = c.iter().map(|&(u, v)| vec![u, v]).collect();
            numpy::PyArray2::from_vec2(py, &rows).expect("rows of two")
        })
    }

    /// The object mask the law used (H x W uint8, 255 object), for the laws that use one.
    #[getter]
    fn mask<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        use numpy::PyArrayMethods;
        match &self.mask {
            None => Ok(None),
            Some(m) => {
                let (w, h) = m.dimensions();
                let a = PyArray1::from_slice(py, m.as_raw());
                Ok(Some(a.reshape([h as usize, w as usize])?.into_any()))
            }
        }
    }

    /// The camera twist (vx, vy, vz, wx, wy, wz) the law asked for (camera frame).
    #[getter]
    fn twist<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.twist.as_ref().map(|f| vector_array(py, f))
    }

    fn __repr__(&self) -> String {
        match &self.stop {
            Some((c, _)) => format!("Tick(iteration={}, stop={c:?})", self.iteration),
            None => {
                let py = |x: Option<String>| x.unwrap_or_else(|| "None".into());
                format!(
                    "Tick(iteration={}, stage={}, error_norm={})",
                    self.iteration,
                    py(self.stage.map(|s| s.to_string())),
                    py(self.error_norm.map(|e| e.to_string()))
                )
            }
        }
    }
}
