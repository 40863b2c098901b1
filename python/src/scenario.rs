//! `ibvs.Scenario` and `ibvs.simulate`: the closed-loop simulator's scenarios and runs.

use crate::arrays::{self, pose_array, vector_array};
use crate::errors::{self, arg_value};
use crate::frontend::{self, FrontEnd};
use ibvs::robot::Chain;
use ibvs::sim::{Placement, RunOptions, Scene, render};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

/// A scenario (a built-in name such as "task1", or a TOML file), validated, with its robot
/// placed: the taught and initial joint positions come from inverse kinematics.
#[pyclass(frozen, module = "ibvs")]
pub struct Scenario {
    pub(crate) sc: ibvs::Scenario,
    chain: Chain,
    scene: Scene,
    placement: Placement,
}

/// The built-in scenarios' names.
fn builtin_names() -> Vec<&'static str> {
    ibvs::sim::BUILTIN.iter().map(|(n, _)| *n).collect()
}

/// Converts a JSON value to the Python object `json.loads` makes of it.
pub fn json_to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| crate::errors::Error::new_err(format!("cannot convert to JSON: {e}")))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

#[pymethods]
impl Scenario {
    /// A built-in scenario by name, or else a scenario file. SimError when it cannot be
    /// read, is invalid, or its poses are unreachable.
    #[staticmethod]
    fn load(py: Python<'_>, name_or_path: &Bound<'_, PyAny>) -> PyResult<Self> {
        let name: std::path::PathBuf = name_or_path.extract().map_err(|_| {
            errors::arg_type(
                "name_or_path",
                "expected a str or os.PathLike (a built-in scenario's name or a TOML file)",
            )
        })?;
        let name = name
            .to_str()
            .ok_or_else(|| arg_value("name_or_path", "the path is not valid UTF-8"))?
            .to_string();
        py.detach(move || {
            let sc = ibvs::Scenario::load(&name)?;
            let chain = sc.chain()?;
            let placement = sc.place(&chain)?;
            Ok::<_, ibvs::SimError>(Scenario {
                scene: Scene::from_scenario(&sc),
                chain,
                placement,
                sc,
            })
        })
        .map_err(|e| errors::sim(&e))
    }

    /// The names of the built-in scenarios.
    #[staticmethod]
    fn builtin() -> Vec<&'static str> {
        builtin_names()
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> &str {
        &self.sc.name
    }

    /// What the scenario shows, in one line.
    #[getter]
    fn description(&self) -> &str {
        &self.sc.description
    }

    /// Where it came from: the file, or "builtin:NAME".
    #[getter]
    fn source(&self) -> &str {
        &self.sc.source().label
    }

    /// The whole scenario as a dict (the TOML's tables and keys).
    fn to_dict(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = serde_json::to_value(&self.sc)
            .map_err(|e| crate::errors::SimError::new_err(format!("cannot convert: {e}")))?;
        json_to_py(py, &v)
    }

    /// The true camera's image size (width, height) in pixels.
    #[getter]
    fn image_size(&self) -> (u32, u32) {
        (self.sc.camera.width, self.sc.camera.height)
    }

    /// The true camera's focal length (pixels).
    #[getter]
    fn focal(&self) -> f64 {
        self.sc.camera.focal
    }

    /// The true camera's principal point (u0, v0) in pixels.
    #[getter]
    fn principal(&self) -> (f64, f64) {
        self.sc.camera.principal()
    }

    /// The controller's camera model (focal, u0, v0): the true camera with the scenario's
    /// calibration errors.
    #[getter]
    fn camera_model(&self) -> (f64, f64, f64) {
        let m = self.sc.camera_model();
        (m.focal, m.u0, m.v0)
    }

    /// The robot's URDF text.
    #[getter]
    fn urdf(&self) -> PyResult<String> {
        self.sc.urdf_text().map_err(|e| errors::sim(&e))
    }

    /// The robot's chain.
    #[getter]
    fn robot(&self) -> crate::robot::Robot {
        crate::robot::Robot {
            chain: self.chain.clone(),
        }
    }

