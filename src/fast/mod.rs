//! The fast CPU front end: bit-exact with the reference ([`crate::vision`]), for high-frame-rate
//! pipelines.
//!
//! Each stage has its own file, the twin of the reference's: `closing.rs` (the disk as a union
//! of chords, `O(log r + r)` per pixel, or through its decomposition in `decomposed.rs`; the
//! public [`DiskMorph`]), `gain.rs` (the gain of eq. 2.7 fused with the histogram), `otsu.rs`
//! (the reference's exact threshold, then a bit-packed [`BitMask`]), `speckle.rs` (the opening
//! on 64 pixels per word), `moments.rs` (exact moments from run lengths, [`moments_of_bits`]).
//! `docs/architecture.md` maps them. [`FastExtractor`] runs them with buffers made once per frame size.
//! Turning frames into observations on any backend, on one thread or several, is
//! [`crate::frames`].

pub(crate) mod closing;
pub(crate) mod decomposed;
pub(crate) mod extractor;
pub(crate) mod gain;
pub(crate) mod lattice;
pub(crate) mod mask;
pub(crate) mod moments;
pub(crate) mod otsu;
pub(crate) mod speckle;

pub use closing::{ClosedRows, DiskMorph, MorphScheme};
pub use extractor::{FastExtractor, Isa, STAGES, UnsupportedIsa};
pub use gain::gain_table;
pub use lattice::{Lattice, Max, Min};
pub use mask::BitMask;
pub use moments::{moments_of_bits, prefix_power_sums};
pub use otsu::object_limit;
