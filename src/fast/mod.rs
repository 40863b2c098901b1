//! The fast CPU front end: bit-exact with the reference ([`crate::vision`]), for high-frame-rate
//! pipelines.
//!
//! Each stage has its own file, the twin of the reference's: [`closing`] (the disk as a union of
//! chords, `O(log r + r)` per pixel, or through its decomposition in [`decomposed`]), [`gain`]
//! (the gain of eq. 2.7 fused with the histogram), [`otsu`] (the reference's exact threshold,
//! then a bit-packed mask), [`speckle`] (the opening on 64 pixels per word), [`moments`] (exact
//! moments from run lengths). [`FastExtractor`] runs them with buffers made once per frame size.
//! Turning frames into observations on any backend, on one thread or several, is
//! [`crate::frames`].

pub mod closing;
pub mod decomposed;
pub mod extractor;
pub mod gain;
pub mod mask;
pub mod moments;
pub mod otsu;
pub mod speckle;

pub use closing::MorphScheme;
pub use extractor::{FastExtractor, Isa, STAGES, UnsupportedIsa};
pub use gain::gain_table;
pub use mask::BitMask;
pub use moments::{moments_of_bits, prefix_power_sums};
pub use otsu::object_limit;
