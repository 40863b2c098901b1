//! The one parameter struct shared by Rust and every shader.

/// Uniform parameters of a pass, one `u32` each.
///
/// Keep in sync with `struct Params` in `shaders/params.wgsl` (same fields, same order), which is
/// prepended to every shader; `tests/shaders.rs` checks it against [`Params::FIELDS`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Words (4 pixels each) per row of the strided images.
    pub stride: u32,
    /// Disk radius of the morphology pass that reads this buffer.
    pub radius: u32,
    /// Otsu's threshold `t`.
    pub threshold: u32,
    /// 0: the object is dark (`E <= t`), 1: light (`E > t`).
    pub polarity: u32,
    /// Workgroups of the sum and histogram passes.
    pub groups: u32,
    /// Moment tiles per row.
    pub tiles_x: u32,
}

impl Params {
    /// Field names in declaration order, as the shaders spell them.
    pub const FIELDS: [&'static str; 8] = [
        "width",
        "height",
        "stride",
        "radius",
        "threshold",
        "polarity",
        "groups",
        "tiles_x",
    ];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_is_eight_packed_words() {
        // WGSL lays out eight u32 members at offsets 0, 4, ..., 28 with size 32.
        assert_eq!(std::mem::size_of::<Params>(), 4 * Params::FIELDS.len());
        assert_eq!(std::mem::align_of::<Params>(), 4);
    }
}
