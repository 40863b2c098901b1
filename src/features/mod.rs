//! Image features computed from moments, and their interaction matrices (thesis ch. 3).

pub mod error;
pub mod thesis;

pub use error::FeatureError;
pub use thesis::ThesisFeatures;
