//! Image features computed from moments, and their interaction matrices (thesis ch. 3).
//!
//! - [`interaction`]: rows of raw and central moments of any order for a plane (Chaumette 2004).
//! - [`ThesisFeatures`]: the thesis' `[xg, yg, a, alpha, sx, sy]` in pixels and its 6x6 matrix.
//! - [`TahriFeatures`]: the Tahri-Chaumette set of ViSP's `vpFeatureMomentCommon`, and `Px, Py`.
//! - [`points`]: image points.
//! - [`polygon`]: exact moments of polygons (tests, renderer).

pub(crate) mod corners;
mod error;
pub mod interaction;
mod jet;
mod plane;
pub mod points;
pub mod polygon;
mod tahri;
mod thesis;

pub use error::FeatureError;
pub use interaction::NormalizedMoments;
pub use plane::Plane;
pub use tahri::{ChaumettePxPy, SYMMETRY_THRESHOLD, TahriFeatures, TahriPair, TahriReference};
pub use thesis::{ALPHA_TOLERANCE, ThesisFeatures};
