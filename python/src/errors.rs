//! The exceptions: one class per layer of the library under `ibvs.Error`, each message the
//! whole cause chain (`ibvs::error_chain`), and argument errors that name the argument.

use pyo3::exceptions::{PyException, PyTypeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    ibvs,
    Error,
    PyException,
    "Every error of the ibvs library (not argument errors, which are TypeError or ValueError)."
);
pyo3::create_exception!(
    ibvs,
    VisionError,
    Error,
    "The vision front end refused a frame (no object, all black, size out of range)."
);
pyo3::create_exception!(
    ibvs,
    BackendError,
    Error,
    "A front-end backend could not be opened (no GPU adapter, parameters out of range)."
);
pyo3::create_exception!(
    ibvs,
    FeatureError,
    Error,
    "A feature is undefined for the measured moments (no object, degenerate shape)."
);
pyo3::create_exception!(
    ibvs,
    RobotError,
    Error,
    "Robot kinematics: a URDF that cannot be read, an unknown link, joints out of range, an unreachable pose."
);
pyo3::create_exception!(
    ibvs,
    ControlError,
    Error,
    "The control law's settings are invalid."
);
pyo3::create_exception!(
    ibvs,
    ServoError,
    Error,
    "The servo could not be taught or stepped."
);
pyo3::create_exception!(
    ibvs,
    SimError,
    Error,
    "A scenario could not be read, validated, placed or simulated."
);

/// The message of an error: the error and its sources, joined by ": ".
fn chain(e: &dyn std::error::Error) -> String {
    ibvs::error_chain(e)
}

/// `ibvs.VisionError` for a front-end error.
pub fn vision(e: &ibvs::VisionError) -> PyErr {
    VisionError::new_err(chain(e))
}

/// `ibvs.BackendError` for a backend that could not be opened.
pub fn backend(e: &dyn std::error::Error) -> PyErr {
    BackendError::new_err(chain(e))
}

/// `ibvs.FeatureError` for undefined features.
pub fn feature(e: &ibvs::FeatureError) -> PyErr {
    FeatureError::new_err(chain(e))
}

/// `ibvs.RobotError` for a kinematics error.
pub fn robot(e: &ibvs::RobotError) -> PyErr {
    RobotError::new_err(chain(e))
}

/// `ibvs.ServoError` for a servo that could not be taught.
pub fn servo(e: &ibvs::ServoError) -> PyErr {
    ServoError::new_err(chain(e))
}

/// `ibvs.SimError` for a scenario or a run that failed.
pub fn sim(e: &ibvs::SimError) -> PyErr {
    SimError::new_err(chain(e))
}

/// `TypeError("ARG: WHAT")`.
pub fn arg_type(arg: &str, what: impl std::fmt::Display) -> PyErr {
    PyTypeError::new_err(format!("{arg}: {what}"))
}

/// `ValueError("ARG: WHAT")`.
pub fn arg_value(arg: &str, what: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{arg}: {what}"))
}

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("VisionError", py.get_type::<VisionError>())?;
    m.add("BackendError", py.get_type::<BackendError>())?;
    m.add("FeatureError", py.get_type::<FeatureError>())?;
    m.add("RobotError", py.get_type::<RobotError>())?;
    m.add("ControlError", py.get_type::<ControlError>())?;
    m.add("ServoError", py.get_type::<ServoError>())?;
    m.add("SimError", py.get_type::<SimError>())?;
    Ok(())
}
