//! Frames into observations for camera pipelines, on any backend ([`crate::backend`]):
//! [`FrameProcessor`] on the caller's thread without allocating per frame, [`FramePool`] on
//! several threads with results in frame order.

mod pool;
mod processor;

pub use pool::FramePool;
pub use processor::{FrameProcessor, Observation};
