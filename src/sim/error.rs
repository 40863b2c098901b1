//! Errors of the simulator: bad scenarios, unreachable poses and output failures.

use thiserror::Error;

/// Why a scenario could not be loaded or simulated.
#[derive(Debug, Error)]
pub enum SimError {
    /// The scenario file could not be read.
    #[error("cannot read scenario file {file}")]
    Read {
        /// The file.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The scenario is not valid TOML or does not match the schema (unknown key, wrong type).
    #[error("scenario {file}: {message}")]
    Parse {
        /// The file (or built-in name).
        file: String,
        /// The parser's message, which names the key and the line.
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("scenario {file}: key `{key}` = {value}: {why}")]
    Invalid {
        /// The file (or built-in name).
        file: String,
        /// The dotted key.
        key: String,
        /// The offending value, as written.
        value: String,
        /// What is wrong with it.
        why: String,
    },
    /// No built-in scenario has this name and no such file exists.
    #[error("no built-in scenario or file named `{0}` (built-in: {1})")]
    UnknownScenario(String, String),
    /// The run's frames do not fit the memory budget ([`crate::vision::MemoryBudget`]): the
    /// front end's copies of a camera frame and the pictures a run keeps.
    #[error("scenario {file}: a {width}x{height} camera does not fit the memory budget")]
    OverBudget {
        /// The file (or built-in name).
        file: String,
        /// The camera's width (px).
        width: u32,
        /// The camera's height (px).
        height: u32,
        /// The budget's refusal, or a malformed budget.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The robot model could not be built.
    #[error("scenario {file}: robot")]
    Robot {
        /// The file (or built-in name).
        file: String,
        /// What went wrong.
        source: Box<crate::robot::RobotError>,
    },
    /// A pose of the scenario cannot be reached by the robot.
    #[error("scenario {file}: the {which} camera pose is not reachable")]
    Unreachable {
        /// The file (or built-in name).
        file: String,
        /// `"taught"` or `"initial"`.
        which: &'static str,
        /// The inverse-kinematics error.
        source: Box<crate::robot::RobotError>,
    },
    /// The camera sees no usable object at the taught pose, so nothing can be taught.
    #[error(
        "scenario {file}: teaching failed at the taught pose (the view that `taught`, `camera` and `target` give)"
    )]
    Teach {
        /// The file (or built-in name).
        file: String,
        /// What failed.
        source: Box<crate::servo::ServoError>,
    },
    /// The run would stop at its first frame: the target behind the camera or out of its view
    /// at the initial pose, or the law refusing the first observation.
    #[error("scenario {file}: the run would stop at its first frame: {detail}")]
    FirstFrame {
        /// The file (or built-in name).
        file: String,
        /// Why, with the values involved.
        detail: String,
    },
    /// The output folder is refused or cannot be published ([`crate::outdir`]).
    #[error(transparent)]
    OutputFolder(#[from] crate::outdir::OutDirError),
    /// Writing the outputs failed.
    #[error("cannot write {path}: {message}")]
    Output {
        /// The file or folder.
        path: String,
        /// What went wrong.
        message: String,
    },
}
