//! Choosing the front end that processes frames: `--backend auto|cpu|gpu|reference`.

use crate::fast::FastExtractor;
#[cfg(feature = "gpu")]
use crate::gpu::{DEFAULT_BATCH, GpuContext, GpuError, GpuExtractor};
use crate::vision::{FeatureExtractor, Params, ReferenceExtractor};
#[cfg(feature = "gpu")]
use std::sync::Arc;

/// Why a backend could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// The GPU backend was asked for and failed (no adapter, device or pipeline).
    #[cfg(feature = "gpu")]
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// A front-end parameter is out of range ([`Params::check`]).
    #[error(transparent)]
    Params(#[from] crate::vision::VisionError),
    /// The GPU backend was asked for but this build has no GPU support.
    #[error("this build of ibvs has no GPU backend (it was built without the `gpu` feature)")]
    NoGpuSupport,
}

/// Which implementation of the front end processes frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    /// A hardware GPU if one exists, else the fast CPU path (with a one-line notice).
    #[default]
    Auto,
    /// The fast CPU path (bit-exact with the reference).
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
    /// The kind that was opened: what `auto` chose (`Cpu` or `Gpu`), never `Auto`.
    pub kind: BackendKind,
}

/// Opens a backend for the given front-end parameters.
///
/// `gpu` opens the adapter that `WGPU_BACKEND` / `WGPU_ADAPTER_NAME` select (or fails with the
/// list of adapters found) and reports it in the notice; `auto` takes a hardware GPU if there is
/// one and otherwise falls back to the fast CPU path with a one-line notice (a software adapter
/// such as lavapipe only when `WGPU_ADAPTER_NAME` names it).
pub fn open(kind: BackendKind, params: Params) -> Result<Opened, BackendError> {
    params.check()?;
    match kind {
        #[cfg(not(feature = "gpu"))]
        BackendKind::Auto => Ok(Opened {
            extractor: Box::new(FastExtractor::with_params(params)),
            notice: None,
            kind: BackendKind::Cpu,
        }),
        #[cfg(feature = "gpu")]
        BackendKind::Auto => {
            let fallback = |why: String| Opened {
                extractor: Box::new(FastExtractor::with_params(params)),
                notice: Some(format!("{why}: using the CPU")),
                kind: BackendKind::Cpu,
            };
            match auto_gpu() {
                Err(why) => Ok(fallback(why)),
                Ok(ctx) => Ok(open_gpu(ctx, params)
                    .unwrap_or_else(|e| fallback(format!("the GPU could not be used ({e})")))),
            }
        }
        BackendKind::Cpu => Ok(Opened {
            extractor: Box::new(FastExtractor::with_params(params)),
            notice: None,
            kind: BackendKind::Cpu,
        }),
        BackendKind::Reference => Ok(Opened {
            extractor: Box::new(ReferenceExtractor { params }),
            notice: None,
            kind: BackendKind::Reference,
        }),
        #[cfg(feature = "gpu")]
        BackendKind::Gpu => Ok(open_gpu(GpuContext::from_env()?, params)?),
        #[cfg(not(feature = "gpu"))]
        BackendKind::Gpu => Err(BackendError::NoGpuSupport),
    }
}

/// The GPU `auto` takes, or why it falls back to the CPU. A software rasterizer (lavapipe) is
/// far slower than the CPU path, so `auto` uses one only when `WGPU_ADAPTER_NAME` names it;
/// `--backend gpu` always takes it.
#[cfg(feature = "gpu")]
pub fn auto_gpu() -> Result<GpuContext, String> {
    let ctx = GpuContext::from_env().map_err(|e| format!("no usable GPU ({e})"))?;
    if ctx.info().device_type == wgpu::DeviceType::Cpu
        && std::env::var_os("WGPU_ADAPTER_NAME").is_none()
    {
        return Err(format!(
            "only a software GPU adapter ({}) was found",
            ctx.info().name
        ));
    }
    Ok(ctx)
}

#[cfg(feature = "gpu")]
fn open_gpu(ctx: GpuContext, params: Params) -> Result<Opened, GpuError> {
    let notice = format!("GPU adapter: {}", ctx.describe());
    let extractor = GpuExtractor::new(Arc::new(ctx), params, DEFAULT_BATCH)?;
    Ok(Opened {
        extractor: Box::new(extractor),
        notice: Some(notice),
        kind: BackendKind::Gpu,
    })
}
