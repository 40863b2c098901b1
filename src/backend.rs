//! Choosing the front end that processes frames: `--backend auto|cpu|gpu|reference`.

use crate::vision::{FeatureExtractor, Params, ReferenceExtractor};

/// Which implementation of the front end processes frames.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    /// The GPU if an adapter exists, else the CPU (with a one-line notice).
    #[default]
    Auto,
    /// The CPU.
    Cpu,
    /// The GPU (an error if no adapter exists).
    Gpu,
    /// The plain CPU reference implementation (slow; for checking).
    Reference,
}

/// An opened backend and, where `auto` fell back, the notice to print once.
pub struct Opened {
    /// The extractor.
    pub extractor: Box<dyn FeatureExtractor>,
    /// A one-line notice for the user (e.g. the CPU fallback), if any.
    pub notice: Option<String>,
}

/// Opens a backend for the given front-end parameters.
pub fn open(kind: BackendKind, params: Params) -> anyhow::Result<Opened> {
    match kind {
        BackendKind::Auto => Ok(Opened {
            extractor: Box::new(ReferenceExtractor { params }),
            notice: Some("no GPU backend in this build: using the CPU".into()),
        }),
        BackendKind::Cpu => Ok(Opened {
            extractor: Box::new(crate::fast::FastExtractor::with_params(params)),
            notice: None,
        }),
        BackendKind::Reference => Ok(Opened {
            extractor: Box::new(ReferenceExtractor { params }),
            notice: None,
        }),
        BackendKind::Gpu => anyhow::bail!("the GPU backend is not available in this build"),
    }
}
