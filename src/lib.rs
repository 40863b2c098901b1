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
pub mod sim;
#[cfg(feature = "study")]
pub mod study;
pub mod vision;
