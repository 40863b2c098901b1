//! Reading frames from image files: every format the `image` crate decodes here (PNG, PNM, BMP,
//! JPEG, TIFF), colour converted to luma (docs/reference.md 2.1), with errors that name the file.

use super::{FRONT_END_COPIES, LoadError, MemoryBudget, check_size};
use image::{DynamicImage, GrayImage, ImageDecoder, ImageError, ImageFormat, ImageReader};
use std::io::{BufRead, BufReader, Cursor, ErrorKind, Read, Seek, SeekFrom};
use std::path::Path;

/// Bytes read to recognise the format before anything else is read.
const HEAD: usize = 16;

/// Reads an image file as an 8-bit gray frame that the front end can process, within the
/// memory budget [`MemoryBudget::from_env`] gives (1 GiB unless `IBVS_MEMORY_BUDGET` says
/// otherwise).
///
/// Only a regular file is read (a FIFO, socket or device is refused by its kind, without
/// blocking). The format is recognised from the first bytes (not the extension) before the
/// rest is read; a file larger than the budget is refused unread, and a frame whose decoding or whose copies
/// through the front end ([`FRONT_END_COPIES`]) would exceed the budget is refused from its
/// header, before its pixels are decoded. Colour is converted to luma. A missing, unreadable,
/// unsupported, truncated, empty or oversized image is an error naming the file.
///
/// ```
/// let err = ibvs::vision::load_gray("no/such/frame.png").unwrap_err();
/// assert_eq!(err.to_string(), "no/such/frame.png: no such file");
/// ```
pub fn load_gray(path: impl AsRef<Path>) -> Result<GrayImage, LoadError> {
    load_gray_within(path, MemoryBudget::from_env()?)
}

/// [`load_gray`] with an explicit memory budget.
pub fn load_gray_within(
    path: impl AsRef<Path>,
    budget: MemoryBudget,
) -> Result<GrayImage, LoadError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let unreadable = |e: std::io::Error| match e.kind() {
        ErrorKind::NotFound => LoadError::Missing { path: name.clone() },
        _ => LoadError::Unreadable {
            path: name.clone(),
            reason: e.to_string(),
        },
    };
    let max = budget.max_file_bytes();
    // Only a regular file is read: a FIFO, socket or device is refused by its kind, unopened
    // (a FIFO without a writer would block, a device could be read forever).
    let mut file = crate::files::open_regular(path).map_err(unreadable)?;
    let meta = file.metadata().map_err(unreadable)?;
    if meta.len() > max {
        return Err(LoadError::FileTooLarge {
            path: name,
            size: meta.len(),
            max,
        });
    }
    let mut head = Vec::with_capacity(HEAD);
    (&mut file)
        .take(HEAD as u64)
        .read_to_end(&mut head)
        .map_err(unreadable)?;
    let format = recognise(&head, &name)?;
    // The file is decoded as it is read: its bytes are never all held at once.
    file.seek(SeekFrom::Start(0)).map_err(unreadable)?;
    decode(BufReader::new(file), format, &name, budget)
}

/// Decodes an image held in memory (any format [`load_gray`] reads) as an 8-bit gray frame,
/// within `budget`; `name` names it in errors.
///
/// ```
/// use ibvs::vision::{MemoryBudget, decode_gray};
/// let frame = decode_gray(b"P5\n2 1\n255\n\x10\x20", "mem", MemoryBudget::default()).unwrap();
/// assert_eq!(frame.into_raw(), vec![0x10, 0x20]);
/// let err = decode_gray(b"P5\n30000 30000\n255\n", "mem", MemoryBudget::new(1 << 20)).unwrap_err();
/// assert!(err.to_string().starts_with("mem: a 30000x30000 frame needs"), "{err}");
/// ```
pub fn decode_gray(bytes: &[u8], name: &str, budget: MemoryBudget) -> Result<GrayImage, LoadError> {
    if bytes.len() as u64 > budget.max_file_bytes() {
        return Err(LoadError::FileTooLarge {
            path: name.to_string(),
            size: bytes.len() as u64,
            max: budget.max_file_bytes(),
        });
    }
    let format = recognise(&bytes[..bytes.len().min(HEAD)], name)?;
    decode(Cursor::new(bytes), format, name, budget)
}

/// The formats this build decodes (PNG and PNM always; the others by cargo feature).
const SUPPORTED: &[(ImageFormat, &str)] = &[
    (ImageFormat::Png, "PNG"),
    (ImageFormat::Pnm, "PNM"),
    #[cfg(feature = "bmp")]
    (ImageFormat::Bmp, "BMP"),
    #[cfg(feature = "jpeg")]
    (ImageFormat::Jpeg, "JPEG"),
    #[cfg(feature = "tiff")]
    (ImageFormat::Tiff, "TIFF"),
];

