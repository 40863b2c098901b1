//! Errors of the studies: each names the input or the file that is wrong.

use std::path::PathBuf;
use thiserror::Error;

/// Why a study could not run or could not write its report.
#[derive(Debug, Error)]
pub enum StudyError {
    /// A study parameter is out of range or inconsistent.
    #[error("study parameter `{key}` = {value}: {reason}")]
    Parameter {
        /// The parameter's name (the field of the study configuration).
        key: String,
        /// The offending value.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// No start inside the envelope satisfied the visibility and reachability checks.
    #[error(
        "trial {trial} ({shape}): no start in the envelope after {attempts} draws (last: {last})"
    )]
    NoStart {
        /// Trial index.
        trial: usize,
        /// Shape name.
        shape: String,
        /// Number of draws tried.
        attempts: usize,
        /// Why the last draw was rejected.
        last: String,
    },
    /// The output directory cannot be used.
    #[error("output directory {path}: {reason}")]
    Output {
        /// The directory.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The output folder is refused or cannot be published.
    #[error(transparent)]
    Folder(#[from] crate::outdir::OutDirError),
    /// A file could not be written.
    #[error("writing {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A plot could not be drawn.
    #[error("drawing plot {path}: {reason}")]
    Plot {
        /// The plot file.
        path: PathBuf,
        /// The drawing backend's message.
        reason: String,
    },
    /// The scene or the measurement of a study is undefined (e.g. a degenerate projection).
    #[error("{0}")]
    Measurement(String),
}
