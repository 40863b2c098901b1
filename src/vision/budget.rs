//! The memory budget of a frame through the front end: decoding, the frame itself and the copies
//! every stage makes of it (docs/limits.md).

use super::VisionError;

/// Pixel-sized buffers alive at once while one frame goes through the front end: the frame,
/// the closing and its intermediate, the enhanced image, the Otsu mask, the speckle-free mask
/// and the stage images written by `ibvs preprocess`, with a margin (measured: 7.7 bytes per pixel
/// at the peak of `ibvs preprocess` on the fast CPU path).
pub const FRONT_END_COPIES: u64 = 9;

/// How much memory frames may take: checked before any frame buffer is allocated, so that a
/// frame too large for the budget is refused with its size and the limit instead of exhausting
/// the machine.
///
/// The default is [`MemoryBudget::DEFAULT_BYTES`] (1 GiB); [`MemoryBudget::from_env`] reads
/// [`MemoryBudget::ENV`] instead.
///
/// ```
/// use ibvs::vision::{FRONT_END_COPIES, MemoryBudget};
/// let budget = MemoryBudget::new(1 << 20);
/// assert!(budget.check_frame(256, 256, FRONT_END_COPIES).is_ok());
/// let err = budget.check_frame(1024, 1024, FRONT_END_COPIES).unwrap_err();
/// assert!(err.to_string().contains("memory budget"), "{err}");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryBudget {
    bytes: u64,
}

impl Default for MemoryBudget {
    fn default() -> Self {
        Self::new(Self::DEFAULT_BYTES)
    }
}

/// A malformed [`MemoryBudget::ENV`] value.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{var}={value:?} is not a memory size: give bytes, or a number followed by K, M or G (binary units), at least 1M"
)]
pub struct BudgetError {
    /// The variable.
    pub var: &'static str,
    /// Its value.
    pub value: String,
}

impl MemoryBudget {
    /// The default budget: 1 GiB.
    pub const DEFAULT_BYTES: u64 = 1 << 30;
    /// The environment variable that sets the budget (`IBVS_MEMORY_BUDGET=512M`).
    pub const ENV: &'static str = "IBVS_MEMORY_BUDGET";

    /// A budget of `bytes`.
    pub fn new(bytes: u64) -> Self {
        Self { bytes }
    }

    /// The budget in bytes.
    pub fn bytes(self) -> u64 {
        self.bytes
    }

    /// The budget [`MemoryBudget::ENV`] sets (bytes, or a number with `K`, `M` or `G`, binary
    /// units, at least 1 MiB), or the default when it is unset.
    pub fn from_env() -> Result<Self, BudgetError> {
        match std::env::var(Self::ENV) {
            Err(std::env::VarError::NotPresent) => Ok(Self::default()),
            Err(std::env::VarError::NotUnicode(v)) => Err(BudgetError {
                var: Self::ENV,
                value: v.to_string_lossy().into_owned(),
            }),
            Ok(v) => Self::parse(&v).ok_or(BudgetError {
                var: Self::ENV,
                value: v,
            }),
        }
    }

    fn parse(text: &str) -> Option<Self> {
        let t = text.trim();
        let (digits, shift) = match t.char_indices().last()? {
            (i, 'K' | 'k') => (&t[..i], 10),
            (i, 'M' | 'm') => (&t[..i], 20),
            (i, 'G' | 'g') => (&t[..i], 30),
            _ => (t, 0),
        };
        let n: u64 = digits.parse().ok()?;
        let bytes = n.checked_mul(1u64 << shift)?;
        (bytes >= 1 << 20).then_some(Self::new(bytes))
    }

    /// Checks that `copies` buffers of `width x height` bytes fit the budget (checked
    /// arithmetic: no size overflows).
    pub fn check_frame(self, width: u32, height: u32, copies: u64) -> Result<(), VisionError> {
        let needed = u64::from(width)
            .checked_mul(u64::from(height))
            .and_then(|p| p.checked_mul(copies))
            .unwrap_or(u64::MAX);
        if needed > self.bytes {
            return Err(VisionError::OverBudget {
                width,
                height,
                copies,
                needed,
                budget: self.bytes,
            });
        }
        Ok(())
    }

    /// The largest image file read: the budget itself (a file larger than the memory its
    /// frame may take is refused unread).
    pub fn max_file_bytes(self) -> u64 {
        self.bytes
    }

    /// The image decoder's limits for this budget: at most [`crate::vision::MAX_SIDE`] per
    /// side and the budget as its allocation ceiling.
    pub fn decoder_limits(self) -> image::Limits {
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(super::MAX_SIDE);
        limits.max_image_height = Some(super::MAX_SIDE);
        limits.max_alloc = Some(self.bytes);
        limits
    }

    /// What a PNG decoder may allocate besides the pixels: its ancillary chunks (a colour
    /// profile inflated from `iCCP`, `tEXt`/`zTXt`/`iTXt` text, `eXIf`) and its row buffers.
    /// A 64th of the budget plus the largest row (`MAX_SIDE` pixels of 8 bytes): 16.25 MiB of
    /// the default budget.
    ///
    /// ```
    /// use ibvs::vision::MemoryBudget;
    /// assert_eq!(MemoryBudget::new(64 << 20).png_metadata_bytes(), (1 << 20) + (256 << 10));
    /// ```
    pub fn png_metadata_bytes(self) -> u64 {
        self.bytes / 64 + u64::from(super::MAX_SIDE) * 8
    }

    /// [`MemoryBudget::decoder_limits`] for a PNG: the PNG decoder applies its allocation
    /// ceiling to its ancillary chunks and row buffers alone (the pixels are checked against
    /// the budget from the header, [`MemoryBudget::check_frame`]), so the ceiling is
    /// [`MemoryBudget::png_metadata_bytes`]. A colour profile that would inflate beyond it is
    /// dropped (the frame is converted to luma without it); text or EXIF chunks beyond it make
    /// the image refused.
    pub fn png_decoder_limits(self) -> image::Limits {
        let mut limits = self.decoder_limits();
        limits.max_alloc = Some(self.png_metadata_bytes());
        limits
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_units_and_refuse_nonsense() {
        assert_eq!(MemoryBudget::parse("1G"), Some(MemoryBudget::new(1 << 30)));
        assert_eq!(
            MemoryBudget::parse("512m"),
            Some(MemoryBudget::new(512 << 20))
        );
        assert_eq!(
            MemoryBudget::parse("2097152"),
            Some(MemoryBudget::new(2 << 20))
        );
        for bad in ["", "G", "-1G", "1.5G", "1T", "100", "99999999999999999999G"] {
            assert_eq!(MemoryBudget::parse(bad), None, "{bad}");
        }
    }

    #[test]
    fn frame_sizes_are_multiplied_without_overflow() {
        let b = MemoryBudget::default();
        assert!(b.check_frame(4096, 4096, FRONT_END_COPIES).is_ok());
        let e = b.check_frame(u32::MAX, u32::MAX, u64::MAX).unwrap_err();
        assert!(matches!(
            e,
            VisionError::OverBudget {
                needed: u64::MAX,
                ..
            }
        ));
        // 32768 x 16000 x 9 bytes = 4.5 GiB: refused.
        assert!(b.check_frame(32768, 16000, FRONT_END_COPIES).is_err());
    }
}