/// The format the first bytes announce.
fn recognise(head: &[u8], name: &str) -> Result<ImageFormat, LoadError> {
    let built = SUPPORTED
        .iter()
        .map(|(_, n)| *n)
        .collect::<Vec<_>>()
        .join(", ");
    match image::guess_format(head) {
        Ok(f) if SUPPORTED.iter().any(|(s, _)| *s == f) => Ok(f),
        Ok(f) if [ImageFormat::Bmp, ImageFormat::Jpeg, ImageFormat::Tiff].contains(&f) => {
            Err(LoadError::Unsupported {
                path: name.to_string(),
                reason: format!(
                    "it is {}, and this build of ibvs reads only {built} (cargo features `jpeg`, \
                     `tiff`, `bmp` add the others)",
                    f.extensions_str()
                        .first()
                        .copied()
                        .unwrap_or("?")
                        .to_uppercase()
                ),
            })
        }
        _ => Err(LoadError::Unsupported {
            path: name.to_string(),
            reason: format!("the content is not {built}"),
        }),
    }
}

/// Reads the header, checks the frame against the budget, then decodes the pixels.
fn decode(
    input: impl BufRead + Seek,
    format: ImageFormat,
    name: &str,
    budget: MemoryBudget,
) -> Result<GrayImage, LoadError> {
    let frame_error = |problem| LoadError::Frame {
        path: name.to_string(),
        problem,
    };
    let mut reader = ImageReader::with_format(input, format);
    // A PNG's ancillary chunks are allocated by its decoder before the pixels: a 2 MB iCCP
    // chunk can inflate to 2 GiB. They get a small share of the budget of their own.
    let png = format == ImageFormat::Png;
    reader.limits(if png {
        budget.png_decoder_limits()
    } else {
        budget.decoder_limits()
    });
    let decoder = reader.into_decoder().map_err(|e| match e {
        ImageError::Limits(l)
            if png && l.kind() == image::error::LimitErrorKind::InsufficientMemory =>
        {
            LoadError::TooLarge {
                path: name.to_string(),
                reason: format!(
                    "its ancillary chunks (text, EXIF, colour profile) need more than the {} bytes \
                     the memory budget leaves them",
                    budget.png_metadata_bytes()
                ),
            }
        }
        e => decode_error(name, e),
    })?;
    let (width, height) = decoder.dimensions();
    check_size(width, height).map_err(frame_error)?;
    // The decoded pixels and the gray frame made from them, or the frame and its copies
    // through the front end, whichever is more.
    let decoded = u64::from(decoder.color_type().bytes_per_pixel());
    budget
        .check_frame(width, height, (decoded + 1).max(FRONT_END_COPIES))
        .map_err(frame_error)?;
    let img = DynamicImage::from_decoder(decoder).map_err(|e| decode_error(name, e))?;
    Ok(img.into_luma8())
}

/// Reads an object mask: any nonzero pixel is object (returned as 255), zero is background.
///
/// The same errors as [`load_gray`].
pub fn load_mask(path: impl AsRef<Path>) -> Result<GrayImage, LoadError> {
    let mut mask = load_gray(path)?;
    for p in mask.iter_mut() {
        if *p != 0 {
            *p = 255;
        }
    }
    Ok(mask)
}

fn decode_error(name: &str, e: ImageError) -> LoadError {
    let path = name.to_string();
    match e {
        ImageError::Unsupported(u) => LoadError::Unsupported {
            path,
            reason: u.to_string(),
        },
        ImageError::IoError(io) if io.kind() == ErrorKind::UnexpectedEof => LoadError::Corrupt {
            path,
            reason: "unexpected end of file".into(),
        },
        ImageError::Limits(l) => LoadError::TooLarge {
            path,
            reason: l.to_string(),
        },
        // Decoding and parameter errors (bad headers, zero dimensions, short data) and other
        // I/O errors while decoding all mean the content is not a valid image.
        other => LoadError::Corrupt {
            path,
            reason: other.to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::VisionError;

    fn kind(bytes: &[u8]) -> LoadError {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("frame");
        std::fs::write(&path, bytes).unwrap();
        load_gray(&path).unwrap_err()
    }

    #[test]
    fn each_bad_file_has_its_own_error() {
        assert!(matches!(kind(b"plain text"), LoadError::Unsupported { .. }));
        assert!(matches!(
            kind(b"P5\n4 4\n255\nab"),
            LoadError::Corrupt { .. }
        ));
        match kind(b"P5\n0 3\n255\n") {
            LoadError::Corrupt { .. } => {}
            LoadError::Frame { problem, .. } => {
                assert!(matches!(problem, VisionError::EmptyImage { .. }))
            }
            other => panic!("{other}"),
        }
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(
            load_gray(dir.path()),
            Err(LoadError::Unreadable { .. })
        ));
    }

    #[test]
    fn colour_becomes_luma_and_masks_become_0_255() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.png");
        let rgb = image::RgbImage::from_fn(3, 1, |u, _| image::Rgb([0, (u * 100) as u8, 0]));
        rgb.save(&path).unwrap();
        let gray = load_gray(&path).unwrap();
        let want = image::DynamicImage::ImageRgb8(rgb).to_luma8();
        assert_eq!(gray, want);
        assert_eq!(load_mask(&path).unwrap().into_raw(), vec![0, 255, 255]);
    }
}
