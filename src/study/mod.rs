//! Studies of the servo methods: the occlusion comparison (thesis Table 5-4), the tilt
//! sensitivity of the rotation features (Table 3-1) and a Monte-Carlo comparison of methods.
//!
//! The closed loop itself is not here: a study drives any [`TrialRunner`] (the simulator
//! implements it) and only samples the starts, runs the trials in parallel, aggregates the
//! outcomes and writes the reports (Markdown, JSON, plots) atomically into one directory.

pub mod compare;
pub mod envelope;
mod error;
mod markdown;
pub mod montecarlo;
pub mod output;
pub mod plot;
pub mod sensitivity;
pub mod simulated;
mod statistics;

pub use envelope::{Envelope, Start, StudyScene};
pub use error::StudyError;
pub use montecarlo::{
    Category, MethodShapeSummary, Outcome, StudyConfig, StudyReport, TrialRunner,
};
pub use output::OutputDir;
