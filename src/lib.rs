//! `ibvs`: image-based visual servoing of a 6-DOF eye-in-hand robot with image moments.
//!
//! Data flows one way: frame -> [`vision`] (pre-processing, mask, moments) -> [`features`] and
//! interaction matrices -> [`control`] law -> [`robot`] -> camera ([`sim`]) -> next frame.
#![deny(missing_docs)]
// Index loops mirror the summation formulas (and the shaders) more plainly than iterator chains.
#![allow(clippy::needless_range_loop)]

pub mod backend;
pub mod control;
pub mod fast;
pub mod features;
#[cfg(feature = "gpu")]
pub mod gpu;
#[cfg(feature = "plots")]
pub mod report;
pub mod robot;
pub mod servo;
pub mod sim;
#[cfg(feature = "study")]
pub mod study;
pub mod vision;

/// An error and its chain of sources, joined by ": " (how the command line prints errors).
///
/// ```
/// let e = ibvs::vision::VisionError::EmptyImage;
/// assert_eq!(ibvs::error_chain(&e), e.to_string());
/// ```
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}
