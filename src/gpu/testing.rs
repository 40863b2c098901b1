//! The adapter the crate's GPU unit tests run on.
//!
//! Without an adapter a test prints that it skipped; with `IBVS_REQUIRE_GPU=1` a missing
//! adapter fails it.

use super::GpuContext;
use std::sync::{Arc, OnceLock};

/// The shared context of the unit tests, or `None` (after saying so) without an adapter.
pub(crate) fn context() -> Option<Arc<GpuContext>> {
    static CTX: OnceLock<Option<Arc<GpuContext>>> = OnceLock::new();
    CTX.get_or_init(|| match GpuContext::from_env() {
        Ok(ctx) => {
            eprintln!("GPU tests run on: {}", ctx.describe());
            Some(Arc::new(ctx))
        }
        Err(e) => {
            if std::env::var("IBVS_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("IBVS_REQUIRE_GPU=1 but no GPU adapter: {e}");
            }
            eprintln!("SKIPPED: no GPU adapter ({e}); set IBVS_REQUIRE_GPU=1 to fail instead");
            None
        }
    })
    .clone()
}
