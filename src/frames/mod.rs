//! Frames into observations for camera pipelines, on any backend ([`crate::backend`]):
//! [`FrameProcessor`] on the caller's thread without allocating per frame, [`FramePool`] on
//! several threads with results in frame order; [`FrameReader`] reads them from a byte stream,
//! [`FrameFile`] from a file by position.

mod pool;
mod processor;
mod reader;

pub use pool::{FramePool, MAX_THREADS};
pub use processor::{FrameProcessor, FrameRecord};
#[cfg(any(unix, windows))]
pub use reader::FrameFile;
pub use reader::{FrameReader, MAX_PGM_HEADER_BYTES, ReadError, StreamFormat};