    /// The control period dt (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.sc.sim.dt
    }

    /// The iteration cap.
    #[getter]
    fn max_iterations(&self) -> u32 {
        self.sc.sim.max_iterations
    }

    /// The control law's name ("thesis", "tahri", "points", "points-ideal").
    #[getter]
    fn method(&self) -> &'static str {
        self.sc.control.method.name()
    }

    /// The front end of the scenario (its radius, speckle radius and object) on `backend`.
    #[pyo3(signature = (backend = "auto"))]
    fn front_end(&self, backend: &str) -> PyResult<FrontEnd> {
        FrontEnd::with_params(backend, self.sc.vision, ibvs::gpu::DEFAULT_BATCH)
    }

    /// The joint positions at the taught pose (numpy, rad), placed by inverse kinematics.
    #[getter]
    fn taught_joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_array(py, &self.placement.q_taught)
    }

    /// The joint positions at the start (numpy, rad).
    #[getter]
    fn initial_joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_array(py, &self.placement.q_initial)
    }

    /// The target's pose in the world (4x4; its outline lies in its z = 0 plane).
    #[getter]
    fn target_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        pose_array(py, &self.sc.target.pose.isometry())
    }

    /// The target's outline in the world (N x 3, m), in order.
    #[getter]
    fn target_outline<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<Vec<f64>> = self
            .scene
            .target
            .iter()
            .map(|p| vec![p.x, p.y, p.z])
            .collect();
        PyArray2::from_vec2(py, &rows).expect("rows of three")
    }

    /// The order of the target's rotational symmetry about its normal (1: none): the
    /// camera poses turned by 360/n degrees about it see the taught image too.
    #[getter]
    fn target_symmetry(&self) -> u32 {
        self.placement.target_symmetry
    }

    /// The target's gray level.
    #[getter]
    fn target_gray(&self) -> u8 {
        self.scene.target_gray
    }

    /// The table's (background's) gray level.
    #[getter]
    fn background_gray(&self) -> u8 {
        self.scene.background
    }

    /// The target's outline projected through the true camera at joints `q` (N x 2, px).
    fn project<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = arrays::vector("q", q, &self.chain.joint_names())?;
        let cam = self.chain.fk(&q).map_err(|e| errors::robot(&e))?;
        let rows: Vec<Vec<f64>> = self
            .scene
            .project(&cam, &self.scene.target)
            .iter()
            .map(|p| vec![p.x, p.y])
            .collect();
        Ok(PyArray2::from_vec2(py, &rows).expect("rows of two"))
    }

    /// The frame the simulator's renderer draws at joints `q` (H x W uint8); `index` seeds
    /// the frame's noise and speckles as the simulator's iteration does (0: the taught frame).
    #[pyo3(signature = (q, index = 0))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        index: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = arrays::vector("q", q, &self.chain.joint_names())?;
        let cam = self.chain.fk(&q).map_err(|e| errors::robot(&e))?;
        let frame = py.detach(|| render(&self.scene, &cam, index));
        let (w, h) = frame.image.dimensions();
        let a = PyArray1::from_vec(py, frame.image.into_raw());
        Ok(a.reshape([h as usize, w as usize])?.into_any())
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, source={:?})",
            self.sc.name,
            self.sc.source().label
        )
    }
}

/// Runs a scenario's closed loop in the simulator and returns its summary, as `summary.json`
/// has it (alpha in degrees). `backend` as FrontEnd's; `max_iterations` overrides the cap.
#[pyfunction]
#[pyo3(signature = (scenario, backend = "auto", max_iterations = None))]
pub fn simulate(
    py: Python<'_>,
    scenario: &Scenario,
    backend: &str,
    max_iterations: Option<u32>,
) -> PyResult<Py<PyAny>> {
    let (mut extractor, _) = frontend::open(backend, scenario.sc.vision, ibvs::gpu::DEFAULT_BATCH)?;
    let opts = RunOptions {
        max_iterations,
        skip_frames: true,
    };
    let summary = py.detach(|| {
        ibvs::simulate(&scenario.sc, extractor.as_dyn(), &opts, &mut |_, _, _| {})
            .map(|r| serde_json::to_value(r.summary()))
    });
    let summary = summary.map_err(|e| errors::sim(&e))?.map_err(|e| {
        crate::errors::SimError::new_err(format!("cannot convert the summary: {e}"))
    })?;
    json_to_py(py, &summary)
}
