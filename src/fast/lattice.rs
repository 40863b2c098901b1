//! The two lattice operations of grayscale morphology on u8 (docs/reference.md 2.2), shared by
//! the chords (`closing.rs`) and the decomposition (`decomposed.rs`).

/// A lattice operation on u8 (max for dilation, min for erosion) and its identity element.
pub trait Lattice {
    /// The identity: `op(ID, x) = x` (the border padding).
    const ID: u8;
    /// The binary operation.
    fn op(a: u8, b: u8) -> u8;
}

/// Maximum (dilation); pads with 0.
pub struct Max;
/// Minimum (erosion); pads with 255.
pub struct Min;

impl Lattice for Max {
    const ID: u8 = 0;
    #[inline(always)]
    fn op(a: u8, b: u8) -> u8 {
        a.max(b)
    }
}

impl Lattice for Min {
    const ID: u8 = 255;
    #[inline(always)]
    fn op(a: u8, b: u8) -> u8 {
        a.min(b)
    }
}
