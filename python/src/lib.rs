//! The `ibvs` Python package's native module (`ibvs._ibvs`): numpy frames in, exact moments,
//! features, kinematics and servo steps out. The Rust crate `ibvs` knows nothing of Python;
//! every name here is the Rust name.

mod arrays;
mod errors;
mod frontend;
mod robot;
mod scenario;
mod servo;

use pyo3::prelude::*;

/// The native module: its classes, functions and exceptions (re-exported by `ibvs`).
#[pymodule]
fn _ibvs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<frontend::FrontEnd>()?;
    m.add_class::<frontend::FrameResult>()?;
    m.add_class::<frontend::Stages>()?;
    m.add_class::<frontend::ThesisFeatures>()?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<robot::IkSolution>()?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<servo::Servo>()?;
    m.add_class::<servo::Tick>()?;
    m.add_class::<servo::Stop>()?;
    m.add_function(wrap_pyfunction!(scenario::simulate, m)?)?;
    Ok(())
}
