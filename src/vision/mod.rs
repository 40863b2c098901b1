//! The vision front end (thesis ch. 2 and 3.1): frame -> closing -> gain -> Otsu -> mask -> moments.
//!
//! Every stage lives in its own file and is the exact reference that the fast CPU path and the
//! GPU shaders are checked against, bit for bit. Definitions: `docs/reference.md` section 2.

mod budget;
pub mod closing;
pub mod decompose;
mod error;
mod gain;
mod input;
mod moments;
mod otsu;
mod pipeline;
mod speckle;

pub use budget::{BudgetError, FRONT_END_COPIES, MemoryBudget};
pub use closing::{close, dilate, disk_half_widths, erode};
pub use error::{BackendFailure, LoadError, VisionError};
pub use gain::{GainTable, enhance};
pub use input::{decode_gray, load_gray, load_gray_within, load_mask};
pub use moments::{CentralMoments, MAX_ORDER, RawMoments};
pub use otsu::{Polarity, binarize, histogram, otsu_threshold};
pub use pipeline::{
    FeatureExtractor, FrameResult, MAX_RADIUS, MAX_SIDE, Params, ReferenceExtractor, Stages,
    check_frame_size, check_size, preprocess,
};
pub use speckle::open_mask;
