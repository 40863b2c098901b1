//! `ibvs.Robot`: a kinematic chain from a URDF (forward kinematics, Jacobians, inverse
//! kinematics, limits).

use crate::arrays::{self, matrix_array, pose_array, vector_array};
use crate::errors::{self, arg_value};
use ibvs::robot::{Chain, IkOptions};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

/// A robot's kinematic chain from `root` to `tip` (e.g. "base_link" to "camera_optical_frame").
#[pyclass(frozen, module = "ibvs")]
pub struct Robot {
    pub(crate) chain: Chain,
}

impl Robot {
    /// The joint names, for messages.
    pub fn names(&self) -> Vec<&str> {
        self.chain.joint_names()
    }

    /// `q` checked against the chain: a sequence of finite numbers, one per joint.
    pub fn joints(&self, arg: &str, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        arrays::vector(arg, q, &self.names())
    }
}

/// The URDF text of a built-in robot (`builtin:NAME` or `NAME`), if it is one.
pub fn builtin_urdf(name: &str) -> Option<&'static str> {
    let name = name.strip_prefix("builtin:").unwrap_or(name);
    ibvs::sim::scenario::BUILTIN_ROBOTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

#[pymethods]
impl Robot {
    /// The chain from `root` to `tip` of a URDF file, or of a built-in robot
    /// ("builtin:motoman_upj" or "motoman_upj").
    #[staticmethod]
    fn from_urdf(path_or_builtin: &Bound<'_, PyAny>, root: &str, tip: &str) -> PyResult<Self> {
        let path: std::path::PathBuf = path_or_builtin.extract().map_err(|_| {
            errors::arg_type(
                "path_or_builtin",
                "expected a str or os.PathLike (a URDF file or a built-in robot's name)",
            )
        })?;
        let text = path.to_str().and_then(builtin_urdf);
        let chain = match text {
            Some(xml) if !path.exists() => Chain::from_urdf_str(xml, root, tip),
            _ => Chain::from_urdf_file(&path, root, tip),
        };
        chain
            .map(|chain| Robot { chain })
            .map_err(|e| errors::robot(&e))
    }

    /// The chain from `root` to `tip` of a URDF document given as text.
    #[staticmethod]
    fn from_urdf_str(xml: &str, root: &str, tip: &str) -> PyResult<Self> {
        Chain::from_urdf_str(xml, root, tip)
            .map(|chain| Robot { chain })
            .map_err(|e| errors::robot(&e))
    }

    /// The number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// The root link's name.
    #[getter]
    fn root(&self) -> &str {
        self.chain.root()
    }

    /// The tip link's name.
    #[getter]
    fn tip(&self) -> &str {
        self.chain.tip()
    }

    /// The joint names, root to tip.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.names().into_iter().map(String::from).collect()
    }

    /// The joints' limits: (lower, upper, velocity) each, in rad (m) and rad/s (m/s).
    #[getter]
    fn limits(&self) -> Vec<(f64, f64, f64)> {
        self.chain
            .limits()
            .iter()
            .map(|l| (l.lower, l.upper, l.velocity))
            .collect()
    }

    /// The tip's pose in the root frame at joints `q`: a 4x4 homogeneous transform.
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.joints("q", q)?;
        let pose = self.chain.fk(&q).map_err(|e| errors::robot(&e))?;
        Ok(pose_array(py, &pose))
    }

    /// The pose of link `link` in the root frame at joints `q` (4x4).
    fn fk_link<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        link: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.joints("q", q)?;
        let pose = self
            .chain
            .fk_link(&q, link)
            .map_err(|e| errors::robot(&e))?;
        Ok(pose_array(py, &pose))
    }

    /// The geometric Jacobian (6 x N) in the root frame, rows [v; w] of the tip; with
    /// `frame="tip"` the tip twist in the tip's own frame (for a camera: its velocity screw).
    #[pyo3(signature = (q, frame = "root"))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.joints("q", q)?;
        let j = match frame {
            "root" => self.chain.jacobian(&q),
            "tip" => self.chain.jacobian_tip(&q),
            other => {
                return Err(arg_value(
                    "frame",
                    format!("{other:?} is not \"root\" or \"tip\""),
                ));
            }
        };
        Ok(matrix_array(py, &j.map_err(|e| errors::robot(&e))?))
    }

    /// Joints that put the tip at `pose` (4x4, root frame), starting from `seed` (default the
    /// middle of every joint's range). RobotError when no start reaches it.
    #[pyo3(signature = (pose, seed = None))]
    fn ik(&self, pose: &Bound<'_, PyAny>, seed: Option<&Bound<'_, PyAny>>) -> PyResult<IkSolution> {
        let target = arrays::pose("pose", pose)?;
        let seed = match seed {
            Some(s) => self.joints("seed", s)?,
            None => self
                .chain
                .limits()
                .iter()
                .map(|l| {
                    if l.lower.is_finite() && l.upper.is_finite() {
                        0.5 * (l.lower + l.upper)
                    } else {
                        0.0
                    }
                })
                .collect(),
        };
        let sol = ibvs::robot::ik(&self.chain, &target, &seed, &IkOptions::default())
            .map_err(|e| errors::robot(&e))?;
        Ok(IkSolution {
            q: sol.q.iter().copied().collect(),
            position_residual: sol.position_residual,
            rotation_residual: sol.rotation_residual,
            iterations: sol.iterations,
        })
    }

    fn __repr__(&self) -> String {
        format!("Robot({})", self.chain.describe())
    }
}

/// An inverse-kinematics solution: the joints and the residual pose error.
#[pyclass(frozen, module = "ibvs")]
pub struct IkSolution {
    q: Vec<f64>,
    /// Distance between the reached and the asked tip positions (m).
    #[pyo3(get)]
    position_residual: f64,
    /// Angle between the reached and the asked tip orientations (rad).
    #[pyo3(get)]
    rotation_residual: f64,
    /// Iterations of the successful attempt.
    #[pyo3(get)]
    iterations: usize,
}

#[pymethods]
impl IkSolution {
    /// The joint values (numpy, rad or m).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_array(py, &self.q)
    }

    fn __repr__(&self) -> String {
        format!(
            "IkSolution(q={:?}, position_residual={:e}, rotation_residual={:e})",
            self.q, self.position_residual, self.rotation_residual
        )
    }
}
