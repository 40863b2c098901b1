//! Choosing the front end that processes frames: `--backend auto|cpu|gpu|reference`.

use crate::gpu::{DEFAULT_BATCH, GpuContext, GpuError, GpuExtractor};
use crate::vision::{FeatureExtractor, Params, ReferenceExtractor};
use std::sync::Arc;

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
///
/// `gpu` opens the adapter that `WGPU_BACKEND` / `WGPU_ADAPTER_NAME` select (or fails with the
/// list of adapters found) and reports it in the notice; `auto` does the same but falls back to
/// the CPU with a one-line notice.
pub fn open(kind: BackendKind, params: Params) -> anyhow::Result<Opened> {
    match kind {
        BackendKind::Auto => match open_gpu(params) {
            Ok(opened) => Ok(opened),
            Err(e) => Ok(Opened {
                extractor: Box::new(ReferenceExtractor { params }),
                notice: Some(format!("no usable GPU ({e}): using the CPU")),
            }),
        },
        BackendKind::Cpu | BackendKind::Reference => Ok(Opened {
            extractor: Box::new(ReferenceExtractor { params }),
            notice: None,
        }),
        BackendKind::Gpu => Ok(open_gpu(params)?),
    }
}

fn open_gpu(params: Params) -> Result<Opened, GpuError> {
    let ctx = GpuContext::from_env()?;
    let notice = format!("GPU adapter: {}", ctx.describe());
    let extractor = GpuExtractor::new(Arc::new(ctx), params, DEFAULT_BATCH)?;
    Ok(Opened {
        extractor: Box::new(extractor),
        notice: Some(notice),
    })
}
